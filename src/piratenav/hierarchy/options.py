"""Options of the top level (§2.5.2, §4.1): what may run, when it may start, when it ends.

An :class:`Option` is one sub-policy seen from the top level: an *initiation condition*
(:meth:`Option.can_start`), a run to its *termination condition* (:meth:`Option.run`, which
returns an :class:`Outcome`), and the subgoal it is given (feudal learning, §2.5.1: the manager
sets the goal, the worker reaches it). Options act on one running simulation through an
:class:`OptionContext` — the :class:`~piratenav.control.ScriptedController` on the world, its
:class:`~piratenav.control.EpisodeMonitor` (route progress, falls, wrong branches, time limit,
video frames; every option steps the physics through it) and the
:class:`~piratenav.sim.sensors.Sensors` a learned option observes with.

Options of fig. 4.1 (``clamp_drive``, ``rotate`` with the roll as subgoal, ``turn`` — enter turn
and back turn in one — with the binary or Table 4.1 direction subgoal of §4.3.3):

========== ======================================== =============================================
option     learned (when its policy ships)           scripted (:mod:`piratenav.control`)
========== ======================================== =============================================
clamp      :class:`LearnedClampDrive`: the shipped   :class:`ScriptedDrive`: ``drive_to``
drive      ClampDrive-v0 policy acting through the   the stop point
           ClampDrive task's observation/action
rotate     none written yet (agent ``rotate``)       :class:`ScriptedRotate`: ``roll_for``
turn       none written yet (``enter-turn`` +        :class:`ScriptedTurn`: ``steer`` to the
           ``back-turn``)                            outlet the subgoal resolves to
========== ======================================== =============================================

Besides them, :class:`BackUp` is the back-up/retry primitive the top level recovers with
(scripted only). :class:`ScriptedTurn` runs its two halves, :meth:`ScriptedTurn.enter` (steer
into the bend) and :meth:`ScriptedTurn.back` (drive until the rear is clear), in one; the
learned top level's environment invokes them apart, as its enter-turn and back-turn options.

:func:`build_registry` picks, per option, the learned adapter when one is written *and* its
policies ship (:func:`piratenav.policies.available`), otherwise the scripted move. A learned
turn or rotate plugs in by giving its :class:`OptionSpec` a ``learned`` factory.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np

from piratenav.control import EpisodeMonitor, ScriptedController
from piratenav.errors import InputError
from piratenav.pipes.goals import Goal, resolve_goal
from piratenav.pipes.route import Bend
from piratenav.sim.sensors import Sensors
from piratenav import tasks

Source = Literal["learned", "scripted"]
_DRIVE, _ROTATE = tasks.task("clamp-drive"), tasks.task("rotate")
#: The tasks whose policies a learned turn needs.
_TURNS = (tasks.task("enter-turn").agent, tasks.task("back-turn").agent)


@dataclass
class OptionContext:
    """The running simulation the options share."""

    ctl: ScriptedController
    #: Noise of sampled actions (derived from the run's seed).
    rng: np.random.Generator
    sensors: Sensors | None = None

    @property
    def world(self) -> Any:
        return self.ctl.world

    @property
    def monitor(self) -> EpisodeMonitor:
        """The run's bookkeeper; an option that writes ``ctrl`` itself steps through it."""
        return self.ctl.monitor

    def get_sensors(self) -> Sensors:
        """The sensors a learned option observes with (made on first use: the 64×64 depth
        camera of the sub-policy environments)."""
        if self.sensors is None:
            from piratenav.sim.camera import CameraConfig

            self.sensors = Sensors(self.ctl.world, CameraConfig())
        return self.sensors


@dataclass(frozen=True)
class Situation:
    """What the top level asks of an option: where on the route it stands and the subgoal."""

    #: ``drive``: a straight run (straights, reducers) up to ``s_goal``; ``rotate``/``turn``:
    #: the bend ``bend``; ``back_up``: reverse to ``s_goal``.
    kind: Literal["drive", "rotate", "turn", "back_up"]
    #: Route arclength (m) of the front tip where a drive (a back-up) ends.
    s_goal: float
    #: Route arclength where the run began (the exit of the bend before it, or the start).
    s_from: float = 0.0
    bend: Bend | None = None
    #: ``rotate``: the roll angle (rad, §4.2); ``turn``: ``left``/``right`` or a direction 0–5.
    subgoal: float | Goal | None = None
    #: The last straight run of the route (ends at the target).
    final: bool = False


@dataclass
class Outcome:
    """How an option ended: by its termination condition (``ok``) or by failing (stall,
    timeout, leaving the network), with the reason and the control steps it took."""

    ok: bool
    reason: str
    steps: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


