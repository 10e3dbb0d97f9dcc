"""The scripted roll as a per-step policy of Rotate-v0 (``6+2+2``): an expert that labels states.

The scripted operator (:meth:`~piratenav.control.rolling.RollingController.roll_to`) runs its
own 0.01 s control loop through a fixed timeline of ramps. :class:`RotateExpert` returns, at each
env step, the ``6+2+2`` action (:mod:`piratenav.envs.actions`) of the operator's move the robot is
in now, and decides which move that is from the pose — the roll errors of the two halves, the
roll joint's angle, whether the V's are centred or in the standard clamp, whether a V has
settled into its clamp — so it can label the states a learner visits (DAgger: Ross et al.,
2011), not only its own. The moves (thesis §4.2's swap):

* **centre**: both V's, clamped all the way (apexes position servos, ``clamp_overbend`` past the
  fit, wheels braked), from the standard clamp (the middle module on wall A) to the *centred*
  posture (the middle module on the pipe axis, so the roll joint's axis is the pipe's);
* **front release / front turn / front clamp**: the back V holds by its apex torque (forced
  clamp) on braked wheels; the front V opens to hover on free wheels; the roll joint turns by
  ``delta`` (at most :attr:`RotateExpert.STEP`), which rolls the front half; the front V clamps
  again in the centred posture;
* **back release / back turn / back clamp**: the front V holds by its apex torque, ``bend_3``
  :attr:`RotateExpert.FRONT_HOLD_OFFSET` straighter than the centred posture (without it the
  front V slips down a vertical pipe it hangs in); the back V (its apex a servo) hovers on free
  wheels while the roll joint turns back to 0, so the back half follows the front; the back V
  clamps;
* the swaps repeat, each ``delta`` an equal share of the (shorter-way) roll error still to go,
  until both halves' rolls are within :attr:`RotateExpert.TOLERANCE` of the goal;
* **uncentre** then **hold**: both V's back to the standard clamp, then the forced clamp (apex
  torque, symmetric V's) that the task needs held for ``hold_seconds``; a roll that drifts out
  of the tolerance while held starts again from **centre**.

Where the operator differs from this expert: it swaps at most 25° (the roll joint in the
centred posture turns a hovering half as far as asked, so the expert takes up to 90°: a roll of
π in two swaps instead of eight); its ramps are longer (centring 1.0 s, clamps 0.5 s, waits
0.1 s); and its wheels roll free through a whole hover. In ``6+2+2`` a free wheel is commanded,
for a whole env step (0.05 s), the speed it had at the step's start, so a hovering half's wheels
spun up while the roll joint turned it and drove the robot along the pipe (out of its start
port, a ``left network`` failure): the expert frees a hovering V's wheels only while it opens
and closes, and brakes them while the roll joint turns.

Decisions come from the pose: at :meth:`RotateExpert.reset` a robot rolled to the goal holds (or
uncentres first), one off the goal in the standard clamp centres, a centred one with its roll
joint turned (the halves at different rolls) lets the back follow, otherwise the front turns;
at the end of each swap the roll errors decide whether to swap again. Within a move the expert
keeps the move and the time it started (the ramps' clock, as the operator's timeline does) and
moves on once its clock has run and the pose has got there (the V's centred, the roll joint at
its target, the clamping V's joints settled), or :attr:`RotateExpert.PATIENCE` later. The shape
joints of a centred robot get the operator's integral correction (their soft servos yield under
a one-half hold), the expert's other memory.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from piratenav.control.config import ScriptedConfig
from piratenav.control.moves import posture
from piratenav.envs.actions import joint_ranges
from piratenav.envs.common import pipe_diameter_at
from piratenav.errors import InputError
from piratenav.pipes.route import roll_angle, wrap_angle
from piratenav.robot import names as N

__all__ = ["RotateExpert"]

#: Per move: (back apex forced, front apex forced, back wheels free, front wheels free).
_MODES: dict[str, tuple[bool, bool, bool, bool]] = {
    "centre": (False, False, False, False),
    "front release": (True, False, False, True),
    "front turn": (True, False, False, False),
    "front clamp": (True, False, False, True),
    "back release": (False, True, True, False),
    "back turn": (False, True, False, False),
    "back clamp": (False, True, True, False),
    "uncentre": (False, False, False, False),
    "hold": (True, True, False, False),
}


class RotateExpert:
    """Labels of the scripted roll for the current state of a Rotate-v0 env with
    ``action_space="6+2+2"`` (module doc). Call :meth:`reset` after every ``env.reset``;
    :meth:`action` reads the world and changes nothing in it."""

    PHASES = tuple(_MODES)
    #: Largest roll-joint turn of one swap (rad); the operator's is 25°, but the centred
    #: posture puts the roll joint on the pipe axis, so a hovering half turns as far as asked.
    STEP = math.radians(90.0)
    #: Roll-joint rate of a turn (rad/s).
    ROLL_RATE = 1.5
    #: Both halves' rolls within this of the goal (rad): stop swapping (the task's is 5°).
    TOLERANCE = math.radians(4.0)
    #: The roll joint within this of its target ends a turn (rad).
    TURN_TOLERANCE = math.radians(4.0)
    #: Durations (s): centring / uncentring (the operator's 1.0), opening a V to hover (0.3),
    #: clamping it again (0.5).
    POSTURE_TIME = 0.6
    RELEASE_TIME = 0.3
    CLAMP_TIME = 0.3
    #: A wait after each turn and clamp (s; the operator's 0.1).
    SETTLE = 0.05
    #: Centring has ended when both V's are this far (0–1) from the standard clamp to the
    #: centred posture (or, 0.3 s after the ramp, their joints have settled).
    CENTRED = 0.85
    #: While the front V holds alone (the back's moves), bend_3 this much (rad) straighter than
    #: the centred posture: without it the front V slips down a vertical pipe it hangs in.
    FRONT_HOLD_OFFSET = 0.25
    #: A V has clamped when its joints move slower than this (rad/s).
    SETTLED = 0.1
    #: A move that should have ended by its clock waits at most this long (s) for the pose.
    PATIENCE = 0.5

    def __init__(self, env: object, config: ScriptedConfig | None = None) -> None:
        from piratenav.envs.rotate import RotateEnv

        unwrapped = getattr(env, "unwrapped", env)
        if not isinstance(unwrapped, RotateEnv):
            raise InputError("env", f"the rotate expert labels Rotate-v0, not {type(unwrapped)}")
        if unwrapped.config.action_space != "6+2+2":
            raise InputError("env", f"the rotate expert needs action_space='6+2+2', not "
                                    f"{unwrapped.config.action_space!r}")
        self.env = unwrapped
        self.cfg = config or ScriptedConfig()
        self._phase: str | None = None

    # ---- the pose ---------------------------------------------------------------------------
    def rolls(self) -> tuple[float, float]:
        """(front, back) roll relative to the pipe (rad), as the task measures them."""
        env = self.env
        world = env.world
        pose = env.sensors.pose()
        z = world.data.xmat[world.bodies[N.SECTIONS[2]]].reshape(3, 3)[:, 2]
        return pose.roll, roll_angle(pose.axis, z)

    def errors(self) -> tuple[float, float]:
        """(front, back): goal − roll, wrapped (rad)."""
        goal = float(self.env.episode.goal.roll)
        front, back = self.rolls()
        return wrap_angle(goal - front), wrap_angle(goal - back)

    def _e(self) -> float:
        world = self.env.world
        middle = world.data.xpos[world.bodies[N.SECTIONS[3]]]
        d = pipe_diameter_at(world.network, middle)
        return d / 2.0 - world.robot.wheel_radius

    def _q(self) -> np.ndarray:
        return self.env.world.joint_angles()

    def _settled(self, joints: tuple[int, ...]) -> bool:
        """The ``joints`` (indices into JOINTS) have stopped moving."""
        world = self.env.world
        v = world.data.qvel[world.joint_dof][list(joints)]
        return bool(np.max(np.abs(v)) < self.SETTLED)

    def _rolled(self) -> bool:
        f, b = self.errors()
        return max(abs(f), abs(b)) <= self.TOLERANCE

    # ---- phases ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start from the pose of the env's new episode."""
        self._bias = np.zeros(6)
        self._roll_target = 0.0
        self._enter(self._decide())

    def _enter(self, phase: str) -> None:
        self._phase = phase
        self._since = float(self.env.world.data.time)
        self._begin = self._q()
        if phase == "front release":
            f, b = self.errors()
            err = wrap_angle(b + 0.5 * wrap_angle(f - b))
            steps = max(1, math.ceil(abs(err) / self.STEP - 1e-6))
            self._roll_target = float(self._q()[N.ROLL_INDEX]) + err / steps

    def _decide(self) -> str:
        """The move a robot in this pose starts (module doc)."""
        q = self._q()
        centred = self._centredness() > 0.5
        if self._rolled():
            return "uncentre" if centred else "hold"
        if not centred:
            return "centre"
        if abs(q[N.ROLL_INDEX]) > self.TURN_TOLERANCE:
            return "back release"
        return "front release"

    def _centredness(self) -> float:
        """0 in the standard clamp, 1 in the centred posture (from bend_2 and bend_3)."""
        robot, e = self.env.world.robot, self._e()
        ll = robot.link_length
        std = -math.asin(min(1.0, 2.0 * e / ll))
        cen = -math.asin(min(1.0, e / ll))
        q = self._q()
        f = [(q[k] - std) / (cen - std) for k in (1, 3)]
        return float(np.clip(min(f), 0.0, 1.0))

    def phase(self) -> str:
        """The move the robot is in now (module doc); moves on when the pose has got there."""
        if self._phase is None:
            raise RuntimeError("RotateExpert.reset() after env.reset() first")
        now = float(self.env.world.data.time)
        t = now - self._since
        p = self._phase
        q = self._q()
        nxt: str | None = None
        if p == "hold":
            if not self._rolled() and t > 1.0:
                nxt = "centre"
        elif p == "centre":
            done = t >= 0.2 + self.POSTURE_TIME and \
                (self._centredness() >= self.CENTRED
                 or (t >= 0.5 + self.POSTURE_TIME and self._settled((0, 1, 3, 4, 5))))
            if done or t >= 0.2 + self.POSTURE_TIME + self.PATIENCE:
                nxt = "front release" if abs(q[N.ROLL_INDEX]) <= self.TURN_TOLERANCE \
                    else "back release"
        elif p == "front release" and t >= self.RELEASE_TIME:
            nxt = "front turn"
        elif p == "front turn":
            if t >= self._turn_time() + self.SETTLE and \
                    abs(q[N.ROLL_INDEX] - self._roll_target) <= self.TURN_TOLERANCE:
                nxt = "front clamp"
            elif t >= self._turn_time() + 1.0:
                nxt = "front clamp"
        elif p == "front clamp" and t >= self.CLAMP_TIME + self.SETTLE and \
                (self._settled((3, 4, 5)) or t >= self.CLAMP_TIME + self.SETTLE + self.PATIENCE):
            nxt = "back release"
        elif p == "back release" and t >= self.RELEASE_TIME:
            nxt = "back turn"
        elif p == "back turn":
            if t >= self._turn_time() + self.SETTLE and \
                    abs(q[N.ROLL_INDEX]) <= self.TURN_TOLERANCE:
                nxt = "back clamp"
            elif t >= self._turn_time() + 1.0:
                nxt = "back clamp"
        elif p == "back clamp" and t >= self.CLAMP_TIME and \
                (self._settled((0, 1)) or t >= self.CLAMP_TIME + self.PATIENCE):
            nxt = "uncentre" if self._rolled() else "front release"
        elif p == "uncentre" and t >= self.POSTURE_TIME:
            nxt = "hold"
        if nxt is not None and nxt != p:
            self._enter(nxt)
        return self._phase

    def _turn_time(self) -> float:
        front = self._phase is not None and self._phase.startswith("front")
        turn = abs((self._roll_target if front else 0.0)
                   - float(self._begin[N.ROLL_INDEX]))
        return max(0.3, turn / self.ROLL_RATE)

    # ---- the action --------------------------------------------------------------------------
    def action(self) -> np.ndarray:
        """The normalised action the scripted roll commands now (clipped to [−1, 1])."""
        phase = self.phase()
        robot = self.env.world.robot
        e = self._e()
        ob = robot.clamp_overbend
        q = self._q()
        t = float(self.env.world.data.time) - self._since
        begin = self._begin
        std = posture(robot, e, -e, "both", ob)
        z = posture(robot, e, 0.0, "both", ob)
        tilt = math.asin(min(1.0, e / robot.link_length))
        targets = q.copy()

        def ramp(goal: dict[int, float], duration: float, start: float = 0.0) -> None:
            f = float(np.clip((t - start) / duration, 0.0, 1.0))
            for k, v in goal.items():
                targets[k] = begin[k] + (v - begin[k]) * f

        integrate = phase not in ("hold", "centre")
        if phase == "centre":
            f = float(np.clip((t - 0.2) / self.POSTURE_TIME, 0.0, 1.0))
            ramp(std, 0.2)
            if t > 0.2:
                for k, v in posture(robot, e, -e * (1.0 - f), "both", ob).items():
                    targets[k] = v
            targets[N.ROLL_INDEX] = begin[N.ROLL_INDEX]
        elif phase == "uncentre":
            f = float(np.clip(t / self.POSTURE_TIME, 0.0, 1.0))
            for k, v in posture(robot, e, -e * f, "both", ob).items():
                targets[k] = v
            targets[N.ROLL_INDEX] = begin[N.ROLL_INDEX]
        elif phase == "hold":
            for k, v in std.items():
                targets[k] = v
            targets[1] = -0.5 * q[0]
            targets[3] = targets[5] = -0.5 * q[4]
            targets[N.ROLL_INDEX] = begin[N.ROLL_INDEX]
        elif phase.startswith("front"):
            for k in (0, 1):
                targets[k] = z[k]
            self._half_move(phase, targets, ramp, {3: 0.0, 4: tilt, 5: -tilt},
                            {k: z[k] for k in (3, 4, 5)}, float(begin[N.ROLL_INDEX]),
                            self._roll_target)
        else:  # back moves
            for k in (3, 4, 5):
                targets[k] = z[k]
            targets[3] += self.FRONT_HOLD_OFFSET
            self._half_move(phase, targets, ramp, {0: tilt, 1: 0.0},
                            {k: z[k] for k in (0, 1)}, float(begin[N.ROLL_INDEX]), 0.0)
        if integrate:
            mask = np.array([False, True, False, True, False, True])
            dt = self.env.config.control_dt
            lim = self.cfg.integral_limit
            err = np.where(mask, targets - q, 0.0)
            self._bias = np.clip(self._bias + self.cfg.integral_gain * dt * err, -lim, lim)
            targets = targets + np.where(mask, self._bias, 0.0)
        else:
            self._bias[:] = 0.0
        back_f, front_f, back_free, front_free = _MODES[phase]
        speed = self.cfg.clamp_speed / robot.clamp_max_speed
        switches = [speed if back_f else -1.0, speed if front_f else -1.0,
                    1.0 if back_free else -1.0, 1.0 if front_free else -1.0]
        return self._normalised(targets, switches)

    def _half_move(self, phase: str, targets: np.ndarray,
                   ramp: Callable[[dict[int, float], float], None], hover: dict[int, float],
                   clamp: dict[int, float], roll_from: float, roll_to: float) -> None:
        """One half's release (ramp to ``hover``), turn (hover held, the roll joint ramps from
        ``roll_from`` to ``roll_to``) or clamp (ramp to ``clamp``, the centred posture, the
        roll joint at ``roll_to``)."""
        if phase.endswith("release"):
            ramp(hover, self.RELEASE_TIME)
            targets[N.ROLL_INDEX] = roll_from
        elif phase.endswith("turn"):
            for k, v in hover.items():
                targets[k] = v
            ramp({N.ROLL_INDEX: roll_to}, self._turn_time())
        else:
            ramp(clamp, self.CLAMP_TIME)
            targets[N.ROLL_INDEX] = roll_to

    def _normalised(self, targets: np.ndarray, switches: list[float]) -> np.ndarray:
        ranges = joint_ranges(self.env.world.robot)
        out = list(np.asarray(targets) / ranges) + switches
        return np.clip(np.asarray(out, dtype=np.float32), -1.0, 1.0)
