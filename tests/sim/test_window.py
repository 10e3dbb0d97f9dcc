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


def test_randomised_robot_parameters_survive_a_rebuild() -> None:
    """What domain randomisation writes into the model (friction, masses, inertias, actuator
    gains) is carried into the rebuilt model, with the derived constants recomputed."""
    import mujoco

    world = build_world(preset("straight", lead_in=3, lead_out=14), window=WindowConfig())
    m = world.model
    geoms = world.robot_geoms
    m.geom_friction[geoms, 0] *= 1.3
    m.body_mass[1:] *= 0.8
    m.body_inertia[1:] *= 0.8
    m.actuator_gainprm[:, 0] *= 1.1
    m.actuator_biasprm[:, 1:3] *= 1.1
    mujoco.mj_setConst(m, world.data)  # (it uses the data as scratch: place the robot after)
    want = {k: getattr(m, k).copy() for k in ("body_mass", "body_inertia", "actuator_gainprm",
                                              "actuator_biasprm", "body_subtreemass")}
    friction = m.geom_friction[geoms].copy()
    pipe_geoms = len(world.pipe_elements)
    world.reset_robot()  # a windowed reset rebuilds around the placement
    world.set_wheel_speeds(6.0)
    for _ in range(200):
        if world.generation >= 2:
            break
        world.step(n=25)
    assert world.generation >= 2 and len(world.pipe_elements) != pipe_geoms
    assert np.array_equal(world.model.geom_friction[world.robot_geoms], friction)
    for k, v in want.items():
        assert np.array_equal(getattr(world.model, k), v), k


def test_a_windowed_env_keeps_its_randomisation_through_rebuilds() -> None:
    import gymnasium as gym

    import piratenav  # noqa: F401  (registers the ids)

    env = gym.make("piratenav/ClampDrive-v0", randomize=True,
                   window=WindowConfig(radius=0.5, shift=0.2)).unwrapped
    _, info = env.reset(seed=3)
    world = env.world
    nominal = env._slot.nominal["geom_friction"][:, 0]
    generation = world.generation
    world.set_wheel_speeds(6.0)  # the clamp of the reset holds; drive on it
    for _ in range(200):
        if world.generation > generation:
            break
        world.step(n=env.config.substeps)
    assert world.generation > generation, "the window moved with the robot"
    assert np.allclose(world.model.geom_friction[world.robot_geoms, 0],
                       nominal * info["dr_friction"])
    with pytest.raises(InputError, match="window"):
        gym.make("piratenav/ClampDrive-v0", window=0.5)
