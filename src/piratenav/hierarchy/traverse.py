"""Pipe traversal (§4.4) by the top level: walk the planned route, pick an option at each
point, give it its subgoal, record what ran where.

The route (:func:`~piratenav.pipes.planning.plan_route`, §5.2) is cut at its bends into
straight runs. For each run and bend the top level invokes, in order:

1. ``clamp_drive`` along the run to a stop point ``roll_clearance`` before the next bend (or
   to the target's far end); at the target the learned drive stops a few centimetres early
   and the scripted drive creeps to the end;
2. ``rotate`` to the roll the bend asks for (subgoal: the roll angle, fig. 4.1), when the
   robot is not already within 5° of it, where the last turn left it — which may be past the
   stop point when bends lie closer together than the robot is long; with ``roll_at_stop``
   the top level backs up to the stop point first;
3. ``turn`` through the bend (subgoal: ``left``/``right`` where it names the outlet, else the
   Table 4.1 direction, §4.3.3; fig. 4.2).

Each runs as the learned option when the registry holds one and its initiation condition
holds, else as the scripted move. Scripted options run where a learned one was asked for (no
policy ships, or its initiation condition does not hold) count as *substitutes*. A learned
option that fails its termination check (stalls, times out, leaves the network, a wrong
target) hands over, with ``fallback``, to the scripted move — a *fallback*, counted; a failed
learned turn first backs up to the stop point before the bend and rolls for it, where the
scripted turn starts. Otherwise — and for a jammed scripted option — the top level
*recovers*: the ``back_up`` option reverses, clamped, a little (a drive) or to the stop point
before the bend (a rotate or turn), and the option is retried, at most ``retries`` times,
before the run ends with the option's failure as its reason.

The learned share of a run (:attr:`HierarchyResult.learned_share`) is the part of the route
whose last drive was a learned option's (:func:`last_drivers`), over the distance driven.

Whenever a learned option ends, the scripted controller takes over its state (servo targets,
apex modes), clamps both halves again and, if the option left the roll joint turned, aligns
the two halves (``take_over(scripted)`` in the log), so every option starts from a clamped,
aligned robot.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from piratenav.control import (
    FrameCallback,
    RunResult,
    RunStopped,
    ScriptedConfig,
    ScriptedController,
    check_run_options,
    start_run,
)
from piratenav.errors import InputError
from piratenav.hierarchy.options import (
    BackUp,
    Option,
    OptionContext,
    OptionObserver,
    Outcome,
    Registry,
    Situation,
    build_registry,
)
from piratenav.pipes.goals import Goal, goal_of_outlet, resolve_goal
from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.route import Bend, plan_scripted_route
from piratenav.robot import names as N
from piratenav.robot.model import RobotConfig
from piratenav.sim.world import WindowConfig


@dataclass
class OptionRun:
    """One invocation of an option."""

    option: str  # label, e.g. "clamp_drive(learned)"
    start: float  # sim time (s)
    duration: float
    #: Front tip's route arclength at the start and the metres it advanced.
    s_start: float
    distance: float
    element: int  # element of the front tip at the start
    ok: bool
    reason: str
    steps: int
    #: rotate: the roll (rad); turn: left/right or a direction 0-5; take_over: the roll
    #: joint's angle the learned option left (rad).
    subgoal: Any = None
    fallback: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {"option": self.option, "start": round(self.start, 2),
                "duration": round(self.duration, 2), "s_start": round(self.s_start, 3),
                "distance": round(self.distance, 3), "element": self.element, "ok": self.ok,
                "reason": self.reason, "steps": self.steps,
                "subgoal": (round(self.subgoal, 3) if isinstance(self.subgoal, float)
                            else self.subgoal), "fallback": self.fallback}


@dataclass(kw_only=True)
class HierarchyResult(RunResult):
    """What a traversal by the top level did (see :func:`run_hierarchy`)."""

    log: list[OptionRun]
    fallbacks: int
    #: Back-up/retry recoveries, and scripted options run where a learned one was wanted.
    recoveries: int = 0
    substitutes: int = 0
    #: The option chosen for each name (``clamp_drive(learned)`` ...) and why.
    registry: dict[str, str]
    why: dict[str, str]

    def options(self) -> dict[str, dict[str, float]]:
        """Per option label: invocations, simulated seconds, metres driven, control steps."""
        out: dict[str, dict[str, float]] = {}
        for r in self.log:
            o = out.setdefault(r.option, {"count": 0, "sim_time": 0.0, "distance": 0.0,
                                          "steps": 0})
            o["count"] += 1
            o["sim_time"] = round(o["sim_time"] + r.duration, 2)
            o["distance"] = round(o["distance"] + r.distance, 3)
            o["steps"] += r.steps
        return out

    def sequence(self) -> list[str]:
        """The options in the order they ran (hand-overs left out)."""
        return [r.option for r in self.log if not r.option.startswith("take_over")]

    @property
    def learned_distance(self) -> float:
        """Metres of the route last driven by a learned option (:func:`last_drivers`)."""
        return float(sum(b - a for a, b, learned in last_drivers(self.log) if learned))

    @property
    def learned_share(self) -> float:
        """The learned options' share of the distance driven (0 when none was driven): clamp
        drives, turns and the little a rotate moves along."""
        return min(1.0, self.learned_distance / self.distance) if self.distance > 0 else 0.0

    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "options": self.options(), "fallbacks": self.fallbacks,
                "recoveries": self.recoveries, "substitutes": self.substitutes,
                "learned_distance": round(self.learned_distance, 3),
                "learned_share": round(self.learned_share, 3),
                "registry": self.registry, "log": [r.to_dict() for r in self.log]}


def last_drivers(log: list[OptionRun]) -> list[tuple[float, float, bool]]:
    """The stretches of route arclength the front tip advanced over, each with whether the
    option that advanced over it *last* was learned: a stretch driven again after a back-up
    (a failed turn, a retry) counts once, for whoever drove it in the end."""
    pieces: list[tuple[float, float, bool]] = []
    for r in log:
        if r.distance <= 0.0:
            continue
        a, b = r.s_start, r.s_start + r.distance
        kept = [(x, min(y, a), m) for x, y, m in pieces if x < a] + \
               [(max(x, b), y, m) for x, y, m in pieces if y > b]
        pieces = [p for p in kept if p[1] > p[0]] + [(a, b, r.option.endswith("(learned)"))]
    return sorted(pieces)


def subgoal_of(network: PipeNetwork, bend: Bend) -> Goal | None:
    """The subgoal that selects the route's outlet of ``bend``: ``left``/``right`` where one
    does (a tee, §4.3.3), else its Table 4.1 direction; None when neither resolves to it (a
    tee entered by another port than the one facing the start, in a closed network)."""
    try:
        g = goal_of_outlet(network, bend.element, bend.exit)
    except (InputError, StopIteration):
        return None
    candidates = [c for c in (g["binary"], g["direction"]) if c is not None]
    for candidate in candidates:
        try:
            if resolve_goal(network, bend.element, candidate) == (  # type: ignore[arg-type]
                    bend.element, bend.exit):
                return candidate  # type: ignore[return-value]
        except InputError:
            continue
    return None


class TopLevel:
    """The top-level controller of §4.1 over one running simulation (see module doc).

    ``fallback``: a learned option that fails may hand over to its scripted version (counted
    in ``fallbacks``); without it the top level backs up and retries the learned option.
    ``retries``: back-up/retry recoveries per drive or turn before the run ends with the
    option's failure (counted in ``recoveries``). ``roll_at_stop``: a rotate whose tip the
    last turn left past the bend's stop point backs up to it first (default: it rolls there,
    and backs up only when that fails)."""

    def __init__(self, ctx: OptionContext, registry: Registry, *, fallback: bool = True,
                 retries: int = 2, roll_at_stop: bool = False) -> None:
        self.ctx = ctx
        self.registry = registry
        self.log: list[OptionRun] = []
        self.fallbacks = 0
        self.recoveries = 0
        #: Scripted options run because the learned one wanted has no policy or cannot start.
        self.substitutes = 0
        self.fallback_allowed = fallback
        self.retries = retries
        self.roll_at_stop = roll_at_stop
        self.back_up = BackUp()

    @property
    def ctl(self) -> ScriptedController:
        return self.ctx.ctl

    def _element_at_tip(self) -> int:
        r = self.ctl.route
        i = int(np.clip(np.searchsorted(r.line.s, self.ctl.tip_s), 0, len(r.elements) - 1))
        return int(r.elements[i])

    def invoke(self, option: Option, situation: Situation, fallback: bool = False) -> Outcome:
        """Run ``option`` to its termination and record it; a jam ends the option (not the
        run) with ``ok`` false, so the caller can recover."""
        ctl = self.ctl
        t0, s0, element = ctl.time, ctl.tip_s, self._element_at_tip()
        subgoal = situation.subgoal if situation.kind in ("rotate", "turn") else None
        ticks = ctl.ticks
        if option.source == "scripted" and self.registry.wants_learned(option.name):
            self.substitutes += 1
        try:
            outcome = option.run(self.ctx, situation)
        except RunStopped as stop:
            self.log.append(OptionRun(option.label, t0, ctl.time - t0, s0, ctl.tip_s - s0,
                                      element, False, stop.reason, ctl.ticks - ticks, subgoal,
                                      fallback))
            if stop.reason != "jammed":
                raise
            ctl.wheels = np.zeros(6)
            ctl.watch(None)
            return Outcome(False, stop.reason, ctl.ticks - ticks)
        self.log.append(OptionRun(option.label, t0, ctl.time - t0, s0, ctl.tip_s - s0, element,
                                  outcome.ok, outcome.reason, outcome.steps, subgoal, fallback))
        if option.source == "learned":
            self.take_over()
        return outcome

    def take_over(self) -> None:
        """The scripted controller takes the world back from a learned option: it holds the
        posture the option left, clamps both halves (standard pose, forced clamp) and, when
        the option left the roll joint turned, aligns the halves (the scripted moves assume
        one roll for both). Recorded as ``take_over(scripted)``."""
        ctl = self.ctl
        t0, s0, element, ticks = ctl.time, ctl.tip_s, self._element_at_tip(), ctl.ticks
        q_roll = float(ctl.q()[N.ROLL_INDEX])
        try:
            ctl.sync_from_world()
            ctl.clamp("both")
            ctl.align_halves()
        except RunStopped as stop:
            self.log.append(OptionRun("take_over(scripted)", t0, ctl.time - t0, s0,
                                      ctl.tip_s - s0, element, False, stop.reason,
                                      ctl.ticks - ticks, round(q_roll, 3)))
            raise
        self.log.append(OptionRun("take_over(scripted)", t0, ctl.time - t0, s0, ctl.tip_s - s0,
                                  element, True, "clamped", ctl.ticks - ticks, round(q_roll, 3)))

    def recover(self, s_back: float, failed: Outcome, label: str, attempt: int) -> None:
        """Back up to ``s_back`` after ``failed`` (the back-up/retry primitive), or end the run
        with the failure when the retries are spent."""
        if attempt >= self.retries:
            raise RunStopped(f"{label} {failed.reason}")
        self.recoveries += 1
        outcome = self.invoke(self.back_up, Situation("back_up", s_back))
        if not outcome.ok:
            raise RunStopped(f"back_up {outcome.reason}")

    def choose(self, name: str, situation: Situation,
               prepare: Callable[[], Outcome] | None = None) -> tuple[Outcome, str, bool]:
        """Run option ``name`` for ``situation``: the registry's choice when its initiation
        condition holds, else the scripted move (a substitute); a learned one that fails hands
        over to the scripted move when fallbacks are allowed (a fallback, after ``prepare()``
        puts the robot where the scripted move starts). Returns the outcome, the label of the
        option chosen first, and whether that option itself ended ok."""
        option, scripted = self.registry[name], self.registry.fallback(name)
        if not option.can_start(self.ctx, situation):
            self.substitutes += option is not scripted
            return self.invoke(scripted, situation), scripted.label, False
        outcome = self.invoke(option, situation)
        if not outcome.ok and option is not scripted and self.fallback_allowed:
            self.fallbacks += 1
            ready = prepare() if prepare is not None else Outcome(True, "ready")
            return (self.invoke(scripted, situation, fallback=True) if ready.ok else ready,
                    option.label, False)
        return outcome, option.label, outcome.ok

    def drive(self, situation: Situation) -> None:
        """The ``clamp_drive`` option along a straight run: the scripted fallback when allowed,
        back-up/retry otherwise."""
        option = self.registry["clamp_drive"]
        for attempt in range(self.retries + 1):
            if situation.s_goal - self.ctl.tip_s <= 0.005:
                return  # nothing left of this run (the previous turn ended at the stop point)
            outcome, label, done = self.choose("clamp_drive", situation)
            if done and situation.s_goal - self.ctl.tip_s > 0.005:
                # the learned drive stops short of an open end (end_slack): the rest, slowly
                self.substitutes += option is not self.registry.fallback("clamp_drive")
                outcome = self.invoke(self.registry.fallback("clamp_drive"), situation)
            if outcome.ok:
                return
            self.recover(max(self.ctl.tip_s - RETRY_BACK, situation.s_from), outcome, label,
                         attempt)

    def turn(self, bend: Bend, stop: float, s_next: float, s_from: float) -> None:
        """``rotate`` (when the roll is off) and ``turn`` through ``bend``; a jammed turn backs
        up to the stop point ``stop`` before the bend, rolls again and retries. A failed
        learned turn falls back to the scripted one from the stop point, rolled for the bend
        (backing up and rolling by the scripted moves first)."""
        ctl = self.ctl

        def rotate_situation() -> Situation:
            return Situation("rotate", stop, s_from, bend, ctl.required_roll(bend))

        def ready() -> Outcome:
            if ctl.tip_s > stop + 0.005:
                backed = self.invoke(self.back_up, Situation("back_up", stop))
                if not backed.ok:
                    return backed
            rot = rotate_situation()
            if ctl.roll_ok(float(rot.subgoal)):  # type: ignore[arg-type]
                return Outcome(True, "ready")
            return self.invoke(self.registry.fallback("rotate"), rot, fallback=True)

        for attempt in range(self.retries + 1):
            rot = rotate_situation()
            if not ctl.roll_ok(float(rot.subgoal)):  # type: ignore[arg-type]
                if self.roll_at_stop and ctl.tip_s > stop + 0.005:
                    # the last turn left the tip past this bend's roll point (bends closer
                    # than the robot is long): back to it, not rolling with the tip in the bend
                    backed = self.invoke(self.back_up, Situation("back_up", stop))
                    if not backed.ok:
                        raise RunStopped(f"back_up {backed.reason}")
                outcome, label, _ = self.choose("rotate", rot)
                if not outcome.ok:
                    self.recover(min(stop, ctl.tip_s), outcome, label, attempt)
                    continue
            outcome, label, _ = self.choose(
                "turn", Situation("turn", s_next, s_from, bend,
                                  subgoal_of(ctl.world.network, bend)), ready)
            if outcome.ok:
                return
            self.recover(min(stop, ctl.tip_s), outcome, label, attempt)

    def run(self) -> str:
        """Traverse the route; the reason it ended (``reached target`` on success)."""
        ctl, cfg = self.ctl, self.ctl.cfg
        line = ctl.route.line
        try:
            ctl.begin()
            bends = ctl.route.bends
            s_from = ctl.rear_s
            stops = [b.s_entry - cfg.roll_clearance for b in bends] + [line.length - cfg.end_margin]
            for k, stop in enumerate(stops):
                final = k == len(bends)
                self.drive(Situation("drive", stop, s_from, final=final))
                if final:
                    break
                self.turn(bends[k], stop, stops[k + 1], s_from)
                s_from = bends[k].s_exit
            return ctl.finish()
        except RunStopped as stop:
            ctl.wheels = np.zeros(6)
            return stop.reason


#: How far a failed drive backs up before it retries (m).
RETRY_BACK = 0.08


def run_hierarchy(network: PipeNetwork, *, target: int | None = None, seed: int = 0,
                  registry: Registry | None = None, max_sim_time: float | None = None,
                  on_frame: FrameCallback | None = None, frame_every: int = 4,
                  config: ScriptedConfig | None = None, robot: RobotConfig | None = None,
                  start_roll: float | None = None, window: WindowConfig | None = None,
                  fallback: bool = True, retries: int = 2,
                  roll_at_stop: bool = False,
                  observer: OptionObserver | None = None) -> HierarchyResult:
    """Traverse ``network`` from its start port to the far end of ``target`` (default: the last
    straight added, §5.2) with the top level over the options of ``registry`` (default
    :func:`~piratenav.hierarchy.options.build_registry`: the shipped policies where an adapter
    exists, the scripted moves elsewhere).

    ``seed`` draws the start roll exactly as :func:`~piratenav.control.run_scripted`
    does (same seed, same start), then the generator of the learned options' action noise.
    ``max_sim_time`` defaults to 60 s plus 60 s per bend; ``on_frame(world)`` runs every
    ``frame_every`` control steps of 0.01 s. ``window``: simulate only the pipe near the
    robot (long networks; default: the whole network). ``fallback``, ``retries`` and
    ``roll_at_stop``: see :class:`TopLevel`. ``observer`` watches the learned options' steps
