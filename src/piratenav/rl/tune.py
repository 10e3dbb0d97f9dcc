"""Population based training of a sub-policy with Ray Tune (thesis §3.6, §5.4, §6.2, app. A).

``piratenav tune AGENT`` trains a population of PPO agents side by side. Every
``perturbation_interval`` iterations (an *iteration* is one PPO rollout and update,
``ppo.n_steps · train.n_envs`` env steps, the x axis of figs. A.1–A.3) the population is compared
on the mean reward per episode; the worst quarter copies the weights *and* hyperparameters of a
random member of the best quarter, and those hyperparameters are then perturbed (×0.8 or ×1.2,
or one step along the learning-rate list, or with probability 0.25 drawn afresh) — Ray Tune's
:class:`~ray.tune.schedulers.PopulationBasedTraining`, in synchronous mode by default: the whole
population is compared at the same iteration, as §5.4 describes. The compared mean reward per
episode is smoothed over recent episodes as RLlib's ``episode_reward_mean`` is (see ``METRIC``).

Search space: the agent config's ``tune.space`` (:class:`piratenav.rl.config.TuneConfig`), by
default Table 5.1; every key is a flat dotted ``ppo.*`` key of
:func:`piratenav.rl.config.make_config`, every entry a list (``V1,V2,...``) or a uniform range
(``LOW:HIGH``). It is edited like any other config field —
``--set tune.space.ppo.gamma=0.8:0.99``, ``--set tune.space.ppo.learning_rate=1e-5,1e-4``,
``--set tune.space.ppo.ent_coef=off``, or the ``"tune"`` object of a JSON config given with
``--config FILE`` — and ``--space KEY=SPEC`` edits it once more on top. ``tune.population`` and ``tune.perturbation_interval`` (12 and 50) are the
defaults of ``--population`` and ``--perturbation-interval``. A bad entry (an unknown key, low ≥
high, an empty list, a value the field does not accept) is one :class:`InputError` line naming
the key. Defaults:

================== ===================================== ==========================
key                Table 5.1                             SB3 gets
================== ===================================== ==========================
ppo.learning_rate  one of 5e-6, 1e-5, 5e-5, 1e-4, 5e-4,  the value
                   1e-3 (uniform over the list)
ppo.gamma          uniform [0.7, 0.9997]                 the value
ppo.gae_lambda     uniform [0.7, 1.2]                    ``min(λ, 1)``: see below
ppo.clip_range     uniform [0.1, 0.3]                    the value
ppo.ent_coef       uniform [0.001, 0.02]                 the value
================== ===================================== ==========================

λ is searched over Table 5.1's [0.7, 1.2] (so PBT's perturbations behave as in the thesis), but
the trainer is given ``min(λ, 1.0)``: GAE with γλ > 1 weights far-future TD errors more than near
ones and its advantages grow without bound with the horizon, and SB3 (whose GAE assumes
λ ∈ [0, 1]) has no guard. A searched λ may not exceed 1.2 (``ppo.gae_lambda``'s own bound).
Both the searched and the applied value are in every result row and in ``best.json``;
``best_config.json`` holds the applied one (and, in its ``tune`` group, the space the run
searched). Perturbed values are clipped back into their range (a perturbed γ of 0.9997 · 1.2
would otherwise exceed 1).

Each trial checkpoints its SB3 model (and the VecNormalize statistics) in the trainer's own
checkpoint layout (``config.json``, ``checkpoints/latest.json``, ``checkpoints/ckpt-N/``, see
:mod:`piratenav.rl.train`), at every perturbation boundary and every ``checkpoint_interval``
iterations; a clone restores the donor's checkpoint, a crashed trial is retried from its own
(``max_failures``), and a killed run continues with ``resume`` (:meth:`ray.tune.Tuner.restore`).

Outputs in ``out``: ``progress.csv`` / ``progress.json`` (every trial's every iteration),
``perturbations.json`` (every clone: who, from whom, when, old and new hyperparameters),
``best.json`` and ``best_config.json`` (the trainer's :class:`~piratenav.rl.config.RunConfig`,
accepted by ``load_config``), ``pbt.png`` (figs. A.1–A.3), ``summary.json`` and
``history.jsonl`` (every result the driver received, append-only); Ray's experiment
(trial checkpoints, its own logs) lies under ``storage`` (default ``out/ray``).

:func:`compare` is ``piratenav tune-compare``: the baseline (Table 6.1's previous-work column)
and a tuned config trained on the same seeds and evaluated on fresh seeds (Table 6.2).

This module builds on :mod:`piratenav.rl.train`'s public pieces (``algorithm_class``,
``hyperparameters``, ``save_checkpoint``, ``latest_checkpoint``), with ``make_train_vec_env`` and
``policy_spec``, instead of calling :func:`~piratenav.rl.train.train`: PBT needs one iteration at
a time with the env kept alive between iterations, and a restore that applies *new*
hyperparameters to someone else's weights (:func:`build_model`).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import shlex
import tempfile
import time
import uuid
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

from piratenav.errors import InputError
from piratenav.rl.config import (
    AGENTS,
    SB3_MAX_LAMBDA,
    SPACE_OFF,
    RunConfig,
    SearchParam,
    TuneConfig,
    make_config,
    sb3_value,
)
from piratenav.rl.config import TABLE_5_1 as _TABLE_5_1

try:  # Ray is needed to tune, not to import this module (its search space, outputs, compare)
    from ray.tune import Callback as _TuneCallback
except ImportError:  # pragma: no cover
    _TuneCallback = object  # type: ignore[misc,assignment]

#: The metric PBT compares (§5.4, §6.1): the mean reward per episode as Ray RLlib — which the
#: thesis tuned with — reports it: over the episodes that ended in the iteration, topped up with
#: the most recent earlier ones to at least ``smooth_episodes`` (RLlib's
#: ``metrics_num_episodes_for_smoothing``, 100). ``episode_reward_mean_iter`` is the raw mean of
#: the iteration's episodes alone.
METRIC = "episode_reward_mean"
SMOOTH_EPISODES = 100
#: PBT's clock: PPO iterations (one rollout + update).
TIME_ATTR = "iteration"
#: Thesis defaults (§5.4, app. A): those of the config's ``tune`` group.
POPULATION: int = TuneConfig.model_fields["population"].default
PERTURBATION_INTERVAL: int = TuneConfig.model_fields["perturbation_interval"].default
#: Figs. A.1–A.3 run to a few hundred iterations (best windows at 200–350).
ITERATIONS = 400
#: Where results go unless ``--out`` says otherwise.
DEFAULT_OUT = "runs/tune"

SETTINGS_FILE = "tune.json"
#: Every result of every trial as the driver receives it, one JSON object a line (append-only:
#: it survives crashes, clones, kills and resumes; Tune's own per-trial result.json does not).
HISTORY_FILE = "history.jsonl"
EXPERIMENT_NAME = "pbt"


# ----------------------------------------------------------------------------- search space


@dataclass(frozen=True)
class Param:
    """One searched hyperparameter: a list (sampled uniformly, perturbed by one step along it)
    or a uniform range (perturbed ×0.8 / ×1.2 and clipped back into it)."""

    key: str
    low: float | None = None
    high: float | None = None
    choices: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.choices is not None:
            if not self.choices:
                raise InputError(self.key, "needs at least one value")
        elif self.low is None or self.high is None or not self.low < self.high:
            raise InputError(self.key, f"needs LOW < HIGH, got {self.low}:{self.high}")

    def domain(self) -> Any:
        from ray import tune

        if self.choices is not None:
            return tune.choice(list(self.choices))
        return tune.uniform(float(self.low), float(self.high))  # type: ignore[arg-type]

    def mutation(self) -> Any:
        from ray import tune

        if self.choices is not None:
            return list(self.choices)
        return tune.uniform(float(self.low), float(self.high))  # type: ignore[arg-type]

    def clip(self, value: float) -> float:
        if self.choices is not None:
            return value if value in self.choices else min(self.choices, key=lambda c: abs(c - value))
        return float(min(max(value, self.low), self.high))  # type: ignore[type-var]

    def describe(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(f"{c:g}" for c in self.choices)
        return f"uniform [{self.low:g}, {self.high:g}]"

    def to_dict(self) -> dict[str, Any]:
        if self.choices is not None:
            return {"choices": list(self.choices)}
        return {"low": self.low, "high": self.high}

    @classmethod
    def from_search(cls, key: str, param: SearchParam) -> Param:
        """The config's search-space entry ``param`` of ``key``."""
        return cls(key, param.low, param.high, param.choices)