class Option(ABC):
    """One sub-policy as the top level sees it."""

    #: ``clamp_drive``, ``rotate``, ``turn``.
    name: str
    source: Source

    @property
    def label(self) -> str:
        return f"{self.name}({self.source})"

    def can_start(self, ctx: OptionContext, situation: Situation) -> bool:
        """The initiation condition (default: anywhere)."""
        return True

    @abstractmethod
    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        """Act until the termination condition; may raise
        :class:`~piratenav.control.RunStopped` (the whole run ends)."""


# ---- scripted options -----------------------------------------------------------------------


class ScriptedDrive(Option):
    """Clamp drive by the operator's move: ``drive_to`` the stop point (forced clamp, slowing
    for the last ``slow_distance``); ends there (jammed after ``jam_time`` stalled)."""

    name = _DRIVE.option
    source: Source = "scripted"

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        ticks = ctx.ctl.ticks
        if ctx.ctl.tip_s < situation.s_goal:
            ctx.ctl.drive_to(situation.s_goal)
        return Outcome(True, "reached", ctx.ctl.ticks - ticks)


class ScriptedRotate(Option):
    """Rotate (§4.2) by the clamp-swap-roll moves to the subgoal roll; ends within 5°."""

    name = _ROTATE.option
    source: Source = "scripted"

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        assert situation.bend is not None
        ticks = ctx.ctl.ticks
        sub = situation.subgoal
        goal = None if sub is None else float(sub)  # type: ignore[arg-type]
        ctx.ctl.roll_for(situation.bend, goal)
        return Outcome(True, "rolled", ctx.ctl.ticks - ticks)


class ScriptedTurn(Option):
    """Take a corner or a tee towards the outlet the subgoal selects (§4.3.3): steer through it
    (drive through a smooth corner or a tee straight on; follow-the-leader into a tee's turn or
    a mitred corner). Ends when the whole robot is past the bend (the rear tip beyond its exit
    port) or at the next stop point, whichever comes first."""

    name = "turn"
    source: Source = "scripted"

    #: The rear tip this far past the bend's exit port counts as clear of it (m).
    clear_margin: float = 0.01

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        ticks = ctx.ctl.ticks
        self.enter(ctx, situation)
        self.back(ctx, situation)
        return Outcome(True, "through", ctx.ctl.ticks - ticks)

    def enter(self, ctx: OptionContext, situation: Situation) -> None:
        """The enter-turn half: check the subgoal selects the route's outlet, then steer
        through the bend."""
        bend = situation.bend
        assert bend is not None
        net = ctx.ctl.world.network
        if situation.subgoal is not None:
            port = resolve_goal(net, bend.element, situation.subgoal)[1]  # type: ignore[arg-type]
            if port != bend.exit:
                raise InputError("subgoal", f"{situation.subgoal!r} selects port {port} of "
                                            f"element {bend.element}; the route leaves by "
                                            f"{bend.exit}")
        ctx.ctl.steer(bend)

    def back(self, ctx: OptionContext, situation: Situation) -> None:
        """The back-turn half: drive on until the rear tip is ``clear_margin`` past the bend's
        exit port (at most to ``s_goal``)."""
        bend = situation.bend
        assert bend is not None
        ctl = ctx.ctl
        clear = bend.s_exit + self.clear_margin
        if ctl.rear_s < clear and not ctl.at_end():
            goal = min(ctl.tip_s + (clear - ctl.rear_s), situation.s_goal)
            if goal > ctl.tip_s:
                ctl.drive_to(goal)


class BackUp(Option):
    """The back-up/retry primitive the top level recovers with (§4.4: a robot stuck in a
    junction): stop, clamp both halves afresh (roll joint aligned) and drive backwards,
    clamped, until the front tip is back at ``situation.s_goal`` (not behind the start),
    then clamp again. Ends there, or after ``timeout`` of reversing."""

    name = "back_up"
    source: Source = "scripted"

    def __init__(self, timeout: float = 8.0) -> None:
        self.timeout = timeout

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        ctl = ctx.ctl
        ticks = ctl.ticks
        ctl.wheels = np.zeros(6)
        ctl.watch(None)
        ctl.sync_from_world()
        ctl.clamp("both")
        ctl.align_halves()
        mon = ctl.monitor
        goal = max(situation.s_goal, mon.start_tip_s)

        def arrived() -> bool:
            # a deliberate reverse: the monitor's slid-back check (the middle 0.1 m behind
            # its best) measures from here on; falling out of a port still ends the run
            mon.best_mid_s = mon.middle_s()
            return ctl.tip_s <= goal

        if goal < ctl.tip_s:
            ctl.drive(-ctl.cfg.slow_speed, until=arrived, timeout=self.timeout,
                      progress=lambda: -ctl.tip_s)
        ctl.clamp("both")
        return Outcome(True, "backed up", ctl.ticks - ticks)


