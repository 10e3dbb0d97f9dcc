"""``left network`` is a tip beyond an open port and in no other pipe: a dead end whose open
port points at the pipe the robot drives does not end the robot's episode."""

from __future__ import annotations

import numpy as np

from piratenav.envs.base import in_another_pipe
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate


def test_a_point_in_one_pipe_is_in_another_pipe_than_any_other_element() -> None:
    net = generate(NetworkConfig(segments=3), np.random.default_rng(4))
    a = net.elements[1]
    p = a.centre
    other = next(e.index for e in net.elements if e.index != a.index)
    assert in_another_pipe(net, p, other)
    assert not in_another_pipe(net, p, a.index)  # its own pipe does not count
    far = p + np.array([0.0, 0.0, 10.0])
    assert not in_another_pipe(net, far, other)  # outside every pipe
