"""Typed, frozen training configuration: one per agent, defaults from Table 6.1.

A run is described by a :class:`RunConfig` whose groups are

* ``env``     — keyword arguments of the agent's Gymnasium env (any field of its task config,
  dotted for nested groups: ``env.action_space=9``, ``env.rewards.end=2000``),
* ``ppo``     — PPO hyperparameters (``ppo.learning_rate``, ``ppo.gamma``, ...),
* ``policy``  — the policy model of §4.3.5 (``policy.model=old-cnn|new-cnn|lstm``),
* ``train``   — run mechanics (``train.timesteps``, ``train.n_envs``, ``train.seed``, ...,
  ``train.init_from`` and ``train.demos``: carried weights and demonstrations),
* ``bc``      — behaviour cloning on ``train.demos`` before PPO (``bc.epochs``, ...),
* ``tune``    — population based training (``piratenav tune``, :mod:`piratenav.rl.tune`): the
  population, the perturbation interval and the search space, Table 5.1 by default
  (``tune.population=6``, ``tune.space.ppo.gamma=0.8:0.99``, ``tune.space.ppo.ent_coef=off``;
  see :class:`TuneConfig`),

and ``hparams`` picks the Table 6.1 column that seeds the five tuned PPO fields
(``previous`` = the previous work's grid-search values, ``tuned`` = this thesis's PBT values).
Every field is overridable with a flat dotted key (:func:`make_config`); the same keys are the
CLI's ``--set KEY=VALUE`` and the keys of the PBT search space (``tune.space``).

Table 6.1 as printed has the Backturn row's gamma / lambda / entropy columns shuffled (gamma 1.14
lies outside Table 5.1's tuning range [0.7, 0.9997], entropy 0.792 outside [0.001, 0.02]); the
values are put back in the columns whose ranges they fit: gamma 0.792, lambda 1.14, entropy
0.008. Rotate has no row in Table 6.1 and uses the previous-work column.

The top level (agent ``traverse``, §4.4) has no row either: the thesis never trained it to the
end. Both columns give it :data:`TOP_PPO`, and :data:`AGENT_DEFAULTS` sizes its runs for an env
whose one step is a whole option (seconds of simulation): short rollouts, one env, a few
thousand steps, many cloning epochs over a few hundred demonstrated decisions.
"""

from __future__ import annotations

import json
import math
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, field_validator, model_serializer, model_validator

from piratenav.errors import InputError
from piratenav.tasks import TOP_LEVEL, agent_task, task
from piratenav.tasks import TRAIN_AGENTS as AGENTS
from piratenav.validation import FrozenModel, first_problem

PolicyModel = Literal["old-cnn", "new-cnn", "lstm", "state-mlp"]
HParams = Literal["previous", "tuned"]

if typing.TYPE_CHECKING:
    AgentName = str
else:  # the agent names of the task table, as a Literal pydantic checks
    AgentName = Literal[AGENTS]

_PREVIOUS = {"learning_rate": 5e-5, "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.2,
             "ent_coef": 0.01}
#: The top level's five PPO fields (no Table 6.1 row): a faster rate than the sub-policies'
#: (a few thousand steps in all) and a shorter horizon (an episode is ~10-20 options).
TOP_PPO = {"learning_rate": 1e-4, "gamma": 0.95, "gae_lambda": 0.95, "clip_range": 0.2,
           "ent_coef": 0.01}
#: Table 6.1 (see the module doc for the Backturn row), and the top level's :data:`TOP_PPO`.
TABLE_6_1: dict[str, dict[str, dict[str, float]]] = {
    "previous": {agent: dict(TOP_PPO if agent == TOP_LEVEL.agent else _PREVIOUS)
                 for agent in AGENTS},
    "tuned": {
        TOP_LEVEL.agent: dict(TOP_PPO),
        "back-turn": {"learning_rate": 1e-3, "gamma": 0.792, "gae_lambda": 1.14,
                      "clip_range": 0.24, "ent_coef": 0.008},
        "clamp-drive": dict(_PREVIOUS),
        "enter-turn": {"learning_rate": 1e-5, "gamma": 0.9, "gae_lambda": 1.1,
                       "clip_range": 0.24, "ent_coef": 0.0025},
        "rotate": dict(_PREVIOUS),
    },
}

