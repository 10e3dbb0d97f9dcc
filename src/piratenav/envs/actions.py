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

Rotate variants (§4.2): ``6`` — six joint setpoints; ``5+1`` — ``bend_1``'s forced-clamp velocity
then the five other setpoints. Wheels are held at 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from piratenav.robot import names as N
from piratenav.robot.model import RobotConfig
from piratenav.sim.world import World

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
    wheel_rule: str  # "none", "forward", "majority", "sign", "signed"

    @property
    def size(self) -> int:
        return (self.clamp_joint is not None) + len(self.servo_joints) + len(self.wheels) + (
            self.wheel_rule == "sign")

    @property
    def layout(self) -> tuple[str, ...]:
        out = [f"{self.clamp_joint}_velocity"] if self.clamp_joint is not None else []
        out += [f"{j}_setpoint" for j in self.servo_joints]
        out += [f"{N.WHEELS[k]}_speed" for k in self.wheels]
        if self.wheel_rule == "sign":
            out.append("direction")
        return tuple(out)

    def space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(self.size,), dtype=np.float32)

    def configure(self, world: World) -> None:
        """Put the clamp joint in the mode this map drives it in."""
        for joint in N.APEX_JOINTS:
            world.set_clamp_mode(joint, "velocity" if joint == self.clamp_joint else "position")

    def ctrl(self, action: np.ndarray, world: World) -> np.ndarray:
        """The 14 ``ctrl`` values for ``action`` (clipped to [−1, 1]); joints the action does not
        name keep their current servo target."""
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
        for j in self.servo_joints:
            i = N.JOINT_INDEX[j]
            ctrl[i] = a[k] * ranges[i]
            k += 1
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
    """§4.2: ``6`` joint setpoints, or ``5+1``: bend_1 in velocity mode plus five setpoints."""
    if variant == "6":
        return ActionMap(variant, None, N.JOINTS, (), "none")
    return ActionMap(variant, N.BEND_1, tuple(j for j in N.JOINTS if j != N.BEND_1), (), "none")
