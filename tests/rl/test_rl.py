"""piratenav.rl: configs, seeds, training of every policy model, kill + resume, eval, plot, CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from piratenav.cli import main
from piratenav.errors import InputError
from piratenav.rl.config import TABLE_6_1, make_config
from piratenav.rl.envs import eval_seed, is_eval_seed, train_seed
from piratenav.rl.metrics import moving_average, read_episodes, windowed_rate

#: A tiny, quick clamp-drive run: short segments, short episodes, small rollouts.
TINY = {"env.segment_length": [6, 6], "env.max_episode_seconds": 4.0, "ppo.n_steps": 64,
        "ppo.batch_size": 32, "ppo.n_epochs": 1, "train.n_envs": 1, "train.timesteps": 128,
        "train.checkpoint_every": 64}
TINY_FLAGS = [f"--set={k}={json.dumps(v) if isinstance(v, list) else v}" for k, v in TINY.items()
              if k not in ("train.n_envs", "train.timesteps")]


def _train(tmp: Path, **over: Any) -> Path:
    from piratenav.rl.train import train

    config = make_config("clamp-drive", {**TINY, **over})
    train(config, tmp, progress=False)
    return tmp


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _train(tmp_path_factory.mktemp("run") / "old")


# ---- config ------------------------------------------------------------------------------------
def test_defaults_follow_table_6_1() -> None:
    for agent in ("clamp-drive", "enter-turn", "back-turn", "rotate"):
        for column in ("previous", "tuned"):
            ppo = make_config(agent, {"hparams": column}).ppo
            for key, value in TABLE_6_1[column][agent].items():
                assert getattr(ppo, key) == value
    assert make_config("enter-turn").ppo.learning_rate == 1e-5
    assert make_config("enter-turn").policy.model == "new-cnn"
    assert make_config("back-turn", {"hparams": "previous"}).ppo.gamma == 0.99


def test_dotted_overrides_and_errors() -> None:
    c = make_config("clamp-drive", {"ppo.learning_rate": 3e-4, "env.action_space": "9",
                                    "policy.model": "lstm", "train.seed": 7})
    assert c.ppo.learning_rate == 3e-4 and c.env["action_space"] == "9"
    assert c.flat()["policy.model"] == "lstm" and c.flat()["train.seed"] == 7
    again = make_config("clamp-drive", {"ppo.n_epochs": 3}, base=c)
    assert again.ppo.learning_rate == 3e-4 and again.ppo.n_epochs == 3
    for bad, field in ([{"ppo.lr": 1}, "ppo.lr"], [{"ppo.gamma": 2}, "ppo.gamma"],
                       [{"env.bogus": 1}, "env.bogus"], [{"nonsense": 1}, "nonsense"],
                       [{"policy.model": "mlp"}, "policy.model"], [{"hparams": "x"}, "hparams"],
                       [{"ppo.batch_size": 4096, "ppo.n_steps": 64}, "ppo.batch_size"]):
        with pytest.raises(InputError) as err:
            make_config("clamp-drive", bad)
        assert err.value.field == field


# ---- seeds -------------------------------------------------------------------------------------
def test_train_and_eval_seed_spaces_are_disjoint() -> None:
    train = {train_seed(s, r, i, k) for s in (0, 1, 2**31 - 1) for r in (0, 1, 5) for i in (0, 1, 63)
             for k in (0, 1, 2, 10**6, 2**32 - 1)}
    evals = {eval_seed(s, k) for s in (0, 1, 2**31 - 1, 10**9) for k in (0, 1, 199, 2**32 - 1)}
    assert len(train) == 3 * 3 * 3 * 5 and len(evals) == 4 * 4  # injective
    assert not train & evals
    assert all(not is_eval_seed(t) for t in train) and all(is_eval_seed(e) for e in evals)
    with pytest.raises(ValueError):
        train_seed(0, 0, 64, 0)


def test_filters() -> None:
    assert moving_average([0, 2, 4, 6], 2).tolist() == [0, 1, 3, 5]
    assert windowed_rate([True, False, True, True], 2).tolist() == [1, 0.5, 0.5, 1]


# ---- training ----------------------------------------------------------------------------------
def test_train_old_cnn(tiny_run: Path) -> None:
    assert (tiny_run / "model.zip").is_file() and (tiny_run / "config.json").is_file()
    latest = json.loads((tiny_run / "checkpoints" / "latest.json").read_text())
    assert latest["timesteps"] == 128
    assert (tiny_run / "checkpoints" / latest["dir"] / "vecnormalize.pkl").is_file()
    assert (tiny_run / "logs" / "session-0" / "progress.csv").is_file()
    assert any(p.name.startswith("events.out.tfevents") for p in (tiny_run / "logs" / "session-0").iterdir())
    rows = read_episodes(tiny_run / "episodes.csv")
    assert rows and all(not is_eval_seed(r["episode_seed"]) for r in rows)


@pytest.mark.parametrize("model", ["new-cnn", "lstm"])
def test_train_other_models(tmp_path: Path, model: str) -> None:
    run = _train(tmp_path / model, **{"policy.model": model})
    summary = json.loads((run / "summary.json").read_text())
    assert summary["timesteps"] == 128
    saved = json.loads((run / "config.json").read_text())
    assert saved["policy"]["model"] == model


def test_kill_and_resume(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "piratenav.cli", "train", "clamp-drive", "--envs", "2",
           "--timesteps", "100000", "--out", str(out), "--no-progress", *TINY_FLAGS]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    latest = out / "checkpoints" / "latest.json"
    deadline = time.monotonic() + 240  # generous: a loaded CI machine, torch and numba imports
    try:
        while not latest.exists():
            assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
            assert time.monotonic() < deadline, "no checkpoint within 240 s"
            time.sleep(0.2)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    killed_at = json.loads(latest.read_text())["timesteps"]
    assert killed_at >= 64
    total = killed_at + 128
    r = subprocess.run([sys.executable, "-m", "piratenav.cli", "train", "--resume", str(out),
                        "--timesteps", str(total), "--no-progress"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["timesteps"] == total and summary["sessions"] == 2
    lines = (out / "logs" / "session-1" / "progress.csv").read_text().splitlines()
    first = dict(zip(lines[0].split(","), lines[1].split(",")))
    assert int(first["time/total_timesteps"]) > killed_at  # the step count continued
    rows = read_episodes(out / "episodes.csv")
    steps = [row["timestep"] for row in rows]
    assert steps == sorted(steps) and [row["episode"] for row in rows] == list(range(1, len(rows) + 1))
    assert len({row["episode_seed"] for row in rows}) == len(rows)  # no episode seed reused
    assert not list((out / "checkpoints").glob(".tmp-*"))


# ---- evaluation, plots -------------------------------------------------------------------------
def test_eval_shipped_policy_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "clamp-drive", "--episodes", "2", "--seed", "3", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("success_rate", "wrong_target_rate", "mean_reward", "mean_distance", "episodes"):
        assert key in result
    assert result["episodes"] == 2 and result["seed"] == 3


def test_eval_run_dir(tiny_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "clamp-drive", "--policy", str(tiny_run), "--episodes", "2", "--json",
                 "--set", "env.max_episode_seconds=2"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["episodes"] == 2 and 0.0 <= result["success_rate"] <= 1.0


def test_plot(tiny_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(tiny_run)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {Path(p).name for p in out["plots"]} == {"reward.png", "success.png", "distance.png"}
    assert all(Path(p).stat().st_size > 5000 for p in out["plots"])


@pytest.mark.parametrize("agent", ["clamp-drive", "back-turn", "enter-turn"])
def test_shipped_card(agent: str) -> None:
    from piratenav.policies import card, shipped_policy

    assert shipped_policy(agent).stat().st_size < 5 * 2**20
    c = card(agent)
    for key in ("config", "timesteps", "wall_time", "machine", "seed", "eval_mean",
                "eval_sampled", "baselines", "deploy"):
        assert key in c
    assert c["eval_mean"]["episodes"] >= 200 and c["eval_mean"]["deterministic"]
    assert c["eval_sampled"]["episodes"] >= 200 and not c["eval_sampled"]["deterministic"]


# ---- bad input: one line on stderr, exit 2 -----------------------------------------------------
@pytest.mark.parametrize("args", [
    ["train", "walk"],
    ["train", "clamp-drive", "--set", "ppo.lr=1"],
    ["train", "clamp-drive", "--set", "noequals"],
    ["train", "clamp-drive", "--set", "env.action_space=7"],
    ["train", "clamp-drive", "--timesteps", "-1"],  # 0 is valid: only the starting model
    ["train", "--resume", "/nonexistent/run"],
    ["train"],
    ["eval", "clamp-drive", "--policy", "/nonexistent/model.zip"],
    ["eval", "clamp-drive", "--episodes", "-1"],
    ["eval", "rotate", "--set", "env.observe_move_state=maybe"],
    ["eval", "clamp-drive", "--set", "ppo.gamma=0.5"],
    ["plot", "/nonexistent/run"],
])
def test_bad_input_one_line(args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    try:
        code = main(args)
    except SystemExit as exc:  # argparse
        code = int(exc.code or 0)
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "error" in err, err