#: Flat-key defaults of an agent beyond the field defaults (``--set`` keys win over them).
AGENT_DEFAULTS: dict[str, dict[str, Any]] = {
    TOP_LEVEL.agent: {"ppo.n_steps": 64, "ppo.batch_size": 32, "train.n_envs": 1,
                      "train.timesteps": 2048, "train.checkpoint_every": 256,
                      "train.success_window": 20, "bc.epochs": 200, "bc.batch_size": 64,
                      "bc.learning_rate": 1e-3},
}


class PPOConfig(FrozenModel):
    """SB3 PPO / RecurrentPPO hyperparameters (ranges: Table 5.1 where it gives one)."""

    learning_rate: float = Field(default=5e-5, gt=0.0, le=1e-2)
    gamma: float = Field(default=0.99, ge=0.0, le=1.0)
    #: Table 5.1 searches λ in [0.7, 1.2]; above 1 the GAE weights grow with the horizon, so SB3
    #: is given :func:`sb3_gae_lambda` of it.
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


class PolicyConfig(FrozenModel):
    """The policy model (§4.3.5, fig. 4.3; ``state-mlp``: the top level's); see
    :mod:`piratenav.rl.policies`."""

    model: PolicyModel = "old-cnn"
    #: Pass the goal into the last hidden layer (fig. 4.3b) instead of with the other inputs.
    goal_at_last_layer: bool | None = None
    #: Hidden width of the LSTM model.
    lstm_hidden_size: int = Field(default=128, ge=8, le=1024)
    #: Arithmetic of the CNNs' convolutions. ``bfloat16`` runs them under CPU autocast (AMX /
    #: AVX-512-BF16 kernels where the CPU has them), the rest of the model in float32.
    cnn_precision: Literal["float32", "bfloat16"] = "float32"
    #: Hidden layers of the state MLP's actor and critic (each its own stack of tanh layers).
    mlp_hidden: tuple[Annotated[int, Field(ge=8, le=1024)], ...] = Field(
        default=(64, 64), min_length=1, max_length=4)


class TrainConfig(FrozenModel):
    """Run mechanics."""

    #: 0 trains nothing: the run saves its starting model (after ``init_from`` / ``demos``).
    timesteps: int = Field(default=1_000_000, ge=0, le=10**10)
    #: Parallel environments (subprocesses when > 1).
    n_envs: int = Field(default=2, ge=1, le=64)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    #: Write a checkpoint every this many steps (at the end of the iteration that crosses it).
    checkpoint_every: int = Field(default=20_000, ge=1)
    #: Checkpoints kept on disk (the newest ones).
    keep_checkpoints: int = Field(default=2, ge=1, le=100)
    #: Normalise rewards with VecNormalize (its statistics go into every checkpoint).
    normalize_reward: bool = True
    #: Torch CPU threads of rollout inference (0: as many as cores). 1 by default: the env
    #: workers use the cores then, and a batch of a few observations gains nothing from more.
    torch_threads: int = Field(default=1, ge=0, le=256)
    #: Torch CPU threads of the PPO update (0: one per env, at most the cores; the env workers
    #: idle during the update, so their cores are free).
    update_threads: int = Field(default=0, ge=0, le=256)
    device: Literal["auto", "cpu", "cuda"] = "cpu"
    #: Stop once the windowed training success rate reaches this (0: never).
    stop_success_rate: float = Field(default=0.0, ge=0.0, le=1.0)
    #: Window (episodes) of that success rate.
    success_window: int = Field(default=200, ge=1, le=100_000)
    #: Start from this run's (or model.zip's) weights and reward normalisation (§4.3.4's
    #: carried weights; :mod:`piratenav.rl.curriculum`).
    init_from: str | None = None
    #: Pre-train by behaviour cloning on the demonstrations in this folder
    #: (``piratenav demos``; :mod:`piratenav.rl.bc`).
    demos: str | None = None
    #: PPO steps, from the run's first, in which only the value function learns (the actor and
    #: its log std frozen): a cloned or carried actor is not pushed around by the advantages of
    #: a value head that has only seen demonstrations (0: none).
    critic_warmup: int = Field(default=0, ge=0, le=10**9)


