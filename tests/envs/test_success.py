"""The ``held`` success of every task (the state the next option starts from) against the
thesis's instantaneous one, in hand-made situations on worlds built outside any env."""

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
from piratenav.envs.common import HeldSuccess, clamp_limit, clamped_halves
from piratenav.envs.config import EnvConfig
from piratenav.envs.enter_turn import tip_ahead_of_roll
from piratenav.envs.scenarios import PathStart, StraightStart, apply_start, first_bend, turn_path
from piratenav.robot import names as N
from piratenav.robot.model import RobotConfig, clamp_targets
from piratenav.pipes.presets import preset
from piratenav.sim.sensors import Sensors
from piratenav.sim.world import build_world

#: Servo-only drive config whose first action is the front V's apex: a test can clamp the front
#: V by setpoints alone.
SERVO_FRONT = {"action_space": "12", "clamp_joint": "bend_4", "forced_clamp": False}


def clamp_front_action(task: EnterTurnTask | BackTurnTask, diameter: float) -> np.ndarray:
    """The normalised action that clamps the front V (servo setpoints, wheels still)."""
    targets = clamp_targets(RobotConfig(), diameter, "front")
    joints = (N.BEND_4,) + tuple(j for j in N.JOINTS if j != N.BEND_4)
    action = np.zeros(task.action_space.shape, np.float32)
    for k, joint in enumerate(joints):
        action[k] = targets[joint] / (math.pi if joint == N.ROLL else 2.0)
    return action


def run(task, world, sensors, action: np.ndarray, seconds: float) -> list:
    """Apply ``action`` for ``seconds``; the evaluation of every control step."""
    out = []
    for _ in range(int(round(seconds / task.config.control_dt))):
        task.apply(action)
        world.step(n=task.config.substeps)
        out.append(task.evaluate(sensors.read()))
    return out


def test_held_success_waits_for_hold_seconds_without_a_break() -> None:
    config = EnvConfig(hold_seconds=0.5)
    held = HeldSuccess()
    steps = [(0.0, True), (0.3, True), (0.35, False), (0.4, True), (0.85, True), (0.9, True)]
    assert [held.update(config, t, True, ready) for t, ready in steps] == \
        [False, False, False, False, False, True]
    assert held.thesis
    thesis = HeldSuccess()
    assert thesis.update(EnvConfig(success_rule="thesis"), 0.0, True, False)
    assert not HeldSuccess().update(config.model_copy(update={"hold_seconds": 0.0}), 0.0, True,
                                    False)


def test_clamp_limit_is_the_fit_clamping_distance() -> None:
    robot = RobotConfig()
    # the fit in a 0.1 m pipe: the apex 0.05 m off the line of the outer wheels
    assert clamp_limit(robot, 0.1, 0.0) == pytest.approx(2.0 * math.sqrt(0.09**2 - 0.05**2))
    assert clamp_limit(robot, 0.1, 0.005) > clamp_limit(robot, 0.1, 0.0)
    assert clamp_limit(robot, 0.12, 0.0) < clamp_limit(robot, 0.1, 0.0)
    assert clamp_limit(robot, 0.25, 0.0) == 0.0  # too wide for a V to span


@pytest.fixture(scope="module")
def straight_world():
    world = build_world(preset("corner", lead_in=5, lead_out=1))
    return world, Sensors(world)


def test_rotate_roll_must_be_held_for_half_a_second_with_both_vs_clamped(straight_world) -> None:
    world, sensors = straight_world
    task = RotateTask(RotateConfig(action_space="6"))
    hold = clamp_targets(world.robot, world.diameter, "both")
    action = np.array([hold[j] / (math.pi if j == N.ROLL else 2.0) for j in N.JOINTS], np.float32)
    apply_start(world, StraightStart(2, 0.1, 1.0))
    task.attach(world, sensors, task.goal_for(1.0))
    evs = run(task, world, sensors, action, 1.0)
    assert all(ev.extra["success_thesis"] for ev in evs)
    assert clamped_halves(world, sensors.read(), task.config.clamp_tolerance) == (True, True)
    first = next(k for k, ev in enumerate(evs) if ev.success)
    assert 0.5 - 1e-6 <= (first + 1) * task.config.control_dt <= 0.55 + 1e-6
    assert not any(ev.success for ev in evs[:first])
    # outside the 5°: never, however long it is held
    apply_start(world, StraightStart(2, 0.1, 1.0 + math.radians(8.0)))
    task.attach(world, sensors, task.goal_for(1.0))
    assert not any(ev.success or ev.extra["success_thesis"]
                   for ev in run(task, world, sensors, action, 1.0))


