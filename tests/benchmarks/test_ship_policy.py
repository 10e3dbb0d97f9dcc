"""benchmarks/ship_policy.py end to end on a tiny budget: one demonstration, cloning only, one
selection and one test episode, shipped into a temporary folder with its card."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "ship_policy.py"


def _run(*args: str) -> dict:
    proc = subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_demos_clone_select_ship_card(tmp_path: Path) -> None:
    demos, run, ship = tmp_path / "demos", tmp_path / "run", tmp_path / "ship"
    common = ["--demos-dir", str(demos), "--run", str(run), "--workers", "1"]
    out = _run("back-turn", "demos", "--demo-episodes", "1", *common)
    assert out["recorded"] == 1 and (demos / "manifest.json").exists()
    out = _run("back-turn", "train", "--timesteps", "0", *common)
    assert out["timesteps"] == 0
    out = _run("back-turn", "select", "--episodes", "1", *common)
    assert out["best"]["timesteps"] == 0 and len(out["rows"]) == 1
    # candidates judged into a folder that does not exist yet: it is made for the selection
    chosen = tmp_path / "chosen"
    out = _run("back-turn", "select", "--episodes", "1", *common, "--run", str(chosen),
               "--candidates", str(run / "model.zip"))
    assert json.loads((chosen / "selection.json").read_text())["rows"] == out["rows"]
    out = _run("back-turn", "ship", "--episodes", "1", "--ship-dir", str(ship), *common)
    assert out["episodes"] == 1 and (ship / "model.zip").exists()
    card = json.loads((ship / "card.json").read_text())
    assert card["eval_mean"]["deterministic"] and not card["eval_sampled"]["deterministic"]
    assert card["eval_mean"]["seed"] == 0 and card["selection"]["seed"] == 1
    assert card["demos"]["episodes"] == 1 and card["timesteps"] == 0
    text = (ship / "card.md").read_text()
    assert "mean action" in text and "piratenav train back-turn --demos" in text
    # the baselines taken again after the ship: the rows of results/task_baselines.json
    card["baselines"] = {"rows": {}}
    (ship / "card.json").write_text(json.dumps(card))
    _run("back-turn", "card", "--baselines", "--ship-dir", str(ship))
    assert json.loads((ship / "card.json").read_text())["baselines"]["rows"]


def _dagger_card(ship_policy: Any, agent: str, dagger: dict) -> dict:
    """A card of a cloned ``agent`` policy (90% mean and sampled on 2 episodes) with the
    DAgger account ``dagger``."""
    rate = {"success_rate": 0.9, "wrong_target_rate": 0.0, "episodes": 2, "seed": 0,
            "episode_seeds": "2k+1"}
    return {"agent": agent, "env_id": f"piratenav/{agent}", "recipe": ship_policy.RECIPES[agent],
            "eval_mean": rate, "eval_sampled": rate, "baselines": {"rows": {}},
            "demos": {"episodes": 100, "attempts": 100, "operator_success_rate": 1.0,
                      "replay_success_rate": 0.8},
            "config": {"bc": {"epochs": 60}}, "timesteps": 0, "wall_time": 60.0,
            "machine": "test", "flat_config": {}, "command": f"piratenav train {agent}",
            "eval_command": f"piratenav eval {agent}", "dagger": dagger}


def test_card_of_a_dagger_model_names_its_rounds() -> None:
    sys.path.insert(0, str(SCRIPT.parent))
    import ship_policy

    rounds = [{"round": r, "episodes": 20, "decisions": 3000, "learner_success_rate": s,
               "aggregate_episodes": 100 + 20 * r, "aggregate_decisions": 20000 + 3000 * r,
               "rollout_wall_time": 60.0, "clone_wall_time": 90.0}
              for r, s in ((1, 0.45), (2, 0.7))]
    card = _dagger_card(ship_policy, "enter-turn",
                        {"command": "python benchmarks/dagger_traverse.py --agent enter-turn",
                         "demos": "d", "policy": "p", "rounds": rounds})
    text = ship_policy.card_md(card)
    assert "**DAgger**" in text and "2 rounds" in text and "45.0%, 70.0%" in text
    assert "python benchmarks/dagger_traverse.py --agent enter-turn" in text


def test_a_continued_dagger_run_numbers_its_rounds_on(tmp_path: Path) -> None:
    sys.path.insert(0, str(SCRIPT.parent))
    from ship_policy import _dagger_info

    def rnd(r: int, run: str) -> dict:
        return {"round": r, "model": f"runs/{run}/round-{r}/bc/model.zip", "episodes": 20,
                "decisions": 100, "learner_success_rate": 0.5,
                "aggregate_episodes": 100 + 20 * r, "aggregate_decisions": 1000,
                "rollout_wall_time": 1.0, "clone_wall_time": 2.0}

    first = {"command": "a", "demos": "d", "policy": "p0",
             "rounds": [rnd(r, "a") for r in (1, 2, 3)]}
    then = {"command": "b", "demos": "runs/a/round-2/demos",
            "policy": "runs/a/round-2/bc/model.zip", "rounds": [rnd(r, "b") for r in (1, 2, 3)]}
    (tmp_path / "a.json").write_text(json.dumps(first))
    (tmp_path / "b.json").write_text(json.dumps(then))
    info = _dagger_info([tmp_path / "a.json", tmp_path / "b.json"],
                        Path("runs/b/round-2/bc/checkpoints/ckpt-0/model.zip"))
    # the first run's rounds 1-2 (round 3 was not continued), then the continuation's 1-2
    assert [r["round"] for r in info["rounds"]] == [1, 2, 3, 4]
    assert info["command"] == "a" and info["continued"] == ["b"]


def test_hierarchy_rounds_continue_from_the_aggregate_they_add_to(tmp_path: Path) -> None:
    """A ``dagger_hierarchy.py`` log that adds to round 2's aggregate (its first learner the
    shipped copy of round 2's model) continues after round 2, and the card says its rounds ran
    inside the hierarchy."""
    sys.path.insert(0, str(SCRIPT.parent))
    import ship_policy

    def rnd(r: int, run: str, **extra: Any) -> dict:
        return {"round": r, "model": f"runs/{run}/round-{r}/bc/model.zip",
                "demos": f"runs/{run}/round-{r}/demos", "episodes": 20, "decisions": 100,
                "learner_success_rate": 0.5, "aggregate_episodes": 100 + 20 * r,
                "aggregate_decisions": 1000, "rollout_wall_time": 1.0, "clone_wall_time": 2.0,
                **extra}

    first = {"command": "a", "demos": "d", "policy": "p0",
             "rounds": [rnd(r, "a") for r in (1, 2, 3)]}
    inside = {"command": "h", "demos": "runs/a/round-2/demos",
              "policy": "src/piratenav/policies/back_turn/model.zip",
              "rounds": [rnd(1, "h", in_hierarchy=True, networks=[40000, 40019],
                             routes_reached=12)]}
    (tmp_path / "a.json").write_text(json.dumps(first))
    (tmp_path / "h.json").write_text(json.dumps(inside))
    info = ship_policy._dagger_info([tmp_path / "a.json", tmp_path / "h.json"],
                                    Path("runs/h/round-1/bc/model.zip"))
    assert [r["round"] for r in info["rounds"]] == [1, 2, 3]
    assert info["rounds"][-1]["in_hierarchy"] and "in_hierarchy" not in info["rounds"][0]
    text = ship_policy.card_md(_dagger_card(ship_policy, "back-turn", info))
    assert "**inside the hierarchy**" in text and "40000–40019" in text and "12/20" in text