# ---- the learned clamp drive ------------------------------------------------------------------


class LearnedClampDrive(Option):
    """The shipped clamp-drive policy (ClampDrive-v0, §6.4) driving a straight run.

    It acts through a :class:`~piratenav.envs.clamp_drive.ClampDriveTask` built from the
    policy's own env config and attached to the running world, so it observes what it was
    trained on (64×64 depth image, joint angles, module orientations, previous action, wheel
    speeds, clamping distances; control period ``control_dt``) and its action is mapped to
    ``ctrl`` by the same action map. Actions are *sampled* from its Gaussian (its mean action
    drives slowly: the wheels are forced forward, speed = |a|·8 rad/s; see the policy card),
    with noise from the run's seeded generator.

    Initiation: the whole robot in the straight run (rear tip past the previous bend) with at
    least ``min_run`` to go. Termination: the front tip at the stop point (``s_goal``, before
    the next bend; ``end_slack`` before it at the target, an open end the policy never learned
    to stop at: its training episodes end there, and down a vertical pipe it arrives fast) —
    success; or a failure: no ``stall_distance`` of progress
    in ``stall_time``, the time limit ``timeout_base + distance / timeout_speed``, or the task's
    own failure (left the network, unstable).
    """

    name = _DRIVE.option
    source: Source = "learned"
    agent = _DRIVE.agent

    def __init__(self, policy: str | Path | None = None, *, deterministic: bool = False,
                 min_run: float = 0.05, end_slack: float = 0.04, stall_time: float = 6.0,
                 stall_distance: float = 0.01, timeout_base: float = 10.0,
                 timeout_speed: float = 0.03) -> None:
        import torch

        from piratenav.envs.base import make_config
        from piratenav.envs.clamp_drive import ClampDriveConfig, ClampDriveTask
        from piratenav.rl.evaluate import load_model, resolve_policy

        torch.set_num_threads(1)
        self.path, run_config = resolve_policy(self.agent, policy)
        self.model = load_model(self.path, run_config)
        if hasattr(self.model.policy, "lstm_actor"):
            raise InputError("policy", f"{self.path}: a recurrent clamp-drive policy is not "
                                       "supported by the top level yet")
        env = dict(run_config.env) if run_config is not None else {}
        self.task = ClampDriveTask(make_config(ClampDriveConfig, **env))
        want = self.task.observation_space["state"].shape
        have = self.model.observation_space["state"].shape
        if want != have:
            raise InputError("policy", f"{self.path} expects state of shape {have}, the "
                                       f"ClampDrive task gives {want}")
        self.deterministic = deterministic
        self.min_run = min_run
        self.end_slack = end_slack
        self.stall_time = stall_time
        self.stall_distance = stall_distance
        self.timeout_base = timeout_base
        self.timeout_speed = timeout_speed

    def can_start(self, ctx: OptionContext, situation: Situation) -> bool:
        ctl = ctx.ctl
        return (situation.kind == "drive" and ctl.rear_s >= situation.s_from
                and self._stop(situation) - ctl.tip_s >= self.min_run)

    def _stop(self, situation: Situation) -> float:
        return situation.s_goal - (self.end_slack if situation.final else 0.0)

    def act(self, obs: dict[str, np.ndarray], rng: np.random.Generator) -> np.ndarray:
        """The policy's action for ``obs``: its Gaussian's mean plus std × noise from ``rng``
        (``deterministic``: the mean), clipped to the action space — what SB3's ``predict``
        does, with the noise drawn from our generator instead of torch's global one."""
        import torch

        policy = self.model.policy
        obs_t, _ = policy.obs_to_tensor(obs)
        with torch.no_grad():
            dist = policy.get_distribution(obs_t).distribution
            mean = dist.mean.cpu().numpy().reshape(-1)
            std = dist.stddev.cpu().numpy().reshape(-1)
        a = mean if self.deterministic else mean + std * rng.standard_normal(mean.shape)
        space = self.task.action_space
        return np.clip(a, space.low, space.high).astype(np.float32)

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        from piratenav.envs.clamp_drive import ClampDriveTask

        ctl, task = ctx.ctl, self.task
        world = ctl.world
        sensors = ctx.get_sensors()
        element = int(ctl.route.elements[np.searchsorted(ctl.route.line.s, ctl.tip_s)
                                         .clip(0, len(ctl.route.elements) - 1)])
        net = world.network
        if net.elements[element].kind not in ("straight", "reducer"):
            return Outcome(False, f"not in a straight ({net.elements[element].kind})")
        goal = ClampDriveTask.goal_for(net, element, ctl.route.tangent(ctl.tip_s))
        ctl.wheels = np.zeros(6)
        ctl.watch(None)  # this option watches its own progress
        task.attach(world, sensors, goal)
        every = max(1, int(round(task.config.control_dt / ctl.cfg.control_dt)))
        s0, t0 = ctl.tip_s, ctl.time
        stop = self._stop(situation)
        timeout = self.timeout_base + max(0.0, stop - s0) / self.timeout_speed
        best, best_t = s0, t0
        reading = sensors.read()
        steps = 0
        while True:
            task.apply(self.act(task.observe(reading), ctx.rng))
            for _ in range(every):
                ctx.monitor.step()
            steps += 1
            reading = sensors.read()
            ev = task.evaluate(reading)
            if ctl.tip_s >= stop or ev.success:
                return Outcome(True, "reached", steps * every)
            if ev.failure:
                return Outcome(False, ev.failure, steps * every)
            if ctl.tip_s > best + self.stall_distance:
                best, best_t = ctl.tip_s, ctl.time
            elif ctl.time - best_t > self.stall_time:
                return Outcome(False, "stalled", steps * every)
            if ctl.time - t0 > timeout:
                return Outcome(False, "timeout", steps * every)


