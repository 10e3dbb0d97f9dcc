"""The task-baselines benchmark runs end to end on one episode and writes its table."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.benchmarks.loading import load_benchmark



@pytest.fixture(scope="module")
def bench():
    return load_benchmark("task_baselines")


def test_runs_with_one_episode(bench, tmp_path: Path, capsys) -> None:
    out = tmp_path / "tb"
    assert bench.main(["--episodes", "1", "--screen", "1", "--agents", "clamp-drive,rotate",
                       "--json", "--out", str(out)]) == 0
    doc = json.loads(out.with_suffix(".json").read_text())
    assert json.loads(capsys.readouterr().out) == doc
    clamp = doc["tasks"]["clamp-drive"]["baselines"]
    # the shipped clamp drive is the learned row
    assert list(clamp) == ["random", "constant", "scripted", "learned (mean)",
                           "learned (sampled)"]
    # rotate ships too (its policy judged in its own env)
    assert list(doc["tasks"]["rotate"]["baselines"]) == ["random", "constant", "scripted",
                                                         "learned (mean)", "learned (sampled)"]
    for b in clamp.values():
        assert b["episodes"] == 1 and 0.0 <= b["held"] <= b["thesis"] <= 1.0
    assert clamp["constant"]["action"] in clamp["constant"]["screened"]
    md = out.with_suffix(".md").read_text()
    assert "## rotate (`piratenav/Rotate-v0`)" in md and "learned (sampled)" in md


def test_bad_policy_argument_is_one_line(bench, capsys) -> None:
    assert bench.main(["--policy", "spin=x.zip"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "--policy" in err and err.count("\n") == 1


def test_constants_fit_every_action_space(bench) -> None:
    from piratenav.envs import ENVS

    for cls in ENVS.values():
        env = cls()
        for name, action in bench.constants(env).items():
            assert env.action_space.contains(action), name


def test_the_rotate_moves_constants_are_each_move_always(bench) -> None:
    from piratenav.envs.rotate import RotateEnv
    from piratenav.envs.rotate_expert import MOVES

    env = RotateEnv(action_space="moves")
    consts = bench.constants(env)
    assert len(consts) == len(MOVES)
    for move, (name, action) in zip(MOVES, consts.items()):
        assert env.action_space.contains(action) and name == f"always {move}"
        assert MOVES[int(np.argmax(action))] == move