#: Table 5.1: the default ``tune.space`` of every agent's config.
TABLE_5_1: dict[str, Param] = {k: Param.from_search(k, p) for k, p in _TABLE_5_1.items()}

#: Short names for the figure, tables and result columns.
SHORT = {"ppo.learning_rate": "lr", "ppo.gamma": "gamma", "ppo.gae_lambda": "lambda",
         "ppo.clip_range": "clip", "ppo.ent_coef": "entropy"}


def parse_param(key: str, text: str) -> Param:
    """``LOW:HIGH`` (uniform) or ``V1,V2,...`` (a list) for ``key``."""
    text = text.strip()
    try:
        if ":" in text:
            lo, hi = text.split(":", 1)
            return Param(key, float(lo), float(hi))
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InputError("--space", f"{key}: expected LOW:HIGH or V1,V2,..., got {text!r}") from None
    return Param(key, choices=values)


def search_config(agent: str, edits: dict[str, str | Param] | None = None,
                  fixed: dict[str, Any] | None = None,
                  base: RunConfig | None = None) -> RunConfig:
    """The agent's config (or ``base``) with the flat dotted overrides ``fixed`` (which may
    edit ``tune.*`` too), and then the ``--space`` ``edits`` (key → ``"LOW:HIGH"``,
    ``"V1,V2"``, a :class:`Param`, or ``"off"`` to stop searching a key) on its ``tune.space``.
    Errors name ``--set KEY`` for ``fixed`` and ``--space`` for ``edits``."""
    try:
        config = make_config(agent, dict(fixed or {}), base=base)
    except InputError as err:
        raise InputError(f"--set {err.field}", err.message) from None
    sets: dict[str, Any] = {}
    for key, spec in (edits or {}).items():
        if isinstance(spec, Param):
            spec = spec.to_dict()
        elif isinstance(spec, str) and spec.strip().lower() in SPACE_OFF:
            spec = None
        sets[f"tune.space.{key}"] = spec
    if sets:
        try:
            config = make_config(agent, sets, base=config)
        except InputError as err:
            key = err.field.removeprefix("tune.space.")
            raise InputError("--space", f"{key}: {err.message}") from None
    return config


def search_space(agent: str, edits: dict[str, str | Param] | None = None,
                 fixed: dict[str, Any] | None = None,
                 base: RunConfig | None = None) -> dict[str, Param]:
    """The searched :class:`Param` s: ``tune.space`` of :func:`search_config` (by default
    Table 5.1); every value, as SB3 gets it, is checked against the rest of that config."""
    config = search_config(agent, edits, fixed, base)
    space = {k: Param.from_search(k, p) for k, p in config.tune.space.items()}
    if not space:
        raise InputError("--space" if edits else "tune.space", "nothing left to search")
    for key, param in space.items():
        field = "--space" if key in (edits or {}) else f"tune.space.{key}"
        values = param.choices if param.choices is not None else (param.low, param.high)
        for v in values:
            try:
                make_config(agent, {key: sb3_value(key, v)}, base=config)
            except InputError as err:
                what = err.message if err.field == key else f"{err.field} {err.message}"
                raise InputError(field, f"{key}={v:g}: {what}") from None
    return space


class ClipToSpace:
    """``custom_explore_fn`` of the scheduler: perturbed values back into their range."""

    def __init__(self, space: dict[str, Param]) -> None:
        self.space = dict(space)

    def __call__(self, config: dict[str, Any]) -> dict[str, Any]:
        for key, param in self.space.items():
            if key in config:
                config[key] = param.clip(config[key])
        return config


# ----------------------------------------------------------------------------- settings


