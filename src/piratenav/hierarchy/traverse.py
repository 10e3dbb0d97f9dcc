"""Pipe traversal (§4.4) by the top level: walk the planned route, pick an option at each
point, give it its subgoal, record what ran where.

The route (:func:`~piratenav.pipes.planning.plan_route`, §5.2) is cut at its bends into
straight runs. For each run and bend the top level invokes, in order:

1. ``clamp_drive`` along the run to a stop point ``roll_clearance`` before the next bend (or
   to the target's far end): the learned policy when its initiation condition holds (the whole
   robot in the run, enough run left), else the scripted drive. A learned drive that fails its
   termination check (stalls, times out, leaves the network) hands over to the scripted drive
   — a *fallback*, counted; at the target the learned drive stops a few centimetres early and
   the scripted drive creeps to the end;
2. ``rotate`` to the roll the bend asks for (subgoal: the roll angle, fig. 4.1), when the
   robot is not already within 5° of it;
3. ``turn`` through the bend (subgoal: ``left``/``right`` where it names the outlet, else the
   Table 4.1 direction, §4.3.3; fig. 4.2).

Whenever a learned option ends, the scripted controller takes over its state (servo targets,
apex modes), clamps both halves again and, if the option left the roll joint turned, aligns
the two halves (``take_over(scripted)`` in the log), so every option starts from a clamped,
aligned robot.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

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
    Option,
    OptionContext,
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
        return float(sum(r.distance for r in self.log if r.option.endswith("(learned)")))

    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "options": self.options(), "fallbacks": self.fallbacks,
                "learned_distance": round(self.learned_distance, 3),
                "registry": self.registry, "log": [r.to_dict() for r in self.log]}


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
    """The top-level controller of §4.1 over one running simulation (see module doc)."""

    def __init__(self, ctx: OptionContext, registry: Registry) -> None:
        self.ctx = ctx
        self.registry = registry
        self.log: list[OptionRun] = []
        self.fallbacks = 0

    @property
    def ctl(self) -> ScriptedController:
        return self.ctx.ctl

    def _element_at_tip(self) -> int:
        r = self.ctl.route
        i = int(np.clip(np.searchsorted(r.line.s, self.ctl.tip_s), 0, len(r.elements) - 1))
        return int(r.elements[i])

    def invoke(self, option: Option, situation: Situation, fallback: bool = False) -> Outcome:
        """Run ``option`` to its termination and record it."""
        ctl = self.ctl
        t0, s0, element = ctl.time, ctl.tip_s, self._element_at_tip()
        subgoal = situation.subgoal if situation.kind != "drive" else None
        ticks = ctl.ticks
        try:
            outcome = option.run(self.ctx, situation)
        except RunStopped as stop:
            self.log.append(OptionRun(option.label, t0, ctl.time - t0, s0, ctl.tip_s - s0,
                                      element, False, stop.reason, ctl.ticks - ticks, subgoal,
                                      fallback))
            raise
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

    def drive(self, situation: Situation) -> None:
        """The ``clamp_drive`` option along a straight run, with the scripted fallback."""
        if situation.s_goal - self.ctl.tip_s <= 0.005:
            return  # nothing left of this run (the previous turn ended at the stop point)
        option = self.registry["clamp_drive"]
        scripted = self.registry.fallback("clamp_drive")
        if not option.can_start(self.ctx, situation):
            self.invoke(scripted, situation)
            return
        outcome = self.invoke(option, situation)
        if not outcome.ok and option is not scripted:
            self.fallbacks += 1
            self.invoke(scripted, situation, fallback=True)
        elif situation.s_goal - self.ctl.tip_s > 0.005:
            # the learned drive stops short of an open end (end_slack): the rest, slowly
            self.invoke(scripted, situation)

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
                bend = bends[k]
                rotate = self.registry["rotate"]
                roll = ctl.required_roll(bend)
                rot = Situation("rotate", stop, s_from, bend, roll)
                if not ctl.roll_ok(roll) and rotate.can_start(self.ctx, rot):
                    self.invoke(rotate, rot)
                turn = self.registry["turn"]
                self.invoke(turn, Situation("turn", stops[k + 1], s_from, bend,
                                            subgoal_of(ctl.world.network, bend)))
                s_from = bend.s_exit
            return ctl.finish()
        except RunStopped as stop:
            ctl.wheels = np.zeros(6)
            return stop.reason


def run_hierarchy(network: PipeNetwork, *, target: int | None = None, seed: int = 0,
                  registry: Registry | None = None, max_sim_time: float | None = None,
                  on_frame: FrameCallback | None = None, frame_every: int = 4,
                  config: ScriptedConfig | None = None, robot: RobotConfig | None = None,
                  start_roll: float | None = None, window: WindowConfig | None = None
                  ) -> HierarchyResult:
    """Traverse ``network`` from its start port to the far end of ``target`` (default: the last
    straight added, §5.2) with the top level over the options of ``registry`` (default
    :func:`~piratenav.hierarchy.options.build_registry`: the shipped policies where an adapter
    exists, the scripted moves elsewhere).

    ``seed`` draws the start roll exactly as :func:`~piratenav.control.run_scripted`
    does (same seed, same start), then the generator of the learned options' action noise.
    ``max_sim_time`` defaults to 60 s plus 60 s per bend; ``on_frame(world)`` runs every
    ``frame_every`` control steps of 0.01 s. ``window``: simulate only the pipe near the
    robot (long networks; default: the whole network).
    """
    t_wall = time.perf_counter()
    check_run_options(frame_every, max_sim_time)
    registry = registry or build_registry()
    order, tgt, _ = plan_scripted_route(network, target=target)
    ctl, roll, rng = start_run(network, order, seed, start_roll, robot, config, max_sim_time,
                               on_frame, frame_every, window)
    noise = np.random.default_rng(int(rng.integers(2**63)))
    top = TopLevel(OptionContext(ctl, noise), registry)
    reason = top.run()
    return HierarchyResult(
        success=reason == "reached target", reason=reason, sim_time=ctl.time,
        distance=ctl.monitor.distance, elements_visited=list(ctl.monitor.visited),
        route=order, target=tgt, start_roll=roll, seed=int(seed), log=top.log,
        fallbacks=top.fallbacks, registry=registry.describe(), why=dict(registry.why),
        wall_time=time.perf_counter() - t_wall, problems=ctl.monitor.all_problems(),
    )
