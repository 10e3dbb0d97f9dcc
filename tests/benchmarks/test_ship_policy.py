"""benchmarks/ship_policy.py end to end on a tiny budget: one demonstration, cloning only, one
selection and one test episode, shipped into a temporary folder with its card."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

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
    out = _run("back-turn", "ship", "--episodes", "1", "--ship-dir", str(ship), *common)
    assert out["episodes"] == 1 and (ship / "model.zip").exists()
    card = json.loads((ship / "card.json").read_text())
    assert card["eval_mean"]["deterministic"] and not card["eval_sampled"]["deterministic"]
    assert card["eval_mean"]["seed"] == 0 and card["selection"]["seed"] == 1
    assert card["demos"]["episodes"] == 1 and card["timesteps"] == 0
    text = (ship / "card.md").read_text()
    assert "mean action" in text and "piratenav train back-turn --demos" in text
