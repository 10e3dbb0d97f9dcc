"""``train --demos``: behaviour cloning on SB3's policy before PPO (piratenav.rl.bc)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from piratenav.cli import main
from piratenav.errors import InputError
from piratenav.rl.bc import discounted_returns
from piratenav.rl.config import make_config
from piratenav.rl.demos import load_demos, record_demos
from piratenav.rl.train import train

#: A tiny clamp-drive run on the demonstrations' env (short segments the operator finishes).
TINY = {"env.segment_length": [6, 6], "env.max_episode_seconds": 8.0, "ppo.n_steps": 64,
        "ppo.batch_size": 32, "ppo.n_epochs": 1, "train.n_envs": 1, "train.timesteps": 0,
        "bc.epochs": 15, "bc.batch_size": 64, "bc.learning_rate": 1e-3}


@pytest.fixture(scope="module")
def demos(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demos")
    record_demos("clamp-drive", 2, out, seed=1,
                 env_overrides={"segment_length": [6, 6], "max_episode_seconds": 8.0})
    return out


def _mean_action_error(model_zip: Path, demos: Path) -> float:
    from stable_baselines3 import PPO

    model = PPO.load(model_zip, device="cpu")
    _, episodes = load_demos(demos, "clamp-drive")
    errors = []
    for ep in episodes:
        obs = {k.removeprefix("obs_"): v for k, v in ep.items() if k.startswith("obs_")}
        mean, _ = model.predict(obs, deterministic=True)
        errors.append(np.mean((mean - ep["actions"]) ** 2))
    return float(np.mean(errors))


def test_cloning_moves_the_mean_action_to_the_operator(demos: Path, tmp_path: Path) -> None:
    before = train(make_config("clamp-drive", TINY), tmp_path / "before", progress=False)
    assert main(["train", "clamp-drive", "--demos", str(demos), "--timesteps", "0", "--envs", "1",
                 *sum((["--set", f"{k}={v}".replace(" ", "")] for k, v in TINY.items()
                       if k not in ("train.timesteps", "train.n_envs")), []),
                 "--out", str(tmp_path / "after"), "--no-progress"]) == 0
    e0 = _mean_action_error(before.run_dir / "model.zip", demos)
    e1 = _mean_action_error(tmp_path / "after" / "model.zip", demos)
    assert e1 < 0.5 * e0, (e0, e1)
    # seeded: the same demonstrations and seed give the same weights
    again = train(make_config("clamp-drive", {**TINY, "train.demos": str(demos)}),
                  tmp_path / "again", progress=False)
    from stable_baselines3.common.save_util import load_from_zip_file

    a = load_from_zip_file(tmp_path / "after" / "model.zip")[1]["policy"]
    b = load_from_zip_file(again.run_dir / "model.zip")[1]["policy"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    # the log std is left for PPO to explore with
    assert torch.equal(a["log_std"], torch.zeros_like(a["log_std"]))


def test_cloning_then_ppo_runs(demos: Path, tmp_path: Path) -> None:
    result = train(make_config("clamp-drive", {**TINY, "train.demos": str(demos),
                                               "train.timesteps": 64, "bc.epochs": 1}),
                   tmp_path / "run", progress=False)
    assert result.timesteps == 64 and (tmp_path / "run" / "model.zip").is_file()


def test_cloning_refuses_other_demonstrations(demos: Path, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="env.action_space=12, this run has 9"):
        train(make_config("clamp-drive", {**TINY, "env.action_space": 9,
                                          "train.demos": str(demos)}), tmp_path / "a",
              progress=False)
    with pytest.raises(InputError, match="not lstm"):
        train(make_config("clamp-drive", {**TINY, "policy.model": "lstm",
                                          "train.demos": str(demos)}), tmp_path / "b",
              progress=False)
    with pytest.raises(InputError, match="holds no manifest.json"):
        train(make_config("clamp-drive", {**TINY, "train.demos": str(tmp_path)}), tmp_path / "c",
              progress=False)


def test_discounted_returns() -> None:
    np.testing.assert_allclose(discounted_returns(np.array([1.0, 0.0, 2.0]), 0.5),
                               [1.5, 1.0, 2.0])


def test_critic_warmup_moves_only_the_value_function(demos: Path, tmp_path: Path) -> None:
    from stable_baselines3.common.save_util import load_from_zip_file

    from piratenav.rl.train import critic_parameters

    start = train(make_config("clamp-drive", {**TINY, "train.demos": str(demos), "bc.epochs": 1}),
                  tmp_path / "start", progress=False)
    warm = train(make_config("clamp-drive", {**TINY, "train.init_from": str(start.run_dir),
                                             "train.timesteps": 128, "train.critic_warmup": 128}),
                 tmp_path / "warm", progress=False)
    a = load_from_zip_file(start.run_dir / "model.zip")[1]["policy"]
    b = load_from_zip_file(warm.run_dir / "model.zip")[1]["policy"]
    from stable_baselines3 import PPO

    critic = critic_parameters(PPO.load(warm.run_dir / "model.zip", device="cpu").policy)
    assert critic and "log_std" not in critic and not any(k.startswith("action_net") for k in critic)
    assert all(torch.equal(a[k], b[k]) for k in a if k not in critic)
    assert any(not torch.equal(a[k], b[k]) for k in critic)
