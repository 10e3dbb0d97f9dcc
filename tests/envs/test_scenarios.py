"""The §5.3 scenario distributions, drawn without building worlds."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from piratenav.envs.scenarios import build_network, first_bend, turn_roll
from piratenav.pipes.goals import outlets
from tests.envs.helpers import BACK, CLAMP, ROTATE, TURN, make

N = 2000


def specs(env_id: str, **kwargs):
    env = make(env_id, **kwargs)
    rng = np.random.default_rng(0)
    return env, [env.sample_spec(rng) for _ in range(N)]


def share(items, pred) -> float:
    return sum(map(pred, items)) / len(items)


def test_common_start_distribution() -> None:
    _, ss = specs(TURN)
    assert share(ss, lambda s: s.wide) == pytest.approx(0.5, abs=0.04)
    dirs = Counter(s.direction for s in ss)
    for d in ("horizontal", "up", "down"):
        assert dirs[d] / N == pytest.approx(1 / 3, abs=0.04)
    assert {s.rotation for s in ss} == {0, 1, 2, 3}
    _, ss = specs(TURN, start_orientation="down", p_wide_start=0.0)
    assert {(s.direction, s.wide) for s in ss} == {("down", False)}


def test_enter_turn_distribution() -> None:
    _, ss = specs(TURN)
    assert share(ss, lambda s: s.bend == "tee") == pytest.approx(0.75, abs=0.04)
    assert {s.tee for s in ss if s.bend == "tee"} == {"transversal"}
    _, ss = specs(TURN, tee_orientation="longitudinal")
    assert {s.tee for s in ss if s.bend == "tee"} == {"longitudinal"}
    _, ss = specs(TURN, curriculum="far")
    assert {s.static for s in ss} == {"tee-horizontal"} and ss[0].lead_out == (3, 3)


def test_enter_turn_target_drawn_between_the_outlets() -> None:
    env, ss = specs(TURN, p_tee=1.0)
    net = build_network(ss[0])
    rng = np.random.default_rng(1)
    ports = Counter(env.sample_episode(net, ss[0], rng).goal.port for _ in range(400))
    assert len(ports) == 2 and min(ports.values()) / 400 == pytest.approx(0.5, abs=0.08)


def test_back_turn_distribution() -> None:
    _, ss = specs(BACK)
    assert share(ss, lambda s: s.bend == "corner") == pytest.approx(0.25, abs=0.04)
    tees = [s for s in ss if s.bend == "tee"]
    assert share(tees, lambda s: s.tee == "transversal") == pytest.approx(0.5, abs=0.05)


def test_clamp_drive_distribution() -> None:
    _, ss = specs(CLAMP)
    assert share(ss, lambda s: s.reducer) == pytest.approx(0.2, abs=0.03)
    assert {s.lead_in for s in ss} == set(range(8, 13))
    net = build_network(next(s for s in ss if s.reducer))
    assert sum(e.kind == "reducer" for e in net.elements) == 1


def test_rotate_goal_is_the_bend_orientation() -> None:
    env = make(ROTATE)
    for seed in range(5):
        _, info = env.reset(seed=seed)
        net = env.network
        bend = first_bend(net)
        assert info["bend"] == bend
        rolls = {round(turn_roll(net, bend, p), 6) for p in outlets(net, bend)}
        assert round(info["goal_roll"], 6) in rolls
        assert info["roll_error"] > 2 * np.radians(5.0) - 1e-3  # not solved at reset


def test_static_scenario_reuses_one_world() -> None:
    env = make(TURN, static="tee-horizontal")
    env.reset(seed=0)
    world = env.world
    for seed in (1, 2, 3):
        env.reset(seed=seed)
        assert env.world is world


def test_enter_turn_aligned_start_roll_is_the_turns_within_the_noise() -> None:
    env, ss = specs(TURN, start_roll="aligned")
    rng = np.random.default_rng(2)
    for spec in ss[:40]:
        net = build_network(spec)
        episode = env.sample_episode(net, spec, rng)
        want = turn_roll(net, episode.goal.bend, episode.goal.port)
        error = (episode.start.roll - want + np.pi) % (2 * np.pi) - np.pi
        assert abs(error) <= np.radians(4.0) + 1e-9
    _, random_ss = specs(TURN)
    episode = env.sample_episode(build_network(random_ss[0]), random_ss[0],
                                 np.random.default_rng(3))
    assert episode.start.element is None and episode.start.s == 0.0
