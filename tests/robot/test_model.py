"""The PIRATE model on its own (thesis §2.7, §4.2): names, joints, actuators, clamp geometry."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from piratenav.errors import InputError
from piratenav.robot import (
    RobotConfig,
    add_robot,
    clamp_pose,
    clamp_targets,
    fit_half_angle,
    names,
    posture_frame,
    station_offsets,
)


def compile_robot(config: RobotConfig | None = None) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    add_robot(spec, config or RobotConfig(), [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])
    return spec.compile()


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return compile_robot()


def test_compiles_with_every_named_part(model: mujoco.MjModel) -> None:
    for body in names.SECTIONS + names.WHEELS:
        assert model.body(body).id >= 0
    for joint in names.JOINTS + names.WHEELS + (names.FREE_JOINT,):
        assert model.joint(joint).id >= 0
    for site in names.SITES:
        assert model.site(site).id >= 0
    assert model.camera(names.CAMERA).id >= 0
    assert [model.actuator(i).name for i in range(model.nu)] == list(names.ACTUATORS)
    assert model.nbody == 1 + 7 + 6 and model.nu == 6 + 6 + 2


def test_six_actuated_rotational_joints_and_six_wheel_motors(model: mujoco.MjModel) -> None:
    assert len(names.JOINTS) == 6 and len(names.WHEEL_MOTORS) == 6
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    for j in names.JOINTS:
        assert model.jnt_type[model.joint(j).id] == hinge
        servo = model.actuator(f"{j}_servo")
        assert model.actuator_trnid[servo.id, 0] == model.joint(j).id
        assert model.actuator_forcelimited[servo.id]
    for w, motor in zip(names.WHEELS, names.WHEEL_MOTORS):
        a = model.actuator(motor)
        assert model.actuator_trnid[a.id, 0] == model.joint(w).id
        # a velocity servo: gain kv on ctrl, bias −kv on the joint velocity
        assert model.actuator_biasprm[a.id, 2] == -model.actuator_gainprm[a.id, 0] < 0
    for j in names.APEX_JOINTS:
        a = model.actuator(f"{j}_velocity")
        assert model.actuator_trnid[a.id, 0] == model.joint(j).id
    assert names.CLAMP_JOINT in names.APEX_JOINTS


def test_ranges_are_radians(model: mujoco.MjModel) -> None:
    cfg = RobotConfig()
    bend = model.jnt_range[model.joint(names.BEND_1).id]
    roll = model.jnt_range[model.joint(names.ROLL).id]
    np.testing.assert_allclose(bend, [-cfg.bend_range, cfg.bend_range])
    np.testing.assert_allclose(roll, [-math.pi, math.pi])
    with pytest.raises(InputError):
        spec = mujoco.MjSpec()  # degree left True
        add_robot(spec, cfg, [0, 0, 0], [1, 0, 0, 0])


def test_robot_never_collides_with_itself(model: mujoco.MjModel) -> None:
    ct, ca = model.geom_contype, model.geom_conaffinity
    for i in range(model.ngeom):
        for j in range(model.ngeom):
            assert not (ct[i] & ca[j]), "robot geoms must not collide with each other"


def test_camera_looks_forward_from_the_head(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = data.cam_xmat[model.camera(names.CAMERA).id].reshape(3, 3)
    np.testing.assert_allclose(-cam[:, 2], [1.0, 0.0, 0.0], atol=1e-9)  # looks along +x
    np.testing.assert_allclose(cam[:, 1], [0.0, 0.0, 1.0], atol=1e-9)  # up is the robot's +z
    head = data.xpos[model.body(names.SECTIONS[-1]).id]
    assert data.cam_xpos[model.camera(names.CAMERA).id][0] > head[0]


def test_straight_robot_dimensions(model: mujoco.MjModel) -> None:
    cfg = RobotConfig()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    wheels = data.xpos[[model.body(w).id for w in names.WHEELS]]
    np.testing.assert_allclose(wheels[:, 0], cfg.wheel_offsets, atol=1e-12)
    assert 0.8 < float(np.sum(model.body_mass)) < 1.2


@pytest.mark.parametrize("diameter", [0.1, 0.12])
def test_clamp_pose_puts_each_v_across_the_pipe(diameter: float) -> None:
    cfg = RobotConfig()
    w0, pitch, joints = posture_frame(cfg, diameter + cfg.fit_clearance, "fit")
    pts = station_offsets(cfg, pitch, joints) + w0
    lateral = pts[[0, 1, 2, 4, 5, 6], 2]  # wheel stations
    reach = diameter / 2.0 - cfg.wheel_radius
    np.testing.assert_allclose(lateral, [-reach, reach, -reach, -reach, reach, -reach], atol=1e-9)
    # middle and head parallel to the axis; apex bent past the fit for the clamp
    np.testing.assert_allclose(pts[3, 2], -reach, atol=1e-9)
    np.testing.assert_allclose(pts[7, 2], -reach, atol=1e-9)
    targets = clamp_targets(cfg, diameter)
    pose = clamp_pose(cfg, diameter)
    assert targets[names.BEND_1] > pose[names.BEND_1] > 0
    assert abs(targets[names.BEND_1]) <= cfg.bend_range


def test_clamp_geometry_limits() -> None:
    cfg = RobotConfig()
    assert fit_half_angle(cfg, 0.1) < fit_half_angle(cfg, 0.12)
    assert cfg.max_diameter() > 0.12 * 1.01
    with pytest.raises(InputError):
        fit_half_angle(cfg, cfg.max_diameter() + 0.01)
    with pytest.raises(InputError):
        fit_half_angle(cfg, 2 * cfg.wheel_radius)


def test_config_is_validated() -> None:
    with pytest.raises(InputError, match="robot.wheel_radius"):
        RobotConfig(wheel_radius=-0.01)
    with pytest.raises(InputError, match="robot.body_radius"):
        RobotConfig(body_radius=0.03)
    # another config compiles too (e.g. longer links)
    assert compile_robot(RobotConfig(link_length=0.1)).nu == len(names.ACTUATORS)
