"""Action spaces of the sub-policies (§4.2, §4.3.2, §6.6.2): normalised actions → ``ctrl``.

Every action space is ``Box(−1, 1)`` (what SB3 expects); :class:`ActionMap` scales each component
to its physical unit and writes the 14 ``ctrl`` values of :class:`~piratenav.sim.world.World`
in the layout of :mod:`piratenav.robot.names` (servo targets of ``JOINTS``, wheel speeds, apex
velocities).

Drive variants (ClampDrive, EnterTurn, BackTurn), §4.3.2:

========== ===== =================================================================================
variant    size  components
========== ===== =================================================================================
``9``      9     clamp-joint velocity, 5 joint orientations, 3 back-wheel velocities; wheels
                 forced forward (the motor controller passes ``|v|``); front wheels held at 0
``9-backward`` 9 the same, backward-capable (§6.6.2): if more than half of the wheel actions are
                 positive all controlled wheels get ``+|v|``, otherwise ``−|v|``
``10``     10    ``9`` plus a direction action whose sign sets forward (≥ 0) or backward
``12``     12    clamp-joint velocity, 5 joint orientations, all six wheel velocities (``|v|``)
``12-signed`` 12 ``12`` with signed wheel velocities (``v``, backward where negative): every
                 component is linear in the action, so Gaussian noise around the mean action is
                 unbiased and the mean action does what the sampled actions do on average (with
                 ``|v|`` noise always adds forward speed, and a policy can learn to drive on it)
========== ===== =================================================================================

The clamp joint (``bend_1`` by default, the back V's apex next to the driven back wheels; or
``bend_4``) runs in velocity mode when ``forced_clamp`` is on: its action ``a`` maps to
``(a + 1)/2 · clamp_max_speed`` rad/s towards closing the V (§4.2, §4.3.2: "to force the robot to
clamp"). With ``forced_clamp`` off it is a position servo like the others and its action is a
setpoint. Joint orientations are setpoints ``a · range`` (bends ±``bend_range``, roll ±π).

Rotate variants (§4.2):

========== ===== =================================================================================
variant    size  components
========== ===== =================================================================================
``6``      6     six joint setpoints; wheels held at 0 (their velocity servos)
``5+1``    6     ``bend_1``'s forced-clamp velocity, then the five other setpoints; wheels at 0
``6+2+2``  10    six joint setpoints; an apex switch for ``bend_1`` and one for ``bend_4``; a
                 wheels-free action for the back half (wheels 0–2) and one for the front (3–5)
``6+2+2-relative`` ``6+2+2`` with each setpoint relative to the joint's angle at the step's start:
           10    ``q + a · RELATIVE_RANGE`` (incremental position control); the action that holds
                 a pose is near 0 wherever the pose is, so a policy need not reproduce ``q``; and
                 binary apex switches: a forced clamp runs at the operator's clamp speed, so
                 the two modes' actions are ±1, not an asymmetric +speed / −1
``6+2+2-mixed`` ``6+2+2-relative`` but for the apexes (``bend_1``, ``bend_4``), whose setpoints
           10    stay absolute (``a · range``): a clamping V presses as hard as the servo's error
                 to an overbent apex, which is one angle per pipe, not an offset that must be
                 reproduced to the radian at every step
========== ===== =================================================================================

``6+2+2`` expresses the scripted operator's roll moves (§4.2's swaps): each half holds by its
apex torque while the other hovers on free wheels. An apex switch ``c ≥ 0`` puts that apex in
velocity mode at ``c · clamp_max_speed`` towards closing the V (a forced clamp; its setpoint is then
unused), ``c < 0`` makes it a position servo at its setpoint. A half's wheels-free action ``≥ 0``
lets its wheels roll freely (each is commanded the speed it has at the step's start, as the
operator does every tick, so its motor gives next to no torque); otherwise they are braked: held at the angle where they last rolled, speed command
``−brake_gain · (angle − held)`` (the operator's brake). The held angles are the task's memory
(:meth:`ActionMap.start_hold` at the start of an episode, then updated by :meth:`ActionMap.ctrl`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from piratenav.control.config import ScriptedConfig
from piratenav.robot import names as N
from piratenav.robot.model import RobotConfig
from piratenav.sim.world import World

#: Largest setpoint change (rad) of one step of the ``-relative`` rotate variant.
RELATIVE_RANGE = 0.5


def joint_ranges(robot: RobotConfig) -> np.ndarray:
    """Setpoint scale (rad) of each of the six joints: ±bend_range, roll ±π."""
    return np.array([robot.roll_range if j == N.ROLL else robot.bend_range for j in N.JOINTS])


@dataclass(frozen=True)
class ActionMap:
    """Maps one normalised action to ``ctrl``. ``layout`` names each component."""

    variant: str
    clamp_joint: str | None  # velocity-driven apex (None: all six joints are servos)
    servo_joints: tuple[str, ...]  # joints whose setpoints the action gives, in action order
    wheels: tuple[int, ...]  # wheels the action drives, in action order
    wheel_rule: str  # "none", "forward", "majority", "sign", "signed", "brake"
    #: Apex joints whose mode one component each switches (after the setpoints; see module doc).
    switched_apexes: tuple[str, ...] = ()
    #: The ``brake`` rule's hold gain (1/s): speed command −brake_gain · (angle − held).
    brake_gain: float = 0.0
    #: Setpoints relative to the current joint angles, ``q + a · relative_range`` (rad); 0:
    #: absolute, ``a · range``.
    relative_range: float = 0.0
    #: A forced switched apex's speed (rad/s) whatever the switch's size; 0: ``c ·
    #: clamp_max_speed``.
    switch_clamp_speed: float = 0.0
    #: Joints whose setpoints stay absolute (``a · range``) in a relative map.
    absolute_joints: tuple[str, ...] = ()

    @property
    def size(self) -> int:
        return len(self.layout)

    @property
    def layout(self) -> tuple[str, ...]:
        out = [f"{self.clamp_joint}_velocity"] if self.clamp_joint is not None else []
        out += [f"{j}_setpoint" for j in self.servo_joints]
        out += [f"{j}_clamp" for j in self.switched_apexes]
        out += [f"{N.WHEELS[k]}_speed" for k in self.wheels]
        if self.wheel_rule == "sign":
            out.append("direction")
        if self.wheel_rule == "brake":
            out += ["back_wheels_free", "front_wheels_free"]
        return tuple(out)

    @property
    def switches(self) -> tuple[int, ...]:
        """Components read only by their sign (apex modes, wheels free)."""
        return tuple(k for k, name in enumerate(self.layout)
                     if name.endswith(("_clamp", "_wheels_free")))

    def space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(self.size,), dtype=np.float32)

    def configure(self, world: World) -> None:
        """Put the clamp joint in the mode this map drives it in (switched apexes: position until
        the first action)."""
        for joint in N.APEX_JOINTS:
            world.set_clamp_mode(joint, "velocity" if joint == self.clamp_joint else "position")

    def start_hold(self, world: World) -> np.ndarray | None:
        """The angles the ``brake`` rule holds the wheels at first: where they are (None for
        the other rules)."""
        return world.data.qpos[world.wheel_qpos].copy() if self.wheel_rule == "brake" else None

    def servo_target(self, joint: str, value: float, q: np.ndarray | None,
                     ranges: np.ndarray) -> float:
        """The setpoint (rad) that action component ``value`` commands to servo ``joint``:
        ``value · range``, or with :attr:`relative_range` (but for :attr:`absolute_joints`)
        ``q + value · relative_range`` from the joint angles ``q``."""
        i = N.JOINT_INDEX[joint]
        if q is None or not self.relative_range or joint in self.absolute_joints:
            return value * float(ranges[i])
        return float(q[i]) + value * self.relative_range

    def component(self, joint: str) -> int:
        """The index of servo ``joint``'s setpoint in an action."""
        return self.servo_joints.index(joint) + (self.clamp_joint is not None)

    def ctrl(self, action: np.ndarray, world: World, hold: np.ndarray | None = None
             ) -> np.ndarray:
        """The 14 ``ctrl`` values for ``action`` (clipped to [−1, 1]); joints the action does not
        name keep their current servo target. Switched apexes are put in the mode the action
        chooses; the ``brake`` rule needs ``hold`` (see :meth:`start_hold`), which follows the
        free wheels."""
        a = np.clip(np.asarray(action, dtype=np.float64).ravel(), -1.0, 1.0)
        if a.shape != (self.size,):
            raise ValueError(f"action must have shape ({self.size},), got {np.shape(action)}")
        robot = world.robot
        ctrl = world.data.ctrl.copy()
        ctrl[N.APEX_CTRL] = 0.0
        ctrl[N.WHEEL_CTRL] = 0.0
        k = 0
        if self.clamp_joint is not None:
            ctrl[N.APEX_VELOCITY_CTRL[self.clamp_joint]] = 0.5 * (a[0] + 1.0) * robot.clamp_max_speed
            k = 1
        ranges = joint_ranges(robot)
        q = world.joint_angles() if self.relative_range else None
        for j in self.servo_joints:
            ctrl[N.JOINT_INDEX[j]] = self.servo_target(j, float(a[k]), q, ranges)
            k += 1
        for j in self.switched_apexes:
            velocity = bool(a[k] >= 0.0)
            world.set_clamp_mode(j, "velocity" if velocity else "position")
            if velocity:
                ctrl[N.APEX_VELOCITY_CTRL[j]] = (self.switch_clamp_speed
                                                 or a[k] * robot.clamp_max_speed)
            k += 1
        if self.wheel_rule == "brake":
            if hold is None:
                raise ValueError("the brake rule needs the wheels' hold angles (start_hold)")
            free = np.repeat(a[k:k + 2] >= 0.0, 3)
            angle = world.data.qpos[world.wheel_qpos]
            hold[free] = angle[free]
            ctrl[N.WHEEL_CTRL] = np.where(free, world.data.qvel[world.wheel_dof],
                                          -self.brake_gain * (angle - hold))
        if self.wheels:
            v = a[k:k + len(self.wheels)] * robot.wheel_max_speed
            k += len(self.wheels)
            if self.wheel_rule == "forward":
                v = np.abs(v)
            elif self.wheel_rule == "majority":
                v = np.abs(v) if np.count_nonzero(v > 0.0) > len(v) / 2 else -np.abs(v)
            elif self.wheel_rule == "sign":
                v = np.abs(v) if a[k] >= 0.0 else -np.abs(v)
            ctrl[N.WHEEL_CTRL.start + np.asarray(self.wheels)] = v
        return ctrl

    def step_action(self, ticks: list[np.ndarray]) -> np.ndarray:
        """The one action that stands for per-tick actions ``ticks`` held over an env step
        (clipped to [−1, 1]): their mean; a switch takes the majority's sign (ties: ≥ 0) and the
        mean of the ticks of that sign."""
        mean = np.clip(np.mean(ticks, axis=0), -1.0, 1.0).astype(np.float32)
        if self.switches:
            arr = np.asarray(ticks, dtype=np.float64)
            for k in self.switches:
                on = arr[:, k] >= 0.0
                side = on if 2 * np.count_nonzero(on) >= len(on) else ~on
                mean[k] = np.float32(np.clip(np.mean(arr[side, k]), -1.0, 1.0))
        return mean


