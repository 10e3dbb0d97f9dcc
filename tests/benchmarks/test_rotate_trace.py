"""benchmarks/rotate_trace.py on a tiny budget: a one-episode clone of the rotate expert, traced
for one short episode beside the expert's labels."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from piratenav.envs.rotate_expert import MOVES

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def _run(*args: str) -> str:
    proc = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


@pytest.mark.parametrize("space", ["moves", "6+2+2-mixed"])
def test_trace_prints_moves_labels_and_the_outcome(tmp_path: Path, space: str) -> None:
    """The recipe's ``moves`` space: the expert's move beside the policy's; a setpoint space:
    the label's switches beside the policy's."""
    demos, run = tmp_path / "demos", tmp_path / "run"
    common = ["--demos-dir", str(demos), "--run", str(run), "--workers", "1",
              "--set", f"env.action_space={space}"]
    _run(str(BENCH / "ship_policy.py"), "rotate", "demos", "--demo-episodes", "1", *common)
    # a short episode to trace (the demonstration needed the whole roll)
    _run(str(BENCH / "ship_policy.py"), "rotate", "train", "--timesteps", "0",
         "--set", "bc.epochs=1", "--set", "env.max_episode_seconds=1.0", *common)
    out = _run(str(BENCH / "rotate_trace.py"), "--policy", str(run), "--episodes", "1",
               "--every", "5").splitlines()
    assert out[0].startswith("episode 0:")
    assert out[1].split()[:2] == ["0", "centre"]
    if space == "moves":
        chosen = out[1].split("policy ", 1)[1][:13].strip()
        assert chosen in MOVES
    else:
        assert "label ----" in out[1]
    assert out[-1].startswith("end: success")
