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
option     learned (when its policies ship)         scripted (:mod:`piratenav.control`)
========== ======================================== =============================================
clamp      :class:`LearnedClampDrive`: the          :class:`ScriptedDrive`: ``drive_to``
drive      ClampDrive-v0 policy to the stop point   the stop point
rotate     :class:`LearnedRotate`: the Rotate-v0    :class:`ScriptedRotate`: ``roll_for``
           policy to the subgoal roll
turn       :class:`LearnedTurn`: the EnterTurn-v0   :class:`ScriptedTurn`: ``steer`` to the
           policy into the outlet the subgoal       outlet the subgoal resolves to, then drive
           selects, then the BackTurn-v0 policy     until the rear is clear
           until the rear is clear
========== ======================================== =============================================

Every learned option is a :class:`LearnedOption` over one or two :class:`SubPolicy`: the
policy's task (:mod:`piratenav.envs`), built from the policy's own env config, attached to the
running world with the goal the subgoal gives, so the policy observes what it was trained on
and its action reaches ``ctrl`` through the same action map. A learned option acts with its
mean action — a deployed controller must not depend on sampling noise — except the clamp
drive, whose first shipped policy only drives well sampled; a card's ``"deploy": "mean"`` or
``"sampled"`` overrides either default.

Besides them, :class:`BackUp` is the back-up/retry primitive the top level recovers with
(scripted only). A turn runs its two halves, ``enter`` (into the bend; a subgoal that selects
another outlet than the route's is refused, :func:`check_turn_subgoal`) and ``back`` (until
the rear is clear), in one; the learned top level's environment invokes them apart, as its
enter-turn and back-turn options. Each half returns an :class:`Outcome`.

:func:`build_registry` picks, per option, the learned adapter when its policies ship
(:func:`piratenav.policies.available`) or are given, otherwise the scripted move.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Literal

import numpy as np

from piratenav.control import EpisodeMonitor, ScriptedController
from piratenav.errors import InputError
from piratenav.pipes.goals import Goal, resolve_goal
from piratenav.pipes.route import Bend
from piratenav.sim.sensors import SensorReading, Sensors
from piratenav import tasks

if TYPE_CHECKING:
    from piratenav.envs.base import Evaluation

Source = Literal["learned", "scripted"]
_DRIVE, _ROTATE = tasks.task("clamp-drive"), tasks.task("rotate")
#: The tasks whose policies a learned turn needs.
_TURNS = (tasks.task("enter-turn").agent, tasks.task("back-turn").agent)


class OptionObserver:
    """What a watcher of the learned options sees (all no-ops here): each option's start with
    its sub-policy and goal, every step's observation and action (before the action is
    applied), the step's evaluation, and the outcome."""

    def begin(self, ctx: OptionContext, sub: SubPolicy, goal: Any) -> None:
        """A learned option starts acting through ``sub.task`` (attached) towards ``goal``."""

    def step(self, sub: SubPolicy, obs: dict[str, np.ndarray], action: np.ndarray) -> None:
        """``sub`` observed ``obs`` and chose ``action``; the world is still in that state."""

    def evaluated(self, sub: SubPolicy, ev: Evaluation) -> None:
        """The task's evaluation after the step."""

    def end(self, sub: SubPolicy, outcome: Outcome) -> None:
        """The option ended with ``outcome``."""


@dataclass
class OptionContext:
    """The running simulation the options share."""

    ctl: ScriptedController
    #: Noise of sampled actions (derived from the run's seed).
    rng: np.random.Generator
    sensors: Sensors | None = None
    #: Watches every learned option's steps (DAgger in the hierarchy: label what it visits).
    observer: OptionObserver | None = None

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