def test_rotate_roll_reached_unclamped_is_thesis_success_only(straight_world) -> None:
    world, sensors = straight_world
    world.reset_robot((2, 0.1, 1.0), roll=1.0, posture="straight")
    held = RotateTask(RotateConfig(hold_seconds=0.0))
    held.attach(world, sensors, held.goal_for(1.0))
    reading = sensors.read()
    assert clamped_halves(world, reading, held.config.clamp_tolerance) == (False, False)
    ev = held.evaluate(reading)
    assert not ev.success and not ev.terminated and ev.extra["success_thesis"]
    thesis = RotateTask(RotateConfig(success_rule="thesis"))
    thesis.attach(world, sensors, thesis.goal_for(1.0))
    assert thesis.evaluate(reading).success
    world.reset_robot((2, 0.1, 1.0), roll=1.0, posture="fit")  # the fixture's posture again


def test_enter_turn_needs_the_front_v_clamped_in_the_chosen_outlet() -> None:
    world = build_world(preset("tee-horizontal", lead_in=4, lead_out=2))
    sensors = Sensors(world)
    net = world.network
    bend = first_bend(net)
    task = EnterTurnTask(EnterTurnConfig(goal="binary", **SERVO_FRONT))
    goal = task.goal_for(net, bend, goal="left")
    path = turn_path(net, bend, goal.port)
    arc = 0.5 * math.pi * path.radius
    # the front tip on the target: the thesis's success, but the front V is still in the tee
    apply_start(world, PathStart(bend, goal.port, arc + 0.225 - path.radius, path.radius))
    task.attach(world, sensors, goal)
    ev = task.evaluate(sensors.read())
    assert ev.extra["success_thesis"] and not ev.success and not ev.terminated
    # the front V past the tee in the outlet, first lying straight, then clamped
    apply_start(world, PathStart(bend, goal.port, arc + 0.40 - path.radius, path.radius))
    task.attach(world, sensors, goal)
    reading = sensors.read()
    assert goal.inside(reading.wheel_positions[3:6]) == (True, False)
    assert not task.evaluate(reading).success
    evs = run(task, world, sensors, clamp_front_action(task, world.diameter), 1.0)
    assert evs[-1].success and evs[-1].terminated and evs[-1].terms["end"] == 5000.0
    assert not evs[0].success  # the V needs time to close


def test_back_turn_needs_a_clamped_v_out_of_the_bend() -> None:
    world = build_world(preset("corner", lead_in=3, lead_out=6))
    sensors = Sensors(world)
    net = world.network
    bend = first_bend(net)
    task = BackTurnTask(BackTurnConfig(**SERVO_FRONT))
    goal = task.goal_for(net, bend)
    path = turn_path(net, bend, goal.port)
    apply_start(world, PathStart(bend, goal.port, 0.5 * math.pi * path.radius + 0.62, path.radius))
    task.attach(world, sensors, goal)
    ev = task.evaluate(sensors.read())
    assert ev.extra["success_thesis"] and not ev.success  # out, lying straight: not clamped
    evs = run(task, world, sensors, clamp_front_action(task, world.diameter), 1.0)
    assert evs[-1].success and evs[-1].terminated


def test_clamp_drive_end_counts_clamped_only() -> None:
    net = preset("straight", lead_in=4, lead_out=4)
    world = build_world(net)
    sensors = Sensors(world)
    task = ClampDriveTask(ClampDriveConfig())
    last = max(e.index for e in net.elements)
    s = net.elements[last].length - tip_ahead_of_roll(world.robot, world.diameter) - 0.005
    world.reset_robot((last, s, 0.0), roll=0.0, posture="straight")
    task.attach(world, sensors, task.goal_for(net))
    ev = task.evaluate(sensors.read())
    assert ev.extra["success_thesis"] and not ev.success
    world.reset_robot((last, s, 0.0), roll=0.0, posture="fit")  # the starts' clamp fit
    task.attach(world, sensors, task.goal_for(net))
    assert task.evaluate(sensors.read()).success
