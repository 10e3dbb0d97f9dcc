"""The scripted roll as a per-step policy of Rotate-v0 (``6+2+2``): an expert that labels states.

The scripted operator (:meth:`~piratenav.control.rolling.RollingController.roll_to`) runs its
own 0.01 s control loop through a fixed timeline of ramps. :class:`RotateExpert` returns, at each
env step, the ``6+2+2`` action (:mod:`piratenav.envs.actions`) of the operator's move the robot is
in now, and both the move and its setpoints are (as far as possible) functions of the pose a
policy observes — the joint angles, the roll errors of the two halves and the goal — so it can
label the states a learner visits (DAgger: Ross et al., 2011), not only its own, and a
memoryless policy can fit its labels. The moves (thesis §4.2's swap):

* **centre**: both V's, clamped all the way (apexes position servos, ``clamp_overbend`` past the
  fit, wheels braked), from the standard clamp (the middle module on wall A) to the *centred*
  posture (the middle module on the pipe axis, so the roll joint's axis is the pipe's);
* **front release / front turn / front clamp**: the back V holds by its apex torque (forced
  clamp) on braked wheels; the front V opens to hover on free wheels; the roll joint turns the
  front half until the front's roll error is the back's less ``delta``; the front V clamps
  again in the centred posture;
* **back release / back turn / back clamp**: the front V holds by its apex torque, ``bend_3``
  :attr:`RotateExpert.FRONT_HOLD_OFFSET` straighter than the centred posture (without it the
  front V slips down a vertical pipe it hangs in); the back V (its apex a servo) hovers on free
  wheels while the roll joint turns until the back's roll error is the front's (the roll joint
  back at about 0), so the back half follows the front; the back V clamps;
* the swaps repeat until both halves' rolls are within :attr:`RotateExpert.TOLERANCE` of the
  goal; each ``delta`` is ``sign(e_b)·min(|e_b|, STEP)`` of the back's roll error ``e_b`` (which
  the clamped back keeps constant through the front's moves), a function of the current errors;
* **uncentre** then **hold**: both V's back to the standard clamp, then the forced clamp (apex
  torque, symmetric V's) that the task needs held for ``hold_seconds``; a roll that drifts out
  of the tolerance while held starts again from **centre**.

Where the operator differs from this expert: it swaps at most 25° (the roll joint in the
centred posture turns a hovering half as far as asked, so the expert takes up to 90°: a roll of
π in two swaps instead of eight); its setpoints follow timed ramps, where the expert's are
state-based steps: a bounded step ahead of the *current* pose towards the move's goal
(``target = q + clip(goal − q, ±rate·LEAD)`` for the roll joint, the same on the 0–1 fraction of a
V's opening or of the centring, so the other joints move with it), and the last step commands
the goal itself (a clamping apex ``clamp_overbend`` past the fit, full force); and its wheels
roll free through a whole hover. In ``6+2+2`` a free wheel is commanded, for a whole env step
(0.05 s), the speed it had at the step's start, so a hovering half's wheels spun up while the
roll joint turned it and drove the robot along the pipe (out of its start port, a ``left
network`` failure): the expert frees a hovering V's wheels only while it opens and closes, and
brakes them while the roll joint turns.

The move comes from the pose at every step: a robot rolled to the goal holds (or uncentres
first: the tolerance is :attr:`RotateExpert.TOLERANCE` in the centred posture and
:attr:`RotateExpert.HOLD_TOLERANCE` towards the standard clamp, so neither undoes the other);
a robot off the goal and not centred centres; in the centred posture a V that is open goes on
with its half's move (open to hover, turn, then clamp once its half's turn is done), and with
both V's clamped the back follows if the halves are at different rolls (the back's turn still
to go, front error − back error, over :attr:`RotateExpert.TURN_TOLERANCE`), otherwise the front
turns; with both V's open (a learner's state, never the expert's) the half nearer the end of
its turn clamps first. What a policy does not see: the move the robot was in, which widens the
tolerance that ends a half's turn while its V clamps (:attr:`RotateExpert.RECLAMP`, against
flicking between opening and closing) and keeps a clamping V's move on until its joints have settled
(:attr:`RotateExpert.SETTLED`, joint velocities; without it the other half let go of a V that
was still closing, and the robot slid down vertical pipes) or :attr:`RotateExpert.CLAMP_PATIENCE`
has passed; and the time the move began, for a safety net: a turn that has not got there after
:attr:`RotateExpert.PATIENCE` clamps where it is. The shape joints of the held half (and of both
V's while centring) aim :attr:`RotateExpert.HOLD_GAIN` times their error past their setpoint, a
proportional stand-in for the operator's integral correction.

**Memory** (``memory``): with ``"own"`` the expert remembers its own move and when it began, as
above. A DAgger learner's states were not driven by the expert, so that memory is a history the
learner never had, and two identical observations can get different labels. With
``"observed"`` (the default where the env shows the previous action) the move the robot was in
is read off the previous action the env executed (:meth:`RotateExpert.previous_move`: its
switches, and for a release or a clamp whether its apex setpoint opens or closes the V), and
the timers (``PATIENCE``, ``CLAMP_PATIENCE``) are off: a label is then a function of the pose,
the joint velocities, the goal and the previous action, all of which such a policy observes.
``"none"`` (a diagnostic: how much the moves need a memory) decides from the pose alone.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from piratenav.control.config import ScriptedConfig
from piratenav.control.moves import posture
from piratenav.envs.actions import joint_ranges
from piratenav.envs.common import pipe_diameter_at
from piratenav.errors import InputError
from piratenav.pipes.route import roll_angle, wrap_angle
from piratenav.robot import names as N

if TYPE_CHECKING:
    from piratenav.envs.rotate import RotateTask
    from piratenav.sim.world import World

__all__ = ["EXPERT_SPACES", "MOVES", "RotateExpert"]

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

_ROLL = N.ROLL_INDEX

#: The moves, in the order of the ``moves`` action space's components.
MOVES: tuple[str, ...] = tuple(_MODES)

#: The Rotate-v0 action spaces the expert labels.
EXPERT_SPACES = ("6+2+2", "6+2+2-relative", "6+2+2-mixed", "moves")


class RotateExpert:
    """Labels of the scripted roll for the current state of a Rotate-v0 env with
    ``action_space`` ``"6+2+2"``, ``"6+2+2-relative"`` or ``"6+2+2-mixed"`` (module doc). Call
    :meth:`reset` after every ``env.reset``; :meth:`action` reads the world and changes nothing
    in it."""

    PHASES = MOVES
    #: Largest turn of one swap (rad); the operator's is 25°, but the centred posture puts the
    #: roll joint on the pipe axis, so a hovering half turns as far as asked.
    STEP = math.radians(90.0)
    #: Rates of the state-based steps: the roll joint's (rad/s), a V's opening or closing and
    #: the centring (fractions of the move per s: the operator's ramps take 0.3 s and 0.6 s).
    ROLL_RATE = 1.5
    RELEASE_RATE = 1.0 / 0.3
    POSTURE_RATE = 1.0 / 0.6
    #: How far ahead of the current pose a step aims (s of its rate): the servos lag.
    LEAD = 0.1
    POSTURE_LEAD = 0.36
    #: Both halves' rolls within this of the goal (rad) in the centred posture: stop swapping
    #: (the task's is 5°) ...
    TOLERANCE = math.radians(4.0)
    #: ... and towards the standard clamp: held (uncentre, hold) or centred again.
    HOLD_TOLERANCE = math.radians(4.8)
    #: A half's turn still to go within this (rad) ends its turn ...
    TURN_TOLERANCE = math.radians(2.0)
    #: ... and while its V clamps, within this (rad).
    RECLAMP = math.radians(9.0)
    #: Centredness (0 standard clamp, 1 centred) from which the swaps begin.
    CENTRED = 0.55
    #: From this centredness on, the swaps' moves go on and their tolerance applies.
    MIDWAY = 0.4
    #: Below this centredness an uncentring robot holds.
    UNCENTRED = 0.1
    #: A V's opening (0 clamped at the fit, 1 hovering) over this: open (its half's move goes
    #: on); at least HOVER: hovering (its half turns).
    OPEN = 0.3
    HOVER = 0.85
    #: While the front V holds alone (the back's moves), bend_3 this much (rad) straighter than
    #: the centred posture: without it the front V slips down a vertical pipe it hangs in.
    FRONT_HOLD_OFFSET = 0.25
    #: Stiffer holds: the held half's bend_2 / bend_3 / bend_5 aim this share of their error
    #: past their setpoint (their soft servos yield under a one-half hold; the operator
    #: integrates, a memory a policy cannot see).
    HOLD_GAIN = 1.0
    #: A clamping V has closed when its joints move slower than this (rad/s) ...
    SETTLED = 0.1
    #: ... or after this long clamping (s).
    CLAMP_PATIENCE = 1.0
    #: A turn that has not got there after this long (s) clamps where it is (safety net).
    PATIENCE = 3.0

    def __init__(self, env: object, config: ScriptedConfig | None = None,
                 memory: str = "auto") -> None:
        from piratenav.envs.rotate import RotateEnv, RotateTask

        unwrapped = getattr(env, "unwrapped", env)
        if not isinstance(unwrapped, (RotateEnv, RotateTask)):
            raise InputError("env", f"the rotate expert labels Rotate-v0, not {type(unwrapped)}")
        if unwrapped.config.action_space not in EXPERT_SPACES:
            raise InputError("env", f"the rotate expert needs action_space one of "
                                    f"{', '.join(repr(v) for v in EXPERT_SPACES)}, not "
                                    f"{unwrapped.config.action_space!r}")
        if memory not in ("auto", "own", "observed", "none"):
            raise InputError("memory", f"one of 'auto', 'own', 'observed', 'none', not "
                                       f"{memory!r}")
        #: A Rotate-v0 env (its task read at every call) or an attached task (the task's own
        #: move primitives, ``action_space="moves"``).
        self._source = unwrapped
        self.cfg = config or ScriptedConfig()
        #: ``own``: the move the expert was in, and when it began; ``observed``: the move the
        #: env's previous action (the one executed, whoever chose it) was in, and no timers,
        #: so a label is a function of what a policy that sees its previous action observes;
        #: ``auto``: ``observed`` when the env shows the previous action, else ``own``.
        if memory == "auto":
            memory = "observed" if unwrapped.config.observe_previous_action else "own"
        self.memory = memory
        self._phase: str | None = None

    @property
    def task(self) -> RotateTask:
        """The Rotate-v0 task whose world, sensors and goal the expert reads."""
        from piratenav.envs.rotate import RotateTask

        source = self._source
        return source if isinstance(source, RotateTask) else source.task  # type: ignore

    @property
    def world(self) -> World:
        world = self.task.world
        if world is None:
            raise RuntimeError("the rotate task is not attached to a world")
        return world

    # ---- the pose ---------------------------------------------------------------------------
    def rolls(self) -> tuple[float, float]:
        """(front, back) roll relative to the pipe (rad), as the task measures them."""
        world = self.world
        sensors = self.task.sensors
        assert sensors is not None
        pose = sensors.pose()
        z = world.data.xmat[world.bodies[N.SECTIONS[2]]].reshape(3, 3)[:, 2]
        return pose.roll, roll_angle(pose.axis, z)

    def errors(self) -> tuple[float, float]:
        """(front, back): goal − roll, wrapped (rad)."""
        assert self.task.goal is not None
        goal = float(self.task.goal.roll)
        front, back = self.rolls()
        return wrap_angle(goal - front), wrap_angle(goal - back)

    def turns(self) -> tuple[float, float]:
        """(front, back): the roll-joint turn (rad) still to go of the front's turn (to a front
        error of the back's less ``delta``) and of the back's (to the front's error)."""
        f, b = self.errors()
        delta = math.copysign(min(abs(b), self.STEP), b)
        back = wrap_angle(f - b)
        return wrap_angle(back + delta), back

    def _e(self) -> float:
        world = self.world
        middle = world.data.xpos[world.bodies[N.SECTIONS[3]]]
        d = pipe_diameter_at(world.network, middle)
        return d / 2.0 - world.robot.wheel_radius

    def _q(self) -> np.ndarray:
        return self.world.joint_angles()

    def _clamped(self, half: str) -> bool:
        """The ``half``'s V has closed and stopped moving (or has tried for CLAMP_PATIENCE)."""
        world = self.world
        joints = [0, 1] if half == "back" else [3, 4, 5]
        v = world.data.qvel[world.joint_dof][joints]
        waited = self.memory == "own" \
            and float(world.data.time) - self._since > self.CLAMP_PATIENCE
        return bool(np.max(np.abs(v)) < self.SETTLED) or waited

    def _rolled(self, tolerance: float) -> bool:
        f, b = self.errors()
        return max(abs(f), abs(b)) <= tolerance

    def _angles(self) -> tuple[float, float, float]:
        """(std, cen, tilt): the inner joints' angle in the standard clamp and in the centred
        posture, and the apex of a hovering V (rad)."""
        ll, e = self.world.robot.link_length, self._e()
        std = -math.asin(min(1.0, 2.0 * e / ll))
        cen = -math.asin(min(1.0, e / ll))
        return std, cen, -cen

    def _centredness(self) -> float:
        """0 in the standard clamp, 1 in the centred posture: from bend_2 and bend_3, the inner
        joints of the V's that are closed (an opening V's inner joint leaves the posture, and
        would otherwise send a half-released robot back to centring)."""
        std, cen, _ = self._angles()
        q = self._q()
        closed = [k for k, half in ((1, "back"), (3, "front")) if self._opening(half) <= self.OPEN]
        f = [(q[k] - std) / (cen - std) for k in closed or (1, 3)]
        return float(np.clip(min(f), 0.0, 1.0))

    def _opening(self, half: str) -> float:
        """0 with the ``half``'s V clamped at the centred fit, 1 hovering (from its apex)."""
        std, cen, tilt = self._angles()
        fit = tilt - std  # inner + outer of the centred posture
        q = self._q()[0 if half == "back" else 4]
        return float(np.clip((fit - q) / (fit - tilt), 0.0, 1.0))

    def move_state(self) -> np.ndarray:
        """What the moves are decided on, from the pose and the goal: the roll-joint turn still
        to go of the front's and of the back's swap (:meth:`turns`, rad), the back's and the
        front's V opening (0 clamped at the centred fit, 1 hovering) and the centredness (0
        standard clamp, 1 centred)."""
        front, back = self.turns()
        return np.array([front, back, self._opening("back"), self._opening("front"),
                         self._centredness()])

    def previous_move(self) -> str | None:
        """The move the env's previous action was in, read from its switches (``_MODES``) and,
        for a release or a clamp, from whether its apex setpoint opens or closes the V; None
        for a mode no move has (or the episode's first step)."""
        a = np.asarray(self.task.previous_action, dtype=float)
        if self.task.config.action_space == "moves":
            return MOVES[int(np.argmax(a))] if np.any(a) else None
        amap = self.task.action_map
        modes = tuple(bool(a[k] > 0.0) for k in amap.switches)
        moves = [m for m, mode in _MODES.items() if mode == modes]
        if not np.any(a) or not moves:
            return None
        if len(moves) == 1 or not moves[0].endswith("release"):
            return moves[0]
        half = moves[0].split()[0]
        apex = 0 if half == "back" else 4
        joint, q = N.JOINTS[apex], self._q()
        target = amap.servo_target(joint, float(a[amap.component(joint)]), q,
                                   joint_ranges(self.world.robot))
        # the V closes as its apex grows (_opening)
        return f"{half} clamp" if target > q[apex] else f"{half} release"

    # ---- phases ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start from the pose of the env's new episode."""
        self._phase = None
        self._phase = self._decide()
        self._since = float(self.world.data.time)
        self._forced = False

    def _decide(self) -> str:
        """The move a robot in this pose is in (module doc); the current move only widens the
        tolerance of a clamping half's turn."""
        c = self._centredness()
        front_turn, back_turn = self.turns()
        p = self._phase
        if min(self._opening("back"), self._opening("front")) > self.OPEN:
            # both V's open (only a learner gets here): the half nearer its turn's end clamps
            return "back clamp" if abs(back_turn) <= abs(front_turn) else "front clamp"
        if c >= self.MIDWAY:
            for half, turn in (("back", back_turn), ("front", front_turn)):
                o = self._opening(half)
                clamping = p == f"{half} clamp"
                if o <= self.OPEN and not (clamping and not self._clamped(half)):
                    continue
                tol = math.inf if clamping and self._forced \
                    else self.RECLAMP if clamping else self.TURN_TOLERANCE
                if abs(turn) <= tol:
                    return f"{half} clamp"
                return f"{half} turn" if o >= self.HOVER or p == f"{half} turn" \
                    else f"{half} release"
        if self._rolled(self.TOLERANCE if c >= self.MIDWAY else self.HOLD_TOLERANCE):
            return "uncentre" if c > self.UNCENTRED else "hold"
        if c < self.CENTRED:
            return "centre"
        return "back release" if abs(back_turn) > abs(front_turn) else "front release"

    def phase(self) -> str:
        """The move the robot is in now (module doc), from the pose."""
        if self._phase is None:
            raise RuntimeError("RotateExpert.reset() after env.reset() first")
        now = float(self.world.data.time)
        if self.memory in ("observed", "none"):
            self._phase = self.previous_move() if self.memory == "observed" else None
            self._forced = False
            self._phase = self._decide()
            return self._phase
        p = self._phase
        if p.endswith("turn") and now - self._since > self.PATIENCE:
            self._forced = True
            nxt = p.replace("turn", "clamp")
        else:
            nxt = self._decide()
        if nxt != p:
            if not (self._forced and nxt == p.replace("turn", "clamp")):
                self._forced = False
            self._phase = nxt
            self._since = now
        return self._phase

    # ---- the action --------------------------------------------------------------------------
    def action(self) -> np.ndarray:
        """The normalised action the scripted roll commands now (clipped to [−1, 1]); in the
        ``moves`` space, +1 for the move the robot is in and −1 for the others."""
        phase = self.phase()
        if self.task.config.action_space == "moves":
            return np.where(np.asarray(MOVES) == phase, 1.0, -1.0).astype(np.float32)
        return self.move_action(phase)

    def move_action(self, phase: str) -> np.ndarray:
        """The normalised action (in the task's executing map: ``6+2+2-mixed`` for ``moves``)
        of move ``phase`` from the pose now: its setpoints and switches (module doc)."""
        robot = self.world.robot
        e = self._e()
        ob = robot.clamp_overbend
        q = self._q()
        std_inner, cen_inner, tilt = self._angles()
        z = posture(robot, e, 0.0, "both", ob)
        targets = q.copy()
        front_turn, back_turn = self.turns()

        def centring(c: float) -> None:
            """Both V's clamped in the posture of centredness ``c``, the roll joint kept."""
            inner = -(std_inner + c * (cen_inner - std_inner))
            h = e - robot.link_length * math.sin(inner)
            for k, v in posture(robot, e, h, "both", ob).items():
                targets[k] = v

        if phase in ("centre", "uncentre"):
            c = self._centredness()
            step = self.POSTURE_RATE * self.POSTURE_LEAD
            centring(min(1.0, c + step) if phase == "centre" else max(0.0, c - step))
        elif phase == "hold":
            for k, v in posture(robot, e, -e, "both", ob).items():
                targets[k] = v
            targets[1] = -0.5 * q[0]
            targets[3] = targets[5] = -0.5 * q[4]
        elif phase.startswith("front"):
            held = (1,)
            for k in (0, 1):
                targets[k] = z[k]
            self._half_move(phase, targets, q, "front", {3: 0.0, 4: tilt, 5: -tilt},
                            {k: z[k] for k in (3, 4, 5)}, front_turn)
        else:  # back moves
            held = (3, 5)
            for k in (3, 4, 5):
                targets[k] = z[k]
            targets[3] += self.FRONT_HOLD_OFFSET
            self._half_move(phase, targets, q, "back", {0: tilt, 1: 0.0},
                            {k: z[k] for k in (0, 1)}, back_turn)
        if phase == "centre":
            held = (1, 3)
        if phase not in ("uncentre", "hold"):
            for k in held:
                targets[k] += self.HOLD_GAIN * (targets[k] - q[k])
        back_f, front_f, back_free, front_free = _MODES[phase]
        # binary switches (the map forces its own clamp speed) or the speed as the switch
        binary = bool(self.task.action_map.switch_clamp_speed)
        speed = 1.0 if binary else self.cfg.clamp_speed / robot.clamp_max_speed
        switches = [speed if back_f else -1.0, speed if front_f else -1.0,
                    1.0 if back_free else -1.0, 1.0 if front_free else -1.0]
        return self._normalised(targets, switches)

    def _half_move(self, phase: str, targets: np.ndarray, q: np.ndarray, half: str,
                   hover: dict[int, float], clamp: dict[int, float], turn: float) -> None:
        """One half's release (a step of its V's opening towards ``hover``), turn (hover held,
        the roll joint a step towards the end of the half's ``turn``) or clamp (a step of the
        opening towards ``clamp``, the centred posture; the last step commands it, the apex
        past the fit); the roll joint aims at the end of the turn but for the turn's step."""
        o = self._opening(half)
        step = self.RELEASE_RATE * self.LEAD
        apex = 0 if half == "back" else 4
        fit = dict(clamp)
        fit[apex] -= self.world.robot.clamp_overbend
        if phase.endswith("turn"):
            goal = 1.0
        elif phase.endswith("release"):
            goal = min(1.0, o + step)
        else:
            goal = max(0.0, o - step)
        for k, v in hover.items():
            targets[k] = clamp[k] if goal == 0.0 else fit[k] + (v - fit[k]) * goal
        lim = self.ROLL_RATE * self.LEAD
        if phase.endswith("turn"):
            targets[_ROLL] = q[_ROLL] + float(np.clip(turn, -lim, lim))
        elif phase.endswith("clamp"):
            targets[_ROLL] = q[_ROLL] + turn

    def _normalised(self, targets: np.ndarray, switches: list[float]) -> np.ndarray:
        amap = self.task.action_map
        absolute = np.asarray(targets) / joint_ranges(self.world.robot)
        if amap.relative_range:
            setpoints = (np.asarray(targets) - self._q()) / amap.relative_range
            for j in amap.absolute_joints:
                setpoints[N.JOINT_INDEX[j]] = absolute[N.JOINT_INDEX[j]]
        else:
            setpoints = absolute
        out = list(setpoints) + switches
        return np.clip(np.asarray(out, dtype=np.float32), -1.0, 1.0)
