"""The scripted controller (:mod:`piratenav.control`) as a baseline for each task.

The controller drives the world itself (its own 0.01 s control loop, wheel speeds of either sign,
symmetric V's), which none of the learned action spaces can express, so it is not a per-step
policy: :func:`scripted_episode` resets the env and runs the task's baseline (the row's
``baseline`` in :data:`piratenav.tasks.TASKS`) on the env's world. The episode monitor asks the
task every ``control_dt`` — exactly as the env would — for its reward terms and termination, and
ends the run when the task terminates or its time limit passes.

* :func:`scripted_clamp_drive`: clamp, drive to the end of the segment (``follow`` along it).
* :func:`scripted_enter_turn`: ``follow`` the route through the target outlet (roll, approach,
  steer), from a straight start (curriculum ``none``, ``between``, ``far``).
* :func:`scripted_back_turn`: clamp the front V in the exit pipe, release the back V, drive
  all wheels.
* :func:`scripted_rotate`: clamp and ``roll_to`` the goal (§4.2's clamp-swap-roll moves).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piratenav.control import RunStopped, ScriptedConfig, ScriptedController
from piratenav.envs.base import Episode, Evaluation, PirateEnv
from piratenav.envs.scenarios import PathStart, direction_of, end_of_straights
from piratenav.errors import InputError
from piratenav.pipes.route import plan_scripted_route, route_line
from piratenav.sim.world import World
from piratenav.tasks import task_of_env

__all__ = ["BaselineResult", "BaselineRun", "scripted_back_turn", "scripted_clamp_drive",
           "scripted_enter_turn", "scripted_episode", "scripted_rotate", "success_rate"]

#: The reason a run ends with when the task terminated it.
TASK_ENDED = "task"


@dataclass
class BaselineResult:
    """One scripted episode, measured by the task."""

    success: bool
    wrong_target: bool
    ended_by: str  # "task" (terminated), "time limit", or the controller's reason
    reward: float
    sim_time: float
    distance: float
    info: dict[str, Any]


@dataclass
class BaselineRun:
    """A reset env's episode as a task's baseline sees it: the controllers it makes report
    every ``control_dt`` to the task, whose termination ends the run."""

    env: PirateEnv
    config: ScriptedConfig
    #: The task's reward summed over the run, and its last evaluation.
    reward: float = 0.0
    last: Evaluation | None = None
    _every: int = field(init=False)

    def __post_init__(self) -> None:
        self._every = max(1, int(round(self.env.config.control_dt / self.config.control_dt)))

    @property
    def episode(self) -> Episode:
        return self.env.episode

    @property
    def limit(self) -> float:
        return self.env.config.max_episode_seconds

    def _evaluate(self, _: World) -> str | None:
        self.last = self.env.task.evaluate(self.env.sensors.read())
        self.reward += self.last.reward
        return TASK_ENDED if self.last.terminated else None

    def controller(self, order: list[int]) -> ScriptedController:
        """A controller along the route ``order`` on the env's world, reporting to the task."""
        world = self.env.world
        ctl = ScriptedController(world, route_line(world.network, order), self.config,
                                 max_sim_time=self.limit)
        ctl.monitor.add_hook(self._evaluate, self._every)
        return ctl


def scripted_clamp_drive(run: BaselineRun) -> str:
    """Clamp and drive to the end of the straight segment the robot starts in."""
    network = run.env.world.network
    last_straight = end_of_straights(network, network.start)[0]
    return run.controller(plan_scripted_route(network, target=last_straight)[0]).follow()


def scripted_enter_turn(run: BaselineRun) -> str:
    """Follow the route through the target outlet (a straight start only)."""
    if isinstance(run.episode.start, PathStart):
        raise InputError("curriculum", "the scripted baseline starts straight: not 'facing'")
    network = run.env.world.network
    order = plan_scripted_route(network, goal=int(run.episode.goal.direction))[0]
    return run.controller(order).follow()


def scripted_back_turn(run: BaselineRun) -> str:
    """Clamp the front V in the exit pipe, release the back V, drive all wheels."""
    network = run.env.world.network
    g = run.episode.goal
    direction = direction_of(network.elements[g.bend].ports[g.port].dir)
    ctl = run.controller(plan_scripted_route(network, goal=direction)[0])
    # a robot bent through a junction projects ambiguously onto the route: measure the
    # middle's progress from where the windowed projection puts it
    ctl.monitor.best_mid_s = ctl.monitor.middle_s()
    ctl.clamp("front")
    ctl.unclamp("back")
    ctl.drive(run.config.pull_speed, timeout=run.limit)
    return "time limit"


def scripted_rotate(run: BaselineRun) -> str:
    """Clamp both halves and roll to the goal by §4.2's swaps."""
    network = run.env.world.network
    segment_end = end_of_straights(network, network.start)[0]
    ctl = run.controller(plan_scripted_route(network, target=segment_end)[0])
    ctl.wait(run.config.settle_time)
    ctl.clamp("both")
    ctl.roll_to(float(run.episode.goal.roll))
    # the task counts a roll once it has been held (``hold_seconds``): wait that long, and a margin
    ctl.wait(run.env.config.hold_seconds + 0.2)
    return "roll done"


def scripted_episode(env: PirateEnv, seed: int | None = None,
                     config: ScriptedConfig | None = None) -> BaselineResult:
    """Reset ``env`` (unwrapped) with ``seed`` and run the scripted baseline of its task."""
    baseline = task_of_env(env).load("baseline")
    _, info = env.reset(seed=seed)
    run = BaselineRun(env, config or ScriptedConfig(jam_time=env.config.max_episode_seconds))
    try:
        ended_by = baseline(run)
    except RunStopped as stop:
        ended_by = stop.reason
    ev = run.last
    return BaselineResult(
        success=bool(ev and ev.success), wrong_target=bool(ev and ev.wrong_target),
        ended_by=ended_by, reward=run.reward, sim_time=float(env.world.data.time),
        distance=float(ev.distance) if ev else 0.0, info=dict(info))


def success_rate(env: PirateEnv, seeds: range | list[int]) -> dict[str, float]:
    """Share of ``seeds`` the baseline succeeds on (and reaches a wrong target on)."""
    results = [scripted_episode(env, s) for s in seeds]
    return {"episodes": len(results),
            "success": float(np.mean([r.success for r in results])),
            "wrong_target": float(np.mean([r.wrong_target for r in results])),
            "mean_sim_time": float(np.mean([r.sim_time for r in results]))}
