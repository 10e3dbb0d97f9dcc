"""The soak (benchmarks/soak.py): its JSON object, per-episode seeds, and that each check can
see the failure it counts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from piratenav.pipes.presets import preset
from piratenav.sim.world import build_world
from tests.benchmarks.loading import load_benchmark

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "soak.py"


@pytest.fixture(scope="module")
def soak():
    return load_benchmark("soak")


def test_four_episodes_one_json_object() -> None:
    proc = subprocess.run([sys.executable, str(SCRIPT), "--episodes", "4", "--workers", "1",
                           "--seed", "3", "--json"], capture_output=True, text=True, timeout=300)
    assert proc.returncode in (0, 1), proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["episodes"] == 4 and out["networks"] == 4 and out["seed"] == 3
    assert sorted(out["per_kind"]) == sorted(f"env:{a}" for a in
                                             ("clamp-drive", "enter-turn", "back-turn", "rotate"))
    assert all(c["episodes"] == 1 and c["steps"] > 0 for c in out["per_kind"].values())
    assert set(out["totals"]) == {"exceptions", "non_finite", "mujoco_warnings", "escapes"}
    assert (proc.returncode == 1) == bool(out["failures"])


def test_a_scripted_episode_replays_exactly(soak) -> None:
    first = soak.run_episode(3, 4)
    again = soak.run_episode(3, 4)
    assert first["kind"] == "scripted" and first["exception"] is None and first["steps"] > 0
    assert first["seed"] == (3 << 32) | 4
    drop = {"wall"}
    assert {k: v for k, v in first.items() if k not in drop} == \
        {k: v for k, v in again.items() if k not in drop}


def test_checks_see_an_escape_and_a_non_finite_state(soak) -> None:
    world = build_world(preset("straight"))
    checks = soak._Checks()
    checks.world(world)
    assert not checks.escapes and not checks.non_finite
    world.data.qpos[2] += 0.3  # the free root joint: the whole robot out through the wall
    mujoco.mj_forward(world.model, world.data)
    checks.world(world)
    assert checks.escapes and not checks.left_open_port
    world.data.qvel[0] = np.nan
    checks.world(world)
    checks.values("reward", float("nan"))
    assert checks.non_finite == ["non-finite qpos/qvel", "non-finite reward"]