def check_turn_subgoal(ctx: OptionContext, situation: Situation) -> None:
    """An :class:`InputError` on ``subgoal`` when the turn's subgoal selects another outlet of
    the bend than the one the route leaves by."""
    bend = situation.bend
    assert bend is not None
    if situation.subgoal is not None:
        net = ctx.ctl.world.network
        port = resolve_goal(net, bend.element, situation.subgoal)[1]  # type: ignore[arg-type]
        if port != bend.exit:
            raise InputError("subgoal", f"{situation.subgoal!r} selects port {port} of "
                                        f"element {bend.element}; the route leaves by "
                                        f"{bend.exit}")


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

    def enter(self, ctx: OptionContext, situation: Situation) -> Outcome:
        """The enter-turn half: check the subgoal selects the route's outlet, then steer
        through the bend."""
        check_turn_subgoal(ctx, situation)
        assert situation.bend is not None
        ticks = ctx.ctl.ticks
        ctx.ctl.steer(situation.bend)
        return Outcome(True, "entered", ctx.ctl.ticks - ticks)

    def back(self, ctx: OptionContext, situation: Situation) -> Outcome:
        """The back-turn half: drive on until the rear tip is ``clear_margin`` past the bend's
        exit port (at most to ``s_goal``)."""
        bend = situation.bend
        assert bend is not None
        ctl = ctx.ctl
        ticks = ctl.ticks
        clear = bend.s_exit + self.clear_margin
        if ctl.rear_s < clear and not ctl.at_end():
            goal = min(ctl.tip_s + (clear - ctl.rear_s), situation.s_goal)
            if goal > ctl.tip_s:
                ctl.drive_to(goal)
        return Outcome(True, "cleared", ctl.ticks - ticks)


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


# ---- the learned options ----------------------------------------------------------------------

#: The card field that says how a shipped policy is deployed: ``mean`` or ``sampled`` action.
DEPLOY_FIELD = "deploy"


def deploys_mean(model: Path, default: bool) -> bool:
    """Whether the policy at ``model`` acts with its mean action: its card's ``deploy`` field
    (``mean`` or ``sampled``) when the ``card.json`` beside it has one, else ``default``."""
    import json

    card = model.parent / "card.json"
    if not card.is_file():
        return default
    value = json.loads(card.read_text(encoding="utf-8")).get(DEPLOY_FIELD)
    if value is None:
        return default
    if value not in ("mean", "sampled"):
        raise InputError(DEPLOY_FIELD, f"{card}: must be 'mean' or 'sampled', got {value!r}")
    return bool(value == "mean")


class SubPolicy:
    """A frozen sub-policy of agent ``agent`` and the task it acts through.

    The task is built from the policy's own env config (its run config or card) so it observes
    what the policy was trained on and maps its action to ``ctrl`` by the same action map; the
    state's shape is checked against the model's. ``deterministic``: act with the Gaussian's
    mean (None: the card's ``deploy`` field, else ``mean_by_default``)."""

    def __init__(self, agent: str, policy: str | Path | None = None, *,
                 deterministic: bool | None = None, mean_by_default: bool = True) -> None:
        import torch

        from piratenav.envs.base import make_config
        from piratenav.rl.evaluate import load_model, resolve_policy
        from piratenav.rl.export import load_obs_norm

        torch.set_num_threads(1)
        row = tasks.agent_task(agent)
        self.agent = agent
        self.path, run_config = resolve_policy(agent, policy)
        self.model = load_model(self.path, run_config)
        if hasattr(self.model.policy, "lstm_actor"):
            raise InputError("policy", f"{self.path}: a recurrent {agent} policy is not "
                                       "supported by the top level yet")
        env = dict(run_config.env) if run_config is not None else {}
        self.task = row.load("task")(make_config(row.load("config"), **env))
        want = self.task.observation_space["state"].shape
        have = self.model.observation_space["state"].shape
        if want != have:
            raise InputError("policy", f"{self.path} expects state of shape {have}, the "
                                       f"{row.name} task gives {want}")
        self.norm = load_obs_norm(self.path)
        self.deterministic = (deploys_mean(self.path, mean_by_default) if deterministic is None
                              else deterministic)

    def act(self, obs: dict[str, np.ndarray], rng: np.random.Generator) -> np.ndarray:
        """The policy's action for ``obs``: its Gaussian's mean plus std × noise from ``rng``
        (``deterministic``: the mean), clipped to the action space — what SB3's ``predict``
        does, with the noise drawn from our generator instead of torch's global one."""
        import torch

        from piratenav.rl.export import normalize_obs

        policy = self.model.policy
        obs_t, _ = policy.obs_to_tensor(normalize_obs(self.norm, obs))
        with torch.no_grad():
            dist = policy.get_distribution(obs_t).distribution
            mean = dist.mean.cpu().numpy().reshape(-1)
            std = dist.stddev.cpu().numpy().reshape(-1)
        a = mean if self.deterministic else mean + std * rng.standard_normal(mean.shape)
        space = self.task.action_space
        return np.clip(a, space.low, space.high).astype(np.float32)