class BCConfig(FrozenModel):
    """Behaviour cloning before PPO (``train.demos``, :mod:`piratenav.rl.bc`)."""

    epochs: int = Field(default=10, ge=1, le=1000)
    batch_size: int = Field(default=256, ge=2, le=65536)
    learning_rate: float = Field(default=3e-4, gt=0.0, le=1e-1)
    #: Weight of the value head's regression on the demonstrations' discounted returns.
    value_coef: float = Field(default=0.5, ge=0.0, le=100.0)


# ----------------------------------------------------------------------------- PBT search space

#: Largest λ SB3's GAE is given (:func:`sb3_gae_lambda`): Table 5.1 searches λ in [0.7, 1.2] and
#: Table 6.1 trains with 1.1 and 1.14, but GAE with γλ > 1 weights far TD errors more than near
#: ones and its advantages grow with the horizon; SB3 assumes λ ∈ [0, 1] and has no guard. A
#: configured or searched λ itself may not exceed ``ppo.gae_lambda``'s own bound, 1.2.
SB3_MAX_LAMBDA = 1.0
#: ``--set tune.space.KEY=off`` (or ``null``) stops searching KEY.
SPACE_OFF = ("off", "none", "null", "fixed")
#: PPO fields PBT may search (``log_std_init`` is not: it shapes a new policy only, a clone
#: restores its donor's).
SEARCHABLE = ("learning_rate", "gamma", "gae_lambda", "clip_range", "ent_coef", "vf_coef",
              "max_grad_norm", "n_steps", "batch_size", "n_epochs", "target_kl")


def sb3_gae_lambda(gae_lambda: float) -> float:
    """The GAE λ SB3 is given for a configured ``ppo.gae_lambda`` (§5.4, Table 6.1): clipped to
    :data:`SB3_MAX_LAMBDA`. The one place that decides it, for ``piratenav train`` and for every
    tuning trial alike (both build SB3's arguments with
    :func:`piratenav.rl.train.hyperparameters`)."""
    return min(float(gae_lambda), SB3_MAX_LAMBDA)


def gae_lambda_report(config: RunConfig) -> dict[str, float]:
    """``{"configured": ppo.gae_lambda, "sb3": what SB3 is given}`` of ``config``."""
    return {"configured": config.ppo.gae_lambda, "sb3": sb3_gae_lambda(config.ppo.gae_lambda)}


def sb3_value(key: str, value: Any) -> Any:
    """The value SB3 is given for a configured or searched ``value`` of ``key``
    (:func:`sb3_gae_lambda` for λ; everything else as it is)."""
    if key == "ppo.gae_lambda":
        return sb3_gae_lambda(value)
    return value


class SpaceError(ValueError):
    """A bad search-space entry; ``key`` is its flat dotted key (``ppo.gamma``)."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}")


class SearchParam(FrozenModel):
    """One searched field: ``choices`` (sampled uniformly, perturbed one step along the list) or
    ``low`` < ``high`` (uniform, perturbed ×0.8 / ×1.2 and clipped back into the range).

    In a JSON config: ``{"choices": [V1, ...]}`` or ``{"low": L, "high": H}`` (also accepted:
    a list of values, or the ``--set`` spellings ``"L:H"`` and ``"V1,V2,..."``).
    """

    choices: tuple[float, ...] | None = None
    low: float | None = None
    high: float | None = None

    @model_validator(mode="after")
    def _one_form(self) -> SearchParam:
        if self.choices is not None:
            if self.low is not None or self.high is not None:
                raise ValueError("give either choices or low and high, not both")
            if not self.choices:
                raise ValueError("an empty choice list; give at least one value")
        elif self.low is None or self.high is None:
            raise ValueError("needs choices [V1, V2, ...] or both low and high")
        if not all(math.isfinite(v) for v in self.values):
            raise ValueError("values must be finite numbers")
        if self.choices is None and not self.low < self.high:  # type: ignore[operator]
            raise ValueError(f"needs low < high, got {self.low:g}:{self.high:g}")
        return self

    @model_serializer(mode="plain")
    def _dump(self) -> dict[str, Any]:
        if self.choices is not None:
            return {"choices": list(self.choices)}
        return {"low": self.low, "high": self.high}

    @property
    def values(self) -> tuple[float, ...]:
        """The choices, or (low, high)."""
        if self.choices is not None:
            return self.choices
        return (float(self.low), float(self.high))  # type: ignore[arg-type]

    def spec(self) -> str | list[float]:
        """The ``--set tune.space.KEY=...`` spelling: ``"LOW:HIGH"`` or a list."""
        if self.choices is not None:
            return list(self.choices)
        return f"{self.low!r}:{self.high!r}"

    def describe(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(f"{c:g}" for c in self.choices)
        return f"uniform [{self.low:g}, {self.high:g}]"

    def domain(self) -> Any:
        """Ray Tune's sampling domain: a uniform choice from the list, or uniform in the range."""
        from ray import tune

        if self.choices is not None:
            return tune.choice(list(self.choices))
        return tune.uniform(float(self.low), float(self.high))  # type: ignore[arg-type]

    def mutation(self) -> Any:
        """PBT's ``hyperparam_mutations`` entry: the list (one step along it) or the range."""
        if self.choices is not None:
            return list(self.choices)
        return self.domain()

    def clip(self, value: float) -> float:
        """``value`` back into the space: the nearest choice, or clipped into [low, high]."""
        if self.choices is not None:
            return value if value in self.choices else min(self.choices, key=lambda c: abs(c - value))
        return float(min(max(value, self.low), self.high))  # type: ignore[type-var]


