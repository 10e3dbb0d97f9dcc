"""benchmarks/ship_explore.py end to end on a tiny budget: a one-second training call (one
decision, checkpointed), a resumed call that finds the budget spent, and the card from an
explore_table result, shipped into a temporary folder."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "ship_explore.py"


def _run(*args: str) -> str:
    proc = subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_train_resume_card(tmp_path: Path) -> None:
    run, ship = tmp_path / "run", tmp_path / "ship"
    _run("train", "--out", str(run), "--max-wall", "1", "--max-sim-time", "8")
    state = json.loads((run / "state.json").read_text())
    assert state["timesteps"] >= 1 and (run / "model.zip").is_file()
    assert "budget spent" in _run("train", "--out", str(run), "--max-wall", "1")
    rows = [{"seed": 1000 + k, "explored_percent": 50.0 + k, "map_correct": k == 0,
             "reason": "explored" if k == 0 else "fell", "sim_time": 10.0, "recoveries": k}
            for k in range(3)]
    for top in ("frontier", "learned"):
        (tmp_path / f"{top}.json").write_text(json.dumps({"summary": {
            "command": f"explore_table.py --top {top}", "top": top, "wall_time": 1.0,
            "machine": "test"}, "runs": rows}))
    _run("card", "--out", str(run), "--ship-dir", str(ship), "--first", "2", "--results",
         str(tmp_path / "frontier"), str(tmp_path / "learned"))
    card = json.loads((ship / "card.json").read_text())
    assert [(r["top"], r["networks"]) for r in card["evaluation"]] == [
        ("frontier", 2), ("learned", 2), ("frontier", 3), ("learned", 3)]
    assert card["evaluation"][0]["explored_percent"] == 50.5
    assert card["timesteps"] == state["timesteps"] and (ship / "model.zip").is_file()
    text = (ship / "card.md").read_text()
    assert "| learned | 3 (1000-1002) | 51.0 | 1/3 | 1/3 |" in text
