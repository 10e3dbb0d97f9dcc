"""Typed, frozen training configuration: one per agent, defaults from Table 6.1.

A run is described by a :class:`RunConfig` whose groups are

* ``env``     — keyword arguments of the agent's Gymnasium env (any field of its task config,
  dotted for nested groups: ``env.action_space=9``, ``env.rewards.end=2000``),
* ``ppo``     — PPO hyperparameters (``ppo.learning_rate``, ``ppo.gamma``, ...),
* ``policy``  — the policy model of §4.3.5 (``policy.model=old-cnn|new-cnn|lstm``),
* ``train``   — run mechanics (``train.timesteps``, ``train.n_envs``, ``train.seed``, ...),

and ``hparams`` picks the Table 6.1 column that seeds the five tuned PPO fields
(``previous`` = the previous work's grid-search values, ``tuned`` = this thesis's PBT values).
Every field is overridable with a flat dotted key (:func:`make_config`); the same keys are the
CLI's ``--set KEY=VALUE`` and the search space of a later PBT.

Table 6.1 as printed has the Backturn row's gamma / lambda / entropy columns shuffled (gamma 1.14
lies outside Table 5.1's tuning range [0.7, 0.9997], entropy 0.792 outside [0.001, 0.02]); the
values are put back in the columns whose ranges they fit: gamma 0.792, lambda 1.14, entropy
0.008. Rotate has no row in Table 6.1 and uses the previous-work column.
"""

from __future__ import annotations

import json
import typing
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from piratenav.errors import InputError

AgentName = Literal["clamp-drive", "enter-turn", "back-turn", "rotate"]
PolicyModel = Literal["old-cnn", "new-cnn", "lstm"]
HParams = Literal["previous", "tuned"]

#: Agent -> Gymnasium id.
ENV_ID: dict[str, str] = {
    "clamp-drive": "piratenav/ClampDrive-v0",
    "enter-turn": "piratenav/EnterTurn-v0",
    "back-turn": "piratenav/BackTurn-v0",
    "rotate": "piratenav/Rotate-v0",
}
AGENTS: tuple[str, ...] = tuple(ENV_ID)

_PREVIOUS = {"learning_rate": 5e-5, "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.2,
             "ent_coef": 0.01}
#: Table 6.1 (see the module doc for the Backturn row).
TABLE_6_1: dict[str, dict[str, dict[str, float]]] = {
    "previous": {agent: dict(_PREVIOUS) for agent in AGENTS},
    "tuned": {
        "back-turn": {"learning_rate": 1e-3, "gamma": 0.792, "gae_lambda": 1.14,
                      "clip_range": 0.24, "ent_coef": 0.008},
        "clamp-drive": dict(_PREVIOUS),
        "enter-turn": {"learning_rate": 1e-5, "gamma": 0.9, "gae_lambda": 1.1,
                       "clip_range": 0.24, "ent_coef": 0.0025},
        "rotate": dict(_PREVIOUS),
    },
}

#: The policy model each agent trains with by default (§4.3.5: the new CNN for the turn agent;
#: the old one elsewhere, as in the previous work).
DEFAULT_MODEL: dict[str, str] = {"clamp-drive": "old-cnn", "enter-turn": "new-cnn",
                                 "back-turn": "old-cnn", "rotate": "old-cnn"}


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PPOConfig(_Frozen):
    """SB3 PPO / RecurrentPPO hyperparameters (ranges: Table 5.1 where it gives one)."""

    learning_rate: float = Field(default=5e-5, gt=0.0, le=1e-2)
    gamma: float = Field(default=0.99, ge=0.0, le=1.0)
    #: Table 5.1 searches λ in [0.7, 1.2]; above 1 the GAE weights grow with the horizon.
    gae_lambda: float = Field(default=0.95, ge=0.0, le=1.2)
    clip_range: float = Field(default=0.2, gt=0.0, le=1.0)
    ent_coef: float = Field(default=0.01, ge=0.0, le=1.0)
    vf_coef: float = Field(default=0.5, ge=0.0, le=10.0)
    max_grad_norm: float = Field(default=0.5, gt=0.0, le=100.0)
    #: Steps per env per iteration; an iteration is ``n_steps · n_envs`` steps (§6.1's x axis).
    n_steps: int = Field(default=1024, ge=8, le=65536)
    batch_size: int = Field(default=256, ge=2, le=65536)
    n_epochs: int = Field(default=10, ge=1, le=100)
    target_kl: float | None = Field(default=None, gt=0.0)
    #: Initial log standard deviation of the Gaussian policy.
    log_std_init: float = Field(default=0.0, ge=-5.0, le=2.0)