@dataclass(frozen=True)
class TuneSettings:
    """Everything a tuning run needs; saved as ``out/tune.json`` (``--resume`` reads it)."""

    agent: str
    #: None: the config's ``tune.population`` (12, §5.4).
    population: int | None = None
    #: None: the config's ``tune.perturbation_interval`` (50).
    perturbation_interval: int | None = None
    iterations: int = ITERATIONS
    out: str = DEFAULT_OUT
    #: Where Ray keeps the experiment (trial checkpoints): a path or a URI (``s3://...``) every
    #: node of a cluster can reach. Default ``out/ray``.
    storage: str | None = None
    #: Flat dotted config overrides applied to every trial (``--set``; ``tune.*`` keys edit
    #: the search space and the defaults of ``population`` / ``perturbation_interval``).
    overrides: dict[str, Any] = field(default_factory=dict)
    #: Search space edits (``--space``) on top of the config's: key → ``LOW:HIGH`` /
    #: ``V1,V2`` / ``off``.
    space_edits: dict[str, str] = field(default_factory=dict)
    #: The config the overrides apply to, as JSON (``--config FILE``); None: the agent's defaults.
    config: dict[str, Any] | None = None
    seed: int = 0
    #: CPUs a trial asks Ray for (default: its ``train.n_envs``).
    cpus_per_trial: int | None = None
    #: Retries of a crashed trial from its last checkpoint.
    max_failures: int = 3
    checkpoint_interval: int = 10
    keep_checkpoints: int = 4
    #: Episodes the compared mean reward is smoothed over (see ``METRIC``; 1: the iteration's).
    smooth_episodes: int = SMOOTH_EPISODES
    quantile_fraction: float = 0.25
    resample_probability: float = 0.25
    synch: bool = True
    #: Test hooks: a crash ``{"trial_index", "iteration", "marker"}`` injected once, and a
    #: folder where every restore saves the restored policy's parameters
    #: (``<trial id>-<session>.pt`` and ``.json``).
    fault: dict[str, Any] | None = None
    record_restores: str | None = None

    def resolved(self) -> TuneSettings:
        """These settings with ``population`` and ``perturbation_interval`` filled in from the
        config's ``tune`` group where they are None."""
        if self.population is not None and self.perturbation_interval is not None:
            return self
        tune = self.base_config().tune
        return replace(self, population=tune.population if self.population is None
                       else self.population,
                       perturbation_interval=tune.perturbation_interval
                       if self.perturbation_interval is None else self.perturbation_interval)

    def check(self) -> None:
        if self.agent not in AGENTS:
            raise InputError("agent", f"unknown agent {self.agent!r}; allowed: {', '.join(AGENTS)}")
        if self.population is None or self.perturbation_interval is None:
            self.resolved().check()
            return
        for name, value, lo in (("--population", self.population, 2),
                                ("--perturbation-interval", self.perturbation_interval, 1),
                                ("--iterations", self.iterations, 1),
                                ("--max-failures", self.max_failures, 0),
                                ("--checkpoint-interval", self.checkpoint_interval, 1),
                                ("--keep-checkpoints", self.keep_checkpoints, 1),
                                ("--smooth-episodes", self.smooth_episodes, 1)):
            if int(value) < lo:
                raise InputError(name, f"must be at least {lo}, got {value}")
        if self.cpus_per_trial is not None and self.cpus_per_trial < 1:
            raise InputError("--cpus-per-trial", f"must be at least 1, got {self.cpus_per_trial}")
        if not 0.0 < self.quantile_fraction <= 0.5:
            raise InputError("--quantile", f"must be in (0, 0.5], got {self.quantile_fraction}")
        if not 0.0 <= self.resample_probability <= 1.0:
            raise InputError("--resample-probability",
                             f"must be in [0, 1], got {self.resample_probability}")

    @property
    def storage_path(self) -> str:
        if self.storage is None:
            return str((Path(self.out) / "ray").resolve())
        if "://" in self.storage:
            return self.storage
        return str(Path(self.storage).resolve())

    @property
    def experiment_path(self) -> str:
        return self.storage_path.rstrip("/") + "/" + EXPERIMENT_NAME

    def base_config(self) -> RunConfig:
        """The agent's config (or ``config``) with ``overrides`` (before any searched value)."""
        base = RunConfig(**self.config) if self.config is not None else None
        try:
            return make_config(self.agent, dict(self.overrides), base=base)
        except InputError as err:
            raise InputError(f"--set {err.field}", err.message) from None

    def search_config(self) -> RunConfig:
        """:meth:`base_config` with the ``--space`` edits and this run's population and
        perturbation interval in its ``tune`` group: what the run searches."""
        s = self.resolved()
        config = search_config(self.agent, self.space_edits, self.overrides,
                               RunConfig(**self.config) if self.config is not None else None)
        return config.model_copy(update={"tune": config.tune.model_copy(update={
            "population": s.population, "perturbation_interval": s.perturbation_interval})})

    def space(self) -> dict[str, Param]:
        """The searched parameters (:func:`search_space`)."""
        return search_space(self.agent, self.space_edits, self.overrides,
                            RunConfig(**self.config) if self.config is not None else None)

    def trial_cpus(self) -> int:
        return int(self.cpus_per_trial or max(1, self.base_config().train.n_envs))

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1, sort_keys=True)

    @classmethod
    def load(cls, path: Path) -> TuneSettings:
        data = json.loads(path.read_text(encoding="utf-8"))
        return cls(**data)


def trial_run_config(agent: str, overrides: dict[str, Any], hp: dict[str, Any], seed: int,
                     torch_threads: int | None = None,
                     base: RunConfig | dict[str, Any] | None = None) -> RunConfig:
    """The trainer's config of one trial: ``base`` (a config or its JSON; default the agent's)
    with ``overrides``, the searched values as SB3 gets them, the trial's seed."""
    values = {**overrides, **{k: sb3_value(k, v) for k, v in hp.items()}, "train.seed": int(seed)}
    if torch_threads and "train.torch_threads" not in overrides:
        values["train.torch_threads"] = int(torch_threads)
    if isinstance(base, dict):
        base = RunConfig(**base)
    return make_config(agent, values, base=base)


# ----------------------------------------------------------------------------- SB3 adapter


def latest_checkpoint_state(run_dir: Path) -> dict[str, Any]:
    """``state.json`` of the newest checkpoint of a trainer-layout run directory ({} if none)."""
    from piratenav.rl.train import latest_checkpoint

    found = latest_checkpoint(run_dir)
    return dict(found[1]) if found is not None else {}


def build_model(config: RunConfig, session: int = 0, checkpoint: Path | None = None
                ) -> tuple[Any, Any, dict[str, Any]]:
    """(model, vec env, checkpoint state) for ``config``; from the trainer-layout run directory
    ``checkpoint`` when given, whose weights (and VecNormalize statistics) are loaded under
    ``config``'s hyperparameters. ``session`` selects a fresh stream of episode seeds."""
    import torch
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecNormalize

    from piratenav.rl.envs import make_train_vec_env
    from piratenav.rl.policies import policy_spec
    from piratenav.rl.train import algorithm_class, hyperparameters, latest_checkpoint

    torch.set_num_threads(config.train.torch_threads or max(1, os.cpu_count() or 1))
    found = latest_checkpoint(checkpoint) if checkpoint is not None else None
    if checkpoint is not None and found is None:
        raise FileNotFoundError(f"no checkpoint in {checkpoint}")
    venv = make_train_vec_env(config.env_id, config.env, config.train.n_envs, config.train.seed,
                              session)
    state: dict[str, Any] = {}
    try:
        if config.train.normalize_reward:
            if found is not None and (found[0] / "vecnormalize.pkl").exists():
                venv = VecNormalize.load(str(found[0] / "vecnormalize.pkl"), venv)
                venv.training = True
                venv.gamma = config.ppo.gamma  # a clone may discount differently
            else:
                venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=config.ppo.gamma)
        algo = algorithm_class(config)
        if found is not None:
            ckpt, state = found
            model = algo.load(str(ckpt / "model.zip"), env=venv, device=config.train.device,
                              custom_objects=hyperparameters(config))
            model.num_timesteps = int(state["timesteps"])
            model.set_random_seed(config.train.seed * 4099 + session)
        else:
            policy, policy_kwargs = policy_spec(config.policy, config.ppo.log_std_init)
            model = algo(policy, venv, policy_kwargs=policy_kwargs, seed=config.train.seed,
                         device=config.train.device, verbose=0, **hyperparameters(config))
    except BaseException:
        venv.close()
        raise
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model, venv, state


