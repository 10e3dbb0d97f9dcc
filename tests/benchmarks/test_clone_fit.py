"""benchmarks/clone_fit.py: the offline fit of a demonstration folder's labels."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.benchmarks.loading import load_benchmark



@pytest.fixture(scope="module")
def clone_fit():
    return load_benchmark("clone_fit")


def write_demos(folder: Path, episodes: int = 6, steps: int = 40) -> None:
    """Episodes whose 10-wide labels are a known function of the state: the first six follow
    it linearly, the last four are its signs (a rotate map's switches)."""
    rng = np.random.default_rng(0)
    folder.mkdir()
    for i in range(episodes):
        state = rng.normal(size=(steps, 5)).astype(np.float32)
        goal = rng.normal(size=(steps, 1)).astype(np.float32)
        lin = np.tanh(state @ rng.normal(size=(5, 6)) * 0.3 + goal)
        sw = np.where(state[:, :4] >= 0.0, 1.0, -1.0)
        np.savez(folder / f"episode-{i:04d}.npz", obs_state=state, obs_goal=goal,
                 actions=np.concatenate([lin, sw], axis=1).astype(np.float32))


def test_reports_held_out_error_and_switch_agreement(tmp_path, clone_fit, capsys) -> None:
    write_demos(tmp_path / "demos")
    assert clone_fit.main(["--demos", str(tmp_path / "demos"), "--epochs", "40", "--lr", "3e-3",
                           "--holdout", "0.34", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["episodes"] == 6 and out["steps"] == 240 and out["held_out_episodes"] == 2
    # the switches are the signs of four inputs: a fitted MLP agrees far above chance (0.5)
    assert out["held_out"]["switch_sign_agreement"] > 0.8
    assert 0.0 <= out["held_out"]["continuous_mae"] < 0.5


def test_bad_input_is_one_line(tmp_path, clone_fit) -> None:
    with pytest.raises(SystemExit, match="--demos"):
        clone_fit.main(["--demos", str(tmp_path)])
    write_demos(tmp_path / "demos", episodes=2)
    with pytest.raises(SystemExit, match="--holdout"):
        clone_fit.main(["--demos", str(tmp_path / "demos"), "--holdout", "1.5"])
    with pytest.raises(SystemExit, match="--hidden"):
        clone_fit.main(["--demos", str(tmp_path / "demos"), "--hidden", "wide"])


def test_the_previous_action_joins_the_inputs(tmp_path, clone_fit) -> None:
    """``--previous-action``: each step's inputs end with the action executed one step before
    (zeros at an episode's start), the ``executed`` array where the folder has one."""
    write_demos(tmp_path / "demos", episodes=2, steps=5)
    x, y, ep = clone_fit.load(tmp_path / "demos")
    xp, yp, _ = clone_fit.load(tmp_path / "demos", previous=True)
    assert xp.shape == (10, x.shape[1] + 10)
    np.testing.assert_array_equal(xp[:, :x.shape[1]], x)
    np.testing.assert_array_equal(xp[0, x.shape[1]:], 0.0)
    np.testing.assert_array_equal(xp[1:5, x.shape[1]:], y[:4])
    np.testing.assert_array_equal(xp[5, x.shape[1]:], 0.0)  # the second episode starts afresh
