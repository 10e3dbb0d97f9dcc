"""PNGs of a training run in the style of the thesis's result figures.

* ``reward.png``   — mean reward per episode vs iteration (figs. 6.1, 6.6a)
* ``success.png``  — success rate over a window of episodes vs iteration, with the overall
  rate (and the wrong-target rate where the task has one) (figs. 6.4, 6.6c, 6.9)
* ``distance.png`` — distance travelled per episode through an average filter of 20 (fig. 6.6b)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from piratenav.errors import InputError
from piratenav.rl.metrics import moving_average, per_iteration, read_episodes, windowed_rate


def plot_run(run_dir: str | Path, out: str | Path | None = None, window: int = 100,
             distance_filter: int = 20) -> list[Path]:
    """Write the three PNGs of ``run_dir`` (into ``out``, default ``run_dir/plots``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    log = run_dir / "episodes.csv"
    if not log.is_file():
        raise InputError("run_dir", f"{run_dir} has no episodes.csv (not a training run?)")
    rows = read_episodes(log)
    if not rows:
        raise InputError("run_dir", f"{log} has no finished episodes yet")
    folder = Path(out) if out is not None else run_dir / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    iters = np.array([r["iteration"] for r in rows])
    name = run_dir.name
    paths = []

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    it, mean_reward = per_iteration(rows, "reward")
    ax.plot(it, mean_reward, color="tab:blue")
    ax.set(xlabel="iteration", ylabel="mean reward per episode", title=f"{name}: reward")
    ax.grid(alpha=0.3)
    paths.append(_save(fig, folder / "reward.png"))

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    success = [bool(r["success"]) for r in rows]
    overall = float(np.mean(success))
    ax.plot(iters, windowed_rate(success, window), color="tab:blue",
            label=f"success, last {window} episodes (overall {100 * overall:.1f}%)")
    wrong = [bool(r["wrong_target"]) for r in rows]
    if any(wrong):
        ax.plot(iters, windowed_rate(wrong, window), color="tab:red",
                label=f"wrong target (overall {100 * float(np.mean(wrong)):.1f}%)")
    ax.set(xlabel="iteration", ylabel="success rate", ylim=(0, 1.02), title=f"{name}: success")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    paths.append(_save(fig, folder / "success.png"))

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    distance = np.array([r["distance"] for r in rows], float)
    ax.plot(np.arange(1, len(rows) + 1), distance, color="tab:blue", alpha=0.25, lw=0.8,
            label="per episode")
    ax.plot(np.arange(1, len(rows) + 1), moving_average(distance, distance_filter),
            color="tab:blue", label=f"average filter of {distance_filter}")
    ax.set(xlabel="episode", ylabel="distance travelled (m)", title=f"{name}: distance")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    paths.append(_save(fig, folder / "distance.png"))
    return paths


def _save(fig: object, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()  # type: ignore[attr-defined]
    fig.savefig(path, dpi=110)  # type: ignore[attr-defined]
    plt.close(fig)  # type: ignore[arg-type]
    return path