# ---- the registry ----------------------------------------------------------------------------


@dataclass(frozen=True)
class OptionSpec:
    """An option's two implementations: the scripted move, and (when written) the adapter of
    a learned policy, used when every one of ``agents`` ships."""

    name: str
    scripted: Callable[[], Option]
    #: Sub-policies (``piratenav.policies`` agent names) a learned version needs.
    agents: tuple[str, ...] = ()
    #: Factory of the learned option (policy paths by agent → Option); None: not written yet.
    learned: Callable[[dict[str, Path | None]], Option] | None = None


#: The options by name: ``clamp_drive`` and ``rotate`` are tasks' options (their rows of
#: :data:`piratenav.tasks.TASKS`); ``turn`` joins the enter-turn and back-turn tasks.
OPTIONS: dict[str, OptionSpec] = {
    _DRIVE.option: OptionSpec(_DRIVE.option, ScriptedDrive, (_DRIVE.agent,),
                              lambda paths: LearnedClampDrive(paths.get(_DRIVE.agent))),
    _ROTATE.option: OptionSpec(_ROTATE.option, ScriptedRotate, (_ROTATE.agent,), None),
    ScriptedTurn.name: OptionSpec(ScriptedTurn.name, ScriptedTurn, _TURNS, None),
}


@dataclass
class Registry:
    """The option chosen for each name, and the scripted ones kept for fallbacks."""

    options: dict[str, Option]
    scripted: dict[str, Option]
    #: Why each option is what it is (``learned: <model>``, ``scripted: no learned adapter``...).
    why: dict[str, str]
    #: Whether learned options were asked for (then a scripted one is a substitute).
    learned: bool = True

    def __getitem__(self, name: str) -> Option:
        return self.options[name]

    def fallback(self, name: str) -> Option:
        return self.scripted[name]

    def wants_learned(self, name: str) -> bool:
        """Learned options were asked for, but ``name`` has none (or none that ships)."""
        return self.learned and name in self.options and self.options[name].source == "scripted"

    def describe(self) -> dict[str, str]:
        return {name: opt.label for name, opt in self.options.items()}


def build_registry(*, learned: bool = True, available: list[str] | None = None,
                   policies: dict[str, Path | None] | None = None,
                   specs: dict[str, OptionSpec] | None = None) -> Registry:
    """Pick each option: learned when ``learned``, an adapter is written and its policies are
    available (``available``: default :func:`piratenav.policies.available`; ``policies``:
    model paths by agent, default the shipped ones), otherwise scripted."""
    from piratenav import policies as shipped

    have = set(shipped.available() if available is None else available)
    paths: dict[str, Path | None] = dict(policies or {})
    have |= {a for a, p in paths.items() if p is not None}
    options: dict[str, Option] = {}
    scripted: dict[str, Option] = {}
    why: dict[str, str] = {}
    for name, spec in (specs or OPTIONS).items():
        scripted[name] = spec.scripted()
        missing = [a for a in spec.agents if a not in have]
        if not learned:
            options[name], why[name] = scripted[name], "scripted: learned options switched off"
        elif spec.learned is None:
            options[name], why[name] = scripted[name], "scripted: no learned adapter written"
        elif missing:
            options[name] = scripted[name]
            why[name] = f"scripted: no shipped policy for {', '.join(missing)}"
        else:
            options[name] = spec.learned(paths)
            model = getattr(options[name], "path", None)
            why[name] = f"learned: {model}" if model is not None else "learned"
    return Registry(options, scripted, why, learned)
