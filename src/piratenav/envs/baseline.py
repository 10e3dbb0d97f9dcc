"""The scripted controller (:mod:`piratenav.robot.scripted`) as a baseline for each task.

The controller drives the world itself (its own 0.01 s control loop, wheel speeds of either sign,
symmetric V's), which none of the learned action spaces can express, so it is not a per-step
policy: :func:`scripted_episode` resets the env, runs the controller's moves for the task on the
env's world, and every ``control_dt`` asks the task — exactly as the env would — for its
reward terms and termination, stopping when the task terminates or its time limit passes.

* ClampDrive: clamp, drive to the end of the segment (``follow`` along the segment).
* EnterTurn: ``follow`` the route through the target outlet (roll, approach, steer), from a
  straight start (curriculum ``none``, ``between``, ``far``).
* BackTurn: clamp the front V in the exit pipe, release the back V, drive all wheels.
* Rotate: clamp and ``roll_to`` the goal (§4.2's clamp-swap-roll moves).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from piratenav.envs.back_turn import BackTurnEnv
from piratenav.envs.base import Evaluation, PirateEnv
from piratenav.envs.clamp_drive import ClampDriveEnv
from piratenav.envs.enter_turn import EnterTurnEnv
from piratenav.envs.rotate import RotateEnv
from piratenav.envs.scenarios import PathStart, direction_of, end_of_straights
from piratenav.errors import InputError
from piratenav.robot.scripted import (
    ScriptedConfig,
    ScriptedController,
    _Stop,  # the controller's end-of-run signal (jammed, fell, timeout)
    plan_scripted_route,
    route_line,
)


class _TaskEnded(Exception):
    def __init__(self, evaluation: Evaluation) -> None:
        super().__init__("task ended")
        self.evaluation = evaluation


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


def scripted_episode(env: PirateEnv, seed: int | None = None,
                     config: ScriptedConfig | None = None) -> BaselineResult:
    """Reset ``env`` (unwrapped) with ``seed`` and run the scripted baseline of its task."""
    obs, info = env.reset(seed=seed)
    del obs
    world, task, sensors = env.world, env.task, env.sensors
    network = world.network
    limit = env.config.max_episode_seconds
    cfg = config or ScriptedConfig(jam_time=limit)
    every = max(1, int(round(env.config.control_dt / cfg.control_dt)))
    total = 0.0
    last: Evaluation | None = None

    def check(_: Any) -> None:
        nonlocal total, last
        last = task.evaluate(sensors.read())
        total += last.reward
        if last.terminated:
            raise _TaskEnded(last)

    def controller(order: list[int]) -> ScriptedController:
        return ScriptedController(world, route_line(network, order), cfg, max_sim_time=limit,
                                  on_frame=check, frame_every=every)

    episode = env._episode
    assert episode is not None
    ended_by = "time limit"
    try:
        if isinstance(env, ClampDriveEnv):
            last_straight = end_of_straights(network, network.start)[0]
            ended_by = controller(plan_scripted_route(network, target=last_straight)[0]).follow()
        elif isinstance(env, EnterTurnEnv):
            if isinstance(episode.start, PathStart):
                raise InputError("curriculum",
                                 "the scripted baseline starts straight: not 'facing'")
            order = plan_scripted_route(network, goal=int(episode.goal.direction))[0]
            ended_by = controller(order).follow()
        elif isinstance(env, BackTurnEnv):
            g = episode.goal
            direction = direction_of(network.elements[g.bend].ports[g.port].dir)
            ctl = controller(plan_scripted_route(network, goal=direction)[0])
            # a robot bent through a junction projects ambiguously onto the route: measure the
            # middle's progress from where the windowed projection puts it
            ctl.best_mid_s = ctl.route.line.project(ctl.middle(), ctl.rear_s - 0.05,
                                                    ctl.tip_s + 0.05)
            ctl.clamp("front")
            ctl.unclamp("back")
            ctl.drive(cfg.pull_speed, timeout=limit)
        elif isinstance(env, RotateEnv):
            segment_end = end_of_straights(network, network.start)[0]
            ctl = controller(plan_scripted_route(network, target=segment_end)[0])
            ctl.wait(cfg.settle_time)
            ctl.clamp("both")
            ctl.roll_to(float(episode.goal.roll))
            ctl.wait(0.2)
            ended_by = "roll done"
        else:
            raise InputError("env", f"no scripted baseline for {type(env).__name__}")
    except _TaskEnded as done:
        last, ended_by = done.evaluation, "task"
    except _Stop as stop:
        ended_by = stop.reason
    ev = last
    return BaselineResult(
        success=bool(ev and ev.success), wrong_target=bool(ev and ev.wrong_target),
        ended_by=ended_by, reward=total, sim_time=float(world.data.time),
        distance=float(ev.distance) if ev else 0.0, info=dict(info))


def success_rate(env: PirateEnv, seeds: range | list[int]) -> dict[str, float]:
    """Share of ``seeds`` the baseline succeeds on (and reaches a wrong target on)."""
    results = [scripted_episode(env, s) for s in seeds]
    return {"episodes": len(results),
            "success": float(np.mean([r.success for r in results])),
            "wrong_target": float(np.mean([r.wrong_target for r in results])),
            "mean_sim_time": float(np.mean([r.sim_time for r in results]))}
