"""A tuning run's settings (``out/tune.json``), its constants and the trainer config of a trial
(thesis §5.4, app. A)."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

from piratenav.errors import InputError
from piratenav.rl.config import AGENTS, RunConfig, SearchParam, TuneConfig, make_config
from piratenav.rl.tune.space import search_config, search_space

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

#: The run's settings in ``out`` (what ``--resume`` reads).
SETTINGS_FILE = "tune.json"
#: Every result of every trial as the driver receives it, one JSON object a line (append-only:
#: it survives crashes, clones, kills and resumes; Tune's own per-trial result.json does not).
HISTORY_FILE = "history.jsonl"
#: Ray's experiment folder under the storage path.
EXPERIMENT_NAME = "pbt"


def trial_index(trial_id: str) -> int:
    """The population index of a Ray trial id (``..._00003`` → 3)."""
    try:
        return int(trial_id.rsplit("_", 1)[-1])
    except ValueError:
        return 0


def as_float(value: Any) -> float:
    """``value`` as a float; NaN where it is none (a missing result field)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def finite_mean(values: Sequence[float]) -> float:
    """The mean of the values that are not NaN (NaN when there are none)."""
    vals = [v for v in values if not math.isnan(v)]
    return float(sum(vals) / len(vals)) if vals else math.nan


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
    #: Test hooks: a fault ``{"trial_index", "iteration", "marker", "kind"}`` injected once
    #: (see :func:`piratenav.rl.tune.trial.inject_fault`), and a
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

    def space(self) -> dict[str, SearchParam]:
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
    with ``overrides``, the searched values and the trial's seed. The searched values are kept
    as searched: SB3 gets what :func:`piratenav.rl.train.hyperparameters` makes of them, as
    in ``piratenav train`` (λ: :func:`~piratenav.rl.config.sb3_gae_lambda`)."""
    values = {**overrides, **hp, "train.seed": int(seed)}
    if torch_threads and "train.torch_threads" not in overrides:
        values["train.torch_threads"] = int(torch_threads)
    if isinstance(base, dict):
        base = RunConfig(**base)
    return make_config(agent, values, base=base)

