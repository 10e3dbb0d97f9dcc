"""``piratenav tune | tune-compare``: population based training of a sub-policy's PPO
hyperparameters (§5.4) and Table 6.2's comparison (piratenav.rl.tune)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from piratenav.cli.args import assignments, positive_int, seed_int
from piratenav.errors import InputError


def _cmd_tune(args: argparse.Namespace) -> int:
    from piratenav.rl.config import load_config
    from piratenav.rl.tune import DEFAULT_OUT, TuneSettings, run_tune

    space: dict[str, str] = {}
    for text in args.space or []:
        key, sep, spec = text.partition("=")
        if not sep or not key.strip():
            raise InputError("--space", f"expected KEY=LOW:HIGH, KEY=V1,V2,... or KEY=off, "
                                        f"got {text!r}")
        space[key.strip()] = spec
    out = args.out or f"{DEFAULT_OUT}/{args.agent}"
    given = {name: getattr(args, name) for name in (
        "population", "perturbation_interval", "iterations", "seed", "cpus_per_trial",
        "max_failures", "checkpoint_interval", "storage", "smooth_episodes")}
    if args.resume:
        extra = [f"--{k.replace('_', '-')}" for k, v in given.items() if v is not None]
        extra += [flag for flag, v in (("--set", args.set), ("--space", args.space),
                                       ("--config", args.config),
                                       ("--async", args.asynchronous)) if v]
        if extra:
            raise InputError("--resume", "continues the run with its saved settings (only "
                                         "--address may change); drop " + ", ".join(extra))
        settings = TuneSettings(agent=args.agent, out=out)
    else:
        base = None
        if args.config is not None:
            base = load_config(args.config, field="--config")
            if base.agent != args.agent:
                raise InputError("--config", f"{args.config} is a config of {base.agent}, not "
                                             f"{args.agent}")
        # population / perturbation interval left out (None): the config's tune group's
        defaults = TuneSettings(agent=args.agent)
        settings = TuneSettings(
            agent=args.agent, out=out, overrides=assignments(args.set, "--set"),
            space_edits=space, synch=not args.asynchronous,
            config=None if base is None else base.model_dump(mode="json"),
            **{k: (v if v is not None else getattr(defaults, k)) for k, v in given.items()})
    outcome = run_tune(settings, resume=args.resume, address=args.address, verbose=not args.quiet)
    print(json.dumps({"out": str(outcome.out), "best": outcome.best,
                      "figure": str(outcome.out / "pbt.png"),
                      "perturbations": outcome.summary["perturbations"],
                      "wall_time_s": outcome.summary["wall_time_s"],
                      "complete": outcome.summary["complete"],
                      "errors": outcome.summary["errors"]}))
    if not outcome.summary["complete"]:
        print(f"piratenav: tuning stopped before the end; continue it with: piratenav tune "
              f"{args.agent} --out {outcome.out} --resume", file=sys.stderr)
    return 0 if outcome.summary["complete"] and not outcome.summary["errors"] else 1


def _cmd_tune_compare(args: argparse.Namespace) -> int:
    from piratenav.rl.config import load_config
    from piratenav.rl.tune import compare, compare_table

    tuned = load_config(args.tuned, field="--tuned")
    report = compare(args.agent, tuned, seeds=args.seeds, out=args.out, timesteps=args.timesteps,
                     eval_episodes=args.eval_episodes, overrides=assignments(args.set, "--set"),
                     verbose=not args.json, jobs=args.jobs, stochastic=args.stochastic)
    if args.json:
        print(json.dumps({**{k: report[k] for k in ("agent", "seeds", "timesteps", "difference")},
                          **{name: arm["success_rate"] for name, arm in report["arms"].items()}}))
    else:
        print(compare_table(report))
    return 0


def add_parsers(sub: Any, parser_class: type[argparse.ArgumentParser]) -> None:
    """``tune`` and ``tune-compare`` (piratenav.rl.tune)."""
    from piratenav.rl.config import AGENTS

    tp = sub.add_parser("tune", help="population based training of a sub-policy's PPO "
                                     "hyperparameters with Ray Tune (§5.4, Table 5.1)")
    tp.add_argument("agent", choices=AGENTS)
    tp.add_argument("--population", type=int,
                    help="trials trained side by side (default: the config's tune.population, 12)")
    tp.add_argument("--perturbation-interval", type=int, metavar="ITERS",
                    help="compare and perturb every ITERS PPO iterations (default: the config's "
                         "tune.perturbation_interval, 50)")
    tp.add_argument("--iterations", type=int, help="PPO iterations per trial (400); one iteration "
                                                   "= ppo.n_steps x train.n_envs env steps")
    tp.add_argument("--address", metavar="RAY_ADDRESS",
                    help="an existing Ray cluster (auto, or HEAD_IP:6379); default: start Ray on "
                         "this machine and run as many trials at once as its cores allow")
    tp.add_argument("--out", help="output folder (default runs/tune/AGENT)")
    tp.add_argument("--resume", action="store_true",
                    help="continue the killed or interrupted run in --out where it stopped")
    tp.add_argument("--config", type=Path, metavar="FILE",
                    help="start from a saved RunConfig JSON (its tune group: the search space); "
                         "--set and --space apply on top")
    tp.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="config override for every trial, e.g. train.n_envs=1, or of the search "
                         "space, e.g. tune.space.ppo.gamma=0.8:0.999 (repeatable)")
    tp.add_argument("--space", action="append", metavar="KEY=SPEC",
                    help="edit the config's search space once more: ppo.gamma=0.8:0.999, "
                         "ppo.learning_rate=1e-5,1e-4, ppo.ent_coef=off (repeatable)")
    tp.add_argument("--seed", type=seed_int, help="trial i trains with seed SEED+i (0)")
    tp.add_argument("--storage", help="where Ray keeps the trials' checkpoints: a path or URI every "
                                      "cluster node reaches (default OUT/ray)")
    tp.add_argument("--cpus-per-trial", type=int, help="CPUs one trial reserves (train.n_envs)")
    tp.add_argument("--max-failures", type=int,
                    help="retries of a crashed trial from its last checkpoint (3)")
    tp.add_argument("--checkpoint-interval", type=int, metavar="ITERS",
                    help="checkpoint every ITERS iterations besides every perturbation (10)")
    tp.add_argument("--smooth-episodes", type=int, metavar="N",
                    help="compare the mean reward of at least the N latest episodes, as RLlib "
                         "does (100); 1: the iteration's episodes only")
    tp.add_argument("--async", dest="asynchronous", action="store_true",
                    help="asynchronous PBT: a trial is compared as soon as it reaches a boundary")
    tp.add_argument("--quiet", action="store_true", help="no Tune status table")
    tp.set_defaults(func=_cmd_tune)

    cp = sub.add_parser("tune-compare", help="Table 6.2: train the previous-work and a tuned config "
                                             "on the same seeds; success rates on fresh seeds")
    cp.add_argument("agent", choices=AGENTS)
    cp.add_argument("--tuned", required=True, type=Path, metavar="CONFIG",
                    help="a config JSON (e.g. tune's best_config.json)")
    cp.add_argument("--seeds", type=positive_int, default=3, help="training seeds per config (3)")
    cp.add_argument("--timesteps", type=positive_int,
                    help="training steps per run (default: the config's)")
    cp.add_argument("--eval-episodes", type=positive_int, default=50,
                    help="evaluation episodes per trained policy, on fresh seeds (50)")
    cp.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override for both configs, e.g. train.n_envs=1 (repeatable)")
    cp.add_argument("--stochastic", action="store_true",
                    help="evaluate with sampled actions (default: the policy's mean action)")
    cp.add_argument("--jobs", type=positive_int, default=1,
                    help="training runs at once, each in its own process (1)")
    cp.add_argument("--out", help="output folder (default runs/tune-compare/AGENT)")
    cp.add_argument("--json", action="store_true", help="print one JSON object")
    cp.set_defaults(func=_cmd_tune_compare)