#: Table 5.1, the default search space (λ: see :data:`SB3_MAX_LAMBDA`).
TABLE_5_1: dict[str, SearchParam] = {
    "ppo.learning_rate": SearchParam(choices=(5e-6, 1e-5, 5e-5, 1e-4, 5e-4, 1e-3)),
    "ppo.gamma": SearchParam(low=0.7, high=0.9997),
    "ppo.gae_lambda": SearchParam(low=0.7, high=1.2),
    "ppo.clip_range": SearchParam(low=0.1, high=0.3),
    "ppo.ent_coef": SearchParam(low=0.001, high=0.02),
}


def parse_search_param(key: str, spec: Any) -> SearchParam:
    """A search-space entry from any accepted spelling (see :class:`SearchParam`); a
    :class:`SpaceError` naming ``key`` otherwise."""
    expected = ('expected LOW:HIGH, V1,V2,..., a list of values, {"low": L, "high": H} or '
                '{"choices": [V1, ...]}')
    if isinstance(spec, SearchParam):
        return spec
    fields: dict[str, Any]
    if isinstance(spec, dict):
        fields = dict(spec)
    elif isinstance(spec, (list, tuple)) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in spec):
        fields = {"choices": tuple(float(v) for v in spec)}
    elif isinstance(spec, (int, float)) and not isinstance(spec, bool):
        fields = {"choices": (float(spec),)}
    elif isinstance(spec, str):
        text = spec.strip()
        try:
            if ":" in text:
                lo, hi = text.split(":", 1)
                fields = {"low": float(lo), "high": float(hi)}
            else:
                fields = {"choices": tuple(float(v) for v in text.split(",") if v.strip())}
        except ValueError:
            raise SpaceError(key, f"{expected}; got {spec!r}") from None
    else:
        raise SpaceError(key, f"{expected}; got {spec!r}")
    try:
        return SearchParam(**fields)
    except ValidationError as err:
        p = first_problem(err, root="")
        if p.kind == "extra_forbidden":
            raise SpaceError(key, f"unknown entry {p.loc[0]!r}; {expected}") from None
        raise SpaceError(key, f"{p.field}: {p.message}" if p.field else p.message) from None


def _allowed(name: str) -> tuple[Any, str]:
    """(predicate, text) of what ``ppo.<name>`` accepts, from its field's bounds."""
    lo: tuple[float, bool] | None = None
    hi: tuple[float, bool] | None = None
    for m in PPOConfig.model_fields[name].metadata:
        if getattr(m, "ge", None) is not None:
            lo = (float(m.ge), True)
        elif getattr(m, "gt", None) is not None:
            lo = (float(m.gt), False)
        elif getattr(m, "le", None) is not None:
            hi = (float(m.le), True)
        elif getattr(m, "lt", None) is not None:
            hi = (float(m.lt), False)

    def ok(v: float) -> bool:
        return ((lo is None or (v >= lo[0] if lo[1] else v > lo[0]))
                and (hi is None or (v <= hi[0] if hi[1] else v < hi[0])))

    if lo is not None and hi is not None:
        text = f"{'[' if lo[1] else '('}{lo[0]:g}, {hi[0]:g}{']' if hi[1] else ')'}"
    elif lo is not None:
        text = f"{'>=' if lo[1] else '>'} {lo[0]:g}"
    elif hi is not None:
        text = f"{'<=' if hi[1] else '<'} {hi[0]:g}"
    else:
        text = "any number"
    return ok, text


