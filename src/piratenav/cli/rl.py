"""``piratenav train | eval | export | plot | demos``: PPO training of a sub-policy or of the top
level (agent ``traverse``; from carried weights, through a curriculum, after cloning
demonstrations), its evaluation, its ONNX export, its plots, and the operator's (for the top
level: the rules walker's) demonstrations (piratenav.rl)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from piratenav.cli.args import (
    agent_name,
    assignments,
    int_at_least,
    positive_int,
    probability,
    print_result,
    seed_int,
)
from piratenav.errors import InputError


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    """``--set`` items, then ``--seed``, ``--envs`` and ``--timesteps`` on top."""
    overrides = assignments(args.set)
    for key, flag in (("train.seed", "seed"), ("train.n_envs", "envs"),
                      ("train.timesteps", "timesteps"), ("train.init_from", "init_from"),
                      ("train.demos", "demos")):
        if getattr(args, flag, None) is not None:
            overrides[key] = getattr(args, flag)
    return overrides


def _same_agent(given: str | None, agent: str, source: str) -> None:
    """An AGENT argument must name the agent ``source`` (a config file, a run) holds."""
    if given is not None and given != agent:
        raise InputError("agent", f"{given} differs from the agent of {source} ({agent}); drop it "
                                  f"or give {agent}")


def _cmd_train(args: argparse.Namespace) -> int:
    from piratenav.rl.config import load_config, make_config
    from piratenav.tasks import TRAIN_AGENTS as AGENTS
    from piratenav.rl.train import CONFIG as RUN_CONFIG
    from piratenav.rl.train import train

    from piratenav.rl.curriculum import CURRICULUM, load_curriculum, run_curriculum

    if args.resume is not None and (Path(args.resume) / CURRICULUM).exists():
        if args.config or args.set or args.curriculum or args.timesteps is not None:
            raise InputError("--resume", "continues a curriculum run with its saved config and "
                                         "curriculum; give only --resume DIR")
        summary = run_curriculum(None, None, args.resume, resume=True,
                                 progress=not args.no_progress)
        print(json.dumps({"run": str(args.resume), **summary}))
        return 0
    if args.resume is not None:
        if args.curriculum is not None or args.init_from is not None or args.demos is not None:
            raise InputError("--resume", "continues a run with its saved config; give only "
                                         "--resume DIR (and optionally --timesteps N)")
        if args.config is not None:
            raise InputError("--config", "starts a new run from a config file; --resume continues "
                                         "a run with its saved config: give one of them")
        if args.set or args.seed is not None or args.envs is not None:
            raise InputError("--resume", "continues a run with its saved config; give only "
                                         "--resume DIR (and optionally --timesteps N)")
        saved = Path(args.resume) / RUN_CONFIG
        if args.agent is not None and saved.exists():
            _same_agent(args.agent, load_config(saved, field="--resume").agent,
                        f"the run in {args.resume}")
        result = train(None, args.resume, resume=True, timesteps=args.timesteps,
                       progress=not args.no_progress)
    else:
        base = None
        if args.config is not None:
            base = load_config(args.config, field="--config")
            _same_agent(args.agent, base.agent, f"--config {args.config}")
        agent = base.agent if base is not None else args.agent
        if agent is None:
            raise InputError("agent", f"give an agent ({', '.join(AGENTS)}), "
                                      "--config FILE or --resume DIR")
        config = make_config(agent, _overrides(args), base=base)
        out = Path(args.out) if args.out else Path("runs") / f"{agent}-seed{config.train.seed}"
        if args.curriculum is not None:
            if args.timesteps is not None:
                raise InputError("--timesteps", "a curriculum's steps give their own budgets")
            summary = run_curriculum(config, load_curriculum(args.curriculum), out,
                                     progress=not args.no_progress)
            print(json.dumps({"run": str(out), **summary}))
            return 0
        result = train(config, out, progress=not args.no_progress)
    print(json.dumps({"run": str(result.run_dir), **result.summary}))
    return 0


def _cmd_demos(args: argparse.Namespace) -> int:
    from piratenav.rl.demos import record_demos

    env_overrides = assignments(args.set, prefix="env.", command="demos")
    manifest = record_demos(args.agent, args.episodes, args.out, seed=args.seed,
                            env_overrides=env_overrides, max_attempts=args.max_attempts,
                            log=None if args.json else print, noise=args.noise,
                            noise_fraction=args.noise_fraction, dagger_policy=args.dagger_policy,
                            beta=args.beta, aggregate=args.aggregate, expert=args.expert)
    n = len(manifest["episodes"])
    summary = {k: v for k, v in manifest.items() if k != "episodes"} | {
        "recorded": n, "out": str(args.out)}
    if args.dagger_policy is not None:
        last = manifest["dagger"]["rounds"][-1]
        labeller = "the walker" if args.agent == "traverse" else "the per-step expert"
        line = (f"{args.agent}: DAgger round {last['round']}: {last['episodes']} roll-outs of "
                f"{args.dagger_policy} ({last['decisions']} decisions labelled by {labeller}, "
                f"the learner reached the target in {100 * last['learner_success_rate']:.0f}%); "
                f"{n} episodes in {args.out}")
    else:
        line = (f"{args.agent}: {n} successful {'expert' if args.expert else 'operator'} "
                f"episodes of {manifest['attempts']} tried in {args.out}; replayed through "
                f"env.step, {100 * manifest['replay_success_rate']:.0f}% succeed")
    print_result(args.json, summary, line)
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    from piratenav.rl.baselines import beside_table, task_baselines
    from piratenav.rl.evaluate import evaluate

    env_overrides = assignments(args.set, prefix="env.", command="eval")
    result = evaluate(args.agent, policy=args.policy, episodes=args.episodes, seed=args.seed,
                      deterministic=args.deterministic, env_overrides=env_overrides,
                      log=None if args.json else print, onnx=args.onnx,
                      workers=args.workers, address=args.address)
    result["baselines"] = task_baselines(result["agent"], result["success_rule"])
    # the table, then the summary as the last line
    print_result(args.json, result,
                 beside_table(result, result["baselines"]) + "\n"
                 f"{result['agent']}: success {100 * result['success_rate']:.1f}% of "
                 f"{result['episodes']} episodes, wrong target "
                 f"{100 * result['wrong_target_rate']:.1f}%, mean reward "
                 f"{result['mean_reward']:.1f}, mean distance {result['mean_distance']:.2f} m")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from piratenav.rl.export import export_onnx

    print(json.dumps(export_onnx(args.agent, args.onnx, policy=args.policy)))
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from piratenav.rl.plot import plot_run

    paths = plot_run(args.run_dir, out=args.out, window=args.window)
    print(json.dumps({"run": str(args.run_dir), "plots": [str(p) for p in paths]}))
    return 0


def _add_policy_arguments(p: argparse.ArgumentParser, agents: str) -> None:
    """AGENT and ``--policy``, as ``eval`` and ``export`` take them."""
    p.add_argument("agent", type=agent_name, help=f"one of {agents}")
    p.add_argument("--policy", type=Path, help="model .zip or run directory (default: the "
                                               "shipped policy)")


def add_noise_options(p: argparse.ArgumentParser) -> None:
    """``--noise`` and ``--noise-fraction``: the demonstrations' executed-action noise (DART)."""
    p.add_argument("--noise", type=float, default=0.0, metavar="STD",
                   help="the robot executes the operator's action plus Gaussian noise of this "
                        "std in normalised action units; the label stays the operator's action "
                        "(default 0: no noise)")
    p.add_argument("--noise-fraction", type=probability, default=1.0, metavar="F",
                   help="share of the env steps that get noise (default 1)")


