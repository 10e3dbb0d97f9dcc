"""The scripted baseline controller (thesis §3.5's manual moves, §4.2's roll): postures, the
turn path, the controller's roll, bad input, and short end-to-end runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from piratenav.errors import InputError
from piratenav.pipes.presets import preset
from piratenav.robot import RobotConfig, clamp_pose
from piratenav.robot import names as N
from piratenav.control import (
    ScriptedConfig,
    ScriptedController,
    posture,
    run_scripted,
    turn_path,
)
from piratenav.pipes.route import plan_scripted_route, roll_angle, route_line
from piratenav.sim import build_world, health_check


def test_standard_posture_is_the_model_clamp_pose() -> None:
    cfg = RobotConfig()
    d = 0.1
    e = d / 2 - cfg.wheel_radius
    ours = posture(cfg, e, -e, "both")
    theirs = clamp_pose(cfg, d)
    for k, j in enumerate(N.JOINTS):
        assert ours.get(k, 0.0) == pytest.approx(theirs[j], abs=1e-9)


def test_turn_path_runs_along_the_outer_wall_then_the_exit_axis() -> None:
    e, r = 0.025, 0.06
    path = turn_path(e, r, 0.0)
    assert np.allclose(path.points[0], [-r - 1.5, -e])
    assert np.allclose(path.points[-1], [0.0, -e + r + 1.5])
    # the arc is tangent-continuous: no sample step longer than the sampling
    steps = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
    assert steps.max() < 0.0021
    # a chord ahead lies on the path at the requested distance
    p = np.array([-0.1, -e])
    q = path.chord(p, 0.09)
    assert np.linalg.norm(q - p) == pytest.approx(0.09, abs=1e-6)
    assert np.min(np.linalg.norm(path.points - q, axis=1)) < 1e-3


@pytest.mark.parametrize("roll", [0.0, 1.0, -2.5])
def test_the_controllers_roll_matches_the_placement_convention(roll: float) -> None:
    net = preset("straight")
    world = build_world(net, roll=roll)
    ctl = ScriptedController(world, route_line(net, plan_scripted_route(net)[0]))
    assert ctl.roll("back") == pytest.approx(roll, abs=1e-6)
    assert ctl.roll("front") == pytest.approx(roll, abs=1e-6)
    assert roll_angle(world.placement.axis, world.placement.up) == pytest.approx(roll, abs=1e-9)


@pytest.mark.parametrize("goal", ["up", 4, 7, True, 2.5])
def test_a_bad_goal_raises_input_error(goal: object) -> None:
    with pytest.raises(InputError, match="goal"):
        run_scripted(preset("tee-horizontal"), goal=goal)  # type: ignore[arg-type]


def test_a_goal_without_a_bend_raises_input_error() -> None:
    with pytest.raises(InputError, match="goal"):
        run_scripted(preset("straight"), goal="left")
    with pytest.raises(InputError, match="target"):
        run_scripted(preset("tee-horizontal"), goal="left", target=8)


def test_straight_succeeds_quickly() -> None:
    r = run_scripted(preset("straight"), seed=0)
    assert r.success and r.reason == "reached target"
    assert r.sim_time < 15.0
    assert r.distance > 0.6
    assert r.elements_visited[-1] == 7


def test_a_corner_run_is_deterministic_and_frames_are_delivered() -> None:
    frames: list[float] = []
    a = run_scripted(preset("corner", rotation=1), seed=3,
                     on_frame=lambda w: frames.append(w.data.time), frame_every=10)
    b = run_scripted(preset("corner", rotation=1), seed=3)
    assert (a.success, a.reason, a.sim_time, a.distance) == \
        (b.success, b.reason, b.sim_time, b.distance)
    assert a.moves == b.moves
    assert a.success, a.to_dict()
    assert frames and np.allclose(np.diff(frames), 0.1)
    assert math.isclose(a.start_roll, b.start_roll)


def test_a_tee_is_entered_into_the_requested_branch() -> None:
    r = run_scripted(preset("tee-horizontal"), goal="right", seed=0)
    assert r.success, r.to_dict()
    assert r.target == 8 and 5 in r.elements_visited and 9 not in r.elements_visited


def test_a_short_time_limit_ends_in_timeout() -> None:
    r = run_scripted(preset("straight"), seed=1, max_sim_time=1.0)
    assert not r.success and r.reason == "timeout"


def test_primitives_drive_both_ways_and_unclamp_a_half() -> None:
    net = preset("straight")
    order, _, _ = plan_scripted_route(net)
    world = build_world(net)
    ctl = ScriptedController(world, route_line(net, order))
    ctl.wait(0.3)
    ctl.clamp("both")
    s0 = ctl.tip_s
    ctl.drive(5.0, until=lambda: ctl.tip_s > s0 + 0.08)
    s1 = ctl.tip_s
    ctl.drive(-5.0, until=lambda: ctl.tip_s < s1 - 0.04)
    assert s1 - ctl.tip_s >= 0.04
    ctl.drive(5.0, until=lambda: ctl.tip_s > s1, wheels=[0, 1, 2])  # the back wheels alone
    ctl.unclamp("back")
    ctl.wait(0.3)
    forces, sides = world.wheel_contact_forces(), world.wheel_contact_sides()
    # the back apex wheel left wall B (it rests on wall A with its weight); the front holds
    assert abs(world.joint_angles()[0]) < 0.05 and sides[1] != 1.0 and forces[1] < 5.0
    assert min(forces[3:]) > 5.0 and list(sides[3:]) == [-1.0, 1.0, -1.0]
    assert health_check(world) == []


def test_bad_settings_raise_input_error() -> None:
    with pytest.raises(InputError, match="scripted.push_speed"):
        ScriptedConfig(push_speed=0.0)
    with pytest.raises(InputError, match="frame_every"):
        run_scripted(preset("straight"), frame_every=0)
    with pytest.raises(InputError, match="max_sim_time"):
        run_scripted(preset("straight"), max_sim_time=-1.0)


def test_a_windowed_run_follows_the_robot_and_matches_the_full_model() -> None:
    from piratenav.sim.world import WindowConfig

    net = preset("straight")
    frames: list[int] = []
    windowed = run_scripted(net, seed=0, window=WindowConfig(radius=0.5, shift=0.2),
                            on_frame=lambda world: frames.append(world.generation))
    full = run_scripted(net, seed=0)
    assert windowed.success and max(frames) >= 2, "the window moved with the robot"
    assert windowed.sim_time == pytest.approx(full.sim_time, abs=0.5)
