"""The PIRATE robot as an ``mujoco.MjSpec`` subtree (thesis §2.7, §2.8, §4.2).

Seven rigid sections in a chain, back → front, a wheel at every bending station::

    w0 ─ s0 ─ w1 ─ s1 ─ w2 ─ s2 ┊roll┊ s3 ─ w3 ─ s4 ─ w4 ─ s5 ─ w5 ─ s6 ▸ camera
         ╰── back V (bend_1 apex) ──╯                 ╰── front V (bend_4 apex) ──╯

* Six actuated rotational joints (§4.2): bending hinges ``bend_1``, ``bend_2`` (back half),
  ``bend_3``, ``bend_4``, ``bend_5`` (front half, ``bend_5`` aims the head) and ``roll`` splitting
  the middle module. All bending axes are the sections' local ``y``; the robot bends in its local
  x–z plane, and the roll joint turns the front half's plane relative to the back half's.
* ``bend_1`` and ``bend_4`` are the apexes of the two V's: bending them presses wheels 0, 2
  (3, 5) onto one wall and wheel 1 (4) onto the opposite wall. The clamping distance of §4.2 is
  ``‖p0 − p2‖`` (back) and ``‖p3 − p5‖`` (front).
* Every joint has a position servo with a force limit; the apexes also have a velocity actuator
  for the thesis's forced clamping (§2.8, §4.2: "an angular velocity provided to the second
  joint"), switched in by actuator group (see :mod:`piratenav.robot.names`).
* Six velocity-controlled wheel motors. The wheel axes of wheels 1 and 4 (on the opposite wall)
  are flipped, so a positive speed on all six drives the clamped robot forward.
* Thin capsules for the sections and spheres for the wheels (much cheaper contacts than
  cylinders).

The thesis describes seven sections separated by joints that each carry a wheel, plus the roll
joint in the middle module (§2.7), but gives its policies six rotational joints (§4.2). This
model has six: the robot ends at wheel 0 (no tail section behind it, so no joint there), and the
head has its own joint (``bend_5``) so the camera looks along the pipe while the front V is
clamped. The two middle bodies (sections 2 and 3) are the halves of the middle module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Literal

import mujoco
import numpy as np

from piratenav.errors import InputError
from piratenav.robot import names as N

Half = Literal["back", "front", "both"]

#: contype/conaffinity bits: robot geoms collide with pipe geoms only (pipe: contype 1,
#: conaffinity 2; robot: contype 2, conaffinity 1), never with each other.
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1
PIPE_CONTYPE, PIPE_CONAFFINITY = 1, 2


@dataclass(frozen=True)
class RobotConfig:
    """Every number of the robot model. Lengths in metres, angles in radians, SI otherwise.

    Sized for 0.1 m pipes (thesis §5.1.1's nominal diameter) that also clamps in the 1.2× wide
    0.12 m pipes: the V's apex needs 1.18 rad in 0.1 m and 1.78 rad in 0.12 m.
    """

    # ---- geometry -------------------------------------------------------------------------
    #: Wheel-to-wheel length of each V link (w0–w1, w1–w2, w3–w4, w4–w5). Chosen: links of
    #: 0.075–0.085 m clamp well in 0.09 m pipes; scaled to 0.1 m pipes.
    link_length: float = 0.09
    #: Wheel 2 to wheel 3: the middle module, split in half by the roll joint. Chosen: a little
    #: longer than a link so the two V's do not interfere when the roll turns.
    middle_length: float = 0.10
    #: Wheel 5 to the camera (the head module). Chosen: room for a camera, short for bends.
    head_length: float = 0.05
    #: Capsule radius of the sections. Chosen: well under the wheel radius so only wheels touch
    #: the wall in a clamp (thin capsules keep the contacts few).
    body_radius: float = 0.012
    #: Wheel radius. 0.025 m clamps and drives; 0.015 m wheels did not.
    wheel_radius: float = 0.025

    # ---- masses ---------------------------------------------------------------------------
    #: Mass of each V link section (s0, s1, s4, s5). Chosen: ~1 kg robot in all.
    link_mass: float = 0.12
    #: Mass of each middle half (s2, s3). Chosen: electronics and the roll drive.
    middle_mass: float = 0.10
    #: Mass of the head (s6). Chosen: camera and lights.
    head_mass: float = 0.10
    #: Mass of each wheel. Chosen: a small rubber-tyred wheel.
    wheel_mass: float = 0.02

    # ---- contact --------------------------------------------------------------------------
    #: Sliding friction of the wheels on the wall. Early trials: about 1.2.
    wheel_friction: float = 1.2
    #: Sliding friction of the section capsules (plastic on pipe). Chosen: low, they should slide.
    body_friction: float = 0.3
    #: Contact solref time constant (s). Early trials: 0.004 cut penetration from ~0.9 to
    #: ~0.2 mm at a 0.002 s timestep. MuJoCo raises any time constant below 2 × timestep to
    #: 2 × timestep (its "refsafe" rule), so 0.004 is the stiffest at that timestep.
    solref_timeconst: float = 0.004

    # ---- joints ---------------------------------------------------------------------------
    #: Range of every bending joint, ±. Chosen: the apex needs 1.78 rad in a 0.12 m pipe plus the
    #: overbend; turning into a tee needs ~1.75–1.9 rad on the middle joint.
    bend_range: float = 2.0
    #: Range of the roll joint, ±. Thesis §4.2: setpoints between −π and +π.
    roll_range: float = math.pi
    #: Passive damping of every robot joint (N·m·s/rad). Chosen: a geared motor's friction.
    joint_damping: float = 0.05
    #: Reflected rotor inertia of the joint drives (kg·m²). Chosen: geared DC motor; also
    #: keeps the light links stable at dt = 0.002–0.0025.
    joint_armature: float = 0.002
    #: Position-servo stiffness (N·m/rad). Early trials: kp ~8.
    servo_kp: float = 8.0
    #: Position-servo damping (N·m·s/rad). Chosen: near-critical for the link inertia.
    servo_kv: float = 0.3
    #: Force limit of the bending servos (N·m). Early trials: 1.5–3 N·m (0.6 sagged 24 mm).
    servo_torque: float = 2.0
    #: Stiffness and force limit of the roll servo. Chosen: rolls one half with the other
    #: clamped; the same authority as a bend.
    roll_kp: float = 8.0
    roll_torque: float = 2.0
    #: Velocity-actuator gain of the apex joints in velocity (forced clamping) mode (N·m·s/rad).
    #: Chosen: saturates at ``servo_torque`` for a commanded 1 rad/s with the wheels stopped.
    clamp_kv: float = 2.0
    #: Velocity command range of the apex velocity actuators (rad/s). Chosen.
    clamp_max_speed: float = 2.0

    # ---- wheels ---------------------------------------------------------------------------
    #: Velocity-servo gain of the wheel motors (N·m·s/rad). Chosen: holds the robot in a
    #: vertical pipe with ~1 mm/s creep when stopped.
    wheel_kv: float = 1.0
    #: Torque limit of the wheel motors (N·m). Early trials: 0.3 was too weak, 0.6 worked.
    wheel_torque: float = 0.6
    #: Speed limit of the wheel motors (rad/s); 8 rad/s × 0.025 m = 0.2 m/s. Chosen.
    wheel_max_speed: float = 8.0
    #: Reflected rotor inertia of a wheel drive (kg·m²). Chosen: geared motor; stabilises the
    #: very light spheres.
    wheel_armature: float = 2e-4

    # ---- clamping -------------------------------------------------------------------------
    #: How far past the geometric fit the apex servos aim (rad). Early trials: ~0.2 past.
    clamp_overbend: float = 0.25
    #: Time to ramp the bend in from straight (s). Early trials: ~0.5 s.
    clamp_ramp: float = 0.5
    #: The fit pose is computed for a pipe this much narrower (m), so a robot placed in it does
    #: not start in contact. Chosen.
    fit_clearance: float = 0.002

    # ---- camera ---------------------------------------------------------------------------
    #: Vertical field of view (degrees, as MuJoCo wants it). Chosen: matches sim.camera's 90°.
    camera_fovy: float = 90.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0.0:
                raise InputError(f"robot.{f.name}", f"must be a positive number, got {value!r}")
        if self.body_radius >= self.wheel_radius:
            raise InputError("robot.body_radius", "must be smaller than wheel_radius")

    @property
    def length(self) -> float:
        """Straight length from the rear of wheel 0 to the camera (m)."""
        return 4 * self.link_length + self.middle_length + self.head_length + self.wheel_radius

    @property
    def wheel_offsets(self) -> np.ndarray:
        """Distance of each wheel from wheel 0 along the straight robot (6,)."""
        ll, m = self.link_length, self.middle_length
        return np.array([0.0, ll, 2 * ll, 2 * ll + m, 3 * ll + m, 4 * ll + m])

    def max_diameter(self) -> float:
        """Widest pipe the V's can clamp in with the apex at its range limit."""
        half = min(self.bend_range, math.pi) / 2.0
        return 2.0 * self.wheel_radius + self.link_length * math.sin(half)

    def min_diameter(self) -> float:
        """Narrowest pipe the straight robot fits in (wheels plus a little play)."""
        return 2.0 * self.wheel_radius + 0.002


# ---- clamp geometry (pure functions of the config) ------------------------------------------


def fit_half_angle(config: RobotConfig, diameter: float) -> float:
    """Angle of each V link to the pipe axis when its three wheels just touch the walls of a
    pipe of ``diameter`` (wheel centres ``diameter − 2·wheel_radius`` apart across the pipe)."""
    lateral = diameter - 2.0 * config.wheel_radius
    if lateral <= 0.0:
        raise InputError("diameter", f"{diameter} m is too narrow for wheels of radius "
                         f"{config.wheel_radius} m")
    ratio = lateral / config.link_length
    if ratio >= 1.0 or 2.0 * math.asin(ratio) > config.bend_range:
        raise InputError("diameter", f"{diameter} m is too wide for the robot to clamp "
                         f"(at most {config.max_diameter():.4g} m)")
    return math.asin(ratio)


def clamp_pose(config: RobotConfig, diameter: float, half: Half = "both") -> dict[str, float]:
    """Joint angles of the geometric fit in a straight pipe (§4.2's clamp, no force yet).

    The back V lies with wheels 0 and 2 on wall A (the robot's local −z side) and wheel 1 on
    wall B (+z); the front V the same with wheels 3, 5 and 4; the middle and the head are
    parallel to the axis. Joints of the half not named keep 0 (straight).
    """
    a = fit_half_angle(config, diameter)
    pose = {j: 0.0 for j in N.JOINTS}
    if half in ("back", "both"):
        pose[N.BEND_1], pose[N.BEND_2] = 2.0 * a, -a
    if half in ("front", "both"):
        pose[N.BEND_3], pose[N.BEND_4], pose[N.BEND_5] = -a, 2.0 * a, -a
    return pose


def clamp_targets(config: RobotConfig, diameter: float, half: Half = "both") -> dict[str, float]:
    """Servo targets that clamp: the fit with the apex bent ``clamp_overbend`` further, so the
    force-limited servo presses the wheels on the walls."""
    pose = clamp_pose(config, diameter, half)
    for j in N.APEX_JOINTS:
        if pose[j] != 0.0:
            pose[j] = min(pose[j] + config.clamp_overbend, config.bend_range)
    return pose


def posture_frame(config: RobotConfig, diameter: float, posture: Literal["fit", "straight"]
                  ) -> tuple[np.ndarray, float, dict[str, float]]:
    """Root placement of a robot lying in a straight pipe of ``diameter``, in the pipe frame
    (x: pipe axis, forward; z: towards wall B; origin on the axis at wheel 0's station).

    ``"fit"``: both V's in the geometric fit for ``diameter − fit_clearance``; ``"straight"``:
    all joints 0, the wheels resting on wall A with ``fit_clearance`` of play.
    Returns (wheel 0 centre, pitch of section 0 towards +z, joint angles).
    """
    e = diameter / 2.0 - config.wheel_radius - config.fit_clearance / 2.0
    if e <= 0.0:
        raise InputError("diameter", f"{diameter} m is too narrow for the robot")
    if posture == "straight":
        return np.array([0.0, 0.0, -e]), 0.0, {j: 0.0 for j in N.JOINTS}
    if posture != "fit":
        raise InputError("posture", f"must be 'fit' or 'straight', got {posture!r}")
    d_fit = diameter - config.fit_clearance
    a = fit_half_angle(config, d_fit)
    return np.array([0.0, 0.0, -e]), a, clamp_pose(config, d_fit)



def station_offsets(config: RobotConfig, pitch: float, joints: dict[str, float]) -> np.ndarray:
    """Planar forward kinematics of the robot (roll 0) in its root frame's x–z plane: the
    positions (8, 3) of wheel 0 … wheel 2, the roll joint, wheel 3 … wheel 5 and the front tip,
    relative to wheel 0, for section 0 pitched ``pitch`` towards +z."""
    ll, m = config.link_length, config.middle_length
    lengths = [ll, ll, m / 2, m / 2, ll, ll, config.head_length + config.body_radius]
    bends = [0.0, joints[N.BEND_1], joints[N.BEND_2], 0.0, joints[N.BEND_3], joints[N.BEND_4],
             joints[N.BEND_5]]
    pts = [np.zeros(3)]
    phi = pitch
    for length, q in zip(lengths, bends):
        phi -= q  # a positive bend about +y tilts the next section towards −z
        pts.append(pts[-1] + length * np.array([math.cos(phi), 0.0, math.sin(phi)]))
    return np.array(pts)



# ---- the MjSpec builder ----------------------------------------------------------------------


def _quat_y(angle: float) -> list[float]:
    """Quaternion (w, x, y, z) of a rotation by ``angle`` about +y."""
    return [math.cos(angle / 2.0), 0.0, math.sin(angle / 2.0), 0.0]


def _camera_quat() -> list[float]:
    """Camera frame whose −z (view direction) is the body's +x and whose +y (up) is +z."""
    mat = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # columns: cam x, y, z
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat.ravel())
    return q.tolist()