def drive_action_map(variant: str, clamp_joint: str = N.BEND_1,
                     forced_clamp: bool = True) -> ActionMap:
    """The §4.3.2 action space ``variant`` (``9``, ``9-backward``, ``10``, ``12``, and
    ``12-signed``)."""
    others = tuple(j for j in N.JOINTS if j != clamp_joint)
    servos = others if forced_clamp else (clamp_joint,) + others
    vel = clamp_joint if forced_clamp else None
    back, every = (0, 1, 2), tuple(range(6))
    table = {
        "9": (back, "forward"),
        "9-backward": (back, "majority"),
        "10": (back, "sign"),
        "12": (every, "forward"),
        "12-signed": (every, "signed"),
    }
    wheels, rule = table[variant]
    return ActionMap(variant, vel, servos, wheels, rule)


def rotate_action_map(variant: str) -> ActionMap:
    """§4.2: ``6`` joint setpoints, ``5+1``: bend_1 in velocity mode plus five setpoints, or
    ``6+2+2``: six setpoints, two apex switches, two wheels-free actions, and
    ``6+2+2-relative``, its setpoints relative to the joint angles, or ``6+2+2-mixed``, relative
    but for the apexes (module doc)."""
    if variant == "6":
        return ActionMap(variant, None, N.JOINTS, (), "none")
    if variant == "6+2+2":
        return ActionMap(variant, None, N.JOINTS, (), "brake", N.APEX_JOINTS,
                         ScriptedConfig().brake_gain)
    if variant in ("6+2+2-relative", "6+2+2-mixed"):
        scripted = ScriptedConfig()
        absolute = N.APEX_JOINTS if variant == "6+2+2-mixed" else ()
        return ActionMap(variant, None, N.JOINTS, (), "brake", N.APEX_JOINTS,
                         scripted.brake_gain, RELATIVE_RANGE, scripted.clamp_speed, absolute)
    return ActionMap(variant, N.BEND_1, tuple(j for j in N.JOINTS if j != N.BEND_1), (), "none")
