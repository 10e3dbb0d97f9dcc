"""The episode monitor: one bookkeeper for every run along a planned route.

Whoever writes ``ctrl`` — the scripted moves, a learned option of the top level, a task's
scripted baseline — steps the physics through :meth:`EpisodeMonitor.step`, and the monitor keeps
the record of the run after each control step:

* route progress: the front and rear tips' arclength along the route's centreline (searched
  near their last value, so a robot bent through a junction does not jump between branches);
* the elements the front tip entered, and the end of the run when it enters a straight off the
  route (``wrong branch``);
* falls (``fell``: a geom out of an open port, or the middle sliding back 0.1 m), a non-finite
  state (``unstable``), jams (``jammed``: the watched progress stalled for ``jam_time``) and the
  time limit (``timeout``);
* hooks every so many control steps: video frames, or a task's evaluation that ends the run;
  ``before_step`` runs once each control step between the writer's ``ctrl`` and the physics
  (a demonstration recorder adding noise to what the robot executes).

A run ends by :class:`RunStopped` with the reason.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from piratenav.control.config import ScriptedConfig
from piratenav.pipes.route import RouteLine
from piratenav.robot import names as N
from piratenav.sim.world import World, health_check

__all__ = ["EpisodeMonitor", "FrameCallback", "Hook", "RunStopped", "default_time_limit"]

#: Called with the world every ``frame_every`` control steps (a video recorder).
FrameCallback = Callable[[World], None]
#: Called with the world; a string it returns ends the run with that reason.
Hook = Callable[[World], "str | None"]


class RunStopped(Exception):
    """The end of a run, raised from inside a control step (``reason``: jammed, fell, timeout,
    wrong branch, unstable, or what a hook returned)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class EpisodeMonitor:
    """Steps ``world`` and keeps the record of a run along ``route`` (see module doc)."""

    def __init__(self, world: World, route: RouteLine, config: ScriptedConfig | None = None, *,
                 max_sim_time: float = 120.0, on_frame: FrameCallback | None = None,
                 frame_every: int = 4) -> None:
        self.world, self.route, self.max_sim_time = world, route, max_sim_time
        #: The control period, the checks' period and the jam limits are ``config``'s.
        self.cfg = config or ScriptedConfig()
        #: Physics steps per control step.
        self.substeps = max(1, int(round(self.cfg.control_dt / world.model.opt.timestep)))
        self.hooks: list[tuple[int, Hook]] = []
        #: Called with the world after ``ctrl`` is written and before the physics steps.
        self.before_step: FrameCallback | None = None
        if on_frame is not None:
            self.add_hook(on_frame, frame_every)
        self.ticks = 0
        self.problems: list[str] = []
        #: Elements the front tip entered, in order.
        self.visited: list[int] = []
        self._route_set = set(route.order)
        self._tip = world.sites[N.FRONT_TIP]
        self._rear = world.sites[N.REAR_TIP]
        self._mid = world.sites[N.MIDDLE_SITE]
        line = route.line
        #: Route arclength of the front tip, of the rear tip, and the best of the middle's.
        self.tip_s = line.project(self.tip())
        self.start_tip_s = self.tip_s
        self.rear_s = line.project(self.rear())
        self.best_mid_s = line.project(self.middle())
        self._watch: Callable[[], float] | None = None
        self._watch_best = -np.inf
        self._watch_since = 0.0

    def add_hook(self, hook: Hook | FrameCallback, every: int = 1) -> None:
        """Call ``hook(world)`` every ``every`` control steps; a string it returns ends the run."""
        self.hooks.append((max(1, int(every)), hook))  # type: ignore[arg-type]

    # ---- where the robot is ------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.world.data.time)

    def tip(self) -> np.ndarray:
        return self.world.data.site_xpos[self._tip].copy()

    def rear(self) -> np.ndarray:
        return self.world.data.site_xpos[self._rear].copy()

    def middle(self) -> np.ndarray:
        return self.world.data.site_xpos[self._mid].copy()

    def middle_s(self) -> float:
        """Route arclength of the middle, searched between the two tips."""
        return self.route.line.project(self.middle(), self.rear_s - 0.05, self.tip_s + 0.05)

    # ---- the control step ------------------------------------------------------------------
    def step(self) -> None:
        """Step the physics one control step (``ctrl`` as its writer left it), then keep the
        record; raises :class:`RunStopped` when the run ends."""
        if self.before_step is not None:
            self.before_step(self.world)
        self.world.step(n=self.substeps)
        self.ticks += 1
        for every, hook in self.hooks:
            if self.ticks % every == 0:
                reason = hook(self.world)
                if reason:
                    raise RunStopped(reason)
        line = self.route.line
        self.tip_s = line.project(self.tip(), self.tip_s - 0.1, self.tip_s + 0.2)
        self.rear_s = line.project(self.rear(), self.rear_s - 0.1, self.rear_s + 0.2)
        if self.ticks % self.cfg.check_every == 0:
            self.check()
        if self._watch is not None:
            v = self._watch()
            if v > self._watch_best + self.cfg.jam_distance:
                self._watch_best, self._watch_since = v, self.time
            elif self.time - self._watch_since > self.cfg.jam_time:
                raise RunStopped("jammed")
        if self.time > self.max_sim_time:
            raise RunStopped("timeout")

    def check(self) -> None:
        """Non-finite state, the element the front tip is in (wrong branch), falls."""
        w = self.world
        d = w.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise RunStopped("unstable")
        net = w.network
        loc = net.locate(self.tip())
        radius = max(p.diameter for p in net.elements[loc.element].ports) / 2.0
        if loc.distance < radius and (not self.visited or self.visited[-1] != loc.element):
            if loc.element not in self.visited:
                self.visited.append(loc.element)
            if loc.element not in self._route_set and net.elements[loc.element].kind == "straight":
                raise RunStopped("wrong branch")
        mid_s = self.middle_s()
        self.best_mid_s = max(self.best_mid_s, mid_s)
        problems = health_check(w)
        if problems:
            self.problems.extend(p for p in problems if p not in self.problems)
            if any("out of open port" in p for p in problems):
                raise RunStopped("fell")
        if self.best_mid_s - mid_s > 0.1:
            raise RunStopped("fell")

    def watch(self, progress: Callable[[], float] | None) -> None:
        """Declare the run jammed if ``progress()`` stalls for ``jam_time`` (None: stop)."""
        self._watch = progress
        self._watch_best = progress() if progress is not None else -np.inf
        self._watch_since = self.time

    @property
    def distance(self) -> float:
        """Metres the front tip advanced along the route since the monitor started."""
        return max(0.0, self.tip_s - self.start_tip_s)

    def all_problems(self) -> list[str]:
        """The first few health problems seen and the MuJoCo warnings so far."""
        return self.problems[:5] + [f"warning {k} x{v}" for k, v in self.world.warnings().items()]


def default_time_limit(route: RouteLine) -> float:
    """60 s plus 60 s per bend of ``route`` (the default limit of a route run)."""
    return 60.0 + 60.0 * len(route.bends)

