"""A PBT run on Ray Tune: the scheduler, the driver's result log, and the run itself (thesis
§5.4, app. A).

Ray Tune's :class:`~ray.tune.schedulers.PopulationBasedTraining`, synchronous by default (the
whole population is compared at the same iteration, as §5.4 describes): every
``perturbation_interval`` iterations the worst quarter copies the weights and hyperparameters of
a random member of the best quarter, which are then perturbed (×0.8 / ×1.2, one step along a
list, or with probability 0.25 drawn afresh) and clipped back into the space. A trial that
fails — an exception or its worker process killed — is retried from its last checkpoint up to
``max_failures`` times (:class:`ray.tune.FailureConfig`); a killed driver continues with
``resume`` (:meth:`ray.tune.Tuner.restore`).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from piratenav.errors import InputError
from piratenav.rl.config import SearchParam
from piratenav.rl.tune.cluster import init_ray
from piratenav.rl.tune.results import ROW_KEYS, collect
from piratenav.rl.tune.settings import (
    EXPERIMENT_NAME,
    HISTORY_FILE,
    METRIC,
    SETTINGS_FILE,
    TIME_ATTR,
    TuneSettings,
)
from piratenav.rl.tune.space import ClipToSpace
from piratenav.rl.tune.trial import pbt_trial

try:  # Ray is needed to tune, not to import this module
    from ray.tune import Callback as _TuneCallback
except ImportError:  # pragma: no cover
    _TuneCallback = object  # type: ignore[misc,assignment]


class _PBT:
    """Factory of the scheduler (a subclass made lazily so importing this module needs no Ray)."""

    @staticmethod
    def make(settings: TuneSettings, space: dict[str, SearchParam]) -> Any:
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
               if k in ROW_KEYS or k.startswith(("ppo.", "sb3.", "policy.", "train."))}
        row.update(trial_id=trial.trial_id, time_total_s=result.get("time_total_s"),
                   training_iteration=result.get("training_iteration"), wall=time.time())
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row, default=str) + "\n")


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
    started = init_ray(address, verbose)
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
                "space": {k: p.model_dump() for k, p in space.items()}, "seed": settings.seed,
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

