"""The §6.1 metrics, from a run's per-episode log.

* mean reward per episode per iteration (figs. 6.1, 6.6a),
* success rate, windowed (the rate over the last ``window`` episodes, figs. 6.4, 6.6c, 6.9) and
  overall (successes / episodes over the whole run — the thesis's 97.7% for clamp drive),
* wrong-target rate (the turn agent),
* distance travelled, through an average filter of 20 samples (fig. 6.6b),
* exploration percentage (§5.1.4).

A training run logs one row per finished episode to ``episodes.csv`` (:data:`COLUMNS`). Success is
also split by configuration (:func:`groups`, Table 6.4 style): the start pipe's direction, its
width, the reducer, and the env's ``configuration`` words (the bend kind, where the target outlet
leads, the goal).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

COLUMNS = ("episode", "timestep", "iteration", "wall_time", "reward", "length", "success",
           "wrong_target", "distance", "exploration", "failure", "reducer", "wide", "start",
           "configuration", "episode_seed")
#: Columns a log written before them lacks, and what such a row reads as.
_ADDED = {"configuration": ""}
_INT = {"episode", "timestep", "iteration", "length", "episode_seed"}
_BOOL = {"success", "wrong_target", "reducer", "wide"}
_FLOAT = {"wall_time", "reward", "distance", "exploration"}


def episode_row(info: dict[str, Any], **extra: Any) -> dict[str, Any]:
    """A log row from an episode's final ``info`` (with SB3 Monitor's ``info["episode"]``)."""
    ep = info.get("episode", {})
    row: dict[str, Any] = {"reward": float(ep.get("r", math.nan)), "length": int(ep.get("l", 0))}
    for key in ("success", "wrong_target", "reducer", "wide"):
        row[key] = bool(info.get(key, False))
    row["distance"] = float(info.get("distance", math.nan))
    row["exploration"] = float(info.get("exploration", math.nan))
    row["failure"] = str(info.get("failure", "") or "")
    row["start"] = str(info.get("start", ""))
    row["configuration"] = str(info.get("configuration", ""))
    row["episode_seed"] = int(info.get("episode_seed", -1))
    row.update(extra)
    return row


def _parse(row: dict[str, str]) -> dict[str, Any] | None:
    out: dict[str, Any] = {}
    try:
        for key in COLUMNS:
            value = row[key] if key in row or key not in _ADDED else _ADDED[key]
            if value is None:
                return None
            if key in _INT:
                out[key] = int(value)
            elif key in _BOOL:
                out[key] = value in ("1", "True", "true")
            elif key in _FLOAT:
                out[key] = float(value)
            else:
                out[key] = value
    except (KeyError, TypeError, ValueError):
        return None  # a torn last line of a killed run
    return out


def read_episodes(path: str | Path) -> list[dict[str, Any]]:
    """The rows of an ``episodes.csv`` (a torn last line is skipped)."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = [_parse(r) for r in csv.DictReader(fh)]
    return [r for r in rows if r is not None]


def format_row(row: dict[str, Any]) -> list[str]:
    out = []
    for key in COLUMNS:
        value = row.get(key, "")
        if key in _BOOL:
            value = int(bool(value))
        elif key in _FLOAT:
            value = f"{float(value):.6g}"
        out.append(str(value))
    return out


def moving_average(values: Sequence[float], n: int = 20) -> np.ndarray:
    """Trailing average filter of length ``n`` (shorter at the start), fig. 6.6b."""
    x = np.asarray(values, float)
    if x.size == 0:
        return x
    c = np.cumsum(np.insert(x, 0, 0.0))
    idx = np.arange(1, x.size + 1)
    lo = np.maximum(0, idx - n)
    return (c[idx] - c[lo]) / (idx - lo)


def windowed_rate(flags: Sequence[bool], window: int = 100) -> np.ndarray:
    """Rate of True over the last ``window`` episodes at every episode (§6.1, fig. 6.9)."""
    return moving_average(np.asarray(flags, float), window)


def per_iteration(rows: Iterable[dict[str, Any]], key: str = "reward") -> tuple[np.ndarray, np.ndarray]:
    """(iterations, mean of ``key`` over the episodes that ended in each), figs. 6.1, 6.6a."""
    sums: dict[int, list[float]] = {}
    for r in rows:
        sums.setdefault(int(r["iteration"]), []).append(float(r[key]))
    its = np.array(sorted(sums), int)
    return its, np.array([np.mean(sums[i]) for i in its], float)


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Overall §6.1 figures of a list of episode rows (training or evaluation)."""
    n = len(rows)
    if n == 0:
        return {"episodes": 0}

    def mean(key: str) -> float:
        vals = [float(r[key]) for r in rows if not math.isnan(float(r[key]))]
        return float(np.mean(vals)) if vals else math.nan

    out: dict[str, Any] = {
        "episodes": n,
        "success_rate": sum(bool(r["success"]) for r in rows) / n,
        "wrong_target_rate": sum(bool(r["wrong_target"]) for r in rows) / n,
        "mean_reward": mean("reward"),
        "mean_distance": mean("distance"),
        "mean_length": mean("length"),
        "mean_exploration": mean("exploration"),
    }
    # an episode that neither succeeded nor failed nor reached a wrong target ran out of time
    failures: dict[str, int] = {}
    for r in rows:
        reason = r.get("failure") or (None if r["success"] else
                                      "wrong target" if r.get("wrong_target") else "time limit")
        if reason:
            failures[reason] = failures.get(reason, 0) + 1
    out["failures"] = failures
    return out


def groups(row: dict[str, Any]) -> list[str]:
    """The configuration groups an episode row (or final ``info``) belongs to: ``start=…``,
    ``wide`` or ``nominal``, ``reducer`` (when it had one), and each ``key=value`` word of its
    ``configuration`` (``bend=tee-longitudinal``, ``outlet=up``, ``goal=left``, …)."""
    out = [f"start={row['start']}"] if row.get("start") else []
    out.append("wide" if row.get("wide") else "nominal")
    if row.get("reducer"):
        out.append("reducer")
    return out + str(row.get("configuration") or "").split()


def breakdown(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Success (and wrong-target) rate per configuration group (:func:`groups`)."""
    found: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        for g in groups(r):
            found.setdefault(g, []).append(r)
    return {k: {"episodes": len(v), "success_rate": sum(bool(r["success"]) for r in v) / len(v),
                "wrong_target_rate": sum(bool(r["wrong_target"]) for r in v) / len(v)}
            for k, v in sorted(found.items())}
