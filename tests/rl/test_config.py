"""piratenav.rl.config's ``tune`` group: the PBT search space (Table 5.1) in the agent's config,
edited with ``--set`` keys and in a JSON config file, and its one-line errors."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from piratenav.cli import main
from piratenav.errors import InputError
from piratenav.rl.config import (
    AGENTS,
    SB3_MAX_LAMBDA,
    TABLE_5_1,
    RunConfig,
    SearchParam,
    load_config,
    make_config,
    sb3_value,
)

ROOT = Path(__file__).resolve().parents[2]

#: Table 5.1 as printed, in the config's JSON form.
TABLE_5_1_JSON = {
    "ppo.learning_rate": {"choices": [5e-6, 1e-5, 5e-5, 1e-4, 5e-4, 1e-3]},
    "ppo.gamma": {"low": 0.7, "high": 0.9997},
    "ppo.gae_lambda": {"low": 0.7, "high": 1.2},
    "ppo.clip_range": {"low": 0.1, "high": 0.3},
    "ppo.ent_coef": {"low": 0.001, "high": 0.02},
}


def _space(config: RunConfig) -> dict[str, Any]:
    return json.loads(config.to_json())["tune"]["space"]


def test_default_space_is_table_5_1() -> None:
    for agent in AGENTS:
        for column in ("previous", "tuned"):
            config = make_config(agent, {"hparams": column})
            assert _space(config) == TABLE_5_1_JSON
            assert config.tune.population == 12 and config.tune.perturbation_interval == 50
    assert {k: p.model_dump() for k, p in TABLE_5_1.items()} == TABLE_5_1_JSON
    assert RunConfig(agent="rotate").tune.space == TABLE_5_1
    # λ: searched up to 1.2 as in Table 5.1, SB3 is given min(λ, 1)
    assert SB3_MAX_LAMBDA == 1.0
    assert sb3_value("ppo.gae_lambda", 1.2) == 1.0 and sb3_value("ppo.gae_lambda", 0.8) == 0.8
    assert sb3_value("ppo.gamma", 0.9997) == 0.9997


def test_space_through_set() -> None:
    c = make_config("clamp-drive", {
        "tune.space.ppo.gamma": "0.8:0.99", "tune.space.ppo.learning_rate": "1e-5,1e-4",
        "tune.space.ppo.ent_coef": "off", "tune.space.ppo.clip_range": None,
        "tune.space.ppo.vf_coef": [0.25, 0.5, 1], "tune.space.ppo.n_epochs": "5,10",
        "tune.space.ppo.max_grad_norm": {"low": 0.3, "high": 1.0},
        "tune.population": 6, "tune.perturbation_interval": 20})
    assert c.tune.population == 6 and c.tune.perturbation_interval == 20
    assert c.tune.space == {
        "ppo.learning_rate": SearchParam(choices=(1e-5, 1e-4)),
        "ppo.gamma": SearchParam(low=0.8, high=0.99),
        "ppo.gae_lambda": SearchParam(low=0.7, high=1.2),
        "ppo.vf_coef": SearchParam(choices=(0.25, 0.5, 1.0)),
        "ppo.n_epochs": SearchParam(choices=(5.0, 10.0)),
        "ppo.max_grad_norm": SearchParam(low=0.3, high=1.0)}
    # the rest of the config is untouched
    assert c.ppo == make_config("clamp-drive").ppo
    # flat() spells the space as --set keys, which give the same space back
    flat = c.flat()
    assert flat["tune.space.ppo.gamma"] == "0.8:0.99"
    assert flat["tune.space.ppo.learning_rate"] == [1e-5, 1e-4]
    tune_keys = {k: v for k, v in flat.items() if k.startswith("tune.")}
    again = make_config("clamp-drive", {"tune.space": {}, **tune_keys})
    assert again.tune == c.tune
    # on top of a saved config (train --config, tune --config)
    on_top = make_config("clamp-drive", {"tune.space.ppo.gamma": "0.9:0.95"}, base=c)
    assert on_top.tune.space["ppo.gamma"] == SearchParam(low=0.9, high=0.95)
    assert on_top.tune.space["ppo.learning_rate"] == c.tune.space["ppo.learning_rate"]
    # a whole space at once, as a JSON object
    whole = make_config("clamp-drive", {"tune.space": {"ppo.gamma": "0.9:0.99"}})
    assert list(whole.tune.space) == ["ppo.gamma"]


def test_space_through_config_file(tmp_path: Path) -> None:
    data = json.loads(make_config("enter-turn").to_json())
    data["tune"] = {"population": 8, "space": {
        "ppo.gamma": {"low": 0.9, "high": 0.999}, "ppo.learning_rate": [1e-5, 5e-5],
        "ppo.clip_range": "0.15:0.25"}}
    path = tmp_path / "agent.json"
    path.write_text(json.dumps(data))
    config = load_config(path, field="--config")
    assert config.tune.population == 8 and config.tune.perturbation_interval == 50
    assert config.tune.space == {"ppo.gamma": SearchParam(low=0.9, high=0.999),
                                 "ppo.learning_rate": SearchParam(choices=(1e-5, 5e-5)),
                                 "ppo.clip_range": SearchParam(low=0.15, high=0.25)}
    # saved in the canonical form and read back the same
    (tmp_path / "again.json").write_text(config.to_json())
    assert load_config(tmp_path / "again.json") == config
    assert _space(config)["ppo.clip_range"] == {"low": 0.15, "high": 0.25}
    # the CLI's --set applies on top of the file's group
    assert make_config("enter-turn", {"tune.population": 4}, base=config).tune.space == \
        config.tune.space
    # files written before the group existed load with Table 5.1
    old = load_config(ROOT / "results" / "tune_clamp_drive" / "best_config.json")
    assert _space(old) == TABLE_5_1_JSON and old.tune.population == 12
    del data["tune"]
    path.write_text(json.dumps(data))
    assert _space(load_config(path)) == TABLE_5_1_JSON


BAD: list[tuple[dict[str, Any], str, str]] = [
    ({"tune.space.ppo.nope": "1:2"}, "tune.space.ppo.nope", "allowed: ppo.learning_rate"),
    ({"tune.space.env.max_episode_seconds": "1:2"}, "tune.space.env.max_episode_seconds",
     "not a searchable hyperparameter"),
    ({"tune.space.ppo.log_std_init": "0:1"}, "tune.space.ppo.log_std_init", "allowed:"),
    ({"tune.space.ppo.gamma": "0.99:0.8"}, "tune.space.ppo.gamma", "needs low < high"),
    ({"tune.space.ppo.gamma": "0.9:0.9"}, "tune.space.ppo.gamma", "needs low < high"),
    ({"tune.space.ppo.learning_rate": []}, "tune.space.ppo.learning_rate", "empty choice list"),
    ({"tune.space.ppo.learning_rate": ""}, "tune.space.ppo.learning_rate", "empty choice list"),
    ({"tune.space.ppo.gamma": "abc"}, "tune.space.ppo.gamma", "expected LOW:HIGH"),
    ({"tune.space.ppo.gamma": True}, "tune.space.ppo.gamma", "expected LOW:HIGH"),
    ({"tune.space.ppo.gamma": "nan:1"}, "tune.space.ppo.gamma", "finite"),
    ({"tune.space.ppo.gamma": {"lo": 0.8, "high": 0.9}}, "tune.space.ppo.gamma",
     "unknown entry 'lo'"),
    ({"tune.space.ppo.gamma": {"low": 0.8}}, "tune.space.ppo.gamma", "both low and high"),
    ({"tune.space.ppo.gamma": {"low": 0.8, "high": 0.9, "choices": [0.8]}},
     "tune.space.ppo.gamma", "not both"),
    ({"tune.space.ppo.gamma": "0.5:1.5"}, "tune.space.ppo.gamma", "[0, 1]"),
    # λ above Table 5.1's 1.2: not saved by the min(λ, 1) clip
    ({"tune.space.ppo.gae_lambda": "0.7:1.5"}, "tune.space.ppo.gae_lambda", "[0, 1.2]"),
    ({"tune.space.ppo.gae_lambda": "-0.1:0.9"}, "tune.space.ppo.gae_lambda", "min(λ, 1)"),
    ({"tune.space.ppo.learning_rate": "0,1e-4"}, "tune.space.ppo.learning_rate", "(0, 0.01]"),
    ({"tune.space.ppo.clip_range": "0:0.3"}, "tune.space.ppo.clip_range", "(0, 1]"),
    ({"tune.space.ppo.n_steps": "64:512"}, "tune.space.ppo.n_steps", "integer"),
    ({"tune.space.ppo.n_steps": "64.5,512"}, "tune.space.ppo.n_steps", "integer"),
    ({"tune.space": [1, 2]}, "tune.space", "expected a mapping"),
    ({"tune.population": 1}, "tune.population", "greater than or equal to 2"),
    ({"tune.perturbation_interval": 0}, "tune.perturbation_interval", "greater than"),
    ({"tune.bogus": 1}, "tune.bogus", "allowed: tune.population"),
]


@pytest.mark.parametrize("override,field,text", BAD, ids=[b[1] + ":" + str(i)
                                                          for i, b in enumerate(BAD)])
def test_bad_space_entries(override: dict[str, Any], field: str, text: str) -> None:
    with pytest.raises(InputError) as err:
        make_config("clamp-drive", override)
    assert err.value.field == field and text in err.value.message, str(err.value)
    assert "\n" not in str(err.value)


def test_bad_space_in_config_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = json.loads(make_config("clamp-drive").to_json())
    data["tune"] = {"space": {"ppo.gamma": {"low": 0.99, "high": 0.7}}}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as err:
        load_config(path, field="--config")
    assert err.value.field == "--config"
    assert err.value.message == f"{path}: tune.space.ppo.gamma: needs low < high, got 0.99:0.7"
    data["tune"] = {"space": {"ppo.gae_lambda": [0.9, 1.3]}}
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as err:
        load_config(path, field="--config")
    assert "tune.space.ppo.gae_lambda: value 1.3 is outside" in err.value.message
    # and through the CLI: one line naming the key
    for argv in (["train", "clamp-drive", "--set", "tune.space.ppo.gamma=0.99:0.7"],
                 ["train", "--config", str(path)],
                 ["tune", "clamp-drive", "--config", str(path)],
                 ["tune", "clamp-drive", "--set", "tune.space.ppo.nope=1:2"]):
        assert main(argv) == 2
        out = capsys.readouterr().err.strip()
        assert out.startswith("piratenav: error: ") and "\n" not in out, out
        assert "tune.space.ppo." in out, out
