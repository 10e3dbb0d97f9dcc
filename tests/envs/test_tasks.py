"""Tasks attached to a World + Sensors built outside any env (how a top-level policy runs a
frozen sub-policy as an option), their terminations, and the action maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from piratenav.envs import (
    BackTurnConfig,
    BackTurnTask,
    ClampDriveConfig,
    ClampDriveTask,
    EnterTurnConfig,
    EnterTurnTask,
    RotateConfig,
    RotateTask,
)
from piratenav.envs.actions import drive_action_map, rotate_action_map
from piratenav.envs.enter_turn import tip_ahead_of_roll
from piratenav.envs.scenarios import (
    PathStart,
    StraightStart,
    apply_start,
    first_bend,
    path_joints,
    turn_path,
)
from piratenav.pipes.goals import outlets
from piratenav.pipes.presets import preset
from piratenav.sim.sensors import Sensors
from piratenav.sim.world import build_world, health_check


@pytest.fixture(scope="module")
def tee_world():
    world = build_world(preset("tee-horizontal", lead_in=4, lead_out=5))
    return world, Sensors(world)


def test_enter_turn_option_right_and_wrong_target(tee_world) -> None:
    world, sensors = tee_world
    net = world.network
    bend = first_bend(net)
    task = EnterTurnTask(EnterTurnConfig(goal="binary", success_rule="thesis"))
    goal = task.goal_for(net, bend, goal="left")
    assert goal.binary == "left"
    arc_past = lambda r: 0.5 * math.pi * r + 0.225 - r  # noqa: E731  front tip on the target
    for port, success in ((goal.port, True), (next(p for p in outlets(net, bend) if p != goal.port),
                                               False)):
        path = turn_path(net, bend, port)
        apply_start(world, PathStart(bend, port, arc_past(path.radius), path.radius))
        task.attach(world, sensors, goal)
        reading = sensors.read()
        obs = task.observe(reading)
        assert task.observation_space.contains(obs)
        assert obs["goal"][0] == pytest.approx(-math.pi / 2)
        ev = task.evaluate(reading)
        assert ev.terminated and ev.success is success and ev.wrong_target is (not success)
        assert ev.terms["end"] == (5000.0 if success else -5000.0)
        assert ev.reward == pytest.approx(sum(ev.terms.values()))


def test_enter_turn_map_state_places_the_robot_in_the_turn(tee_world) -> None:
    """The map state says where the robot is in the turn: on the target (the front tip past the
    junction along the outlet, the rear still before it along the incoming axis), the junction
    ahead-and-sideways in the front section's frame, the outlet axis the front's own heading."""
    from piratenav.envs.enter_turn import MAP_STATE_FIELDS, section_frame

    world, sensors = tee_world
    net = world.network
    bend = first_bend(net)
    task = EnterTurnTask(EnterTurnConfig(goal="binary", map_state=True))
    goal = task.goal_for(net, bend, goal="right")
    path = turn_path(net, bend, goal.port)
    apply_start(world, PathStart(bend, goal.port, 0.5 * math.pi * path.radius + 0.1, path.radius))
    task.attach(world, sensors, goal)
    reading = sensors.read()
    obs = task.observe(reading)
    assert task.observation_space.contains(obs)
    n = sum(f.size for f in MAP_STATE_FIELDS)
    assert n == 25 and obs["state"].shape[0] == 44 + n
    m = obs["state"][-n:]
    offset, axis_in, axis_out, coords = m[:3], m[3:6], m[6:9], m[9:].reshape(8, 2)
    frame = section_frame(reading.module_quats[-1])
    assert frame @ offset == pytest.approx(goal.junction - task.front(), abs=1e-5)
    assert np.linalg.norm(axis_in) == pytest.approx(1.0, abs=1e-5)
    assert axis_out[0] > 0.9  # the front section points along the outlet
    assert coords[-1, 1] > 0.1  # front tip past the junction along the outlet
    assert coords[0, 0] < -0.05  # rear tip still before it along the incoming axis
    assert np.all(np.diff(coords[1:4, 0]) > 0)  # back wheels ordered along the incoming axis
    assert coords[6, 1] > 0.0  # wheel 5 in the outlet


@pytest.mark.parametrize("env_id", ["piratenav/EnterTurn-v0", "piratenav/BackTurn-v0"])
def test_the_clamp_margins_say_which_v_counts_as_clamped(env_id: str) -> None:
    """``observe_clamp``: the state ends with both V's clamp margins, at least 0 exactly where
    the task counts the V clamped; the rest of the state is as without it."""
    import gymnasium as gym

    from piratenav.envs.common import CLAMP_MARGIN_FIELDS, clamped_halves

    env = gym.make(env_id, map_state=True, observe_clamp=True, randomize=True).unwrapped
    plain = gym.make(env_id, map_state=True, randomize=True).unwrapped
    assert env.observation_space["state"].shape[0] == plain.observation_space["state"].shape[0] \
        + sum(f.size for f in CLAMP_MARGIN_FIELDS)
    env.action_space.seed(0)
    starts = set()
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        plain_obs, _ = plain.reset(seed=seed)
        np.testing.assert_allclose(obs["state"][:-2], plain_obs["state"])
        starts.add(bool(obs["state"][-1] >= 0.0))
        for _ in range(15):
            reading = env.sensors.read(with_image=False)
            clamped = clamped_halves(env.world, reading, env.config.clamp_tolerance)
            assert tuple(bool(m >= 0.0) for m in obs["state"][-2:]) == clamped
            obs, *_ = env.step(env.action_space.sample())
    # an enter turn starts clamped in the straight; a back turn starts bent, the front V not
    # yet counted as clamped in the exit: between them both signs are checked
    assert starts == {env_id.endswith("EnterTurn-v0")}
    env.close()
    plain.close()


def test_enter_turn_goal_none_accepts_either_outlet(tee_world) -> None:
    world, sensors = tee_world
    net = world.network
    bend = first_bend(net)
    task = EnterTurnTask(EnterTurnConfig(goal="none", success_rule="thesis"))
    assert "goal" not in task.observation_space.spaces
    ports = outlets(net, bend)
    path = turn_path(net, bend, ports[1])
    apply_start(world, PathStart(bend, ports[1], 0.5 * math.pi * path.radius + 0.225 - path.radius,
                                 path.radius))
    task.attach(world, sensors, task.goal_for(net, bend, port=ports[0]))
    ev = task.evaluate(sensors.read())
    assert ev.success and not ev.wrong_target


def test_option_runs_steps_on_a_running_world(tee_world) -> None:
    world, sensors = tee_world
    net = world.network
    task = EnterTurnTask(EnterTurnConfig(goal="directional", action_space="12"))
    world.reset_robot(roll=0.3)
    task.attach(world, sensors, task.goal_for(net, first_bend(net), goal=3))  # +y
    reading = sensors.read()
    t0 = world.data.time
    for _ in range(5):
        task.apply(np.ones(12, np.float32))
        world.step(n=task.config.substeps)
        reading = sensors.read()
        ev = task.evaluate(reading)
    assert world.data.time == pytest.approx(t0 + 5 * 0.05)
    assert ev.distance > 0.0  # drove forward
    assert not ev.terminated
    np.testing.assert_array_equal(task.observe(reading)["state"][27:39], np.ones(12))


def test_clamp_drive_success_at_the_segment_end() -> None:
    net = preset("straight", lead_in=4, lead_out=4)
    world = build_world(net)
    sensors = Sensors(world)
    task = ClampDriveTask(ClampDriveConfig())
    goal = task.goal_for(net)
    last = max(e.index for e in net.elements)
    length = net.elements[last].length
    s = length - tip_ahead_of_roll(world.robot, world.diameter) - 0.005
    starts = ((StraightStart(None, 0.0, 0.0), False), (StraightStart(last, s, 0.0), True))
    for start, success in starts:
        apply_start(world, start)
        task.attach(world, sensors, goal)
        ev = task.evaluate(sensors.read())
        assert ev.success is success and ev.terminated is success
        assert (ev.terms["end"] > 0) is success


def test_back_turn_success_once_out_of_the_bend() -> None:
    world = build_world(preset("corner", lead_in=3, lead_out=6))
    sensors = Sensors(world)
    net = world.network
    bend = first_bend(net)
    task = BackTurnTask(BackTurnConfig(success_rule="thesis"))
    goal = task.goal_for(net, bend)
    path = turn_path(net, bend, goal.port)
    arc = 0.5 * math.pi * path.radius
    for tip, success in ((arc + 0.25, False), (arc + 0.62, True)):
        apply_start(world, PathStart(bend, goal.port, tip, path.radius))
        task.attach(world, sensors, goal)
        assert task.evaluate(sensors.read()).success is success


def test_rotate_success_within_tolerance() -> None:
    world = build_world(preset("corner", lead_in=5, lead_out=1))
    sensors = Sensors(world)
    task = RotateTask(RotateConfig(success_rule="thesis"))
    cases = ((1.0, True), (1.0 + math.radians(4.0), True), (1.0 + math.radians(8), False))
    for roll, success in cases:
        apply_start(world, StraightStart(2, 0.1, roll))
        task.attach(world, sensors, task.goal_for(1.0))
        ev = task.evaluate(sensors.read())
        assert ev.success is success
        assert ev.terms["angle"] == pytest.approx(-4.0 * abs(roll - 1.0), abs=1e-6)


@pytest.mark.parametrize("name", ["corner", "tee-horizontal", "tee-longitudinal", "tee-downwards"])
def test_bent_placement_matches_the_model(name: str) -> None:
    """The wheels land where the path says (checks the kinematics' sign conventions)."""
    world = build_world(preset(name, lead_in=3, lead_out=5))
    net = world.network
    bend = first_bend(net)
    for port in outlets(net, bend):
        path = turn_path(net, bend, port)
        tip = 0.5 * math.pi * path.radius + 0.25
        pts, _, _ = path_joints(world.robot, path, tip)
        apply_start(world, PathStart(bend, port, tip, path.radius))
        np.testing.assert_allclose(world.wheel_positions(), pts[:6], atol=1e-6)
        assert health_check(world) == []


def test_drive_action_maps(tee_world) -> None:
    world, _ = tee_world
    world.reset_robot()
    speed, vmax = world.robot.wheel_max_speed, world.robot.clamp_max_speed
    base = np.zeros(9)
    base[6:9] = [-0.5, -0.5, 0.25]
    nine = drive_action_map("9").ctrl(base, world)
    np.testing.assert_allclose(nine[6:12], [0.5 * speed, 0.5 * speed, 0.25 * speed, 0, 0, 0])
    assert nine[12] == pytest.approx(0.5 * vmax) and nine[13] == 0.0
    back = drive_action_map("9-backward").ctrl(base, world)
    np.testing.assert_allclose(back[6:9], [-0.5 * speed, -0.5 * speed, -0.25 * speed])
    ten = np.append(base, -0.1)
    np.testing.assert_allclose(drive_action_map("10").ctrl(ten, world)[6:9], back[6:9])
    twelve = drive_action_map("12").ctrl(np.r_[np.zeros(6), -np.ones(6)], world)
    np.testing.assert_allclose(twelve[6:12], speed)
    half = np.r_[np.zeros(6), -0.5, 0.5, 0.0, 1.0, -1.0, 0.25]
    signed = drive_action_map("12-signed").ctrl(half, world)  # linear: backward where negative
    np.testing.assert_allclose(signed[6:12], half[6:] * speed)
    off = drive_action_map("9", forced_clamp=False).ctrl(np.r_[0.5, np.zeros(8)], world)
    assert off[0] == pytest.approx(0.5 * world.robot.bend_range) and off[12] == 0.0
    front = drive_action_map("9", clamp_joint="bend_4").ctrl(np.r_[1.0, np.zeros(8)], world)
    assert front[13] == pytest.approx(vmax) and front[12] == 0.0
    rot6 = rotate_action_map("6").ctrl(np.r_[0, 0, 1.0, 0, 0, 0], world)
    assert rot6[2] == pytest.approx(math.pi) and not rot6[6:].any()
    assert rotate_action_map("5+1").layout[0] == "bend_1_velocity"
    with pytest.raises(ValueError):
        drive_action_map("9").ctrl(np.zeros(12), world)


def test_hidden_previous_action_is_zeros_in_env_and_demonstrations() -> None:
    """``observe_previous_action=false`` zeros the state's previous-action entries (shape kept),
    and cloning zeroes them in recorded demonstrations the same way."""
    from piratenav.envs.base import field_slice
    from piratenav.rl.bc import hide_previous_action
    from piratenav.rl.config import make_config as run_config

    from tests.envs.helpers import CLAMP, make

    seen, hidden = make(CLAMP), make(CLAMP, observe_previous_action=False)
    a = np.full(seen.action_space.shape, 0.5, np.float32)
    for env in (seen, hidden):
        env.reset(seed=5)
    s_seen, s_hidden = seen.step(a)[0]["state"], hidden.step(a)[0]["state"]
    cut = field_slice(seen.task.state_fields(), "previous_action")
    assert np.allclose(s_seen[cut], 0.5) and np.all(s_hidden[cut] == 0.0)
    mask = np.ones(s_seen.shape, bool)
    mask[cut] = False
    assert np.allclose(s_seen[mask], s_hidden[mask], atol=1e-6)
    obs = {"state": np.stack([s_seen, s_seen])}
    hide_previous_action(obs, run_config("clamp-drive", {"env.observe_previous_action": False}))
    assert np.all(obs["state"][:, cut] == 0.0) and np.allclose(obs["state"][:, mask], s_seen[mask])
    kept = {"state": np.stack([s_seen])}
    hide_previous_action(kept, run_config("clamp-drive"))
    assert np.array_equal(kept["state"][0], s_seen)
