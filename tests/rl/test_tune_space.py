"""The PBT search space and a run's settings (piratenav.rl.tune.space, .settings): Table 5.1,
the λ clip, ``--set tune.space.*`` / ``--space`` edits and their error lines."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from piratenav.errors import InputError
from piratenav.rl.config import make_config
from piratenav.rl.train import hyperparameters
from piratenav.rl.tune import (
    TABLE_5_1,
    ClipToSpace,
    SearchParam,
    TuneSettings,
    sb3_value,
    search_space,
    trial_run_config,
)


def test_table_5_1_and_lambda_clip() -> None:
    assert TABLE_5_1["ppo.learning_rate"].choices == (5e-6, 1e-5, 5e-5, 1e-4, 5e-4, 1e-3)
    assert (TABLE_5_1["ppo.gamma"].low, TABLE_5_1["ppo.gamma"].high) == (0.7, 0.9997)
    assert (TABLE_5_1["ppo.gae_lambda"].low, TABLE_5_1["ppo.gae_lambda"].high) == (0.7, 1.2)
    assert (TABLE_5_1["ppo.clip_range"].low, TABLE_5_1["ppo.clip_range"].high) == (0.1, 0.3)
    assert (TABLE_5_1["ppo.ent_coef"].low, TABLE_5_1["ppo.ent_coef"].high) == (0.001, 0.02)
    assert sb3_value("ppo.gae_lambda", 1.14) == 1.0 and sb3_value("ppo.gae_lambda", 0.9) == 0.9
    assert sb3_value("ppo.gamma", 0.95) == 0.95
    # the trial's config keeps the searched λ; the trainer clips it as piratenav train does
    cfg = trial_run_config("clamp-drive", {}, {"ppo.gae_lambda": 1.2, "ppo.gamma": 0.8}, 7)
    assert cfg.ppo.gae_lambda == 1.2 and cfg.ppo.gamma == 0.8 and cfg.train.seed == 7
    assert hyperparameters(cfg)["gae_lambda"] == 1.0


def test_space_edits_and_clipping() -> None:
    space = search_space("clamp-drive", {"ppo.gamma": "0.8:0.99", "ppo.ent_coef": "off",
                                         "ppo.learning_rate": "1e-4,3e-4", "ppo.vf_coef": "0.3:1"})
    assert "ppo.ent_coef" not in space and space["ppo.gamma"].high == 0.99
    assert space["ppo.learning_rate"].choices == (1e-4, 3e-4) and "ppo.vf_coef" in space
    clip = ClipToSpace(space)
    out = clip({"ppo.gamma": 0.99 * 1.2, "ppo.vf_coef": 0.1, "ppo.learning_rate": 2.9e-4, "x": 5})
    assert out == {"ppo.gamma": 0.99, "ppo.vf_coef": 0.3, "ppo.learning_rate": 3e-4, "x": 5}
    for bad in ({"ppo.gamma": "0.5:1.5"}, {"ppo.gamma": "abc"}, {"ppo.gamma": "0.9:0.8"},
                {"env.max_episode_seconds": "1:2"}, {"ppo.nope": "1:2"}):
        with pytest.raises(InputError) as err:
            search_space("clamp-drive", bad)
        assert err.value.field == "--space"
    with pytest.raises(ValueError):
        SearchParam(choices=())


def test_tune_uses_the_config_space(tmp_path: Path) -> None:
    """The searched space is the config's ``tune`` group: a ``--config`` file's, with ``--set
    tune.*`` keys and then ``--space`` edits on top; population and perturbation interval
    default to the group's."""
    file_config = make_config("clamp-drive", {"tune.space": {
        "ppo.gamma": "0.8:0.95", "ppo.learning_rate": "1e-5,1e-4", "ppo.ent_coef": "0.005:0.01"},
        "tune.population": 5, "tune.perturbation_interval": 7, "ppo.n_steps": 256})
    settings = TuneSettings(
        agent="clamp-drive", out=str(tmp_path / "t"), config=file_config.model_dump(mode="json"),
        overrides={"tune.space.ppo.clip_range": "0.15:0.2", "train.n_envs": 1},
        space_edits={"ppo.ent_coef": "off", "ppo.gamma": "0.85:0.9"})
    space = settings.space()
    assert list(space) == ["ppo.gamma", "ppo.learning_rate", "ppo.clip_range"]
    assert (space["ppo.gamma"].low, space["ppo.gamma"].high) == (0.85, 0.9)
    assert space["ppo.learning_rate"].choices == (1e-5, 1e-4)
    assert (space["ppo.clip_range"].low, space["ppo.clip_range"].high) == (0.15, 0.2)
    resolved = settings.resolved()
    assert (resolved.population, resolved.perturbation_interval) == (5, 7)
    resolved.check()
    assert replace(settings, population=3).resolved().population == 3
    run = settings.search_config()
    assert run.ppo.n_steps == 256 and run.train.n_envs == 1
    assert run.tune.space["ppo.gamma"] == SearchParam(low=0.85, high=0.9)
    assert space == run.tune.space
    # the trials start from the same base config
    trial = trial_run_config("clamp-drive", settings.overrides, {"ppo.gamma": 0.87}, 3,
                             base=settings.config)
    assert trial.ppo.n_steps == 256 and trial.ppo.gamma == 0.87 and trial.train.seed == 3
    # the agent's defaults: Table 5.1 and 12 / 50
    plain = TuneSettings(agent="clamp-drive").resolved()
    assert (plain.population, plain.perturbation_interval) == (12, 50)
    assert plain.space() == TABLE_5_1
    # every value is checked against the rest of the config; errors name where it came from
    small = {"ppo.n_steps": 64, "ppo.batch_size": 64, "train.n_envs": 1}
    with pytest.raises(InputError) as err:
        search_space("clamp-drive", fixed={**small, "tune.space.ppo.n_steps": "32,64"})
    assert err.value.field == "tune.space.ppo.n_steps" and "batch_size" in err.value.message
    with pytest.raises(InputError) as err:
        search_space("clamp-drive", {"ppo.n_steps": "32,64"}, fixed=small)
    assert err.value.field == "--space"
    with pytest.raises(InputError) as err:
        search_space("clamp-drive", fixed={"tune.space.ppo.gamma": "0.9:0.8"})
    assert err.value.field == "--set tune.space.ppo.gamma"
    with pytest.raises(InputError) as err:
        search_space("clamp-drive", fixed={"tune.space": {}})
    assert err.value.field == "tune.space" and "nothing left" in err.value.message