def add_parsers(sub: Any, parser_class: type[argparse.ArgumentParser]) -> None:
    """``train``, ``eval``, ``export`` and ``plot`` (piratenav.rl)."""
    from piratenav.rl.config import AGENTS

    agents = ", ".join(AGENTS)
    tr = sub.add_parser("train", help="train a sub-policy or the top level (traverse) with PPO "
                                      "(checkpoints, resume, logs)")
    tr.add_argument("agent", nargs="?", type=agent_name,
                    help=f"one of {agents} (default with --config: the file's)")
    tr.add_argument("--config", type=Path, metavar="FILE",
                    help="start from a saved RunConfig JSON, e.g. tune's best_config.json or a "
                         "run's config.json; --set, --seed, --envs, --timesteps apply on top")
    tr.add_argument("--timesteps", type=int_at_least(0, "an integer >= 0"),
                    help="total environment steps (0: only clone --demos / carry --init-from "
                         "and save the model)")
    tr.add_argument("--seed", type=seed_int, help="training seed (default 0)")
    tr.add_argument("--envs", type=positive_int, help="parallel environments (default 2)")
    tr.add_argument("--out", help="run directory (default runs/AGENT-seedN)")
    tr.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override a config field with a dotted key, e.g. ppo.learning_rate=1e-4, "
                         "env.action_space=9, policy.model=lstm, hparams=previous (repeatable)")
    tr.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR from its "
                                                               "last checkpoint")
    tr.add_argument("--init-from", metavar="RUN_OR_MODEL",
                    help="start from another run's (or a model.zip's) weights and reward "
                         "normalisation (§4.3.4)")
    tr.add_argument("--curriculum", metavar="FILE_OR_NAME",
                    help="train through a curriculum's steps, carrying weights (named: "
                         "enter-turn, back-turn; or a JSON file)")
    tr.add_argument("--demos", metavar="DIR",
                    help="behaviour-clone the demonstrations in DIR (piratenav demos) before PPO")
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.set_defaults(func=_cmd_train)

    de = sub.add_parser("demos", help="record the scripted operator's (traverse: the rules "
                                      "walker's) successful episodes in a task's own "
                                      "observation and action space")
    de.add_argument("agent", type=agent_name, help=f"one of {agents}")
    de.add_argument("--episodes", type=positive_int, required=True,
                    help="successful episodes to record")
    de.add_argument("--out", type=Path, required=True, help="folder for the episodes and manifest")
    de.add_argument("--seed", type=seed_int, default=0, help="seed of the episode stream (default 0)")
    de.add_argument("--max-attempts", type=positive_int,
                    help="episodes to try at most (default 3 x --episodes + 5)")
    de.add_argument("--set", action="append", metavar="env.KEY=VALUE",
                    help="override an env option (repeatable)")
    add_noise_options(de)
    de.add_argument("--expert", action="store_true",
                    help="enter-turn, back-turn: record the per-step scripted turn (DAgger's "
                         "labeller) instead of the operator")
    de.add_argument("--dagger-policy", type=Path, metavar="MODEL.zip",
                    help="DAgger (traverse, enter-turn, back-turn): roll out this policy and "
                         "label the states it visits with the rules walker's decisions "
                         "(traverse) or the per-step scripted turn's actions; every episode "
                         "kept")
    de.add_argument("--beta", type=float, default=0.0,
                    help="DAgger: the share of steps that execute the label "
                         "(default 0: the learner's alone)")
    de.add_argument("--aggregate", type=Path, metavar="DIR",
                    help="DAgger: copy DIR's episodes (the operator's, earlier rounds) first")
    de.add_argument("--json", action="store_true", help="last line: one JSON object")
    de.set_defaults(func=_cmd_demos)

    ev = sub.add_parser("eval", help="evaluate a policy on fresh-seed episodes")
    _add_policy_arguments(ev, agents)
    ev.add_argument("--episodes", type=positive_int, default=200, help="episodes (default 200)")
    ev.add_argument("--seed", type=seed_int, default=0, help="evaluation seed (default 0)")
    ev.add_argument("--deterministic", action="store_true",
                    help="act with the Gaussian's mean (default: sample, as in training)")
    ev.add_argument("--set", action="append", metavar="env.KEY=VALUE",
                    help="override an env option of the policy's config (repeatable)")
    ev.add_argument("--onnx", type=Path, metavar="FILE",
                    help="run an exported policy (piratenav export) through onnxruntime, "
                         "without torch; it acts with the mean action")
    ev.add_argument("--workers", type=positive_int,
                    help="worker processes (default: every core, at most one per episode); "
                         "the results do not depend on it")
    ev.add_argument("--address", metavar="ADDR",
                    help="run the episodes as Ray tasks on this cluster (as tune --address)")
    ev.add_argument("--json", action="store_true", help="last line: one JSON object")
    ev.set_defaults(func=_cmd_eval)

    ex = sub.add_parser("export", help="write a policy as ONNX for the robot's own computer")
    _add_policy_arguments(ex, agents)
    ex.add_argument("--onnx", type=Path, metavar="OUT", required=True,
                    help="the ONNX file to write (inputs image, state[, goal]; output action)")
    ex.set_defaults(func=_cmd_export)

    pl = sub.add_parser("plot", help="PNGs of a training run (figs. 6.4, 6.6, 6.9 style)")
    pl.add_argument("run_dir", type=Path)
    pl.add_argument("--out", type=Path, help="folder for the PNGs (default RUN_DIR/plots)")
    pl.add_argument("--window", type=positive_int, default=100,
                    help="episodes in the success-rate window (default 100)")
    pl.set_defaults(func=_cmd_plot)
