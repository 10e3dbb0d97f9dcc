"""The windowed world: only the pipe near the robot is simulated, and the model follows it."""

from __future__ import annotations

import numpy as np
import pytest

from piratenav.errors import InputError
from piratenav.pipes.presets import preset
from piratenav.pipes.collision import GeometryConfig
from piratenav.sim.world import (WindowConfig, build_world, health_check, network_piece_arrays,
                                window_elements, window_pieces)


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
    assert set(np.unique(world.pipe_elements)) <= set(window_elements(net, world.window_centre, 0.5))
    assert len(np.unique(world.pipe_elements)) < len(net.elements)


@pytest.mark.parametrize("name", ["tee-horizontal", "corner", "reducer"])
def test_window_keeps_every_piece_within_reach(name: str) -> None:
    """No piece that reaches into the window is left out, and none left in lies wholly outside."""
    net = preset(name)
    pos, quat, half, elements = network_piece_arrays(net, GeometryConfig())
    radius = 0.3
    rng = np.random.default_rng(0)
    for centre in net._lookup[0].data[rng.choice(len(net._lookup[0].data), 20)]:
        keep = window_pieces(pos, half, centre, radius)
        # the farthest any point of a box lies from its centre is its half-diagonal
        nearest = np.linalg.norm(pos - centre, axis=1) - np.linalg.norm(half, axis=1)
        corners = pos[:, None, :] + np.einsum("nij,nkj->nki", _mats(quat),
                                              half[:, None, :] * _SIGNS[None])
        reach = np.linalg.norm(corners - centre, axis=2).min(axis=1)
        assert np.all(keep[reach <= radius]), "a piece with a corner in the window was dropped"
        assert np.all(nearest[keep] <= radius)
        assert 0 < keep.sum() < len(keep)


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def _mats(quat: np.ndarray) -> np.ndarray:
    import mujoco

    out = np.zeros((len(quat), 9))
    for k, q in enumerate(quat):
        mujoco.mju_quat2Mat(out[k], q)
    return out.reshape(-1, 3, 3)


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
