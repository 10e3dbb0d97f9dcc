"""What a tuning run writes (piratenav.rl.tune.results): timelines, clones, the best window
and ``best_config.json``, from a hand-written result history (no Ray)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from piratenav.rl.config import load_config
from piratenav.rl.tune import (
    HISTORY_FILE,
    METRIC,
    TuneSettings,
    collect,
    perturbation_events,
    pick_best,
    trial_timelines,
)


def test_collect_writes_the_searched_space(tmp_path: Path) -> None:
    """``best_config.json`` carries the run's space (and population, interval) in its ``tune``
    group, so ``tune --config best_config.json`` searches the same space again."""
    out = tmp_path / "out"
    out.mkdir()
    settings = TuneSettings(
        agent="clamp-drive", out=str(out), population=2, iterations=2,
        overrides={"tune.space": {"ppo.learning_rate": "1e-4,5e-4"},
                   "tune.perturbation_interval": 2, "train.n_envs": 1},
        space_edits={"ppo.gamma": "0.9:0.95"})
    rows = [_row("x_00000", 1, 1.0, 0), _row("x_00000", 2, 2.0, 0),
            _row("x_00001", 1, 3.0, 0, lr=5e-4), _row("x_00001", 2, 4.0, 0, lr=5e-4)]
    for r in rows:
        r["ppo.gamma"] = r["sb3.gamma"] = 0.93
    (out / HISTORY_FILE).write_text("".join(json.dumps(r) + "\n" for r in rows))
    best, summary = collect(settings)
    assert best["searched"] == {"ppo.learning_rate": 5e-4, "ppo.gamma": 0.93}
    assert summary["space"] == {"ppo.learning_rate": "one of 0.0001, 0.0005",
                                "ppo.gamma": "uniform [0.9, 0.95]"}
    assert summary["population"] == 2 and summary["perturbation_interval"] == 2
    config = load_config(out / "best_config.json")
    assert config.ppo.learning_rate == 5e-4 and config.ppo.gamma == 0.93
    assert config.train.n_envs == 1
    assert json.loads(config.to_json())["tune"] == {
        "population": 2, "perturbation_interval": 2,
        "space": {"ppo.gamma": {"low": 0.9, "high": 0.95},
                  "ppo.learning_rate": {"choices": [1e-4, 5e-4]}}}
    assert "tune." not in best["train_command"]


def _row(tid: str, it: int, reward: float, session: int, src: str = "", src_it: int = 0,
         lr: float = 1e-4) -> dict[str, Any]:
    return {"trial_id": tid, "iteration": it, METRIC: reward, "session": session,
            "restored_from": src, "restored_iteration": src_it, "trial_index": int(tid[-1]),
            "ppo.learning_rate": lr, "sb3.learning_rate": lr, "success_rate": 0.5,
            "timesteps": it * 16}


def test_timelines_events_best() -> None:
    a, b = "x_00000", "x_00001"
    rows = [_row(a, 1, 1.0, 0), _row(a, 2, 2.0, 0), _row(b, 1, 5.0, 0), _row(b, 2, 6.0, 0),
            # b is better: a clones b at iteration 2 with a new learning rate ...
            _row(a, 3, 7.0, 1, b, 2, lr=5e-4), _row(b, 3, 6.5, 1, b, 2),
            # ... then a crashes and is retried from the same donor checkpoint: not a new clone
            _row(a, 3, 7.5, 2, b, 2, lr=5e-4), _row(a, 4, 9.0, 2, b, 2, lr=5e-4),
            _row(b, 4, 6.0, 2, b, 2)]
    tl = trial_timelines(rows, ["ppo.learning_rate"])
    assert [r["iteration"] for r in tl[a]] == [1, 2, 3, 4]
    assert tl[a][2][METRIC] == 7.5  # the retried iteration's row wins
    assert [r["segment"] for r in tl[a]] == [0, 0, 1, 1]
    events = perturbation_events(tl, ["ppo.learning_rate"])
    assert len(events) == 1
    assert events[0]["trial"] == a and events[0]["donor"] == b and events[0]["iteration"] == 2
    assert events[0]["old"] == {"ppo.learning_rate": 1e-4}
    assert events[0]["new"] == {"ppo.learning_rate": 5e-4}
    best = pick_best(tl, ["ppo.learning_rate"], period=2)
    assert best["trial"] == a and best["iterations"] == [3, 4]
    assert best["searched"] == {"ppo.learning_rate": 5e-4}
    assert math.isclose(best["mean_reward_per_episode"], 8.25)
