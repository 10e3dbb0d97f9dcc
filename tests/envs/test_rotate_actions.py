"""Rotate's ``6+2+2`` action space: apex switches and wheels-free actions express the operator."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from piratenav.envs.actions import drive_action_map, rotate_action_map
from piratenav.rl.demos import demo_seed, operator_action, record_episode, replay
from piratenav.robot import names as N


@pytest.fixture(scope="module")
def rotate_env():
    env = gym.make("piratenav/Rotate-v0", action_space="6+2+2").unwrapped
    env.reset(seed=0)
    yield env
    env.close()


def test_layout_and_size() -> None:
    amap = rotate_action_map("6+2+2")
    assert amap.size == 10 and amap.space().shape == (10,)
    assert amap.layout == tuple(f"{j}_setpoint" for j in N.JOINTS) + (
        "bend_1_clamp", "bend_4_clamp", "back_wheels_free", "front_wheels_free")
    assert amap.switches == (6, 7, 8, 9)
    obs = gym.make("piratenav/Rotate-v0", action_space="6+2+2").observation_space
    assert obs["state"].shape == (41,)  # the default 5+1's 37, with a 10-wide previous action


def test_old_variants_unchanged() -> None:
    for variant, layout0 in (("6", "bend_1_setpoint"), ("5+1", "bend_1_velocity")):
        amap = rotate_action_map(variant)
        assert amap.size == 6 and amap.layout[0] == layout0 and amap.switches == ()
    assert [drive_action_map(v).size for v in ("9", "9-backward", "10", "12")] == [9, 9, 10, 12]
    ticks = [np.array([0.3, -1.0, 0.9, 0.2, -0.2, 1.0]), np.array([-0.1, -0.7, 0.5, 0.4, 0.0, 0.6])]
    for amap in (rotate_action_map("5+1"), drive_action_map("9")):
        t = [np.resize(x, amap.size) for x in ticks]
        np.testing.assert_array_equal(amap.step_action(t),
                                      np.clip(np.mean(t, axis=0), -1, 1).astype(np.float32))


def test_switches_set_modes_and_wheels(rotate_env) -> None:
    world, c = rotate_env.world, rotate_env.world.robot
    amap = rotate_env.task.action_map
    hold = amap.start_hold(world)
    assert hold is not None and hold.shape == (6,)
    world.data.qpos[world.wheel_qpos] = hold + 0.1  # the braked wheels have turned 0.1 rad
    action = np.r_[np.full(6, 0.25), 0.5, -0.3, 1.0, -1.0]
    ctrl = amap.ctrl(action, world, hold)
    assert world.clamp_mode(N.BEND_1) == "velocity" and world.clamp_mode(N.BEND_4) == "position"
    assert ctrl[N.APEX_VELOCITY_CTRL[N.BEND_1]] == pytest.approx(0.5 * c.clamp_max_speed)
    assert ctrl[N.APEX_VELOCITY_CTRL[N.BEND_4]] == 0.0
    assert ctrl[N.JOINT_INDEX[N.BEND_4]] == pytest.approx(0.25 * c.bend_range)
    qvel = world.data.qvel[world.wheel_dof]
    np.testing.assert_allclose(ctrl[N.WHEEL_CTRL][:3], qvel[:3])  # back wheels free
    np.testing.assert_allclose(ctrl[N.WHEEL_CTRL][3:], -amap.brake_gain * 0.1)  # front braked
    angle = world.data.qpos[world.wheel_qpos]
    np.testing.assert_allclose(hold[:3], angle[:3])  # the free wheels' hold follows them
    assert not np.allclose(hold[3:], angle[3:])
    with pytest.raises(ValueError, match="hold"):
        amap.ctrl(action, world)
    rotate_env.reset(seed=0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_operator_action_round_trips(rotate_env, seed: int) -> None:
    """ctrl of an action → the operator's action for that ctrl → the same ctrl."""
    world, amap = rotate_env.world, rotate_env.task.action_map
    rng = np.random.default_rng(seed)
    action = rng.uniform(-1, 1, amap.size)
    action[8:] = [1.0, -1.0] if seed % 2 else [-1.0, 1.0]
    ctrl = amap.ctrl(action, world, amap.start_hold(world))
    world.data.ctrl[:] = ctrl
    free = np.repeat(action[8:] >= 0.0, 3)
    back = operator_action(amap, world, rotate_env.config.control_dt, free)
    assert np.array_equal(back[6:] >= 0.0, action[6:] >= 0.0)
    np.testing.assert_allclose(amap.ctrl(back, world, amap.start_hold(world)), ctrl, atol=1e-6)
    rotate_env.reset(seed=0)


