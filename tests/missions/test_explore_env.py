"""``piratenav/Explore-v0`` (§4.5): map-only observations, the step-able explorer loop, the
frontier's decisions unchanged by it, and ``piratenav explore --top learned|random``."""

from __future__ import annotations

import ast
import inspect
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import piratenav  # noqa: F401 - registers the envs
from piratenav.cli.main import main
from piratenav.errors import InputError
from piratenav.missions import choice
from piratenav.missions.choice import (
    N_SLOTS,
    SLOT_FEATURES,
    DecisionMemory,
    decision,
    frontier_slot,
    observation_size,
    run_with_slots,
    slots,
)
from piratenav.missions.explore import FrontierExplorer
from piratenav.missions.explore_env import ExploreConfig, ExploreEnv, explore_network
from piratenav.missions.mapping import Detection, TopoMap
from piratenav.missions.robot_view import Simulation

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "piratenav" / "missions"


def _imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_the_observation_builder_cannot_read_the_network() -> None:
    """choice.py (slots, features, choosers) imports nothing that holds the network, and the
    observation is built from the explorer, its memory and the clock only."""
    names = _imports(SRC / "choice.py")
    assert not any(n.startswith(("piratenav.pipes", "piratenav.sim", "piratenav.control",
                                 "piratenav.missions.robot_view", "piratenav.missions.score",
                                 "piratenav.missions.explore_env")) for n in names), names
    params = list(inspect.signature(decision).parameters)
    assert params == ["explorer", "node", "entry", "memory", "time", "max_time"]
    # the env's observations all come from choice.slot_decisions
    env_src = (SRC / "explore_env.py").read_text()
    assert "observation = " not in env_src and "def _obs" not in env_src


def _hand_map() -> tuple[FrontierExplorer, object, object]:
    m = TopoMap()
    start = m.add_node("end", np.zeros(3), [(1, 0, 0)])
    tee, _ = m.observe(start, (1, 0, 0), Detection("tee", np.array([0.75, 0, 0]),
                                                    ((0, 1, 0), (0, -1, 0))))
    ex = FrontierExplorer.__new__(FrontierExplorer)
    ex.map = m
    return ex, m, tee


def test_features_of_a_hand_built_map() -> None:
    """A map with no network behind it: slot order, unexplored flags, frontier distances."""
    ex, m, tee = _hand_map()
    f = {name: k for k, name in enumerate(SLOT_FEATURES)}
    d = decision(ex, tee, (-1, 0, 0), DecisionMemory(), 10.0, 100.0)
    assert d.outlets == [(0, -1, 0), (0, 1, 0)]  # no straight on: the horizontals by axis order
    assert d.observation.shape == (observation_size(),) and d.observation.dtype == np.float32
    per = d.observation[:N_SLOTS * len(SLOT_FEATURES)].reshape(N_SLOTS, -1)
    assert per[:, f["valid"]].tolist() == [1, 1] and per[:, f["unexplored"]].tolist() == [1, 1]
    # one outlet explored up to a corner that has an unexplored port: 0.45 m that way
    a = m.add_node("corner", np.array([0.75, 0.45, 0]), [(0, -1, 0), (1, 0, 0)])
    m.connect(tee, (0, 1, 0), a, (0, -1, 0))
    memory = DecisionMemory()
    memory.record(tee, (0, 1, 0))
    d = decision(ex, tee, (-1, 0, 0), memory, 10.0, 100.0)
    per = d.observation[:N_SLOTS * len(SLOT_FEATURES)].reshape(N_SLOTS, -1)
    assert per[1, f["unexplored"]] == 0 and per[1, f["frontier_dist"]] == pytest.approx(0.045)
    assert per[1, f["times_taken"]] == pytest.approx(0.25) and per[0, f["times_taken"]] == 0
    assert ex.choose(tee, (-1, 0, 0)) == (0, -1, 0)
    assert frontier_slot(ex)(d) == 0
    assert np.all(np.abs(d.observation) <= 1.0)


