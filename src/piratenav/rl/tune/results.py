"""What a tuning run leaves in ``out`` (thesis §6.2, figs. A.1–A.3): every trial's timeline,
the perturbations, the best window and its config, and the run's summary.

Every result the driver receives is appended to ``history.jsonl`` (it survives crashes, clones,
kills and resumes); the files here are rebuilt from it: ``progress.csv`` / ``progress.json``
(every trial's every iteration), ``perturbations.json`` (every clone: who, from whom, when, old
and new hyperparameters), ``best.json`` and ``best_config.json`` (the trainer's
:class:`~piratenav.rl.config.RunConfig`, accepted by ``load_config``), ``pbt.png`` and
``summary.json``.
"""

from __future__ import annotations

import csv
import json
import math
import shlex
from pathlib import Path
from typing import Any, Sequence

from piratenav.errors import InputError
from piratenav.rl.config import SB3_MAX_LAMBDA, gae_lambda_report, make_config, sb3_value
from piratenav.rl.tune.figure import plot_pbt
from piratenav.rl.tune.settings import (
    HISTORY_FILE,
    METRIC,
    TIME_ATTR,
    TuneSettings,
    as_float,
    finite_mean,
    trial_index,
)

#: The columns of a result row (with the searched and the applied hyperparameters).
ROW_KEYS = (TIME_ATTR, METRIC, "episode_reward_mean_iter", "episodes_smoothed",
             "episodes_this_iter", "episodes_total", "success_rate", "success_rate_iter",
             "distance_mean", "episode_len_mean", "timesteps", "iteration_s", "steps_per_s",
             "session", "restored_from", "restored_iteration", "restored_sha", "trial_index")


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
            row = {"trial": tid, "trial_index": int(r.get("trial_index", trial_index(tid))),
                   "segment": segment}
            for k in ROW_KEYS:
                row[k] = r.get(k)
            for k in space_keys:
                row[k] = r.get(k)
                row[f"sb3.{k.split('.', 1)[1]}"] = r.get(f"sb3.{k.split('.', 1)[1]}")
            for k in ("ppo.gae_lambda", "sb3.gae_lambda"):  # searched or not
                if k in r:
                    row[k] = r[k]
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
                    "donor": donor, "donor_index": trial_index(donor), "iteration": at,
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
        vals = [as_float(r[METRIC]) for r in g]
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
        "success_rate": finite_mean([as_float(r["success_rate"]) for r in g]),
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
    flat = [r for tid in sorted(timelines, key=trial_index) for r in timelines[tid]]
    events = perturbation_events(timelines, keys)
    _write_csv(out / "progress.csv", flat)
    (out / "progress.json").write_text(json.dumps(
        {"metric": METRIC, "time_attr": TIME_ATTR, "rows": flat}, indent=None) + "\n",
        encoding="utf-8")
    (out / "perturbations.json").write_text(json.dumps(events, indent=1) + "\n", encoding="utf-8")
    best = pick_best(timelines, keys, settings.perturbation_interval)
    # the run's config with the best values as searched (its tune group: the space searched):
    # the trainer gives SB3 what the trial's trainer gave it; the trial's own seed is not a
    # hyperparameter: the trainer's default stays
    config = make_config(settings.agent, dict(best["searched"]), base=settings.search_config())
    (out / "best_config.json").write_text(config.to_json() + "\n", encoding="utf-8")
    sets = {**{k: v for k, v in settings.overrides.items() if not k.startswith("tune.")},
            **best["searched"]}
    if settings.config is not None:  # a --config base: the file says it all
        command = f"piratenav train --config {shlex.quote(str(out / 'best_config.json'))}"
    else:
        command = f"piratenav train {settings.agent} " + " ".join(
            "--set " + shlex.quote(f"{k}={v}" if isinstance(v, str) else
                                   f"{k}={json.dumps(v, separators=(',', ':'))}")
            for k, v in sets.items())
    best = {**best, "config": str(out / "best_config.json"), "train_command": command,
            "gae_lambda": gae_lambda_report(config),
            "lambda_note": f"ppo.gae_lambda as configured or searched (Table 5.1's range); SB3 "
                           f"is given min(lambda, {SB3_MAX_LAMBDA:g}), in tuning and in training"}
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
        "iterations_done": {str(trial_index(t)): (int(s[-1][TIME_ATTR]) if s else 0)
                            for t, s in timelines.items()},
        "timesteps_total": int(sum(as_float(s[-1]["timesteps"]) for s in timelines.values() if s)),
        "complete": bool(timelines) and len(timelines) == settings.population and all(
            s and int(s[-1][TIME_ATTR]) >= settings.iterations for s in timelines.values()),
        "perturbations": len(events), "best": best, "experiment": settings.experiment_path,
        "machine": machine(), "ray": ray_version, **(extra or {}),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    return best, summary
