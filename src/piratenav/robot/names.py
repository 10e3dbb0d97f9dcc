"""Every MJCF name of the PIRATE model, so sensors, envs and tests never spell a string twice.

Layout (thesis §2.7; back → front, see :mod:`piratenav.robot.model`)::

    wheel_0  section_0  wheel_1  section_1  wheel_2  section_2 | roll | section_3
             wheel_3  section_4  wheel_4  section_5  wheel_5  section_6 (head, camera)

A wheel sits on the axis of the bending joint at its station (``bend_k`` at ``wheel_k``);
wheel 0 is the rear end, so it has no bending joint. MuJoCo keeps one namespace per object type,
so a wheel's body, geom and spin joint all share the name ``wheel_k``.
"""

from __future__ import annotations

#: Robot prefix-free names. Bodies, back → front.
SECTIONS: tuple[str, ...] = tuple(f"section_{k}" for k in range(7))
ROOT_BODY = SECTIONS[0]
#: The free joint of the root body (the robot's pose in the world).
FREE_JOINT = "root"

#: Wheels 0 (back) … 5 (front): body, geom and spin-joint names (§4.2: p^0 … p^5).
WHEELS: tuple[str, ...] = tuple(f"wheel_{k}" for k in range(6))
#: Back half (clamping distance wheel_0–wheel_2) and front half (wheel_3–wheel_5), §4.2.
BACK_WHEELS, FRONT_WHEELS = WHEELS[:3], WHEELS[3:]

#: The six actuated rotational joints of §4.2, back → front: five bending hinges (bend_k at
#: wheel k) and the roll joint splitting the middle module.
BEND_1, BEND_2, ROLL = "bend_1", "bend_2", "roll"
BEND_3, BEND_4, BEND_5 = "bend_3", "bend_4", "bend_5"
JOINTS: tuple[str, ...] = (BEND_1, BEND_2, ROLL, BEND_3, BEND_4, BEND_5)
BEND_JOINTS: tuple[str, ...] = (BEND_1, BEND_2, BEND_3, BEND_4, BEND_5)
#: The apex of each V: bending it closes the V and presses the wheels on the walls. BEND_1 is
#: the thesis's "second joint" driven in velocity mode to force the back clamp (§4.2); BEND_4
#: plays the same role for the front half (§4.3.2's "last joint" that forces clamping).
CLAMP_JOINT = BEND_1
APEX_JOINTS: tuple[str, ...] = (BEND_1, BEND_4)

#: Position servo of each of the six joints (ctrl = target angle, rad).
SERVOS: tuple[str, ...] = tuple(f"{j}_servo" for j in JOINTS)
#: Velocity actuators of the two apex joints (ctrl = angular velocity, rad/s). Each apex has a
#: servo and a velocity actuator in its own actuator group; exactly one of the two is enabled
#: at a time (``MjModel.opt.disableactuator``), see :data:`ACTUATOR_GROUPS`.
CLAMP_VELOCITY: tuple[str, ...] = tuple(f"{j}_velocity" for j in APEX_JOINTS)
#: Wheel motors, velocity controlled (ctrl = wheel spin rate, rad/s; positive drives forward
#: in the standard clamp of :func:`~piratenav.robot.model.clamp_pose`).
WHEEL_MOTORS: tuple[str, ...] = tuple(f"{w}_motor" for w in WHEELS)
#: Actuators in ctrl order: six servos, six wheel motors, then the two apex velocity actuators.
ACTUATORS: tuple[str, ...] = SERVOS + WHEEL_MOTORS + CLAMP_VELOCITY

#: The ``ctrl`` layout (slices of :data:`ACTUATORS`): servo targets of :data:`JOINTS` (rad),
#: wheel speeds back → front (rad/s), apex velocities (rad/s; used only in velocity mode).
SERVO_CTRL = slice(0, len(SERVOS))
WHEEL_CTRL = slice(SERVO_CTRL.stop, SERVO_CTRL.stop + len(WHEEL_MOTORS))
APEX_CTRL = slice(WHEEL_CTRL.stop, WHEEL_CTRL.stop + len(CLAMP_VELOCITY))
#: ctrl index of each apex joint's velocity actuator.
APEX_VELOCITY_CTRL: dict[str, int] = {j: APEX_CTRL.start + k for k, j in enumerate(APEX_JOINTS)}
#: Positions in :data:`JOINTS` (and in the servo part of ``ctrl``).
JOINT_INDEX: dict[str, int] = {j: k for k, j in enumerate(JOINTS)}
ROLL_INDEX = JOINT_INDEX[ROLL]
BACK_JOINT_INDICES: tuple[int, ...] = (JOINT_INDEX[BEND_1], JOINT_INDEX[BEND_2])
FRONT_JOINT_INDICES: tuple[int, ...] = tuple(JOINT_INDEX[j] for j in (BEND_3, BEND_4, BEND_5))

#: Actuator groups (bits of ``opt.disableactuator``): 0 = always on; per apex one group for its
#: servo and one for its velocity actuator.
GROUP_ALWAYS = 0
ACTUATOR_GROUPS: dict[str, tuple[int, int]] = {  # apex joint -> (servo group, velocity group)
    BEND_1: (1, 2),
    BEND_4: (3, 4),
}

#: The forward-looking camera at the front of the head (§2.7, §2.8).
CAMERA = "front_camera"
#: Sites: the camera's mount, the front and rear tips, and the middle (roll joint) of the robot.
CAMERA_SITE = "camera_site"
FRONT_TIP = "front_tip"
REAR_TIP = "rear_tip"
MIDDLE_SITE = "middle"
SITES: tuple[str, ...] = (CAMERA_SITE, FRONT_TIP, REAR_TIP, MIDDLE_SITE)

#: The pipe's collision boxes are unnamed geoms of the world body (named geoms would slow the
#: build); :attr:`piratenav.sim.world.World.pipe_geoms` lists their ids.
PIPE_BODY = "world"