def save_run_checkpoint(dest: Path, model: Any, config: RunConfig, state: dict[str, Any]) -> Path:
    """A trainer-layout run directory in ``dest`` (``config.json`` + one checkpoint): what a
    trial reports to Tune, what a clone restores and what ``piratenav train --resume`` takes."""
    from piratenav.rl.train import CONFIG, atomic_write_text, save_checkpoint

    dest.mkdir(parents=True, exist_ok=True)
    atomic_write_text(dest / CONFIG, config.to_json() + "\n")
    save_checkpoint(dest, model, dict(state), float(state.get("wall_time", 0.0)), [], config)
    return dest


def policy_fingerprint(state_dict: dict[str, Any]) -> str:
    """SHA-256 over a policy's tensors (names and bytes, in order)."""
    h = hashlib.sha256()
    for name, tensor in state_dict.items():
        h.update(name.encode())
        h.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


def _episode_collector() -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class Episodes(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[tuple[float, int, bool, float]] = []

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                ep = info.get("episode")
                if ep is not None:
                    self.rows.append((float(ep["r"]), int(ep["l"]), bool(info.get("success")),
                                      float(info.get("distance", math.nan))))
            return True

    return Episodes()


def _mean(values: Sequence[float]) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return float(sum(vals) / len(vals)) if vals else math.nan


def _trial_index(trial_id: str) -> int:
    try:
        return int(trial_id.rsplit("_", 1)[-1])
    except ValueError:
        return 0


def pbt_trial(config: dict[str, Any]) -> None:
    """Ray Tune function trainable: one PBT member, one ``tune.report`` per PPO iteration."""
    from ray import tune

    s = config["_tune"]
    space_keys = list(s["space"])
    hp = {k: config[k] for k in space_keys}
    trial_id = tune.get_context().get_trial_id()
    index = _trial_index(trial_id)
    #: this start of the trial (a fresh one, a clone, a pause, a crash retry or a resume)
    session = uuid.uuid4().hex[:8]
    run_config = trial_run_config(s["agent"], s["overrides"], hp, s["seed"] + index,
                                  torch_threads=s["cpus_per_trial"], base=s.get("config"))

    restored = tune.get_checkpoint()
    restored_from, restored_iteration, restored_sha = "", 0, ""
    if restored is not None:
        with restored.as_directory() as d:
            probe = latest_checkpoint_state(Path(d))
            restored_iteration = int(probe.get("iteration", 0))
            # episode seeds: the trial's own seed and the iteration it restarts at select a
            # stream no other start of this trial used (a crash retry replays the same one)
            model, venv, state = build_model(run_config, min(restored_iteration, 4095), Path(d))
        restored_from = str(state.get("trial_id", ""))
        params = model.policy.state_dict()
        restored_sha = policy_fingerprint(params)
        if s.get("record_restores"):
            import torch

            rec = Path(s["record_restores"])
            rec.mkdir(parents=True, exist_ok=True)
            torch.save({k: v.detach().clone() for k, v in params.items()},
                       rec / f"{trial_id}-{session}.pt")
            (rec / f"{trial_id}-{session}.json").write_text(json.dumps(
                {"trial": trial_id, "from": restored_from, "iteration": restored_iteration,
                 "sha": restored_sha, "hp": hp, "session": session}) + "\n", encoding="utf-8")
    else:
        model, venv, state = build_model(run_config, 0)
    iteration = int(state.get("iteration", 0))
    episodes_total = int(state.get("episodes", 0))
    wall_before = float(state.get("wall_time", 0.0))
    t_session = time.monotonic()
    steps_per_iter = run_config.ppo.n_steps * run_config.train.n_envs
    period, every, last = s["perturbation_interval"], s["checkpoint_interval"], s["iterations"]
    fault = s.get("fault") or {}
    smooth = int(s.get("smooth_episodes", SMOOTH_EPISODES))
    # (reward, success) of the lineage's most recent episodes, carried through checkpoints
    recent: list[list[float]] = [list(e) for e in state.get("recent_episodes", [])][-smooth:]
    hp_report = {k: hp[k] for k in space_keys}
    hp_report.update({f"sb3.{k.split('.', 1)[1]}": sb3_value(k, v) for k, v in hp.items()})
    collector = _episode_collector()
    try:
        while iteration < last:
            if (fault and fault.get("trial_index") == index and fault.get("iteration") == iteration + 1
                    and not Path(fault["marker"]).exists()):
                Path(fault["marker"]).write_text(f"{trial_id} {iteration + 1}\n", encoding="utf-8")
                raise RuntimeError(f"injected fault in trial {trial_id} at iteration {iteration + 1}")
            t0 = time.monotonic()
            collector.rows = []
            model.learn(total_timesteps=steps_per_iter, callback=collector,
                        reset_num_timesteps=False, progress_bar=False)
            iteration += 1
            rows = collector.rows
            episodes_total += len(rows)
            recent = (recent + [[r[0], float(r[2])] for r in rows])[-max(smooth, len(rows)):]
            window = recent[-max(smooth, len(rows)):]
            dt = time.monotonic() - t0
            metrics: dict[str, Any] = {
                TIME_ATTR: iteration,
                METRIC: _mean([e[0] for e in window]),
                "episode_reward_mean_iter": _mean([r[0] for r in rows]),
                "episodes_smoothed": len(window),
                "episodes_this_iter": len(rows),
                "episodes_total": episodes_total,
                "success_rate": _mean([e[1] for e in window]),
                "success_rate_iter": (sum(r[2] for r in rows) / len(rows)) if rows else math.nan,
                "distance_mean": _mean([r[3] for r in rows]),
                "episode_len_mean": _mean([float(r[1]) for r in rows]),
                "timesteps": int(model.num_timesteps),
                "iteration_s": round(dt, 3),
                "steps_per_s": round(steps_per_iter / dt, 1) if dt > 0 else math.nan,
                "session": session,
                "restored_from": restored_from,
                "restored_iteration": restored_iteration,
                "restored_sha": restored_sha,
                "trial_index": index,
                **hp_report,
            }
            if iteration % period == 0 or iteration % every == 0 or iteration >= last:
                wall = wall_before + time.monotonic() - t_session
                ck_state = {"iteration": iteration, "episodes": episodes_total,
                            "trial_id": trial_id, "trial_index": index, "session": session,
                            "seed": run_config.train.seed, "resume": 0, "wall_time": wall,
                            "recent_episodes": recent[-smooth:], "hp": hp}
                with tempfile.TemporaryDirectory(prefix="piratenav-ckpt-") as tmp:
                    save_run_checkpoint(Path(tmp), model, run_config, ck_state)
                    tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(tmp))
            else:
                tune.report(metrics)
    finally:
        venv.close()