class PolicyConfig(_Frozen):
    """The policy model (§4.3.5, fig. 4.3); see :mod:`piratenav.rl.policies`."""

    model: PolicyModel = "old-cnn"
    #: Pass the goal into the last hidden layer (fig. 4.3b) instead of with the other inputs.
    goal_at_last_layer: bool | None = None
    #: Hidden width of the LSTM model.
    lstm_hidden_size: int = Field(default=128, ge=8, le=1024)


class TrainConfig(_Frozen):
    """Run mechanics."""

    timesteps: int = Field(default=1_000_000, ge=1, le=10**10)
    #: Parallel environments (subprocesses when > 1).
    n_envs: int = Field(default=2, ge=1, le=64)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    #: Write a checkpoint every this many steps (at the end of the iteration that crosses it).
    checkpoint_every: int = Field(default=20_000, ge=1)
    #: Checkpoints kept on disk (the newest ones).
    keep_checkpoints: int = Field(default=2, ge=1, le=100)
    #: Normalise rewards with VecNormalize (its statistics go into every checkpoint).
    normalize_reward: bool = True
    #: Torch CPU threads for the learner (0: as many as cores). 1 by default: on shared or
    #: busy cores a multi-threaded OpenMP pool stalls at every barrier (measured up to 10x).
    torch_threads: int = Field(default=1, ge=0, le=256)
    device: Literal["auto", "cpu", "cuda"] = "cpu"
    #: Stop once the windowed training success rate reaches this (0: never).
    stop_success_rate: float = Field(default=0.0, ge=0.0, le=1.0)
    #: Window (episodes) of that success rate.
    success_window: int = Field(default=200, ge=1, le=100_000)


class RunConfig(_Frozen):
    """Everything one training run needs; saved with the run as ``config.json``."""

    agent: AgentName
    hparams: HParams = "tuned"
    env: dict[str, Any] = Field(default_factory=dict)
    ppo: PPOConfig = PPOConfig()
    policy: PolicyConfig = PolicyConfig()
    train: TrainConfig = TrainConfig()

    @property
    def env_id(self) -> str:
        return ENV_ID[self.agent]

    def flat(self) -> dict[str, Any]:
        """The config as flat dotted keys (the ``--set`` spelling)."""
        return _flatten(self.model_dump(mode="json"))

    def to_json(self) -> str:
        return json.dumps(self.model_dump(mode="json"), indent=1, sort_keys=True)


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in d.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def parse_value(text: str) -> Any:
    """A ``--set`` value: JSON where it parses (numbers, true/false, null, lists), else text."""
    try:
        return json.loads(text)
    except ValueError:
        low = text.strip().lower()
        if low in ("true", "false"):
            return low == "true"
        if low in ("none", "null"):
            return None
        return text