def test_step_action_majority_switches() -> None:
    amap = rotate_action_map("6+2+2")
    ticks = [np.r_[np.full(6, k / 10), 0.5, -1.0, 1.0, -1.0] for k in range(5)]
    ticks[0][6] = ticks[1][6] = -1.0  # bend_1 switched to velocity two ticks in
    ticks[4][8] = -1.0  # the back wheels braked at the last tick
    a = amap.step_action(ticks)
    np.testing.assert_allclose(a[:6], 0.2)
    assert a[6] == pytest.approx(0.5) and a[7] == -1.0 and a[8] == 1.0 and a[9] == -1.0


def test_replayed_operator_rolls() -> None:
    """The operator's swaps, derived into 6+2+2 actions, roll the robot again on replay (a short
    demonstration: a 5.5 s episode)."""
    env = gym.make("piratenav/Rotate-v0", action_space="6+2+2", success_halves="both",
                   randomize=True).unwrapped
    seed = demo_seed(0, 24)
    rec = record_episode(env, seed)
    assert rec.success
    actions = np.stack(rec.actions)
    assert np.any(actions[:, 6:8] >= 0.0) and np.any(actions[:, 6:8] < 0.0)  # both apex modes
    assert np.any(actions[:, 8:] >= 0.0)  # some wheels roll freely
    assert replay(env, seed, actions)
    env.close()


def test_relative_setpoints_add_to_the_joint_angles(rotate_env) -> None:
    """``6+2+2-relative``: a setpoint is the joint's angle plus ``a · RELATIVE_RANGE``, so the
    zero action holds the current pose; switches and wheels read as in ``6+2+2``."""
    from piratenav.envs.actions import RELATIVE_RANGE

    world = rotate_env.world
    relative, absolute = rotate_action_map("6+2+2-relative"), rotate_action_map("6+2+2")
    assert relative.layout == absolute.layout and relative.switches == absolute.switches
    hold = relative.start_hold(world)
    q = world.joint_angles()
    action = np.r_[np.zeros(6), -1.0, -1.0, -1.0, -1.0]
    action[N.ROLL_INDEX] = 0.5
    ctrl = relative.ctrl(action, world, hold)
    expected = q.copy()
    expected[N.ROLL_INDEX] += 0.5 * RELATIVE_RANGE
    np.testing.assert_allclose(ctrl[:6], expected)
    np.testing.assert_allclose(absolute.ctrl(action, world, hold)[:6] != expected, True)
    # a forced apex runs at the operator's clamp speed whatever the switch's size
    from piratenav.control.config import ScriptedConfig

    for size in (0.1, 1.0):
        action[6] = size
        ctrl = relative.ctrl(action, world, hold)
        assert world.clamp_mode(N.BEND_1) == "velocity"
        assert ctrl[N.APEX_VELOCITY_CTRL[N.BEND_1]] == pytest.approx(ScriptedConfig().clamp_speed)


def test_mixed_setpoints_keep_the_apexes_absolute(rotate_env) -> None:
    """``6+2+2-mixed``: bends and roll relative to the joint angles, the apexes absolute."""
    from piratenav.envs.actions import RELATIVE_RANGE, joint_ranges

    world = rotate_env.world
    mixed = rotate_action_map("6+2+2-mixed")
    assert mixed.layout == rotate_action_map("6+2+2").layout
    assert mixed.absolute_joints == N.APEX_JOINTS
    hold = mixed.start_hold(world)
    q = world.joint_angles()
    action = np.r_[np.full(6, 0.4), -1.0, -1.0, -1.0, -1.0]
    ctrl = mixed.ctrl(action, world, hold)
    ranges = joint_ranges(world.robot)
    for j in N.JOINTS:
        i = N.JOINT_INDEX[j]
        expected = 0.4 * ranges[i] if j in N.APEX_JOINTS else q[i] + 0.4 * RELATIVE_RANGE
        assert ctrl[i] == pytest.approx(expected), j


def test_rotate_observes_joint_velocities_and_roll_errors() -> None:
    from piratenav.envs.rotate import JOINT_SPEED_BOUND

    env = gym.make("piratenav/Rotate-v0", action_space="6+2+2", observe_joint_velocities=True,
                   observe_roll_errors=True).unwrapped
    obs, _ = env.reset(seed=3)
    assert obs["state"].shape == (49,)  # 41, the joints' 6 velocities, the halves' 2 roll errors
    names = [f.name for f in env.task.state_fields()]
    assert names[-2:] == ["joint_velocities", "roll_errors"]
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
    state, goal = obs["state"], float(obs["goal"][0])
    roll, roll_back = state[37], state[38]
    wrap = lambda a: (a + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    np.testing.assert_allclose(state[47:], [wrap(roll - goal), wrap(roll_back - goal)], atol=1e-5)
    qvel = np.clip(env.world.data.qvel[env.world.joint_dof], -JOINT_SPEED_BOUND, JOINT_SPEED_BOUND)
    np.testing.assert_allclose(state[41:47], qvel, atol=1e-5)
    env.close()
