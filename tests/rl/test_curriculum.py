"""``train --init-from`` (carried weights) and ``train --curriculum`` (piratenav.rl.curriculum)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from piratenav.cli import main
from piratenav.errors import InputError
from piratenav.rl import train as train_module
from piratenav.rl.config import make_config
from piratenav.rl.curriculum import (
    Curriculum,
    load_curriculum,
    named_curricula,
    run_curriculum,
    step_config,
)
from piratenav.rl.train import train

#: Tiny clamp-drive runs (as tests/rl/test_train.py's): one 64-step rollout per iteration.
TINY = {"env.segment_length": [6, 6], "env.max_episode_seconds": 4.0, "ppo.n_steps": 64,
        "ppo.batch_size": 32, "ppo.n_epochs": 1, "train.n_envs": 1, "train.timesteps": 64,
        "train.checkpoint_every": 64}


def _policy(path: Path) -> dict[str, torch.Tensor]:
    from stable_baselines3.common.save_util import load_from_zip_file

    return load_from_zip_file(path)[1]["policy"]


def test_init_from_carries_weights_and_normalisation(tmp_path: Path) -> None:
    donor = train(make_config("clamp-drive", TINY), tmp_path / "donor", progress=False)
    fresh = train(make_config("clamp-drive", {**TINY, "train.seed": 1, "train.timesteps": 0}),
                  tmp_path / "fresh", progress=False)
    carried = train(make_config("clamp-drive", {**TINY, "train.seed": 1, "train.timesteps": 0,
                                                "train.init_from": str(donor.run_dir)}),
                    tmp_path / "carried", progress=False)
    a, b, c = (_policy(r.run_dir / "model.zip") for r in (donor, fresh, carried))
    assert a.keys() == c.keys()
    assert all(torch.equal(a[k], c[k]) for k in a)
    assert not all(torch.equal(a[k], b[k]) for k in a)  # seed 1 alone starts elsewhere
    import pickle

    with open(donor.run_dir / "vecnormalize.pkl", "rb") as fh:
        d = pickle.load(fh)
    with open(carried.run_dir / "vecnormalize.pkl", "rb") as fh:
        e = pickle.load(fh)
    assert d.ret_rms.count > 1 and e.ret_rms.count == d.ret_rms.count
    # a model.zip works as well as its run directory
    again = train(make_config("clamp-drive", {**TINY, "train.seed": 2, "train.timesteps": 0,
                                              "train.init_from": str(donor.run_dir / "model.zip")}),
                  tmp_path / "again", progress=False)
    f = _policy(again.run_dir / "model.zip")
    assert all(torch.equal(a[k], f[k]) for k in a)


def test_init_from_refuses_another_space(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                         ) -> None:
    donor = train(make_config("clamp-drive", {**TINY, "train.timesteps": 0}), tmp_path / "donor",
                  progress=False)
    code = main(["train", "clamp-drive", "--set", "env.action_space=9", "--set",
                 "ppo.n_steps=64", "--set", "ppo.batch_size=32", "--envs", "1",
                 "--timesteps", "0", "--init-from", str(donor.run_dir),
                 "--out", str(tmp_path / "b"), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith("piratenav: error: --init-from:") and "observation space" in err
    assert "(47,)" in err and "(44,)" in err  # previous_action: 12 vs 9 components
    with pytest.raises(InputError, match="no such run or model"):
        train(make_config("clamp-drive", {**TINY, "train.init_from": str(tmp_path / "nope")}),
              tmp_path / "c", progress=False)


def _two_steps(tmp_path: Path) -> Path:
    # step "easy" promotes as soon as one episode of a window of one succeeds; "long" runs
    # its whole budget (no rate of 1.0 over 1000 episodes in 256 steps)
    spec = {"agent": "clamp-drive", "steps": [
        {"name": "easy", "env": {"max_episode_seconds": 3.0}, "success_rate": 0.01, "window": 1,
         "timesteps": 640},
        {"name": "long", "env": {}, "success_rate": 1.0, "window": 1000, "timesteps": 256}]}
    path = tmp_path / "c.json"
    path.write_text(json.dumps(spec), encoding="utf-8")
    return path


def test_curriculum_promotes_carries_and_resumes(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    curriculum = load_curriculum(_two_steps(tmp_path))
    base = make_config("clamp-drive", TINY)
    out = tmp_path / "run"
    real = train_module.save_checkpoint
    seen: list[int] = []

    def killed(run_dir: Path, model, *args, **kwargs):  # type: ignore[no-untyped-def]
        path = real(run_dir, model, *args, **kwargs)
        if Path(run_dir).name == "01-long":
            seen.append(int(model.num_timesteps))
            if len(seen) == 2:
                raise KeyboardInterrupt  # killed in the middle of the second step
        return path

    monkeypatch.setattr(train_module, "save_checkpoint", killed)
    with pytest.raises(KeyboardInterrupt):
        run_curriculum(base, curriculum, out, progress=False)
    monkeypatch.setattr(train_module, "save_checkpoint", real)
    first = json.loads((out / "steps" / "00-easy" / "summary.json").read_text())
    assert first["stopped_early"] and first["timesteps"] < 640  # promoted before its cap
    assert not (out / "steps" / "01-long" / "summary.json").exists()
    # the second step started from the first step's weights
    step = json.loads((out / "steps" / "01-long" / "config.json").read_text())
    assert step["train"]["init_from"] == str(out / "steps" / "00-easy")
    assert step["env"]["max_episode_seconds"] == 4.0 and step["train"]["timesteps"] == 256

    assert main(["train", "--resume", str(out), "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [s["step"] for s in summary["steps"]] == ["easy", "long"]
    assert [s["promoted"] for s in summary["steps"]] == [True, False]
    long = json.loads((out / "steps" / "01-long" / "summary.json").read_text())
    assert long["sessions"] == 2 and long["timesteps"] == 256  # continued in its step
    again = json.loads((out / "steps" / "00-easy" / "summary.json").read_text())
    assert again == first  # the finished step was not retrained
    assert (out / "model.zip").read_bytes() == (out / "steps" / "01-long" / "model.zip").read_bytes()


def test_named_curricula_are_valid() -> None:
    assert {"enter-turn", "back-turn"} <= set(named_curricula())
    for name in ("enter-turn", "back-turn"):
        c = load_curriculum(name)
        assert c.agent == name and len(c.steps) >= 3
        base = make_config(name)
        configs = [step_config(base, c, i, None) for i in range(len(c.steps))]
        assert all(cfg.train.timesteps == s.timesteps for cfg, s in zip(configs, c.steps))
    stages = [s.env.get("curriculum") for s in load_curriculum("enter-turn").steps]
    assert stages == ["facing", "between", "far", "none"]


@pytest.mark.parametrize("steps, where", [
    ([{"name": "a", "env": {}}], "steps.0.timesteps"),
    ([{"name": "a", "timesteps": 10, "success_rate": 2}], "steps.0.success_rate"),
    ([], "steps"),
    ([{"name": "a", "timesteps": 10}, {"name": "a", "timesteps": 10}], "steps"),
    ([{"name": "a", "timesteps": 10, "env": {"bogus": 1}}], "steps.0 (a): env.bogus"),
])
def test_bad_curriculum_is_one_line(steps: list[dict[str, object]], where: str, tmp_path: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"steps": steps}), encoding="utf-8")
    code = main(["train", "clamp-drive", "--curriculum", str(path), "--out",
                 str(tmp_path / "run"), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith("piratenav: error: --curriculum:") and where in err, err
    assert not (tmp_path / "run" / "steps").exists()


def test_curriculum_for_another_agent(tmp_path: Path) -> None:
    c = Curriculum(agent="back-turn", steps=[{"name": "a", "timesteps": 10}])
    with pytest.raises(InputError, match="is for back-turn"):
        run_curriculum(make_config("clamp-drive", TINY), c, tmp_path / "r", progress=False)