def test_env_runs_a_short_episode_in_its_spaces() -> None:
    env = gym.make("piratenav/Explore-v0", max_sim_time=25.0)
    obs, info = env.reset(seed=0, options={"network_seed": 100001})
    assert env.observation_space.contains(obs) and info["network_seed"] == 100001
    done, steps, total = False, 0, 0.0
    while not done:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and np.isfinite(reward)
        total += reward
        done = terminated or truncated
        steps += 1
    assert info["reason"] and 0.0 < info["explored_percent"] <= 100.0
    assert truncated == (info["reason"] == "timeout")
    env.close()


@pytest.mark.slow
def test_env_passes_gymnasium_check_env() -> None:
    """Gymnasium's checker (spaces, seeding, reset and step determinism); 60 simulated seconds
    so the checked step does not run into the time limit (~40 s wall on a loaded machine)."""
    from gymnasium.utils.env_checker import check_env

    check_env(ExploreEnv(max_sim_time=60.0), skip_render_check=True)


def test_env_options_are_checked() -> None:
    with pytest.raises(InputError, match="max_sim_time"):
        ExploreEnv(max_sim_time=0.0)
    with pytest.raises(InputError, match="bogus"):
        ExploreEnv(bogus=1)
    assert ExploreConfig().first_seed >= 100_000  # training never meets seeds 1000-1029


def test_frontier_through_slots_is_the_frontier() -> None:
    """The slot machinery with the frontier's choice drives exactly the frontier explorer's
    run (same log, same outcome), on a short run of a two-loop network."""
    def run(slotted: bool) -> tuple[str, list[str]]:
        sim = Simulation(explore_network(1001), seed=1001, max_sim_time=25.0)
        ex = FrontierExplorer(sim.view())
        out = run_with_slots(ex, frontier_slot(ex), 25.0) if slotted else ex.run()
        return out.reason, out.log
    slotted = run(True)
    assert slotted == run(False) and any("tee" in line for line in slotted[1])


def test_frontier_still_gives_the_published_figures() -> None:
    """results/explore.md's network 1000 explored by the refactored frontier explorer: the same
    explored %, sim time and recoveries as recorded there."""
    from piratenav.missions.score import run_explore

    row = next(r for r in json.loads((ROOT / "results" / "explore.json").read_text())["runs"]
               if r["seed"] == 1000)
    result, _ = run_explore(explore_network(1000), seed=1000, max_sim_time=400.0)
    data = result.to_dict()
    for key in ("reason", "explored_percent", "sim_time", "recoveries", "map_correct"):
        assert data[key] == row[key], key


def test_slot_order_puts_straight_on_first_and_never_offers_the_start() -> None:
    ex, m, tee = _hand_map()
    # arrived through the tee's (0, -1, 0) port: straight on; the pipe to the start is no slot
    assert slots(ex, tee, (0, -1, 0)) == [(0, 1, 0)]
    c = m.add_node("corner", np.array([0.75, -0.45, 0]), [(0, 1, 0), (0, 0, 1)])
    m.connect(tee, (0, -1, 0), c, (0, 1, 0))
    up = m.add_node("tee", np.array([0.75, -0.45, 0.6]), [(0, 0, -1), (0, 0, 1), (1, 0, 0)])
    m.connect(c, (0, 0, 1), up, (0, 0, -1))
    assert slots(ex, up, (1, 0, 0)) == [(0, 0, 1), (0, 0, -1)]  # up before down
    assert slots(ex, up, (0, 0, -1)) == [(0, 0, 1), (1, 0, 0)]  # straight on first
    assert choice.N_SLOTS == 2


@pytest.fixture(scope="module")
def network_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return explore_network(1).save(tmp_path_factory.mktemp("net") / "net.json")


@pytest.mark.parametrize("top", ["learned", "random"])
def test_cli_top_learned_and_random(top: str, network_file: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    from piratenav.missions.explore_env import require_explore_policy

    if top == "learned":
        try:
            require_explore_policy()
        except InputError:
            pytest.skip("no exploration policy ships")
    assert main(["explore", str(network_file), "--top", top, "--max-sim-time", "6",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert data["elements"] == 56 and data["reason"] == "timeout" and data["visited"]


def test_cli_without_a_shipped_policy_is_one_line(network_file: Path, tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    from piratenav import policies

    monkeypatch.setattr(policies, "policy_dir", lambda agent: tmp_path / agent)
    assert main(["explore", str(network_file), "--top", "learned"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--top" in err and "no trained exploration policy" in err