# ----------------------------------------------------------------------------- the run


class _PBT:
    """Factory of the scheduler (a subclass made lazily so importing this module needs no Ray)."""

    @staticmethod
    def make(settings: TuneSettings, space: dict[str, Param]) -> Any:
        from ray.tune.schedulers import PopulationBasedTraining

        class ResumablePBT(PopulationBasedTraining):  # type: ignore[misc]
            """PBT whose clock survives :meth:`Tuner.restore`: Tune does not save a scheduler's
            state, so a restored trial would otherwise look due for a perturbation at once."""

            def on_trial_add(self, tune_controller: Any, trial: Any) -> None:
                super().on_trial_add(tune_controller, trial)
                done = (trial.last_result or {}).get(self._time_attr)
                if done:
                    boundary = int(done) // int(self._perturbation_interval) * int(
                        self._perturbation_interval)
                    state = self._trial_state[trial]
                    state.last_perturbation_time = boundary
                    state.last_train_time = boundary
                    self._next_perturbation_sync = max(
                        self._next_perturbation_sync, boundary + self._perturbation_interval)

        return ResumablePBT(
            time_attr=TIME_ATTR, metric=METRIC, mode="max",
            perturbation_interval=settings.perturbation_interval,
            hyperparam_mutations={k: p.mutation() for k, p in space.items()},
            quantile_fraction=settings.quantile_fraction,
            resample_probability=settings.resample_probability,
            custom_explore_fn=ClipToSpace(space), synch=settings.synch, log_config=True)


class HistoryCallback(_TuneCallback):  # type: ignore[misc,valid-type]
    """Driver-side: appends every trial result to ``HISTORY_FILE`` (flushed line by line)."""

    def __init__(self, path: str) -> None:
        self.path = path

    def on_trial_result(self, iteration: int, trials: Any, trial: Any, result: dict[str, Any],
                        **info: Any) -> None:
        row = {k: v for k, v in result.items()
               if k in _ROW_KEYS or k.startswith(("ppo.", "sb3.", "policy.", "train."))}
        row.update(trial_id=trial.trial_id, time_total_s=result.get("time_total_s"),
                   training_iteration=result.get("training_iteration"), wall=time.time())
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row, default=str) + "\n")


def _init_ray(address: str | None, verbose: bool) -> bool:
    """Connect to ``address`` or start Ray on this machine; True when this call started it."""
    import ray

    if ray.is_initialized():
        return False
    # Ray's own convention: RAY_ADDRESS names the cluster when no address is given
    address = address or os.environ.get("RAY_ADDRESS") or None
    os.environ.setdefault("RAY_DEDUP_LOGS", "1")
    common: dict[str, Any] = {"include_dashboard": False, "log_to_driver": verbose,
                              "logging_level": "WARNING" if not verbose else "INFO"}
    try:
        if address:
            ray.init(address=address, **common)
        else:
            # "local": a new Ray of our own, even where `ray start` left a cluster (or its
            # stale address file) on this machine; --address auto joins that one instead
            ray.init(address="local", num_cpus=os.cpu_count() or 1,
                     object_store_memory=256 * 1024**2, **common)
    except (ConnectionError, ValueError, RuntimeError) as err:
        raise InputError("--address" if address else "ray", f"could not start Ray: {err}") from None
    return True


def _trainable(settings: TuneSettings) -> Any:
    from ray import tune

    return tune.with_resources(pbt_trial, {"cpu": settings.trial_cpus()})


@dataclass
class TuneOutcome:
    out: Path
    experiment: str
    best: dict[str, Any]
    summary: dict[str, Any]


def prepare(settings: TuneSettings, resume: bool) -> TuneSettings:
    """Check the flags against the output folder; with ``resume`` the saved settings win."""
    out = Path(settings.out)
    saved_path = out / SETTINGS_FILE
    if resume:
        if not saved_path.exists():
            raise InputError("--resume", f"{out} holds no tuning run ({SETTINGS_FILE} missing)")
        saved = TuneSettings.load(saved_path)
        return replace(saved, out=settings.out).resolved()
    settings = settings.resolved()
    settings.check()
    if saved_path.exists():
        raise InputError("--out", f"{out} already holds a tuning run; continue it with --resume "
                                  f"or choose another --out")
    return settings