class LearnedOption(Option):
    """The shared run of a learned option: attach its sub-policy's task to the running world
    with a goal, act (mean or sampled with the run's generator) every ``control_dt``, step the
    physics through the monitor, and end by the task's success, the option's own termination,
    or a failure — a wrong target, the task's failure (left the network, unstable), no
    ``stall_distance`` of progress in ``stall_time`` (``stalled``) or the time limit
    (``timeout``)."""

    source: Source = "learned"

    def __init__(self, subs: dict[str, SubPolicy], *, stall_time: float,
                 stall_distance: float) -> None:
        #: The sub-policies by agent.
        self.subs = subs
        self.stall_time = stall_time
        self.stall_distance = stall_distance

    @property
    def models(self) -> dict[str, Path]:
        """The model zip of each sub-policy, by agent."""
        return {agent: sub.path for agent, sub in self.subs.items()}

    def act_until(self, ctx: OptionContext, sub: SubPolicy, goal: Any, *, success: str,
                  progress: Callable[[SensorReading], float], timeout: float,
                  done: Callable[[], bool] = lambda: False) -> Outcome:
        """Run ``sub`` towards ``goal`` until the task succeeds or ``done()`` (ok, reason
        ``success``) or a failure; ``progress(reading)`` must grow by ``stall_distance``."""
        ctl, task = ctx.ctl, sub.task
        sensors = ctx.get_sensors()
        ctl.wheels = np.zeros(6)
        ctl.watch(None)  # this option watches its own progress
        task.attach(ctl.world, sensors, goal)
        every = max(1, int(round(task.config.control_dt / ctl.cfg.control_dt)))
        t0 = ctl.time
        reading = sensors.read()
        observer = ctx.observer or OptionObserver()
        observer.begin(ctx, sub, goal)
        outcome = self._act(ctx, sub, observer, reading, success=success, progress=progress,
                            timeout=timeout, done=done, every=every, t0=t0)
        observer.end(sub, outcome)
        return outcome

    def _act(self, ctx: OptionContext, sub: SubPolicy, observer: OptionObserver,
             reading: SensorReading, *, success: str, progress: Callable[[SensorReading], float],
             timeout: float, done: Callable[[], bool], every: int, t0: float) -> Outcome:
        ctl, task, sensors = ctx.ctl, sub.task, ctx.get_sensors()
        best, best_t = progress(reading), t0
        steps = 0
        while True:
            obs = task.observe(reading)
            action = sub.act(obs, ctx.rng)
            observer.step(sub, obs, action)
            task.apply(action)
            for _ in range(every):
                ctx.monitor.step()
            steps += 1
            reading = sensors.read()
            ev = task.evaluate(reading)
            observer.evaluated(sub, ev)
            if done() or ev.success:
                return Outcome(True, success, steps * every)
            if ev.wrong_target:
                return Outcome(False, "wrong target", steps * every)
            if ev.failure:
                return Outcome(False, ev.failure, steps * every)
            now = progress(reading)
            if now > best + self.stall_distance:
                best, best_t = now, ctl.time
            elif ctl.time - best_t > self.stall_time:
                return Outcome(False, "stalled", steps * every)
            if ctl.time - t0 > timeout:
                return Outcome(False, "timeout", steps * every)


