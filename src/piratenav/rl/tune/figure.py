"""Figs. A.1–A.3 of a tuning run: the compared reward of every trial against iteration, with
its perturbations and clones."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from piratenav.rl.tune.settings import METRIC, TIME_ATTR, TuneSettings, as_float, trial_index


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
        for n, tid in enumerate(sorted(timelines, key=trial_index)):
            seq = timelines[tid]
            colour[tid] = cmap(n % cmap.N)
            xs = [int(r[TIME_ATTR]) for r in seq]
            key = METRIC if panel == 0 else "episode_reward_mean_iter"
            ys = [as_float(r.get(key)) for r in seq]
            ax.plot(xs, ys, lw=1.3 if panel == 0 else 0.9, color=colour[tid],
                    label=f"{trial_index(tid):02d}")
        for i, x in enumerate(rounds):
            ax.axvline(x, color="0.55", ls=":", lw=1, label="perturbation" if i == 0 else None)
        for i, e in enumerate(events):
            seq = timelines[e["trial"]]
            at = [j for j, r in enumerate(seq) if int(r[TIME_ATTR]) == e["iteration"] + 1]
            if not at:
                continue
            y = as_float(seq[at[0]].get(METRIC if panel == 0 else "episode_reward_mean_iter"))
            if panel == 0 and e.get("donor_reward") is not None:
                ax.plot([e["iteration"], e["iteration"] + 1], [as_float(e["donor_reward"]), y],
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
