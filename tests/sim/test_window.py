"""The windowed world: only the pipe near the robot is simulated, and the model follows it."""

from __future__ import annotations

import numpy as np
import pytest

from piratenav.errors import InputError
from piratenav.pipes.presets import preset
from piratenav.sim.world import WindowConfig, build_world, health_check, window_elements


def _drive(world, steps: int) -> np.ndarray:
    world.set_wheel_speeds(6.0)
    xs = []
    for _ in range(steps):
        world.step(n=25)
        xs.append(world.root_position().copy())
    return np.array(xs)


def test_windowed_rollout_matches_the_full_model() -> None:
    net = preset("straight", lead_in=3, lead_out=14)
    full = _drive(build_world(net), 120)
    windowed_world = build_world(net, window=WindowConfig())
    windowed = _drive(windowed_world, 120)
    assert windowed_world.generation >= 2, "the window moved with the robot"
    assert full[-1, 0] > 0.6
    assert np.abs(full - windowed).max() < 2e-3
    assert health_check(windowed_world) == []


def test_window_keeps_only_nearby_elements() -> None:
    net = preset("straight", lead_in=3, lead_out=14)
    world = build_world(net, window=WindowConfig(radius=0.5, shift=0.2))
    assert set(np.unique(world.pipe_elements)) == set(window_elements(net, world.window_centre, 0.5))
    assert len(np.unique(world.pipe_elements)) < len(net.elements)


def test_reset_moves_the_window() -> None:
    net = preset("straight", lead_in=3, lead_out=14)
    world = build_world(net, window=WindowConfig())
    far = max(e.index for e in net.elements)
    world.reset_robot(start=(far - 2, 0.075, 0.0))
    assert far in set(world.pipe_elements.tolist())
    _drive(world, 5)
    assert health_check(world) == []


def test_bad_window() -> None:
    with pytest.raises(InputError, match="window"):
        WindowConfig(radius=0.3, shift=0.5)
