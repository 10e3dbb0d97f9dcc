"""GAE λ above 1 (Table 6.1's 1.1 and 1.14): ``piratenav train`` and a tuning trial give SB3 the
same λ for the same config — min(λ, 1), decided by one function — log one line when it clips,
and record the configured and the effective λ."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from piratenav.rl.config import gae_lambda_report, make_config, sb3_gae_lambda
from piratenav.rl.train import hyperparameters, train
from piratenav.rl.tune.trial import build_model
from piratenav.rl.tune.settings import trial_run_config

#: A tiny back-turn run: one env, 8-step rollouts, no steps trained.
TINY = {"ppo.n_steps": 8, "ppo.batch_size": 8, "ppo.n_epochs": 1, "train.n_envs": 1,
        "train.timesteps": 0, "env.max_episode_seconds": 0.5}


def test_the_rule() -> None:
    assert sb3_gae_lambda(1.14) == 1.0 and sb3_gae_lambda(1.0) == 1.0
    assert sb3_gae_lambda(0.95) == 0.95
    tuned = make_config("enter-turn", {"hparams": "tuned"})
    assert tuned.ppo.gae_lambda == 1.1  # Table 6.1, kept as configured
    assert gae_lambda_report(tuned) == {"configured": 1.1, "sb3": 1.0}
    assert hyperparameters(tuned)["gae_lambda"] == 1.0


def test_train_and_a_trial_give_sb3_the_same_lambda(tmp_path: Path,
                                                    caplog: pytest.LogCaptureFixture) -> None:
    from stable_baselines3 import PPO

    config = make_config("back-turn", {**TINY, "hparams": "tuned"})
    assert config.ppo.gae_lambda == 1.14
    with caplog.at_level(logging.WARNING, logger="piratenav.rl"):
        result = train(config, tmp_path / "run", progress=False)
    clipped = [r for r in caplog.records if "gae_lambda" in r.getMessage()]
    assert len(clipped) == 1 and "1.14" in clipped[0].getMessage()
    trained = PPO.load(str(tmp_path / "run" / "model.zip"), device="cpu")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["gae_lambda"] == result.summary["gae_lambda"] == {"configured": 1.14,
                                                                     "sb3": 1.0}

    # a tuning trial that searched λ = 1.14 on the same config
    trial = trial_run_config("back-turn", {**TINY, "hparams": "tuned"},
                             {"ppo.gae_lambda": 1.14}, config.train.seed)
    assert trial == config
    model, venv, _ = build_model(trial)
    try:
        assert model.gae_lambda == trained.gae_lambda == 1.0
    finally:
        venv.close()

    # λ within [0, 1] goes through unchanged, without a log line
    caplog.clear()
    below = trial_run_config("back-turn", TINY, {"ppo.gae_lambda": 0.9}, 0)
    with caplog.at_level(logging.WARNING, logger="piratenav.rl"):
        model, venv, _ = build_model(below)
    venv.close()
    assert model.gae_lambda == 0.9 and not caplog.records
