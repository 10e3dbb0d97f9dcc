"""The simulated world (thesis §2.9 rebuilt in MuJoCo): clamping, driving, holding, health."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from piratenav.errors import InputError
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate
from piratenav.pipes.presets import preset
from piratenav.robot import names
from piratenav.sim import World, build_world, health_check
from piratenav.sim.world import TIMESTEP

BACK, FRONT = slice(0, 3), slice(3, 6)


def assert_clamped(world: World) -> None:
    """Every wheel presses on the wall; in each half the apex wheel is on the opposite wall."""
    forces = world.wheel_contact_forces()
    sides = world.wheel_contact_sides()
    assert np.all(forces > 1.0), forces
    for half in (BACK, FRONT):
        s = sides[half]
        assert s[0] == s[2] == -s[1] != 0, sides


def forward_distance(world: World, before: np.ndarray) -> float:
    return float(np.dot(world.root_position() - before, world.placement.axis))


@pytest.fixture(scope="module")
def straight() -> World:
    return build_world(preset("straight"))


def test_world_options_and_names(straight: World) -> None:
    m = straight.model
    assert m.opt.timestep == pytest.approx(TIMESTEP)
    assert 0.05 / TIMESTEP == pytest.approx(round(0.05 / TIMESTEP))  # whole steps per 20 Hz
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])
    for j in names.JOINTS + names.WHEELS:
        assert j in straight.joints
    assert set(names.ACTUATORS) <= set(straight.actuators)
    assert names.CAMERA in straight.cameras
    assert len(straight.pipe_elements) == len(straight.pipe_geoms) > 100
    assert len(straight.robot_geoms) == 13
    assert np.array_equal(straight.model.jnt_range[straight.joints[names.BEND_1]],
                          [-straight.robot.bend_range, straight.robot.bend_range])
    assert {"build_ms", "compile_ms"} <= set(straight.timings)


def test_only_robot_pipe_contacts_are_possible(straight: World) -> None:
    m = straight.model
    pipe = np.array(list(straight.pipe_geoms[:50]))
    robot = straight.robot_geoms

    def collide(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        ct, ca = m.geom_contype, m.geom_conaffinity
        return (ct[a][:, None] & ca[b][None, :]) | (ct[b][None, :] & ca[a][:, None])

    assert not collide(pipe, pipe).any()
    assert not collide(robot, robot).any()
    assert collide(robot, pipe).all()


def test_clamps_and_drives_forward_in_a_straight_pipe() -> None:
    world = build_world(preset("straight"))
    world.step(n=150)
    assert_clamped(world)
    start = world.root_position()
    world.set_wheel_speeds(4.0)
    world.step(n=int(3.0 / world.model.opt.timestep))
    assert forward_distance(world, start) > 0.1
    assert_clamped(world)
    assert health_check(world) == []


def test_holds_in_a_vertical_pipe_with_the_wheels_stopped() -> None:
    world = build_world(preset("vertical-up"))
    world.step(n=150)
    assert_clamped(world)
    start = world.root_position()
    world.step(n=int(2.0 / world.model.opt.timestep))
    assert start[2] - world.root_position()[2] < 0.02
    assert health_check(world) == []


def test_clamps_and_drives_in_the_wide_pipe() -> None:
    world = build_world(preset("straight", wide=True))
    assert world.diameter == pytest.approx(0.12)
    world.step(n=150)
    assert_clamped(world)
    start = world.root_position()
    world.set_wheel_speeds(4.0)
    world.step(n=int(1.0 / world.model.opt.timestep))
    assert forward_distance(world, start) > 0.03


def test_straight_posture_then_ramped_clamp() -> None:
    world = build_world(preset("straight"), posture="straight")
    mujoco.mj_forward(world.model, world.data)
    assert np.all(world.wheel_contact_forces()[[1, 4]] == 0.0)  # the apexes hang free
    open_back = world.clamping_distance("back")
    world.clamp()
    assert_clamped(world)
    assert world.clamping_distance("back") < open_back - 0.02


def test_forced_clamping_in_velocity_mode() -> None:
    """§4.2: the clamp joint driven by a constant velocity keeps the robot clamped."""
    world = build_world(preset("vertical-up"))
    assert world.clamp_mode(names.CLAMP_JOINT) == "position"
    for joint, act in zip(names.APEX_JOINTS, names.CLAMP_VELOCITY):
        world.set_clamp_mode(joint, "velocity")
        world.data.ctrl[world.actuators[act]] = 1.0
    assert world.clamp_mode(names.CLAMP_JOINT) == "velocity"
    start = world.root_position()
    world.step(n=500)
    assert_clamped(world)
    assert start[2] - world.root_position()[2] < 0.01
    vel = world.data.actuator_force[world.actuators[names.CLAMP_VELOCITY[0]]]
    servo = world.data.actuator_force[world.actuators[f"{names.CLAMP_JOINT}_servo"]]
    assert vel == pytest.approx(world.robot.servo_torque, rel=1e-3) and servo == 0.0
    world.set_clamp_mode(names.CLAMP_JOINT, "position")
    assert world.clamp_mode(names.CLAMP_JOINT) == "position"


def test_placement_in_an_element_with_a_roll() -> None:
    net = preset("straight")
    world = build_world(net, start=(3, 0.1, math.pi / 2))
    mid = world.data.site_xpos[world.sites[names.MIDDLE_SITE]]
    assert net.locate(mid).element == 3
    # roll π/2 about +X turns the bending plane from vertical to horizontal: apex wheels at −Y
    wheels = world.wheel_positions()
    assert wheels[1, 1] - wheels[0, 1] < -0.04 and abs(wheels[1, 2] - wheels[0, 2]) < 1e-6
    world.step(n=150)
    assert_clamped(world)
    with pytest.raises(InputError, match="start"):
        build_world(preset("corner"), start=(4, 0.1, 0.0))  # the corner itself
    with pytest.raises(InputError, match="does not fit"):
        build_world(preset("corner", lead_in=2), start=(1, 0.1, 0.0))  # reaches into the bend


def test_rollouts_are_deterministic_and_reset_restores_them() -> None:
    net = preset("straight")
    a, b = build_world(net), build_world(net)
    rng = np.random.default_rng(0)
    lo, hi = a.model.actuator_ctrlrange.T
    ctrls = rng.uniform(lo, hi, size=(10, a.model.nu))
    for world in (a, b):
        for c in ctrls:
            world.step(c, n=10)
    assert np.array_equal(a.data.qpos, b.data.qpos)
    first = a.data.qpos.copy()
    a.reset_robot()
    assert a.data.time == 0.0
    for c in ctrls:
        a.step(c, n=10)
    assert np.array_equal(a.data.qpos, first)


def health_networks() -> list:
    cfg = NetworkConfig(segments=3, first_length=6, min_length=1, max_length=2, p_tee=0.5,
                        p_reducer=0.5)
    nets = [generate(cfg, np.random.default_rng(seed)) for seed in (0, 3)]
    # horizontal starts: in a vertical lead-in random controls unclamp the robot and it falls
    # out of the open start port, which is physics, not a model fault
    return nets + [preset("tee-horizontal-vertical"), preset("corner", rotation=1)]


@pytest.mark.parametrize("index", range(4))
def test_model_health_under_random_controls(index: int) -> None:
    """MuJoCo Menagerie's habit: random controls within ctrlrange for 1 s must raise no
    warning, keep the state finite and keep every robot geom inside the pipe."""
    net = health_networks()[index]
    # room on both sides of the robot: its middle in the third straight of the lead-in
    world = build_world(net, start=(2, 0.075, 0.7 * index))
    rng = np.random.default_rng(index)
    lo, hi = world.model.actuator_ctrlrange.T
    world.set_clamp_mode(names.CLAMP_JOINT, "velocity" if index % 2 else "position")
    problems = []
    for _ in range(50):
        world.step(rng.uniform(lo, hi), n=10)
        problems += health_check(world)
    assert problems == []
    assert world.warnings() == {}


def test_camera_pose_looks_into_the_network(straight: World) -> None:
    position, forward, up = straight.camera_pose()
    np.testing.assert_allclose(forward, straight.placement.axis, atol=1e-6)
    assert abs(np.dot(up, forward)) < 1e-9
    assert straight.network.locate(position).distance < straight.diameter / 2.0
