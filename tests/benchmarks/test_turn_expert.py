"""benchmarks/turn_expert.py: the per-step expert alone on the evaluation seeds."""

from __future__ import annotations

import json

import pytest

from tests.benchmarks.loading import load_benchmark


@pytest.fixture(scope="module")
def turn_expert():
    return load_benchmark("turn_expert")


def test_the_rotate_expert_with_its_memory_and_env_options(turn_expert, capsys) -> None:
    assert turn_expert.main(["--agent", "rotate", "--episodes", "1", "--seed", "2",
                             "--set", "env.action_space=6+2+2-mixed",
                             "--set", "env.observe_previous_action=true", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["memory"] == "observed" and out["env"]["action_space"] == "6+2+2-mixed"
    assert out["episodes"] == 1 and out["success_rate"] in (0.0, 1.0)


@pytest.mark.parametrize("argv, field", [
    (["--agent", "rotate", "--set", "env.bogus=1"], "bogus"),
    (["--agent", "rotate", "--set", "action_space=6"], "--set"),
    (["--agent", "back-turn", "--memory", "own"], "--memory"),
])
def test_bad_input_is_one_line(turn_expert, capsys, argv: list[str], field: str) -> None:
    assert turn_expert.main(argv + ["--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0]