def check_search_param(key: str, param: SearchParam) -> None:
    """``key`` is a searchable PPO field and every value of ``param`` (as searched and as SB3
    gets it, :func:`sb3_value`) lies in what that field accepts; a :class:`SpaceError`
    otherwise."""
    head, _, name = key.partition(".")
    if head != "ppo" or name not in SEARCHABLE:
        raise SpaceError(key, "not a searchable hyperparameter; allowed: "
                              + ", ".join("ppo." + f for f in SEARCHABLE))
    if PPOConfig.model_fields[name].annotation is int:
        if param.choices is None:
            raise SpaceError(key, "is an integer: give a list of values (V1,V2,...), not a range")
        if not all(float(v).is_integer() for v in param.choices):
            got = ", ".join(f"{v:g}" for v in param.choices)
            raise SpaceError(key, f"is an integer; got {got}")
    ok, text = _allowed(name)
    note = (f" (Table 5.1 searches it up to 1.2; SB3 is given min(λ, {SB3_MAX_LAMBDA:g}))"
            if key == "ppo.gae_lambda" else "")
    labels = ([f"value {v:g}" for v in param.values] if param.choices is not None
              else [f"low {param.low:g}", f"high {param.high:g}"])
    for label, v in zip(labels, param.values):
        if not (ok(v) and ok(float(sb3_value(key, v)))):
            raise SpaceError(key, f"{label} is outside what {key} accepts: {text}{note}")


class TuneConfig(FrozenModel):
    """Population based training (``piratenav tune``, :mod:`piratenav.rl.tune`, §5.4): the
    population, the perturbation interval (in PPO iterations) and the search space, a mapping
    from a flat dotted ``ppo.*`` key to a :class:`SearchParam` (default: Table 5.1).

    Edited with ``--set tune.population=6``, ``--set tune.space.ppo.gamma=0.8:0.99``,
    ``--set tune.space.ppo.learning_rate=1e-5,1e-4``, ``--set tune.space.ppo.ent_coef=off``, or
    in a JSON config's ``"tune"`` object (whose ``"space"`` is then the whole space).
    """

    population: int = Field(default=12, ge=2, le=100_000)
    perturbation_interval: int = Field(default=50, ge=1, le=10**7)
    space: dict[str, SearchParam] = Field(default_factory=lambda: dict(TABLE_5_1))

    @field_validator("space", mode="before")
    @classmethod
    def _parse_space(cls, value: Any) -> Any:
        if not isinstance(value, dict):
            raise ValueError(f"expected a mapping from ppo.<field> to its range or values; "
                             f"got {type(value).__name__}")
        return {str(k): parse_search_param(str(k), v) for k, v in value.items()}

    @field_validator("space", mode="after")
    @classmethod
    def _check_space(cls, value: dict[str, SearchParam]) -> dict[str, SearchParam]:
        for key, param in value.items():
            check_search_param(key, param)
        return value


class RunConfig(FrozenModel):
    """Everything one training run needs; saved with the run as ``config.json``."""

    agent: AgentName
    hparams: HParams = "tuned"
    env: dict[str, Any] = Field(default_factory=dict)
    ppo: PPOConfig = PPOConfig()
    policy: PolicyConfig = PolicyConfig()
    train: TrainConfig = TrainConfig()
    bc: BCConfig = BCConfig()
    #: PBT's settings and search space (absent from older config files: the defaults).
    tune: TuneConfig = TuneConfig()

    @property
    def env_id(self) -> str:
        return task(self.agent).env_id

    def flat(self) -> dict[str, Any]:
        """The config as flat dotted keys (the ``--set`` spelling; the search space as
        ``tune.space.KEY`` = ``"LOW:HIGH"`` or a list of values)."""
        data = self.model_dump(mode="json")
        data["tune"].pop("space")
        out = _flatten(data)
        out.update({f"tune.space.{k}": p.spec() for k, p in self.tune.space.items()})
        return out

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


_GROUPS = {"ppo": PPOConfig, "policy": PolicyConfig, "train": TrainConfig, "bc": BCConfig}
_TUNE_SCALARS = ("population", "perturbation_interval")


