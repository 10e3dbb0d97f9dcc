"""benchmarks/rotate_trace.py on a tiny budget: a one-episode clone of the rotate expert, traced
for one short episode beside the expert's labels."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def _run(*args: str) -> str:
    proc = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_trace_prints_moves_labels_and_the_outcome(tmp_path: Path) -> None:
    demos, run = tmp_path / "demos", tmp_path / "run"
    common = ["--demos-dir", str(demos), "--run", str(run), "--workers", "1",
              "--set", "env.max_episode_seconds=1.0"]
    _run(str(BENCH / "ship_policy.py"), "rotate", "demos", "--demo-episodes", "1", *common)
    _run(str(BENCH / "ship_policy.py"), "rotate", "train", "--timesteps", "0",
         "--set", "bc.epochs=1", *common)
    out = _run(str(BENCH / "rotate_trace.py"), "--policy", str(run), "--episodes", "1",
               "--every", "5").splitlines()
    assert out[0].startswith("episode 0:")
    assert out[1].split()[:2] == ["0", "centre"] and "label ----" in out[1]
    assert out[-1].startswith("end: success")
