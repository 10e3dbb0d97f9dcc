"""The episode monitor (piratenav.control.monitor): hooks, the time limit, jams, progress."""

from __future__ import annotations

import numpy as np
import pytest

from piratenav.control import EpisodeMonitor, RunStopped, ScriptedConfig
from piratenav.pipes.presets import preset
from piratenav.pipes.route import plan_scripted_route, route_line
from piratenav.sim.world import build_world


def _monitor(**kwargs: object) -> EpisodeMonitor:
    net = preset("straight")
    return EpisodeMonitor(build_world(net), route_line(net, plan_scripted_route(net)[0]),
                          **kwargs)  # type: ignore[arg-type]


def test_a_hook_runs_every_n_steps_and_a_reason_it_returns_ends_the_run() -> None:
    mon = _monitor()
    seen: list[int] = []
    mon.add_hook(lambda world: seen.append(mon.ticks))
    mon.add_hook(lambda world: "task" if mon.ticks == 6 else None, every=3)
    with pytest.raises(RunStopped) as stop:
        for _ in range(20):
            mon.step()
    assert stop.value.reason == "task" and mon.ticks == 6 and seen == [1, 2, 3, 4, 5, 6]


def test_time_limit_and_jam() -> None:
    mon = _monitor(max_sim_time=0.05)
    with pytest.raises(RunStopped, match="timeout"):
        for _ in range(10):
            mon.step()
    assert mon.time > 0.05 and mon.ticks == 5
    mon = _monitor(config=ScriptedConfig(jam_time=0.1))
    mon.watch(lambda: 0.0)  # no progress at all
    with pytest.raises(RunStopped, match="jammed"):
        for _ in range(20):
            mon.step()


def test_progress_follows_the_robot_along_the_route() -> None:
    mon = _monitor()
    mon.world.set_wheel_speeds(6.0)
    s0 = mon.tip_s
    for _ in range(100):
        mon.step()
    assert mon.distance == pytest.approx(mon.tip_s - s0) and mon.distance > 0.05
    assert mon.rear_s < mon.middle_s() < mon.tip_s
    assert mon.visited and mon.all_problems() == [] and np.isfinite(mon.best_mid_s)