def _validation_error(err: ValidationError) -> tuple[str, str, str]:
    """(dotted field, message, ``"; got <input>"`` where the input is worth quoting, else "") of
    the first error; a search-space entry's error names its key (``tune.space.ppo.gamma``)."""
    p = first_problem(err)
    if isinstance(p.cause, SpaceError):
        return f"{p.field}.{p.cause.key}", p.cause.message, ""
    return p.field, p.message, "" if p.field.startswith("tune.space") else f"; got {p.input!r}"


def _set_tune(data: dict[str, Any], key: str, rest: str, value: Any) -> None:
    """Apply one ``tune.*`` override to the config's JSON ``data``."""
    tune = data.setdefault("tune", {})
    if rest in _TUNE_SCALARS or rest == "space":
        tune[rest] = value
        return
    name = rest.removeprefix("space.")
    if rest.startswith("space.") and name:
        space = tune.get("space")
        if space is None:
            space = {k: p.model_dump() for k, p in TABLE_5_1.items()}
        elif not isinstance(space, dict):
            return  # a bad tune.space given before: its validation says so
        space = dict(space)
        if value is None or (isinstance(value, str) and value.strip().lower() in SPACE_OFF):
            space.pop(name, None)
        else:
            space[name] = value
        tune["space"] = space
        return
    raise InputError(key, "unknown option; allowed: tune.population, tune.perturbation_interval, "
                          "tune.space.ppo.<field> (LOW:HIGH, V1,V2,... or off), tune.space")


def make_config(agent: str, overrides: dict[str, Any] | None = None,
                base: RunConfig | None = None) -> RunConfig:
    """The agent's default config (or ``base``) with flat dotted ``overrides`` applied.

    ``hparams`` (when given) first reseeds the five Table 6.1 fields; explicit ``ppo.*`` keys win
    over it. ``env.*`` keys are checked against the env's own config. Errors are
    :class:`InputError` naming the dotted key.
    """
    row = agent_task(agent)
    overrides = dict(overrides or {})
    if base is None:
        hparams = overrides.pop("hparams", "tuned")
        if hparams not in typing.get_args(HParams):
            raise InputError("hparams", f"must be one of 'previous', 'tuned'; got {hparams!r}")
        data: dict[str, Any] = {
            "agent": agent, "hparams": hparams, "env": {},
            "ppo": dict(TABLE_6_1[hparams][agent]),
            "policy": {"model": row.default_model}, "train": {}, "bc": {}, "tune": {}}
        for key, value in AGENT_DEFAULTS.get(agent, {}).items():
            head, _, rest = key.partition(".")
            data[head][rest] = value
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
        elif head == "tune" and rest:
            _set_tune(data, key, rest, value)
        else:
            raise InputError(key, "unknown option; allowed: hparams, env.<env option>, "
                                  "ppo.<field>, policy.<field>, train.<field>, bc.<field>, "
                                  "tune.<field>")
    try:
        config = RunConfig(**data)
    except ValidationError as err:
        name, msg, got = _validation_error(err)
        raise InputError(name, msg + got) from None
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


def env_config(config: RunConfig) -> Any:
    """The agent's env config built from ``config.env``: a task's pydantic config, or a config
    with its own ``from_options`` (the top level's); an :class:`InputError` on the option."""
    from piratenav.envs.config import parse_config

    cls = task(config.agent).load("config")
    parse = getattr(cls, "from_options", None)
    return parse(dict(config.env)) if parse is not None else parse_config(cls, dict(config.env))


def env_config_dict(config: RunConfig) -> dict[str, Any]:
    """:func:`env_config` as plain JSON-ready values."""
    import dataclasses

    cfg = env_config(config)
    return dataclasses.asdict(cfg) if dataclasses.is_dataclass(cfg) else cfg.model_dump(mode="json")


def check_env_options(config: RunConfig) -> None:
    """Validate ``config.env`` against the env's own config; errors name ``env.<key>``."""
    try:
        env_config(config)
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
        loc, msg, _ = _validation_error(err)
        raise InputError(name, f"{where}{loc or 'config'}: {msg}") from None
    try:
        check_config(config)
    except InputError as err:
        raise InputError(name, f"{where}{err.field}: {err.message}") from None
    return config
