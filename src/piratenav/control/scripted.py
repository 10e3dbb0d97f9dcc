"""The scripted baseline controller: the operator's moves along a planned route (thesis §3.5,
§4.2, §5.2).

:class:`ScriptedController` composes the moves (:mod:`~piratenav.control.moves`), the rolls
(:mod:`~piratenav.control.rolling`) and the turns (:mod:`~piratenav.control.turning`) into a
traversal: roll for each bend, approach it, steer through it, drive to the far end of the
target. It is the baseline the learned policies of chapter 4 are measured against, and a check
that the simulated robot can do what they must learn.

:func:`run_scripted` is the entry point: it plans the route, places the robot at a random start
roll, runs the controller and reports a :class:`~piratenav.control.config.ScriptedResult`.
"""

from __future__ import annotations

import math
import time
from typing import Sequence

import numpy as np

from piratenav.control.config import ScriptedConfig, ScriptedResult, check_run_options
from piratenav.control.monitor import FrameCallback, RunStopped, default_time_limit
from piratenav.control.turning import TurningController
from piratenav.pipes.goals import Goal
from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.route import Bend, plan_scripted_route, route_line
from piratenav.robot.clamping import check_clamping_range
from piratenav.robot.model import RobotConfig
from piratenav.sim.world import WindowConfig, build_world

__all__ = ["ScriptedController", "run_scripted", "start_run"]


class ScriptedController(TurningController):
    """The manual moves of §3.5 on a :class:`~piratenav.sim.world.World`, composed by
    :meth:`follow` into a traversal of a route."""

    # The steps of :meth:`follow`, public so a top level can interleave other controllers
    # (:mod:`piratenav.hierarchy`); each may raise :class:`RunStopped`.
    def begin(self) -> None:
        """Settle, then clamp both halves (the first step of a traversal)."""
        self._move("settle")
        self.wait(self.cfg.settle_time)
        self.clamp("both")

    def roll_ok(self, goal: float) -> bool:
        """Both halves within ``roll_tolerance`` of roll ``goal``."""
        return self._roll_ok(goal)

    def roll_point(self, bend: Bend) -> float:
        """Route arclength the front tip rolls at for ``bend``: ``roll_clearance`` before it."""
        return bend.s_entry - self.cfg.roll_clearance

    def roll_for(self, bend: Bend, goal: float | None = None) -> None:
        """Roll to ``goal`` (default: the roll ``bend`` asks for, :meth:`required_roll`) unless
        already there."""
        goal = self.required_roll(bend) if goal is None else goal
        if not self._roll_ok(goal):
            # roll close to the bend: away from the open start port, where a few
            # millimetres of slip per swap (vertical pipes) would otherwise add up
            near = self.roll_point(bend)
            if self.tip_s < near:
                self.drive_to(near)
            self.roll_to(goal)

    def finish(self) -> str:
        """Drive to the far end of the target, stop, and say whether it was reached."""
        c = self.cfg
        self.drive_to(self.route.line.length - c.end_margin)
        self._move("stop")
        self.wait(0.5)
        self.monitor.check()
        if self.tip_s >= self.route.line.length - c.tolerance:
            return "reached target"
        return "stopped short"

    def follow(self) -> str:
        """Traverse the route: roll for each bend, approach it, steer through it, drive to the
        far end of the target. Returns the reason it ended (raises nothing)."""
        try:
            self.begin()
            for bend in self.route.bends:
                self.roll_for(bend)
                self.steer(bend)
            return self.finish()
        except RunStopped as stop:
            self.wheels = np.zeros(6)
            return stop.reason


def start_run(network: PipeNetwork, order: Sequence[int], seed: int, start_roll: float | None,
              robot: RobotConfig | None, config: ScriptedConfig | None,
              max_sim_time: float | None, on_frame: FrameCallback | None, frame_every: int,
              window: WindowConfig | None = None
              ) -> tuple[ScriptedController, float, np.random.Generator]:
    """The world and controller of a route run: the start roll drawn from ``seed`` (uniform in
    [−π, π), unless ``start_roll``), the time limit 60 s plus 60 s per bend unless
    ``max_sim_time``; ``window`` simulates only the pipe near the robot (long networks).
    Returns (controller, roll, the seed's generator after the roll). A network with a pipe
    outside the robot's clamping range is refused first (an :class:`InputError` on
    ``diameter``)."""
    check_clamping_range(network, robot)
    rng = np.random.default_rng(seed)
    roll = float(rng.uniform(-math.pi, math.pi)) if start_roll is None else float(start_roll)
    world = build_world(network, robot, roll=roll, window=window)
    route = route_line(network, order)
    limit = max_sim_time if max_sim_time is not None else default_time_limit(route)
    ctl = ScriptedController(world, route, config, max_sim_time=limit, on_frame=on_frame,
                             frame_every=frame_every)
    return ctl, roll, rng


def run_scripted(network: PipeNetwork, *, goal: Goal | str | None = None, target: int | None = None,
                 seed: int = 0, max_sim_time: float | None = None,
                 on_frame: FrameCallback | None = None, frame_every: int = 4,
                 config: ScriptedConfig | None = None, robot: RobotConfig | None = None,
                 start_roll: float | None = None, window: WindowConfig | None = None
                 ) -> ScriptedResult:
    """Drive the PIRATE with the scripted moves from the start port to the far end of the target.

    ``goal``: ``left``/``right`` or a Table 4.1 direction (0–5) at the first bend (§4.3.3); it
    picks the target (the last straight down that outlet). ``target``: a straight element
    (default: the last straight added, §5.2). ``seed`` draws the start roll uniformly in
    [−π, π) (``start_roll`` overrides it). ``on_frame(world)`` runs every ``frame_every``
    control steps (0.01 s each). ``max_sim_time`` defaults to 60 s plus 60 s per bend.
    ``window``: simulate only the pipe near the robot (default: the whole network).
    """
    t_wall = time.perf_counter()
    check_run_options(frame_every, max_sim_time)
    order, tgt, outlets = plan_scripted_route(network, goal, target)
    ctl, roll, _ = start_run(network, order, seed, start_roll, robot, config, max_sim_time,
                             on_frame, frame_every, window)
    reason = ctl.follow()
    mon = ctl.monitor
    return ScriptedResult(
        success=reason == "reached target", reason=reason, sim_time=ctl.time,
        distance=mon.distance, elements_visited=list(mon.visited), route=order, target=tgt,
        outlets=outlets, start_roll=roll, seed=int(seed), moves=ctl.moves,
        wall_time=time.perf_counter() - t_wall, problems=mon.all_problems(),
    )