def parse_assignment(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` -> (key, parsed value); an :class:`InputError` on ``--set`` otherwise."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise InputError("--set", f"expected KEY=VALUE (e.g. ppo.learning_rate=1e-4), got {text!r}")
    return key.strip(), parse_value(value)


_GROUPS = {"ppo": PPOConfig, "policy": PolicyConfig, "train": TrainConfig}


def make_config(agent: str, overrides: dict[str, Any] | None = None,
                base: RunConfig | None = None) -> RunConfig:
    """The agent's default config (or ``base``) with flat dotted ``overrides`` applied.

    ``hparams`` (when given) first reseeds the five Table 6.1 fields; explicit ``ppo.*`` keys win
    over it. ``env.*`` keys are checked against the env's own config. Errors are
    :class:`InputError` naming the dotted key.
    """
    if agent not in ENV_ID:
        raise InputError("agent", f"unknown agent {agent!r}; allowed: {', '.join(AGENTS)}")
    overrides = dict(overrides or {})
    if base is None:
        hparams = overrides.pop("hparams", "tuned")
        if hparams not in typing.get_args(HParams):
            raise InputError("hparams", f"must be one of 'previous', 'tuned'; got {hparams!r}")
        data: dict[str, Any] = {
            "agent": agent, "hparams": hparams, "env": {},
            "ppo": dict(TABLE_6_1[hparams][agent]),
            "policy": {"model": DEFAULT_MODEL[agent]}, "train": {}}
    else:
        data = base.model_dump(mode="json")
        if "hparams" in overrides:
            data["hparams"] = overrides.pop("hparams")
            if data["hparams"] not in typing.get_args(HParams):
                raise InputError("hparams", f"must be one of 'previous', 'tuned'; got "
                                            f"{data['hparams']!r}")
            data["ppo"].update(TABLE_6_1[data["hparams"]][agent])
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if head == "env" and rest:
            data["env"][rest] = value
        elif head in _GROUPS and rest and "." not in rest:
            if rest not in _GROUPS[head].model_fields:
                raise InputError(key, f"unknown option; allowed: "
                                      f"{', '.join(head + '.' + f for f in _GROUPS[head].model_fields)}")
            data[head][rest] = value
        else:
            raise InputError(key, "unknown option; allowed: hparams, env.<env option>, "
                                  "ppo.<field>, policy.<field>, train.<field>")
    try:
        config = RunConfig(**data)
    except ValidationError as err:
        first = err.errors()[0]
        name = ".".join(str(p) for p in first["loc"])
        raise InputError(name, f"{first['msg']}; got {first.get('input')!r}") from None
    check_config(config)
    return config


def check_config(config: RunConfig) -> None:
    """The checks a field alone cannot make: env options against the agent's env, and
    ``ppo.batch_size`` against one rollout. Errors are :class:`InputError` naming the key."""
    check_env_options(config)
    if config.ppo.batch_size > config.ppo.n_steps * config.train.n_envs:
        raise InputError("ppo.batch_size", f"must be at most ppo.n_steps * train.n_envs = "
                                           f"{config.ppo.n_steps * config.train.n_envs}; got "
                                           f"{config.ppo.batch_size}")


def check_env_options(config: RunConfig) -> None:
    """Validate ``config.env`` against the env's own config; errors name ``env.<key>``."""
    from piratenav.envs import ENVS
    from piratenav.envs.config import parse_config

    try:
        parse_config(ENVS[config.env_id].config_type, dict(config.env))
    except InputError as err:
        raise InputError(f"env.{err.field}", err.message) from None


def load_config(path: str | Path, field: str | None = None) -> RunConfig:
    """A saved :class:`RunConfig` JSON (a run's ``config.json``, PBT's ``best_config.json``).

    Every problem — a missing or unreadable file, bad JSON, an unknown or out-of-range field, an
    env option the agent's env rejects — is an :class:`InputError` named ``field`` (a CLI flag
    such as ``--config``; default the path itself) whose message names the file and the key.
    """
    name = field or str(path)
    where = "" if field is None else f"{path}: "
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except FileNotFoundError:
        raise InputError(name, f"no such file: {path}") from None
    except IsADirectoryError:
        raise InputError(name, f"{path} is a folder, not a config file") from None
    except OSError as err:
        raise InputError(name, f"cannot read {path}: {err.strerror or err}") from None
    except UnicodeDecodeError:
        raise InputError(name, f"{where}not a JSON text file") from None
    except json.JSONDecodeError as err:
        raise InputError(name, f"{where}not valid JSON ({err.msg}, line {err.lineno} column "
                               f"{err.colno})") from None
    if not isinstance(data, dict):
        raise InputError(name, f"{where}expected a JSON object (a RunConfig), got "
                               f"{type(data).__name__}")
    try:
        config = RunConfig(**data)
    except ValidationError as err:
        first = err.errors()[0]
        loc = ".".join(str(p) for p in first["loc"]) or "config"
        raise InputError(name, f"{where}{loc}: {first['msg']}") from None
    try:
        check_config(config)
    except InputError as err:
        raise InputError(name, f"{where}{err.field}: {err.message}") from None
    return config