class LearnedClampDrive(LearnedOption):
    """The shipped clamp-drive policy (ClampDrive-v0, §6.4) driving a straight run.

    It acts through a :class:`~piratenav.envs.clamp_drive.ClampDriveTask` (observation: 64×64
    depth image, joint angles, module orientations, previous action, wheel speeds, clamping
    distances). Actions are *sampled* from its Gaussian by default (the first shipped policy's
    mean action drives slowly: the wheels are forced forward, speed = |a|·8 rad/s), unless its
    card says ``"deploy": "mean"``.

    Initiation: the whole robot in the straight run (rear tip past the previous bend) with at
    least ``min_run`` to go. Termination: the front tip at the stop point (``s_goal``, before
    the next bend; ``end_slack`` before it at the target, an open end the policy never learned
    to stop at: its training episodes end there, and down a vertical pipe it arrives fast) —
    success; or a failure (see :class:`LearnedOption`), with the time limit
    ``timeout_base + distance / timeout_speed``.
    """

    name = _DRIVE.option
    agent = _DRIVE.agent

    def __init__(self, policy: str | Path | None = None, *, deterministic: bool | None = None,
                 min_run: float = 0.05, end_slack: float = 0.04, stall_time: float = 6.0,
                 stall_distance: float = 0.01, timeout_base: float = 10.0,
                 timeout_speed: float = 0.03) -> None:
        sub = SubPolicy(self.agent, policy, deterministic=deterministic, mean_by_default=False)
        super().__init__({self.agent: sub}, stall_time=stall_time,
                         stall_distance=stall_distance)
        self.sub = sub
        self.path, self.model, self.task = sub.path, sub.model, sub.task
        self.min_run = min_run
        self.end_slack = end_slack
        self.timeout_base = timeout_base
        self.timeout_speed = timeout_speed

    @property
    def deterministic(self) -> bool:
        return self.sub.deterministic

    def can_start(self, ctx: OptionContext, situation: Situation) -> bool:
        ctl = ctx.ctl
        return (situation.kind == "drive" and ctl.rear_s >= situation.s_from
                and self._stop(situation) - ctl.tip_s >= self.min_run)

    #: On the final run, a stall this close (m) to the stop point ends the option as reached.
    end_zone: float = 0.2

    def _stop(self, situation: Situation) -> float:
        return situation.s_goal - (self.end_slack if situation.final else 0.0)

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        from piratenav.envs.clamp_drive import ClampDriveTask

        ctl = ctx.ctl
        element = int(ctl.route.elements[np.searchsorted(ctl.route.line.s, ctl.tip_s)
                                         .clip(0, len(ctl.route.elements) - 1)])
        net = ctl.world.network
        if net.elements[element].kind not in ("straight", "reducer"):
            return Outcome(False, f"not in a straight ({net.elements[element].kind})")
        goal = ClampDriveTask.goal_for(net, element, ctl.route.tangent(ctl.tip_s))
        stop = self._stop(situation)
        timeout = self.timeout_base + max(0.0, stop - ctl.tip_s) / self.timeout_speed
        outcome = self.act_until(ctx, self.sub, goal, success="reached",
                                 progress=lambda _: ctl.tip_s, timeout=timeout,
                                 done=lambda: ctl.tip_s >= stop)
        if (situation.final and outcome.reason == "stalled"
                and stop - ctl.tip_s <= self.end_zone):
            # at the target's open end: a policy trained to stop clamped where a segment ends
            # halts short of it; the top level's finish drives the rest
            return Outcome(True, "stopped before the open end", outcome.steps)
        return outcome


#: How far (m) the front tip may be into a bend and the robot still count as before it (the
#: scripted roll creeps forward a little).
ENTRY_SLACK = 0.03


def in_straight_before(ctl: ScriptedController, bend: Bend) -> bool:
    """The whole robot in the straight run before ``bend``: the front tip at most
    :data:`ENTRY_SLACK` into it, the rear tip past every bend before it."""
    return ctl.tip_s <= bend.s_entry + ENTRY_SLACK and all(
        ctl.rear_s >= b.s_exit for b in ctl.route.bends if b.s_entry < bend.s_entry)


