"""Evaluation spread over worker processes: the same rows whatever the split."""

from __future__ import annotations

import pytest

from piratenav.errors import InputError
from piratenav.rl.evaluate import chunks, default_workers, evaluate

TINY = {"max_episode_seconds": 0.3}


def test_one_or_two_workers_give_identical_rows() -> None:
    # sampled actions: the per-episode noise seed is what makes the split irrelevant
    one = evaluate("clamp-drive", episodes=3, seed=5, env_overrides=TINY, workers=1,
                   keep_rows=True)
    two = evaluate("clamp-drive", episodes=3, seed=5, env_overrides=TINY, workers=2,
                   keep_rows=True)
    assert [r["episode"] for r in two["rows"]] == [1, 2, 3]
    assert one["rows"] == two["rows"]
    assert len({r["episode_seed"] for r in one["rows"]}) == 3
    assert one["workers"] == 1 and two["workers"] == 2
    assert {k: v for k, v in one.items() if k not in ("wall_time", "workers")} == \
        {k: v for k, v in two.items() if k not in ("wall_time", "workers")}


def test_pieces_cover_every_episode_once() -> None:
    for episodes, workers in ((1, 1), (7, 2), (200, 2), (10, 16)):
        pieces = chunks(episodes, workers)
        covered = [k for start, count in pieces for k in range(start, start + count)]
        assert covered == list(range(episodes))
    assert default_workers(1) == 1 and default_workers(10_000) >= 1


def test_bad_worker_count_is_one_line() -> None:
    with pytest.raises(InputError, match="--workers"):
        evaluate("clamp-drive", episodes=2, workers=0)


def test_cli_eval_takes_workers() -> None:
    import json

    from tests.cli.helpers import run

    proc = run("eval", "clamp-drive", "--episodes", "2", "--workers", "2", "--seed", "5",
               "--set", "env.max_episode_seconds=0.3", "--json")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["episodes"] == 2 and result["workers"] == 2