(:class:`~piratenav.hierarchy.options.OptionObserver`). A network with a pipe outside the robot's clamping range is refused
    before anything runs (:func:`~piratenav.robot.clamping.check_clamping_range`).
    """
    t_wall = time.perf_counter()
    check_run_options(frame_every, max_sim_time)
    registry = registry or build_registry()
    order, tgt, _ = plan_scripted_route(network, target=target)
    ctl, roll, rng = start_run(network, order, seed, start_roll, robot, config, max_sim_time,
                               on_frame, frame_every, window)
    noise = np.random.default_rng(int(rng.integers(2**63)))
    top = TopLevel(OptionContext(ctl, noise, observer=observer), registry, fallback=fallback,
                   retries=retries, roll_at_stop=roll_at_stop)
    reason = top.run()
    return HierarchyResult(
        success=reason == "reached target", reason=reason, sim_time=ctl.time,
        distance=ctl.monitor.distance, elements_visited=list(ctl.monitor.visited),
        route=order, target=tgt, start_roll=roll, seed=int(seed), log=top.log,
        fallbacks=top.fallbacks, recoveries=top.recoveries, substitutes=top.substitutes,
        registry=registry.describe(), why=dict(registry.why),
        wall_time=time.perf_counter() - t_wall, problems=ctl.monitor.all_problems(),
    )
