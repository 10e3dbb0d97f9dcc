"""The scripted turn as a per-step policy of EnterTurn-v0: an expert that labels any state.

The scripted operator (:meth:`~piratenav.control.turning.TurningController.steer`) runs its own
control loop and remembers which phase of the turn it is in, so it can only demonstrate whole
episodes from their start. :class:`EnterTurnExpert` reads the phase off the robot's pose
instead, with the operator's own thresholds and joint rules, and returns the action of the
task's action space that the operator would command in that phase — so it can label the states
a learner visits (DAgger: Ross et al., 2011), not only the states the operator visits:

* **drive through** (a smooth corner or an outlet straight on, which the operator drives through
  clamped) and **approach** (until the operator's approach stop, ``exit_offset − turn_radius``
  before the junction): both V's in the standard clamp, V's symmetric, all wheels forward at
  ``drive_speed`` (``slow_speed`` over the last ``slow_distance``);
* **follow-the-leader** (until the back V's wheel 2 is ``push_margin`` into the outlet's side):
  the back V clamped and symmetric; each front joint turns its section towards the planned turn
  path one section length ahead (:meth:`~piratenav.control.turning.TurningController._lead_front`);
  the wheels push at ``push_speed`` (wheel 4, on the outer wall, backward);
* **clamp the front**: the front V's centred clamp in the outlet, its sections along the outlet's
  axis; wheels stopped; until the front V counts as clamped (as the task measures it), or with
  ``clamp_until="time"`` for the operator's clamp time and settling wait (a memory of time a
  policy cannot see: its clones drove on through a clamp the pose did not show); a front clamped
  inside the outlet stays still, the task's held state;
* **pull**: the back half follows the path backwards
  (:meth:`~piratenav.control.turning.TurningController._trail_back`), the front V holds its
  clamp, all wheels drive at ``pull_speed`` (wheel 1 backward) — until the task ends with the
  front V held in the outlet (``success_rule=held``).

The phases only move on (a clamp that shifts the back V a little does not send the expert back
to pushing), so the expert keeps the phase it reached and the time it reached it.

Written for curriculum ``none`` with ``start_roll=aligned`` (no roll moves: the rotate option
has rolled the robot) and the drive action spaces without a forced clamp
(``forced_clamp=false``: every joint a servo setpoint).

:class:`BackTurnExpert` labels BackTurn-v0, which starts where the enter half leaves off (the
robot bent along the turn, the front past the arc): it starts in **clamp the front** (for the
operator's clamp time, or not at all where the front V already counts as clamped, as the
enter half hands it over) and goes on with the same **pull** (wheels at the robot's top speed), then, once the rear tip is within
``OUT_MARGIN`` of the task's exit point, **out**: both V's in the standard clamp, wheels at
``slow_speed``, until the task counts a V clamped in the exit pipe. Into an exit pipe that
rises (its axis within 45° of up) the pull stalls against gravity with one V clamped, so the
expert **climbs** instead from the start: both V's clamped, every wheel at full speed. The
expert reads the exit from the task's goal. :func:`expert_for` picks the class for an env,
Rotate-v0's (:class:`~piratenav.envs.rotate_expert.RotateExpert`) included.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np

from piratenav.control import ScriptedConfig, ScriptedController
from piratenav.control.moves import posture
from piratenav.control.turning import turn_path
from piratenav.envs.actions import joint_ranges
from piratenav.envs.rotate_expert import RotateExpert
from piratenav.errors import InputError
from piratenav.pipes.route import plan_scripted_route, route_line
from piratenav.robot import names as N

__all__ = ["BackTurnExpert", "EnterTurnExpert", "expert_for", "task_view"]


def task_view(task: Any, goal: Any, route: Any = None) -> SimpleNamespace:
    """What a turn expert reads of an env (``world``, ``sensors``, ``config``, ``task``,
    ``episode.goal``, and optionally the ``route`` it is on) for an attached ``task`` that is
    not its env's own: the enter half inside BackTurn-v0's reset, a half in the hierarchy."""
    return SimpleNamespace(world=task.world, sensors=task.sensors, config=task.config,
                           task=task, episode=SimpleNamespace(goal=goal), route=route)


class EnterTurnExpert:
    """Labels of the scripted turn for the current state of an EnterTurn-v0 env (module doc).
    Call :meth:`reset` after every ``env.reset``; :meth:`action` reads the world and changes
    nothing in it."""

    def __init__(self, env: object, config: ScriptedConfig | None = None,
                 clamp_until: str | None = None) -> None:
        from piratenav.envs.enter_turn import EnterTurnEnv, EnterTurnTask

        clamp_until = clamp_until or self.CLAMP_UNTIL
        if clamp_until not in ("time", "clamped"):
            raise InputError("clamp_until", f"'time' or 'clamped', not {clamp_until!r}")
        self.clamp_until = clamp_until

        unwrapped = getattr(env, "unwrapped", env)
        # an EnterTurn-v0 env, or a view of an EnterTurn task attached to another env's world
        # (world, sensors, config, task, episode.goal: BackTurn-v0's ``start="entered"``)
        if not isinstance(unwrapped, EnterTurnEnv) \
                and not isinstance(getattr(unwrapped, "task", None), EnterTurnTask):
            raise InputError("env", f"the expert labels EnterTurn-v0, not {type(unwrapped)}")
        c = unwrapped.config
        if c.forced_clamp or c.curriculum != "none" or c.start_roll != "aligned":
            raise InputError("env", "the expert needs forced_clamp=false, curriculum=none and "
                                    "start_roll=aligned")
        self.env = unwrapped
        self.cfg = config or ScriptedConfig()
        self.ctl: ScriptedController | None = None

    def reset(self) -> None:
        """Plan the route through the episode's target outlet on the env's new world (or take
        a view's ``route``, the bend being the goal's)."""
        env = self.env
        network = env.world.network
        goal = env.episode.goal
        route = getattr(env, "route", None)  # a view's: the hierarchy's route
        if route is None:
            route = route_line(network, plan_scripted_route(network,
                                                            goal=int(goal.direction))[0])
        self.ctl = ScriptedController(env.world, route, self.cfg)
        self.bend = next((b for b in self.ctl.route.bends if b.element == goal.bend),
                         self.ctl.route.bends[0])
        self.roll_target = float(self.ctl.targets[N.ROLL_INDEX])
        self._phase, self._since = 0, float(env.world.data.time)
        self._front: dict[int, float] = {}

    PHASES = ("drive", "approach", "follow", "clamp front", "pull")

    def _geometric_phase(self) -> int:
        ctl, bend, cfg = self._ctl(), self.bend, self.cfg
        if not ctl.needs_steering(bend):
            return 0
        a_stop = cfg.exit_offset - cfg.turn_radius - 0.01
        stop = ctl._approach_stop(bend, lambda: float(ctl.turn_coords(bend, ctl.tip())[0]),
                                  a_stop)
        if not stop():
            return 1
        a_end = min(-bend.diameter / 2.0 - cfg.push_margin, cfg.exit_offset - cfg.turn_radius)
        if ctl.turn_coords(bend, ctl.wheel_pos(2))[0] < a_end:
            return 2
        return 3

    #: The default of ``clamp_until`` (:meth:`_clamp_done`).
    CLAMP_UNTIL = "clamped"
    #: ``clamp_until="clamped"``: how long (s) the front may try to clamp before the pull goes on
    #: anyway.
    CLAMP_PATIENCE = 2.0

    def _front_clamped(self) -> tuple[bool, bool]:
        """(clamped, inside): whether the front V counts as clamped, as the task measures it,
        and whether it is also inside the target outlet (the ``held`` state)."""
        from piratenav.envs.common import clamped_halves

        env = self.env
        reading = env.sensors.read(with_image=False)
        clamped = clamped_halves(env.world, reading, env.config.clamp_tolerance)[1]
        return clamped, clamped and env.task.in_outlet(reading)

    def _clamp_done(self, now: float) -> bool:
        """Whether ``clamp front`` hands over to ``pull``: after the operator's clamp time and
        settling wait (``clamp_until="time"``), or (``"clamped"``, a function of the pose) once
        the front V counts as clamped outside the outlet — clamped inside, the task's held
        state, the wheels stay still — or after :attr:`CLAMP_PATIENCE`."""
        waited = now - self._since
        if self.clamp_until == "time":
            return waited >= self.cfg.clamp_time + 0.2
        clamped, inside = self._front_clamped()
        return (clamped and not inside) or waited >= self.CLAMP_PATIENCE

    def phase(self) -> str:
        """The phase of the turn now (module doc): the furthest one the pose has reached this
        episode — the operator's phases only move on — and ``pull`` once the front has clamped
        (:meth:`_clamp_done`)."""
        now = float(self.env.world.data.time)
        k = max(self._phase, self._geometric_phase())
        if k == 3 and self._phase >= 3 and self._clamp_done(now):
            k = 4
        if k != self._phase:
            self._phase, self._since = k, now
            if k == 3:
                ctl, bend, robot = self._ctl(), self.bend, self.env.world.robot
                e = ctl._e(bend.diameter)
                h3 = float(np.clip(-(ctl.turn_coords(bend, ctl.wheel_pos(3))[0]), -e, e))
                self._front = posture(robot, e, h3, "front", robot.clamp_overbend)
        return self.PHASES[self._phase]

    def action(self) -> np.ndarray:
        """The normalised action the scripted turn commands now (clipped to [−1, 1])."""
        ctl, bend, cfg, robot = self._ctl(), self.bend, self.cfg, self.env.world.robot
        q = ctl.q()
        phase = self.phase()
        targets = np.zeros(6)
        targets[N.ROLL_INDEX] = self.roll_target
        wheels = np.zeros(6)
        if phase in ("drive", "approach"):
            tip_a = float(ctl.turn_coords(bend, ctl.tip())[0])
            left = (cfg.exit_offset - cfg.turn_radius - 0.01) - tip_a
            slow = phase == "approach" and left <= cfg.slow_distance
            return self._both_clamped(cfg.slow_speed if slow else cfg.drive_speed)
        e = ctl._e(bend.diameter)
        if phase == "pull":
            path = turn_path(e - cfg.wall_gap, cfg.turn_radius, cfg.exit_offset)
            ctl._trail_back(bend, path)
            for k in (0, 1, 3):
                targets[k] = ctl.targets[k]
            for k in (4, 5):
                targets[k] = self._front[k]
            wheels[:] = cfg.pull_speed * np.array([1.0, -1.0, 1.0, 1.0, 1.0, 1.0])
            return self._normalised(targets, wheels)
        eb = ctl._e()
        for k, v in posture(robot, eb, -eb, "back", robot.clamp_overbend).items():
            targets[k] = v
        targets[1] = -0.5 * q[0]
        if phase == "follow":
            path = turn_path(e - cfg.wall_gap, cfg.turn_radius, cfg.exit_offset)
            lengths = (robot.link_length, robot.link_length,
                       robot.head_length + robot.body_radius)
            ctl._lead_front(bend, path, lengths)
            for k in N.FRONT_JOINT_INDICES:
                targets[k] = ctl.targets[k]
            wheels[:] = cfg.push_speed * np.array([1.0, 1.0, 1.0, 1.0, -1.0, 1.0])
        else:
            for k, v in self._front.items():
                targets[k] = v
            targets[3] = ctl.heading(bend, 2) - (math.pi / 2.0 - self._front[3])
        return self._normalised(targets, wheels)

    def _both_clamped(self, speed: float) -> np.ndarray:
        """Both V's in the standard clamp, symmetric (as the forced clamp keeps them), the roll
        held, every wheel at ``speed``."""
        ctl, robot = self._ctl(), self.env.world.robot
        q = ctl.q()
        targets = np.zeros(6)
        targets[N.ROLL_INDEX] = self.roll_target
        e = ctl._e()
        for k, v in posture(robot, e, -e, "both", robot.clamp_overbend).items():
            targets[k] = v
        targets[1] = -0.5 * q[0]
        targets[3] = targets[5] = -0.5 * q[4]
        return self._normalised(targets, np.full(6, speed))

    def _normalised(self, targets: np.ndarray, wheels: np.ndarray) -> np.ndarray:
        amap = self.env.task.action_map
        robot = self.env.world.robot
        ranges = joint_ranges(robot)
        out = [targets[N.JOINT_INDEX[j]] / ranges[N.JOINT_INDEX[j]] for j in amap.servo_joints]
        out += list(np.asarray(wheels)[list(amap.wheels)] / robot.wheel_max_speed)
        return np.clip(np.asarray(out, dtype=np.float32), -1.0, 1.0)

    def _ctl(self) -> ScriptedController:
        if self.ctl is None:
            raise RuntimeError("EnterTurnExpert.reset() after env.reset() first")
        return self.ctl


class BackTurnExpert(EnterTurnExpert):
    """Labels of the scripted back half of a turn for BackTurn-v0 (module doc). Call
    :meth:`reset` after every ``env.reset``; :meth:`action` reads the world and changes
    nothing in it."""

    PHASES = ("drive", "approach", "follow", "clamp front", "pull", "out", "climb")
    #: The rear tip this close (m) to the task's exit point: both V's clamp and drive on.
    OUT_MARGIN = 0.03
    #: An exit axis with an upward component above this climbs (cos 45°).
    CLIMB_COS = math.cos(math.radians(45.0))

    def __init__(self, env: object, config: ScriptedConfig | None = None) -> None:
        from piratenav.envs.back_turn import BackTurnEnv, BackTurnTask

        unwrapped = getattr(env, "unwrapped", env)
        # a BackTurn-v0 env, or a view of a BackTurn task attached to another world (world,
        # sensors, config, task, episode.goal, and the route it is on: the hierarchy's back half)
        if not isinstance(unwrapped, BackTurnEnv) \
                and not isinstance(getattr(unwrapped, "task", None), BackTurnTask):
            raise InputError("env", f"the back-turn expert labels BackTurn-v0, not "
                                    f"{type(unwrapped)}")
        if unwrapped.config.forced_clamp:
            raise InputError("env", "the expert needs forced_clamp=false")
        self.env = unwrapped  # type: ignore[assignment]
        self._config = config
        self.cfg = config or ScriptedConfig()
        self.ctl = None

    def reset(self) -> None:
        """Plan the route out through the episode's exit port (or take the view's ``route``);
        clamp the front where it is."""
        from piratenav.envs.scenarios import direction_of

        env = self.env
        network = env.world.network
        goal = env.episode.goal
        if self._config is None:  # the pull at the robot's top wheel speed
            self.cfg = ScriptedConfig(pull_speed=env.world.robot.wheel_max_speed)
        route = getattr(env, "route", None)
        if route is None:
            direction = direction_of(network.elements[goal.bend].ports[goal.port].dir)
            route = route_line(network, plan_scripted_route(network, goal=direction)[0])
        ctl = self.ctl = ScriptedController(env.world, route, self.cfg)
        self.bend = next((b for b in ctl.route.bends if b.element == goal.bend),
                         ctl.route.bends[0])
        self.roll_target = float(ctl.q()[N.ROLL_INDEX])
        climb = float(np.asarray(goal.axis)[2]) > self.CLIMB_COS
        self._phase, self._since = (6 if climb else 3), float(env.world.data.time)
        robot, e = env.world.robot, ctl._e(self.bend.diameter)
        h3 = float(np.clip(-(ctl.turn_coords(self.bend, ctl.wheel_pos(3))[0]), -e, e))
        self._front = posture(robot, e, h3, "front", robot.clamp_overbend)

    def phase(self) -> str:
        """``clamp front`` → ``pull`` → ``out``, or ``climb`` throughout (module doc)."""
        now = float(self.env.world.data.time)
        k = self._phase
        if k == 3 and (now - self._since >= self.cfg.clamp_time + 0.2 or self._front_held()):
            k = 4
        if k in (3, 4) and self.env.task.remaining() < self.OUT_MARGIN:
            k = 5
        if k != self._phase:
            self._phase, self._since = k, now
        return self.PHASES[self._phase]

    def _front_held(self) -> bool:
        """The front V counts as clamped (as the tasks measure it): the enter half's success,
        where the hierarchy hands the back half over. From BackTurn-v0's own start the front
        V does not count as clamped before the clamp time is over, so the clamp runs its time;
        handed over clamped, the pull starts at once (a timed clamp there would give states
        that look like the pull's a label the pose does not explain)."""
        from piratenav.envs.common import clamped_halves

        env = self.env
        reading = env.sensors.read(with_image=False)
        return bool(clamped_halves(env.world, reading, env.config.clamp_tolerance)[1])

    def action(self) -> np.ndarray:
        """The normalised action of the phase now (clipped to [−1, 1])."""
        phase = self.phase()
        if phase == "climb":
            return self._both_clamped(self.env.world.robot.wheel_max_speed)
        if phase == "out":
            return self._both_clamped(self.cfg.slow_speed)
        return super().action()


def expert_for(env: object) -> EnterTurnExpert | RotateExpert:
    """The per-step expert of ``env``: :class:`EnterTurnExpert` for EnterTurn-v0,
    :class:`BackTurnExpert` for BackTurn-v0, :class:`~piratenav.envs.rotate_expert.RotateExpert`
    for Rotate-v0 (:class:`InputError` otherwise)."""
    from piratenav.envs.back_turn import BackTurnEnv
    from piratenav.envs.rotate import RotateEnv

    unwrapped = getattr(env, "unwrapped", env)
    if isinstance(unwrapped, BackTurnEnv):
        return BackTurnExpert(env)
    if isinstance(unwrapped, RotateEnv):
        return RotateExpert(env)
    return EnterTurnExpert(env)
