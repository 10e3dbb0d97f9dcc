"""``piratenav tune-compare`` (thesis Table 6.2): the baseline (Table 6.1's previous-work
hyperparameters) and a tuned config, trained on the same seeds and evaluated on fresh seeds."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, Sequence

from piratenav.errors import InputError
from piratenav.rl.config import RunConfig, load_config, make_config, sb3_gae_lambda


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
        "hyperparameters": {name: {**{k: getattr(c.ppo, k) for k in ppo_keys},
                                   "sb3_gae_lambda": sb3_gae_lambda(c.ppo.gae_lambda)}
                            for name, c in arms.items()},
        "arms": {}}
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
                done = results[-1][0]
                print(f"{name} seed {seed}: evaluation success {done['success_rate']:.1%} "
                      f"({done['episodes']} episodes)", flush=True)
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
