"""benchmarks/dagger_traverse.py on a tiny budget: two rounds of one roll-out each on two-segment
networks, cloned for two epochs; a rerun skips what is done."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from tests.hierarchy.test_top_training import SMALL, _untrained_top

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import dagger_traverse  # noqa: E402


def test_two_rounds_aggregate_and_resume(tmp_path: Path) -> None:
    from piratenav.rl.demos import load_demos, record_demos

    walker = tmp_path / "walker"
    env = {k: v for k, v in SMALL.items() if k != "options"}
    record_demos("traverse", 1, walker, env_overrides=SMALL, max_attempts=3)
    _untrained_top(tmp_path / "top.zip")
    out = tmp_path / "dagger"
    argv = ["--demos", str(walker), "--policy", str(tmp_path / "top.zip"), "--rounds", "2",
            "--episodes", "1", "--out", str(out), "--set", "bc.epochs=2"]
    for k, v in env.items():
        argv += ["--set", f"env.{k}={v}"]
    assert dagger_traverse.main(argv) == 0
    log = json.loads((out / "dagger.json").read_text())
    one, two = log["rounds"]
    assert one["learner"] == str(tmp_path / "top.zip") and two["learner"] == one["model"]
    assert (one["aggregate_episodes"], two["aggregate_episodes"]) == (2, 3)
    assert "--dagger-policy" in one["commands"][0] and "--demos" in one["commands"][1]
    manifest, _ = load_demos(two["demos"], "traverse")
    assert [r["round"] for r in manifest["dagger"]["rounds"]] == [1, 2]
    model = Path(two["model"])
    stamp = model.stat().st_mtime_ns
    assert dagger_traverse.main(argv) == 0  # done: nothing is recorded or cloned again
    assert model.stat().st_mtime_ns == stamp
    assert json.loads((out / "dagger.json").read_text())["rounds"] == log["rounds"]


def test_a_continued_runs_reasons_are_its_own_rounds() -> None:
    """The rows of an aggregate carry its round numbers; a run continued from round 2 reports
    round 3's roll-outs as its first round's, not the aggregate's round 1."""
    manifest = {"dagger": {"rounds": [{"round": 1}, {"round": 2}, {"round": 3}]},
                "episodes": [{"round": 1, "ended_by": "success"},
                             {"round": 2, "ended_by": "success"},
                             {"round": 3, "ended_by": "time limit"},
                             {"round": 3, "ended_by": "success"}, {}]}
    assert dagger_traverse._reasons(manifest) == {"time limit": 1, "success": 1}