def run_tune(settings: TuneSettings, resume: bool = False, address: str | None = None,
             verbose: bool = True) -> TuneOutcome:
    """Run (or with ``resume`` continue) a PBT run; write its outputs; see the module doc."""
    settings = prepare(settings, resume)
    base = settings.base_config()
    space = settings.space()
    out = Path(settings.out)
    out.mkdir(parents=True, exist_ok=True)
    if not resume:
        (out / SETTINGS_FILE).write_text(settings.to_json() + "\n", encoding="utf-8")
    address = address or os.environ.get("RAY_ADDRESS") or None
    started = _init_ray(address, verbose)
    try:
        from ray import tune

        trainable = _trainable(settings)
        exp = settings.experiment_path
        t0 = time.monotonic()
        if resume:
            if not tune.Tuner.can_restore(exp):
                raise InputError("--resume", f"no restorable Ray experiment at {exp}")
            tuner = tune.Tuner.restore(exp, trainable=trainable, resume_unfinished=True,
                                       resume_errored=True)
        else:
            internal = {
                "agent": settings.agent, "overrides": dict(settings.overrides),
                "config": settings.config,
                "space": {k: p.to_dict() for k, p in space.items()}, "seed": settings.seed,
                "cpus_per_trial": settings.trial_cpus(),
                "perturbation_interval": settings.perturbation_interval,
                "checkpoint_interval": settings.checkpoint_interval,
                "smooth_episodes": settings.smooth_episodes,
                "iterations": settings.iterations, "fault": settings.fault,
                "record_restores": settings.record_restores}
            tuner = tune.Tuner(
                trainable,
                param_space={**{k: p.domain() for k, p in space.items()}, "_tune": internal},
                tune_config=tune.TuneConfig(scheduler=_PBT.make(settings, space),
                                            num_samples=settings.population, reuse_actors=True),
                run_config=tune.RunConfig(
                    name=EXPERIMENT_NAME, storage_path=settings.storage_path,
                    stop={TIME_ATTR: settings.iterations},
                    checkpoint_config=tune.CheckpointConfig(
                        num_to_keep=settings.keep_checkpoints),
                    failure_config=tune.FailureConfig(max_failures=settings.max_failures),
                    callbacks=[HistoryCallback(str((out / HISTORY_FILE).resolve()))],
                    verbose=1 if verbose else 0))
        grid = tuner.fit()
        wall = time.monotonic() - t0
        import ray

        cluster_cpus = int(ray.cluster_resources().get("CPU", 0))
        errors = [str(r.error).splitlines()[0][:300] for r in grid if r.error is not None]
    finally:
        if started:
            import ray

            ray.shutdown()
    prev = {}
    if resume and (out / "summary.json").exists():
        prev = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    extra = {
        "wall_time_s": round(wall + float(prev.get("wall_time_s", 0.0)), 1),
        "sessions": int(prev.get("sessions", 0)) + 1,
        "cluster_cpus": cluster_cpus, "cpus_per_trial": settings.trial_cpus(),
        "trials_at_once": max(1, cluster_cpus // settings.trial_cpus()),
        "address": address or "local", "errors": errors,
        "steps_per_iteration": base.ppo.n_steps * base.train.n_envs,
    }
    best, summary = collect(settings, extra)
    return TuneOutcome(out, settings.experiment_path, best, summary)


# ----------------------------------------------------------------------------- outputs

_ROW_KEYS = (TIME_ATTR, METRIC, "episode_reward_mean_iter", "episodes_smoothed",
             "episodes_this_iter", "episodes_total", "success_rate", "success_rate_iter",
             "distance_mean", "episode_len_mean", "timesteps", "iteration_s", "steps_per_s", "session", "restored_from", "restored_iteration", "restored_sha",
             "trial_index")


def read_history(out: str | Path) -> list[dict[str, Any]]:
    """Every result the driver(s) received, in order (a torn last line of a kill is skipped)."""
    rows: list[dict[str, Any]] = []
    path = Path(out) / HISTORY_FILE
    if not path.exists():
        return rows
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                rows.append(json.loads(line))
            except ValueError:
                continue
    return rows


def _num(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def trial_timelines(rows: list[dict[str, Any]], space_keys: Sequence[str]
                    ) -> dict[str, list[dict[str, Any]]]:
    """Per trial, one row per iteration (the last one reported: a crash or a resume redoes a
    few), in iteration order, with ``segment``: the number of clones the trial went through."""
    by_trial: dict[str, dict[int, dict[str, Any]]] = {}
    order: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        tid = str(r.get("trial_id", ""))
        if TIME_ATTR not in r:
            continue
        order.setdefault(tid, []).append(r)
    out: dict[str, list[dict[str, Any]]] = {}
    for tid, seq in order.items():
        segment = 0
        last_session = None
        last_source: tuple[str, Any] = ("", 0)
        keep: dict[int, dict[str, Any]] = {}
        for r in seq:
            if r.get("session") != last_session:
                # a new session: a clone when it started from another trial's checkpoint that
                # the previous session did not (a crash retry restores the same one again)
                last_session = r.get("session")
                source = (str(r.get("restored_from") or ""), r.get("restored_iteration"))
                if source[0] and source[0] != tid and source != last_source:
                    segment += 1
                last_source = source
            row = {"trial": tid, "trial_index": int(r.get("trial_index", _trial_index(tid))),
                   "segment": segment}
            for k in _ROW_KEYS:
                row[k] = r.get(k)
            for k in space_keys:
                row[k] = r.get(k)
                row[f"sb3.{k.split('.', 1)[1]}"] = r.get(f"sb3.{k.split('.', 1)[1]}")
            row["time_total_s"] = r.get("time_total_s")
            keep[int(r[TIME_ATTR])] = row
        by_trial[tid] = keep
        out[tid] = [keep[i] for i in sorted(keep)]
    return out


def perturbation_events(timelines: dict[str, list[dict[str, Any]]], space_keys: Sequence[str]
                        ) -> list[dict[str, Any]]:
    """Every clone: the first row of a session that started from another trial's checkpoint."""
    events = []
    for tid, seq in timelines.items():
        prev = None
        for row in seq:
            if prev is not None and row["segment"] != prev["segment"]:
                donor, at = str(row["restored_from"]), int(row["restored_iteration"])
                donor_row = next((r for r in timelines.get(donor, []) if r[TIME_ATTR] == at), None)
                events.append({
                    "trial": tid, "trial_index": row["trial_index"],
                    "donor": donor, "donor_index": _trial_index(donor), "iteration": at,
                    "reward_before": prev[METRIC],
                    "donor_reward": donor_row[METRIC] if donor_row else None,
                    "old": {k: prev[k] for k in space_keys},
                    "donor_hp": {k: donor_row[k] for k in space_keys} if donor_row else None,
                    "new": {k: row[k] for k in space_keys}})
            prev = row
    return sorted(events, key=lambda e: (e["iteration"], e["trial_index"]))


def pick_best(timelines: dict[str, list[dict[str, Any]]], space_keys: Sequence[str],
              period: int) -> dict[str, Any]:
    """§6.2: the trial and perturbation window (constant hyperparameters) with the highest mean
    reward per episode — "an intermediary agent may perform better than the ones at the end"."""
    groups: dict[tuple[str, int, int], list[dict[str, Any]]] = {}
    for tid, seq in timelines.items():
        for row in seq:
            window = (int(row[TIME_ATTR]) - 1) // period
            groups.setdefault((tid, int(row["segment"]), window), []).append(row)
    longest = max((len(v) for v in groups.values()), default=0)
    need = max(1, min(period, longest) // 2)
    best: tuple[float, tuple[str, int, int]] | None = None
    for key, g in groups.items():
        vals = [_num(r[METRIC]) for r in g]
        vals = [v for v in vals if not math.isnan(v)]
        if len(g) < need or not vals:
            continue
        score = sum(vals) / len(vals)
        if best is None or score > best[0]:
            best = (score, key)
    if best is None:
        raise InputError("tune", "no trial reported a finished episode: raise --iterations or "
                                 "lower env.max_episode_seconds")
    score, (tid, _segment, window) = best
    g = groups[(tid, _segment, window)]
    row = g[-1]
    return {
        "trial": tid, "trial_index": row["trial_index"],
        "iterations": [int(g[0][TIME_ATTR]), int(g[-1][TIME_ATTR])],
        "mean_reward_per_episode": score,
        "success_rate": _mean([_num(r["success_rate"]) for r in g]),
        "searched": {k: row[k] for k in space_keys},
        "applied": {k: sb3_value(k, row[k]) for k in space_keys},
    }


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow(r)


def collect(settings: TuneSettings, extra: dict[str, Any] | None = None
            ) -> tuple[dict[str, Any], dict[str, Any]]:
    """Write ``progress.csv/json``, ``perturbations.json``, ``best.json``, ``best_config.json``,
    ``pbt.png`` and ``summary.json`` from the Ray experiment; returns (best, summary)."""
    settings = settings.resolved()
    out = Path(settings.out)
    space = settings.space()
    keys = list(space)
    timelines = trial_timelines(read_history(out), keys)
    flat = [r for tid in sorted(timelines, key=_trial_index) for r in timelines[tid]]
    events = perturbation_events(timelines, keys)
    _write_csv(out / "progress.csv", flat)
    (out / "progress.json").write_text(json.dumps(
        {"metric": METRIC, "time_attr": TIME_ATTR, "rows": flat}, indent=None) + "\n",
        encoding="utf-8")
    (out / "perturbations.json").write_text(json.dumps(events, indent=1) + "\n", encoding="utf-8")
    best = pick_best(timelines, keys, settings.perturbation_interval)
    # the run's config with the best values as SB3 got them (its tune group: the space searched);
    # the trial's own seed is not a hyperparameter: the trainer's default stays
    config = make_config(settings.agent, dict(best["applied"]), base=settings.search_config())
    (out / "best_config.json").write_text(config.to_json() + "\n", encoding="utf-8")
    sets = {**{k: v for k, v in settings.overrides.items() if not k.startswith("tune.")},
            **best["applied"]}
    if settings.config is not None:  # a --config base: the file says it all
        command = f"piratenav train --config {shlex.quote(str(out / 'best_config.json'))}"
    else:
        command = f"piratenav train {settings.agent} " + " ".join(
            "--set " + shlex.quote(f"{k}={v}" if isinstance(v, str) else
                                   f"{k}={json.dumps(v, separators=(',', ':'))}")
            for k, v in sets.items())
    best = {**best, "config": str(out / "best_config.json"), "train_command": command,
            "lambda_note": f"ppo.gae_lambda searched in Table 5.1's range, given to SB3 as "
                           f"min(lambda, {SB3_MAX_LAMBDA:g})"}
    (out / "best.json").write_text(json.dumps(best, indent=1) + "\n", encoding="utf-8")
    plot_pbt(timelines, events, out / "pbt.png", settings)
    from piratenav.rl.train import machine

    try:
        import ray

        ray_version = ray.__version__
    except ImportError:  # pragma: no cover
        ray_version = "?"
    summary = {
        "agent": settings.agent, "population": settings.population,
        "perturbation_interval": settings.perturbation_interval,
        "iterations": settings.iterations, "metric": METRIC,
        "space": {k: p.describe() for k, p in space.items()},
        "trials": len(timelines),
        "iterations_done": {str(_trial_index(t)): (int(s[-1][TIME_ATTR]) if s else 0)
                            for t, s in timelines.items()},
        "timesteps_total": int(sum(_num(s[-1]["timesteps"]) for s in timelines.values() if s)),
        "complete": bool(timelines) and len(timelines) == settings.population and all(
            s and int(s[-1][TIME_ATTR]) >= settings.iterations for s in timelines.values()),
        "perturbations": len(events), "best": best, "experiment": settings.experiment_path,
        "machine": machine(), "ray": ray_version, **(extra or {}),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    return best, summary


def plot_pbt(timelines: dict[str, list[dict[str, Any]]], events: list[dict[str, Any]],
             path: Path, settings: TuneSettings) -> None:
    """Figs. A.1–A.3: the mean reward per episode PBT compares against iteration, one line per
    trial (its ID), perturbation rounds dotted, every clone marked (dashed from its donor's
    point). Below, the raw mean of the episodes that ended in each iteration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(2, 1, figsize=(10, 8.5), dpi=110, sharex=True,
                             gridspec_kw={"height_ratios": [1.25, 1]})
    cmap = plt.get_cmap("tab20" if len(timelines) > 10 else "tab10")
    colour: dict[str, Any] = {}
    rounds = sorted({e["iteration"] for e in events})
    for panel, ax in enumerate(axes):
        for n, tid in enumerate(sorted(timelines, key=_trial_index)):
            seq = timelines[tid]
            colour[tid] = cmap(n % cmap.N)
            xs = [int(r[TIME_ATTR]) for r in seq]
            key = METRIC if panel == 0 else "episode_reward_mean_iter"
            ys = [_num(r.get(key)) for r in seq]
            ax.plot(xs, ys, lw=1.3 if panel == 0 else 0.9, color=colour[tid],
                    label=f"{_trial_index(tid):02d}")
        for i, x in enumerate(rounds):
            ax.axvline(x, color="0.55", ls=":", lw=1, label="perturbation" if i == 0 else None)
        for i, e in enumerate(events):
            seq = timelines[e["trial"]]
            at = [j for j, r in enumerate(seq) if int(r[TIME_ATTR]) == e["iteration"] + 1]
            if not at:
                continue
            y = _num(seq[at[0]].get(METRIC if panel == 0 else "episode_reward_mean_iter"))
            if panel == 0 and e.get("donor_reward") is not None:
                ax.plot([e["iteration"], e["iteration"] + 1], [_num(e["donor_reward"]), y],
                        ls="--", lw=0.8, color=colour.get(e["trial"], "k"))
            ax.plot([e["iteration"] + 1], [y], marker="v", ms=6, color=colour.get(e["trial"], "k"),
                    mec="k", mew=0.6, ls="none",
                    label="clone (dashed: from its donor)" if i == 0 else None)
        ax.grid(alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    smooth = settings.smooth_episodes
    axes[0].set_ylabel(f"mean reward per episode\n(≥ {smooth} latest episodes)" if smooth > 1
                       else "mean reward per episode")
    axes[1].set_ylabel("mean reward per episode\n(episodes of the iteration only)")
    axes[1].set_xlabel("iteration (one PPO rollout + update)")
    axes[0].set_title(f"PBT, {settings.agent}: {len(timelines)} trials, perturbation every "
                      f"{settings.perturbation_interval} iterations")
    axes[0].legend(title="trial", fontsize=7, ncol=1, loc="upper left",
                   bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ----------------------------------------------------------------------------- tune-compare


def _spread(values: Sequence[float]) -> dict[str, Any]:
    import numpy as np

    x = np.asarray(values, float)
    return {"mean": float(x.mean()), "std": float(x.std(ddof=1)) if x.size > 1 else 0.0,
            "min": float(x.min()), "max": float(x.max()), "n": int(x.size),
            "values": [float(v) for v in x]}


def compare(agent: str, tuned: RunConfig, seeds: int = 3, out: str | Path | None = None,
            timesteps: int | None = None, eval_episodes: int = 50,
            overrides: dict[str, Any] | None = None, eval_seed_base: int = 1000,
            verbose: bool = True, jobs: int = 1, stochastic: bool = False) -> dict[str, Any]:
    """Table 6.2: the baseline (Table 6.1's previous-work hyperparameters; everything else as in
    ``tuned``) and ``tuned``, each trained on seeds ``0..seeds-1`` and evaluated on fresh seeds
    (``eval_episodes`` episodes each, the evaluation seed space); success rates per seed and
    their spread. Training runs are kept (and resumed if interrupted) under ``out``; ``jobs``
    of them run at once (separate processes; mind ``train.n_envs`` and ``train.torch_threads``
    against the cores)."""

    if tuned.agent != agent:
        raise InputError("--tuned", f"is a config of {tuned.agent}, not {agent}")
    if seeds < 1:
        raise InputError("--seeds", f"must be at least 1, got {seeds}")
    if eval_episodes < 1:
        raise InputError("--eval-episodes", f"must be at least 1, got {eval_episodes}")
    if jobs < 1:
        raise InputError("--jobs", f"must be at least 1, got {jobs}")
    if overrides:
        try:
            tuned = make_config(agent, dict(overrides), base=tuned)
        except InputError as err:
            raise InputError(f"--set {err.field}", err.message) from None
    if timesteps is not None:
        tuned = tuned.model_copy(update={"train": tuned.train.model_copy(
            update={"timesteps": int(timesteps)})})
    baseline = make_config(agent, {"hparams": "previous"}, base=tuned)
    out = Path(out or f"runs/tune-compare/{agent}")
    out.mkdir(parents=True, exist_ok=True)
    arms = {"baseline": baseline, "tuned": tuned}
    ppo_keys = ("learning_rate", "gamma", "gae_lambda", "clip_range", "ent_coef")
    report: dict[str, Any] = {
        "agent": agent, "seeds": list(range(seeds)), "eval_episodes_per_seed": eval_episodes,
        "actions": "stochastic (sampled)" if stochastic else "deterministic (the policy's mean)",
        "timesteps": tuned.train.timesteps,
        "hyperparameters": {name: {k: getattr(c.ppo, k) for k in ppo_keys}
                            for name, c in arms.items()},
        "arms": {}}
    from piratenav.rl.config import load_config

    jobs_list: list[tuple[str, int, RunConfig, Path]] = []
    for name, base in arms.items():
        for seed in range(seeds):
            config = base.model_copy(update={"train": base.train.model_copy(update={"seed": seed})})
            run_dir = out / f"{name}-seed{seed}"
            if (run_dir / "config.json").exists() and load_config(
                    str(run_dir / "config.json")) != config:
                raise InputError("--out", f"{run_dir} holds a run of another config (other "
                                          f"--timesteps, --set or --tuned?); choose another --out")
            jobs_list.append((name, seed, config, run_dir))
    t0 = time.monotonic()
    args = [(c.to_json(), str(d), eval_episodes, eval_seed_base + seed, not stochastic)
            for _, seed, c, d in jobs_list]
    if jobs <= 1:
        results = []
        for (name, seed, _, _), a in zip(jobs_list, args):
            results.append(_train_and_evaluate(*a))
            if verbose:
                print(f"{name} seed {seed}: evaluation success {results[-1][0]['success_rate']:.1%} "
                      f"({results[-1][0]['episodes']} episodes)", flush=True)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=jobs,
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            results = list(pool.map(_train_and_evaluate, *zip(*args)))
    for name in arms:
        mine = [(j, r) for j, r in zip(jobs_list, results) if j[0] == name]
        rates = [r[0]["success_rate"] for _, r in mine]
        train_rates = [float(r[1].get("training", {}).get("success_rate", math.nan))
                       for _, r in mine]
        runs = [{"seed": j[1], "run": str(j[3]), "eval": r[0], "training": r[1].get("training"),
                 "train_wall_time_s": r[1].get("wall_time"), "timesteps": r[1].get("timesteps")}
                for j, r in mine]
        report["arms"][name] = {"success_rate": _spread(rates),
                                "training_success_rate": _spread(train_rates), "runs": runs}
    report["wall_time_s"] = round(time.monotonic() - t0, 1)
    b = report["arms"]["baseline"]["success_rate"]
    t = report["arms"]["tuned"]["success_rate"]
    report["difference"] = t["mean"] - b["mean"]
    report["paired_difference"] = _spread([x - y for x, y in zip(t["values"], b["values"])])
    name = "compare-stochastic" if stochastic else "compare"
    (out / f"{name}.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    (out / f"{name}.md").write_text(compare_table(report), encoding="utf-8")
    return report


def compare_table(report: dict[str, Any]) -> str:
    """Table 6.2 as markdown."""
    b = report["arms"]["baseline"]["success_rate"]
    t = report["arms"]["tuned"]["success_rate"]
    n = b["n"]

    def cell(s: dict[str, Any]) -> str:
        return (f"{s['mean']:.1%} ± {s['std']:.1%} (min {s['min']:.1%}, max {s['max']:.1%})"
                if s["n"] > 1 else f"{s['mean']:.1%}")

    tb = report["arms"]["baseline"]["training_success_rate"]
    tt = report["arms"]["tuned"]["training_success_rate"]
    lines = [f"Success rate of {report['agent']}: {n} training seed(s) per config, "
             f"{report['timesteps']} training steps each; evaluation on "
             f"{report['eval_episodes_per_seed']} fresh episodes per seed with "
             f"{report.get('actions', 'deterministic actions')} (mean ± sample std over seeds).",
             "", "| success rate | before tuning | after tuning |", "|---|---|---|",
             f"| evaluation, fresh seeds | {cell(b)} | {cell(t)} |",
             f"| training, all episodes (§6.1) | {cell(tb)} | {cell(tt)} |", "",
             f"Evaluation, tuned minus baseline, paired by seed: "
             f"{cell(report['paired_difference'])}.", ""]
    return "\n".join(lines)


def _train_and_evaluate(config_json: str, run_dir: str, episodes: int, seed: int,
                        deterministic: bool = True) -> tuple[dict[str, Any], dict[str, Any]]:
    """One compare run: train (or resume, or reuse) it, then evaluate it; (eval, summary)."""
    from piratenav.rl.train import latest_checkpoint, train

    config = RunConfig(**json.loads(config_json))
    path = Path(run_dir)
    if not (path / "summary.json").exists():
        resume = (path / "config.json").exists() and latest_checkpoint(path) is not None
        train(None if resume else config, path, resume=resume, progress=False)
    summary = json.loads((path / "summary.json").read_text(encoding="utf-8"))
    return _evaluate(path, config, episodes, seed, deterministic), summary


def _evaluate(run_dir: Path, config: RunConfig, episodes: int, seed: int,
              deterministic: bool = True) -> dict[str, Any]:
    """Success rate of the run's final policy on ``episodes`` fresh episodes of evaluation seed
    ``seed`` (:func:`piratenav.rl.evaluate.evaluate`), mean or sampled actions; cached."""
    from piratenav.rl.evaluate import evaluate

    cache = run_dir / f"eval-seed{seed}-{episodes}{'' if deterministic else '-stochastic'}.json"
    if cache.exists():
        return dict(json.loads(cache.read_text(encoding="utf-8")))
    result = dict(evaluate(config.agent, policy=run_dir, episodes=episodes, seed=seed,
                           deterministic=deterministic, log=None))
    keep = {k: v for k, v in result.items() if isinstance(v, (int, float, str, bool))}
    keep.update(seed=seed, episodes=int(result["episodes"]),
                success_rate=float(result["success_rate"]))
    cache.write_text(json.dumps(keep, indent=1) + "\n", encoding="utf-8")
    return keep