class LearnedRotate(LearnedOption):
    """The shipped rotate policy (Rotate-v0, §4.2, §6.5) rolling the robot to the subgoal.

    The subgoal roll θ_g (rad, §4.2's θ: the roll the bend asks for, ``required_roll``, when
    none is given) becomes the :class:`~piratenav.envs.rotate.RotateTask`'s goal, the same
    θ_g its env draws for the bend ahead. Initiation: the whole robot in the straight before
    the bend. Termination: the task's success (the roll within its tolerance, with both halves
    under ``success_halves="both"``, held clamped for ``hold_seconds``); failures as in
    :class:`LearnedOption`, progress being the roll error shrinking by ``stall_distance``
    (rad), the time limit the policy's episode length. Acts with its mean action unless its
    card says ``"deploy": "sampled"``."""

    name = _ROTATE.option
    agent = _ROTATE.agent

    def __init__(self, policy: str | Path | None = None, *, deterministic: bool | None = None,
                 stall_time: float = 8.0, stall_distance: float = 0.02,
                 timeout: float | None = None) -> None:
        sub = SubPolicy(self.agent, policy, deterministic=deterministic)
        super().__init__({self.agent: sub}, stall_time=stall_time,
                         stall_distance=stall_distance)
        self.sub = sub
        self.timeout = sub.task.config.max_episode_seconds if timeout is None else timeout

    def can_start(self, ctx: OptionContext, situation: Situation) -> bool:
        bend = situation.bend
        return situation.kind == "rotate" and bend is not None \
            and in_straight_before(ctx.ctl, bend)

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        from piratenav.envs.rotate import RotateTask

        assert situation.bend is not None
        sub = situation.subgoal
        roll = (ctx.ctl.required_roll(situation.bend) if sub is None
                else float(sub))  # type: ignore[arg-type]
        task = self.sub.task

        def closer(reading: SensorReading) -> float:
            errors = task.errors(reading)
            return -(max(errors) if task.config.success_halves == "both" else errors[0])

        return self.act_until(ctx, self.sub, RotateTask.goal_for(roll), success="rolled",
                              progress=closer, timeout=self.timeout)