@dataclass(frozen=True)
class RobotHandles:
    """The spec elements :func:`add_robot` created (for callers that edit the spec further)."""

    root: mujoco.MjsBody
    sections: tuple[mujoco.MjsBody, ...]
    wheels: tuple[mujoco.MjsBody, ...]
    camera: mujoco.MjsCamera


def add_robot(spec: mujoco.MjSpec, config: RobotConfig, pos: np.ndarray | list[float],
              quat: np.ndarray | list[float]) -> RobotHandles:
    """Add the PIRATE (§2.7) to ``spec``: bodies under the world body with the root (section 0,
    its frame at wheel 0's centre, x forward, z towards the apex wheels) at ``pos``/``quat``
    (w, x, y, z), a free joint, the six joint servos, six wheel motors and two apex velocity
    actuators in :data:`~piratenav.robot.names.ACTUATORS` order.

    ``spec.compiler.degree`` must be False (ranges here are radians).
    """
    if spec.compiler.degree:
        raise InputError("spec.compiler.degree", "must be False: the robot's ranges are radians")
    c = config
    sol = [c.solref_timeconst, 1.0]
    box = {"contype": ROBOT_CONTYPE, "conaffinity": ROBOT_CONAFFINITY, "solref": sol}
    ll, m, h, r = c.link_length, c.middle_length, c.head_length, c.body_radius

    def capsule(body: mujoco.MjsBody, length: float, mass: float, name: str) -> None:
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, length, 0, 0],
                      size=[r, 0, 0], mass=mass, friction=[c.body_friction, 0.005, 0.0001],
                      rgba=[0.85, 0.55, 0.1, 1.0], **box)

    def wheel(body: mujoco.MjsBody, k: int) -> mujoco.MjsBody:
        w = body.add_body(name=N.WHEELS[k])
        # wheels 1 and 4 roll on wall B (+z), the others on wall A (−z): opposite spin senses
        sign = -1.0 if k in (1, 4) else 1.0
        w.add_joint(name=N.WHEELS[k], type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, sign, 0],
                    armature=c.wheel_armature, damping=0.0)
        w.add_geom(name=N.WHEELS[k], type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[c.wheel_radius, 0, 0],
                   mass=c.wheel_mass, friction=[c.wheel_friction, 0.005, 0.0001],
                   rgba=[0.1, 0.1, 0.1, 1.0], **box)
        return w

    def bend(body: mujoco.MjsBody, name: str, axis: list[float], limit: float) -> None:
        body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis,
                       range=[-limit, limit], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                       damping=c.joint_damping, armature=c.joint_armature)

    world = spec.worldbody
    s0 = world.add_body(name=N.SECTIONS[0], pos=list(map(float, pos)), quat=list(map(float, quat)))
    s0.add_freejoint(name=N.FREE_JOINT)
    capsule(s0, ll, c.link_mass, N.SECTIONS[0])
    s0.add_site(name=N.REAR_TIP, pos=[-c.wheel_radius, 0, 0], size=[0.003, 0, 0])
    w0 = wheel(s0, 0)
    # (parent, name, position in parent, joint, joint axis, range, capsule length, mass, wheel)
    chain = [
        (N.SECTIONS[1], [ll, 0, 0], N.BEND_1, [0, 1, 0], c.bend_range, ll, c.link_mass, 1),
        (N.SECTIONS[2], [ll, 0, 0], N.BEND_2, [0, 1, 0], c.bend_range, m / 2, c.middle_mass, 2),
        (N.SECTIONS[3], [m / 2, 0, 0], N.ROLL, [1, 0, 0], c.roll_range, m / 2, c.middle_mass, None),
        (N.SECTIONS[4], [m / 2, 0, 0], N.BEND_3, [0, 1, 0], c.bend_range, ll, c.link_mass, 3),
        (N.SECTIONS[5], [ll, 0, 0], N.BEND_4, [0, 1, 0], c.bend_range, ll, c.link_mass, 4),
        (N.SECTIONS[6], [ll, 0, 0], N.BEND_5, [0, 1, 0], c.bend_range, h, c.head_mass, 5),
    ]
    sections, wheels = [s0], [w0]
    parent = s0
    for name, at, joint, axis, limit, length, mass, k in chain:
        body = parent.add_body(name=name, pos=at)
        bend(body, joint, axis, limit)
        capsule(body, length, mass, name)
        if k is not None:
            wheels.append(wheel(body, k))
        if joint == N.ROLL:
            body.add_site(name=N.MIDDLE_SITE, pos=[0, 0, 0], size=[0.003, 0, 0])
        sections.append(body)
        parent = body
    head = sections[-1]
    tip = h + r
    head.add_site(name=N.FRONT_TIP, pos=[tip, 0, 0], size=[0.003, 0, 0])
    head.add_site(name=N.CAMERA_SITE, pos=[tip + 0.001, 0, 0], quat=_camera_quat(),
                  size=[0.003, 0, 0])
    cam = head.add_camera(name=N.CAMERA, pos=[tip + 0.001, 0, 0], quat=_camera_quat(),
                          fovy=c.camera_fovy)

    # actuators, in names.ACTUATORS order
    for joint in N.JOINTS:
        kp, force = (c.roll_kp, c.roll_torque) if joint == N.ROLL else (c.servo_kp, c.servo_torque)
        limit = c.roll_range if joint == N.ROLL else c.bend_range
        group = N.ACTUATOR_GROUPS[joint][0] if joint in N.ACTUATOR_GROUPS else N.GROUP_ALWAYS
        a = spec.add_actuator(name=f"{joint}_servo", target=joint,
                              trntype=mujoco.mjtTrn.mjTRN_JOINT, group=group,
                              ctrlrange=[-limit, limit],
                              ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                              forcerange=[-force, force],
                              forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE)
        a.set_to_position(kp=kp, kv=c.servo_kv)
    for k in range(6):
        a = spec.add_actuator(name=N.WHEEL_MOTORS[k], target=N.WHEELS[k],
                              trntype=mujoco.mjtTrn.mjTRN_JOINT, group=N.GROUP_ALWAYS,
                              ctrlrange=[-c.wheel_max_speed, c.wheel_max_speed],
                              ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                              forcerange=[-c.wheel_torque, c.wheel_torque],
                              forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE)
        a.set_to_velocity(kv=c.wheel_kv)
    for joint in N.APEX_JOINTS:
        a = spec.add_actuator(name=f"{joint}_velocity", target=joint,
                              trntype=mujoco.mjtTrn.mjTRN_JOINT, group=N.ACTUATOR_GROUPS[joint][1],
                              ctrlrange=[-c.clamp_max_speed, c.clamp_max_speed],
                              ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                              forcerange=[-c.servo_torque, c.servo_torque],
                              forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE)
        a.set_to_velocity(kv=c.clamp_kv)
    return RobotHandles(s0, tuple(sections), tuple(wheels), cam)


def default_disabled_groups() -> int:
    """``opt.disableactuator`` bits for the default mode: apex servos on, velocity actuators off."""
    return sum(1 << N.ACTUATOR_GROUPS[j][1] for j in N.APEX_JOINTS)