class LearnedTurn(LearnedOption):
    """The shipped enter-turn policy (EnterTurn-v0, §4.3) then the back-turn policy
    (BackTurn-v0, §6.3) through a corner or tee, split like :class:`ScriptedTurn` into
    :meth:`enter` and :meth:`back` (the learned top level's environment runs them apart).

    Enter: the subgoal (``left``/``right`` or a Table 4.1 direction, §4.3.3; the route's
    outlet when none) must select the route's outlet — another one is refused as
    :class:`ScriptedTurn` refuses it — and becomes the
    :class:`~piratenav.envs.enter_turn.EnterTurnTask`'s goal (encoded as the policy's goal
    variant); it ends on the task's success (the front V clamped in the chosen outlet), or
    fails (a wrong target, stall, timeout, the task's failure). Back: from there the
    :class:`~piratenav.envs.back_turn.BackTurnTask` towards the same outlet, until the rear tip
    is clear of the bend (the task's success) or the front tip reaches ``s_goal`` (the next
    stop point). Progress is the front tip's (enter) and the rear tip's (back) route
    arclength; each half's time limit is its policy's episode length.

    Initiation: the whole robot in the straight before the bend, the front tip at most as far
    from the bend as the enter-turn policy's episodes start (its ``lead_in`` straights), and the
    route's outlet one of the bend's outlets as the policy sees them (entered by the port
    facing the start). Both act with their mean action unless their cards say
    ``"deploy": "sampled"``."""

    name = ScriptedTurn.name
    agents = _TURNS

    #: The rear tip this far past the bend's exit port counts as clear of it (m).
    clear_margin: float = ScriptedTurn.clear_margin

    def __init__(self, enter_policy: str | Path | None = None,
                 back_policy: str | Path | None = None, *, deterministic: bool | None = None,
                 stall_time: float = 6.0, stall_distance: float = 0.01) -> None:
        enter_agent, back_agent = self.agents
        subs = {enter_agent: SubPolicy(enter_agent, enter_policy, deterministic=deterministic),
                back_agent: SubPolicy(back_agent, back_policy, deterministic=deterministic)}
        super().__init__(subs, stall_time=stall_time, stall_distance=stall_distance)
        self.entering, self.leaving = subs[enter_agent], subs[back_agent]
        if self.entering.task.config.goal == "none":
            raise InputError("policy", f"{self.entering.path}: an enter-turn policy trained "
                                       "without a subgoal (goal=none) cannot pick the outlet")

    def can_start(self, ctx: OptionContext, situation: Situation) -> bool:
        from piratenav.pipes.goals import outlets

        ctl, bend = ctx.ctl, situation.bend
        if situation.kind != "turn" or bend is None:
            return False
        c = self.entering.task.config
        reach = c.lead_in * c.element_length
        return (in_straight_before(ctl, bend) and bend.s_entry - ctl.tip_s <= reach
                and bend.exit in outlets(ctl.world.network, bend.element))

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        ticks = ctx.ctl.ticks
        for half, move in (("enter_turn", self.enter), ("back_turn", self.back)):
            outcome = move(ctx, situation)
            if not outcome.ok:
                return Outcome(False, f"{half} {outcome.reason}", ctx.ctl.ticks - ticks)
        return Outcome(True, "through", ctx.ctl.ticks - ticks)

    def enter(self, ctx: OptionContext, situation: Situation) -> Outcome:
        """The enter-turn half: check the subgoal, then act until the front V holds in the
        outlet."""
        check_turn_subgoal(ctx, situation)
        bend = situation.bend
        assert bend is not None
        ctl, task = ctx.ctl, self.entering.task
        net = ctl.world.network
        goal = (task.goal_for(net, bend.element, port=bend.exit) if situation.subgoal is None
                else task.goal_for(net, bend.element, goal=situation.subgoal))
        return self.act_until(ctx, self.entering, goal, success="entered",
                              progress=lambda _: ctl.tip_s,
                              timeout=task.config.max_episode_seconds)

    def back(self, ctx: OptionContext, situation: Situation) -> Outcome:
        """The back-turn half: act until the rear tip is clear of the bend (at most until the
        front tip reaches ``s_goal``)."""
        from piratenav.envs.back_turn import BackTurnTask

        bend = situation.bend
        assert bend is not None
        ctl = ctx.ctl
        if ctl.rear_s >= bend.s_exit + self.clear_margin or ctl.at_end() \
                or ctl.tip_s >= situation.s_goal:
            return Outcome(True, "clear", 0)
        goal = BackTurnTask.goal_for(ctl.world.network, bend.element, bend.exit)
        return self.act_until(ctx, self.leaving, goal, success="cleared",
                              progress=lambda _: ctl.rear_s,
                              timeout=self.leaving.task.config.max_episode_seconds,
                              done=lambda: ctl.tip_s >= situation.s_goal)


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
    _ROTATE.option: OptionSpec(_ROTATE.option, ScriptedRotate, (_ROTATE.agent,),
                               lambda paths: LearnedRotate(paths.get(_ROTATE.agent))),
    ScriptedTurn.name: OptionSpec(ScriptedTurn.name, ScriptedTurn, _TURNS,
                                  lambda paths: LearnedTurn(*(paths.get(a) for a in _TURNS))),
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
    model paths by agent, default the shipped ones), otherwise scripted. A shipped policy whose
    card says ``"in_hierarchy": false`` (measured worse than the scripted move inside the
    hierarchy) is used only when its path is given in ``policies``."""
    from piratenav import policies as shipped

    have = set(shipped.available() if available is None else available)
    paths: dict[str, Path | None] = dict(policies or {})
    # a shipped policy whose card says it does not beat the scripted move in the hierarchy
    # stays out of it unless its path is given
    held_back = {a for a in have if a not in paths and available is None
                 and not shipped.card(a).get("in_hierarchy", True)}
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
        elif held_back & set(spec.agents):
            options[name] = scripted[name]
            why[name] = (f"scripted: the shipped {', '.join(sorted(held_back & set(spec.agents)))}"
                         " policy does not beat the scripted move (its card: in_hierarchy "
                         "false)")
        else:
            options[name] = spec.learned(paths)
            models = getattr(options[name], "models", {})
            why[name] = f"learned: {', '.join(map(str, models.values()))}" if models \
                else "learned"
    return Registry(options, scripted, why, learned)
