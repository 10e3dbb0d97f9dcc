"""The ``piratenav`` command line. Every user error ends in one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, NoReturn, Sequence

import numpy as np

from piratenav.errors import GenerationError, InputError, PirateNavError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad flag in one line instead of usage plus message."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _probability(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1], got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in [0, 1], got {value:g}")
    return value


def _static_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers 0-3 separated by commas, got {text!r}") from None
    if not values or any(v not in (0, 1, 2, 3) for v in values):
        raise argparse.ArgumentTypeError(f"expected numbers 0-3 separated by commas, got {text!r}")
    return values


def add_network_options(p: argparse.ArgumentParser) -> None:
    """The generator's flags (shared by ``network generate`` and ``demo``)."""
    from piratenav.pipes.presets import PRESETS

    g = p.add_argument_group("network")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--segments", type=int, help="number of segments, each ending in a bend (default 5)")
    g.add_argument("--first-length", type=int, help="straights in the first segment (default 4)")
    g.add_argument("--min-length", type=int, help="minimum straights in later segments (default 2)")
    g.add_argument("--max-length", type=int, help="maximum straights in later segments (default 5)")
    g.add_argument("--p-tee", type=_probability, help="probability a bend is a tee (default 0.5)")
    g.add_argument("--p-transversal", type=_probability, help="probability a tee is transversal (default 0.5)")
    g.add_argument("--p-reducer", type=_probability, help="probability a segment has a reducer (default 0.2)")
    g.add_argument("--p-wide-start", type=_probability, help="probability the start is 1.2x wide (default 0.5)")
    g.add_argument("--start", choices=("horizontal", "up", "down", "random"), help="start orientation")
    g.add_argument("--sharp-corners", action="store_true", default=None, help="mitred corners")
    g.add_argument("--closed", action="store_true", default=None, help="closed (looping) network, §5.1.3")
    g.add_argument("--loops", choices=("1", "2", "random"), help="loops of a closed network (default random)")
    g.add_argument("--diameter", type=float, dest="nominal_diameter", help="nominal inner diameter, m (0.1)")
    g.add_argument("--preset", choices=tuple(PRESETS), help="a named single-element network")
    g.add_argument("--wide", action="store_true", help="preset: start in the wide pipe")
    g.add_argument("--rotation", type=int, default=0, choices=(0, 1, 2, 3),
                   help="preset: rotation of the corner or longitudinal tee branch")
    g.add_argument("--static", type=_static_list, help="static network: numbers 0-3, e.g. 0,1,3 (§5.1.2)")


_FLAG_OF = {"nominal_diameter": "--diameter"}
_NETWORK_FLAGS = {
    "--segments", "--first-length", "--min-length", "--max-length", "--p-tee", "--p-transversal",
    "--p-reducer", "--p-wide-start", "--start", "--sharp-corners", "--closed", "--loops", "--static"}


def network_from_args(args: argparse.Namespace) -> Any:
    """Generate the network the flags describe."""
    from piratenav.pipes.config import NetworkConfig
    from piratenav.pipes.generate import generate
    from piratenav.pipes.presets import preset

    options = {
        key: getattr(args, key) for key in (
            "segments", "first_length", "min_length", "max_length", "p_tee", "p_transversal",
            "p_reducer", "p_wide_start", "start", "sharp_corners", "closed", "nominal_diameter",
            "static")
    }
    if args.loops is not None:
        options["loops"] = args.loops if args.loops == "random" else int(args.loops)
    try:
        config = NetworkConfig.from_options(**options)
    except InputError as err:
        flag = "--" + err.field.replace("_", "-")
        flag = _FLAG_OF.get(err.field, flag if flag in _NETWORK_FLAGS else err.field)
        raise InputError(flag, err.message) from None
    if args.preset:
        return preset(args.preset, wide=args.wide, rotation=args.rotation, config=config)
    return generate(config, np.random.default_rng(args.seed), meta={"seed": args.seed})


def _cmd_generate(args: argparse.Namespace) -> int:
    net = network_from_args(args)
    if args.output is None:
        print(net.to_json())
    else:
        net.save(args.output)
    _write_pictures(net, args.png, args.stl, args.graph_png)
    if args.output is not None:
        print(json.dumps({"network": str(args.output), **net.summary()}))
    return 0


def _write_pictures(net: Any, png: Path | None, stl: Path | None, graph_png: Path | None = None,
                    waypoints: list[int] | None = None) -> None:
    if png is not None:
        from piratenav.pipes.plot import plot_network

        plot_network(net, png, waypoints=waypoints)
    if graph_png is not None:
        from piratenav.pipes.plot import plot_graph

        plot_graph(net, graph_png, waypoints=waypoints)
    if stl is not None:
        from piratenav.pipes.geometry import export_stl

        export_stl(net, stl)


def _cmd_path(args: argparse.Namespace) -> int:
    from piratenav.pipes.network import PipeNetwork
    from piratenav.pipes.planning import plan_route

    net = PipeNetwork.load(args.network)
    route = plan_route(net, target=args.to, method=args.method)
    if args.png is not None:
        _write_pictures(net, args.png, None, waypoints=[w.index for w in route.waypoints])
    print(json.dumps(route.to_dict()))
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from piratenav.pipes.network import PipeNetwork

    net = PipeNetwork.load(args.network)
    _write_pictures(net, args.output, args.stl, args.graph_png)
    print(json.dumps({"network": str(args.network), **net.summary()}))
    return 0


#: The demo network's straights per segment (first, fewest, most) unless any is given.
DEMO_LENGTHS = {"first_length": 8, "min_length": 6, "max_length": 10}


def _cmd_demo(args: argparse.Namespace) -> int:
    """A seeded random network, its route (§5.2), and the top level (§4.1, §4.4) driving it with
    the best controller available for each situation: the shipped policies where they exist
    (clamp drive), the scripted moves elsewhere (rotate, turn) and as the fallback."""
    from piratenav.hierarchy import build_registry, run_hierarchy
    from piratenav.pipes.planning import plan_route
    from piratenav.sim.camera import DepthCamera
    from piratenav.sim.render import FrameRecorder, check_video_path

    out = Path(args.out)
    video = out / "demo.mp4"
    check_video_path(video)
    if args.segments is None:
        args.segments = 3
    if all(getattr(args, k) is None for k in DEMO_LENGTHS):
        # long straight runs, so the learned clamp drive has room (results/demo_long.md)
        for k, v in DEMO_LENGTHS.items():
            setattr(args, k, v)
    net = network_from_args(args)
    route = plan_route(net)
    registry = build_registry(learned=not args.scripted)
    net.save(out / "network.json")
    _write_pictures(net, out / "network.png", out / "network.stl", out / "graph.png",
                    waypoints=[w.index for w in route.waypoints])
    recorder: dict[str, Any] = {}

    def on_frame(world: Any) -> None:
        if "rec" not in recorder:
            recorder["rec"] = FrameRecorder(world, width=320, height=240)
            recorder["cam"] = DepthCamera(world.network)
        recorder["rec"].capture(recorder["cam"].render_rgb(*world.camera_pose()))

    result = run_hierarchy(net, seed=args.seed, registry=registry,
                           on_frame=None if args.no_video else on_frame, frame_every=20)
    if "rec" in recorder:
        recorder["rec"].save(video, fps=10)
        recorder["rec"].close()
    summary = {
        "out": str(out), "seed": args.seed, "controller": "hierarchy", **net.summary(),
        "route_to": route.target, "route_elements": len(route.elements),
        "success": result.success, "reason": result.reason,
        "sim_time": round(result.sim_time, 2), "distance": round(result.distance, 3),
        "elements_visited": len(result.elements_visited),
        "options": result.options(), "fallbacks": result.fallbacks,
        "learned_distance": round(result.learned_distance, 3),
        "option_choice": result.registry,
        "video": None if args.no_video else str(video),
    }
    detail = {**summary, "option_why": result.why, "log": [r.to_dict() for r in result.log],
              "problems": result.problems[:5]}
    (out / "summary.json").write_text(json.dumps(detail, indent=1) + "\n")
    print(json.dumps(summary))
    return 0 if result.success else 1


def _cmd_scripted(args: argparse.Namespace) -> int:
    from piratenav.pipes.goals import parse_goal
    from piratenav.pipes.network import PipeNetwork
    from piratenav.pipes.presets import preset
    from piratenav.control import run_scripted

    goal = parse_goal(args.goal) if args.goal is not None else None
    if args.video is not None:
        from piratenav.sim.render import check_video_path

        check_video_path(args.video)
    if args.network is not None:
        net = PipeNetwork.load(args.network)
    else:
        net = preset(args.preset, wide=args.wide, rotation=args.rotation)
    recorder: dict[str, Any] = {}

    def on_frame(world: Any) -> None:
        from piratenav.sim.camera import DepthCamera
        from piratenav.sim.render import FrameRecorder

        if "rec" not in recorder:
            recorder["rec"] = FrameRecorder(world)
            recorder["cam"] = DepthCamera(world.network)
        cam = recorder["cam"]
        recorder["rec"].capture(cam.render_rgb(*world.camera_pose()))

    result = run_scripted(net, goal=goal, seed=args.seed,
                          on_frame=on_frame if args.video is not None else None,
                          frame_every=args.frame_every)
    if args.video is not None and "rec" in recorder:
        recorder["rec"].save(args.video, fps=max(1, round(100 / args.frame_every / args.speedup)))
        recorder["rec"].close()
    summary = result.to_dict()
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{'success' if result.success else 'failed'}: {result.reason}; "
              f"{result.sim_time:.1f} s simulated, {result.distance:.2f} m, "
              f"{len(result.elements_visited)} elements visited")
    return 0 if result.success else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    from piratenav.sim.bench import run_benchmark

    figures = run_benchmark(segments=args.segments, seed=args.seed)
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key:>32}: {value}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise InputError("display", "no display found (DISPLAY is unset): the interactive viewer "
                                    "needs one; record a video instead (piratenav scripted --video OUT.mp4)")
    import mujoco.viewer

    from piratenav.pipes.network import PipeNetwork
    from piratenav.sim.world import build_world

    net = PipeNetwork.load(args.network) if args.network else network_from_args(args)
    world = build_world(net)
    mujoco.viewer.launch(world.model, world.data)
    return 0


# ---- rl: train / eval / plot (piratenav.rl) ------------------------------------------------------
def _agent_name(text: str) -> str:
    from piratenav.rl.config import AGENTS

    name = text.replace("_", "-").lower()
    if name not in AGENTS:
        raise argparse.ArgumentTypeError(f"unknown agent {text!r} (allowed: {', '.join(AGENTS)})")
    return name


def _int_at_least(low: int, what: str) -> Any:
    """An argparse type: an integer >= ``low``, else a one-line error saying ``what``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected {what}, got {value}")
        return value
    return parse


_positive_int = _int_at_least(1, "a positive integer")
_seed = _int_at_least(0, "an integer >= 0")


def _rl_overrides(args: argparse.Namespace) -> dict[str, Any]:
    from piratenav.rl.config import parse_assignment

    overrides: dict[str, Any] = {}
    for text in args.set or []:
        key, value = parse_assignment(text)
        overrides[key] = value
    if getattr(args, "seed", None) is not None:
        overrides["train.seed"] = args.seed
    if getattr(args, "envs", None) is not None:
        overrides["train.n_envs"] = args.envs
    if getattr(args, "timesteps", None) is not None:
        overrides["train.timesteps"] = args.timesteps
    return overrides


def _cmd_train(args: argparse.Namespace) -> int:
    from piratenav.rl.config import load_config, make_config
    from piratenav.rl.train import train

    if args.resume is not None:
        if args.config is not None:
            raise InputError("--config", "starts a new run from a config file; --resume continues "
                                         "a run with its saved config: give one of them")
        if args.agent is not None or args.set or args.seed is not None or args.envs is not None:
            raise InputError("--resume", "continues a run with its saved config; give only "
                                         "--resume DIR (and optionally --timesteps N)")
        result = train(None, args.resume, resume=True, timesteps=args.timesteps,
                       progress=not args.no_progress)
    else:
        base = None
        if args.config is not None:
            base = load_config(args.config, field="--config")
            if args.agent is not None and args.agent != base.agent:
                raise InputError("agent", f"{args.agent} differs from the agent of --config "
                                          f"{args.config} ({base.agent}); drop it or give "
                                          f"{base.agent}")
        agent = base.agent if base is not None else args.agent
        if agent is None:
            raise InputError("agent", "give an agent (clamp-drive, enter-turn, back-turn, rotate), "
                                      "--config FILE or --resume DIR")
        config = make_config(agent, _rl_overrides(args), base=base)
        out = Path(args.out) if args.out else Path("runs") / f"{agent}-seed{config.train.seed}"
        result = train(config, out, progress=not args.no_progress)
    print(json.dumps({"run": str(result.run_dir), **result.summary}))
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    from piratenav.rl.evaluate import evaluate

    result = evaluate(args.agent, policy=args.policy, episodes=args.episodes, seed=args.seed,
                      deterministic=args.deterministic, env_overrides=_rl_env_overrides(args),
                      log=None if args.json else print)
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{result['agent']}: success {100 * result['success_rate']:.1f}% of "
              f"{result['episodes']} episodes, wrong target {100 * result['wrong_target_rate']:.1f}%, "
              f"mean reward {result['mean_reward']:.1f}, mean distance {result['mean_distance']:.2f} m")
    return 0


def _rl_env_overrides(args: argparse.Namespace) -> dict[str, Any]:
    from piratenav.rl.config import parse_assignment

    out: dict[str, Any] = {}
    for text in args.set or []:
        key, value = parse_assignment(text)
        if not key.startswith("env.") or key == "env.":
            raise InputError("--set", f"eval takes env.<option>=VALUE only, got {key!r}")
        out[key[4:]] = value
    return out


def _cmd_plot(args: argparse.Namespace) -> int:
    from piratenav.rl.plot import plot_run

    paths = plot_run(args.run_dir, out=args.out, window=args.window)
    print(json.dumps({"run": str(args.run_dir), "plots": [str(p) for p in paths]}))
    return 0


def add_rl_parsers(sub: Any) -> None:
    """``train``, ``eval`` and ``plot`` (piratenav.rl)."""
    from piratenav.rl.config import AGENTS

    agents = ", ".join(AGENTS)
    tr = sub.add_parser("train", help="train a sub-policy with PPO (checkpoints, resume, logs)")
    tr.add_argument("agent", nargs="?", type=_agent_name,
                    help=f"one of {agents} (default with --config: the file's)")
    tr.add_argument("--config", type=Path, metavar="FILE",
                    help="start from a saved RunConfig JSON, e.g. tune's best_config.json or a "
                         "run's config.json; --set, --seed, --envs, --timesteps apply on top")
    tr.add_argument("--timesteps", type=_positive_int, help="total environment steps")
    tr.add_argument("--seed", type=_seed, help="training seed (default 0)")
    tr.add_argument("--envs", type=_positive_int, help="parallel environments (default 2)")
    tr.add_argument("--out", help="run directory (default runs/AGENT-seedN)")
    tr.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override a config field with a dotted key, e.g. ppo.learning_rate=1e-4, "
                         "env.action_space=9, policy.model=lstm, hparams=previous (repeatable)")
    tr.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR from its "
                                                               "last checkpoint")
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.set_defaults(func=_cmd_train)

    ev = sub.add_parser("eval", help="evaluate a policy on fresh-seed episodes")
    ev.add_argument("agent", type=_agent_name, help=f"one of {agents}")
    ev.add_argument("--policy", type=Path, help="model .zip or run directory (default: the "
                                                "shipped policy)")
    ev.add_argument("--episodes", type=_positive_int, default=200, help="episodes (default 200)")
    ev.add_argument("--seed", type=_seed, default=0, help="evaluation seed (default 0)")
    ev.add_argument("--deterministic", action="store_true",
                    help="act with the Gaussian's mean (default: sample, as in training)")
    ev.add_argument("--set", action="append", metavar="env.KEY=VALUE",
                    help="override an env option of the policy's config (repeatable)")
    ev.add_argument("--json", action="store_true", help="last line: one JSON object")
    ev.set_defaults(func=_cmd_eval)

    pl = sub.add_parser("plot", help="PNGs of a training run (figs. 6.4, 6.6, 6.9 style)")
    pl.add_argument("run_dir", type=Path)
    pl.add_argument("--out", type=Path, help="folder for the PNGs (default RUN_DIR/plots)")
    pl.add_argument("--window", type=_positive_int, default=100,
                    help="episodes in the success-rate window (default 100)")
    pl.set_defaults(func=_cmd_plot)


# ---- tune / tune-compare (piratenav.rl.tune) -----------------------------------------------------
def _assignments(items: list[str] | None, flag: str) -> dict[str, Any]:
    from piratenav.rl.config import parse_assignment

    out: dict[str, Any] = {}
    for text in items or []:
        try:
            key, value = parse_assignment(text)
        except InputError as err:
            raise InputError(flag, err.message) from None
        out[key] = value
    return out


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
            agent=args.agent, out=out, overrides=_assignments(args.set, "--set"),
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
                     eval_episodes=args.eval_episodes, overrides=_assignments(args.set, "--set"),
                     verbose=not args.json, jobs=args.jobs, stochastic=args.stochastic)
    if args.json:
        print(json.dumps({**{k: report[k] for k in ("agent", "seeds", "timesteps", "difference")},
                          **{name: arm["success_rate"] for name, arm in report["arms"].items()}}))
    else:
        print(compare_table(report))
    return 0


def add_tune_parsers(sub: Any) -> None:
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
    tp.add_argument("--seed", type=_seed, help="trial i trains with seed SEED+i (0)")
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
    cp.add_argument("--seeds", type=_positive_int, default=3, help="training seeds per config (3)")
    cp.add_argument("--timesteps", type=_positive_int,
                    help="training steps per run (default: the config's)")
    cp.add_argument("--eval-episodes", type=_positive_int, default=50,
                    help="evaluation episodes per trained policy, on fresh seeds (50)")
    cp.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override for both configs, e.g. train.n_envs=1 (repeatable)")
    cp.add_argument("--stochastic", action="store_true",
                    help="evaluate with sampled actions (default: the policy's mean action)")
    cp.add_argument("--jobs", type=_positive_int, default=1,
                    help="training runs at once, each in its own process (1)")
    cp.add_argument("--out", help="output folder (default runs/tune-compare/AGENT)")
    cp.add_argument("--json", action="store_true", help="print one JSON object")
    cp.set_defaults(func=_cmd_tune_compare)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="piratenav", description=__doc__)
    from piratenav import __version__

    parser.add_argument("--version", action="version", version=f"piratenav {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    demo = sub.add_parser("demo", help="the main job on its defaults: a random network, its "
                                       "route, and the robot driving it, with a video")
    add_network_options(demo)
    demo.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    demo.add_argument("--no-video", action="store_true", help="skip the video (faster)")
    demo.add_argument("--scripted", action="store_true",
                      help="the scripted moves everywhere (the baseline; no learned options)")
    demo.set_defaults(func=_cmd_demo)

    net = sub.add_parser("network", help="generate, plan through and draw pipe networks")
    net_sub = net.add_subparsers(dest="network_command", required=True, parser_class=_Parser)
    gen = net_sub.add_parser("generate", help="generate a network (§5.1) and write its JSON")
    add_network_options(gen)
    gen.add_argument("-o", "--output", type=Path, help="network JSON to write (default: stdout)")
    gen.add_argument("--png", type=Path, help="also draw it in 3D (fig. 5.2)")
    gen.add_argument("--graph-png", type=Path, help="also draw its graph (fig. 5.3)")
    gen.add_argument("--stl", type=Path, help="also export the pipe as STL")
    gen.set_defaults(func=_cmd_generate)

    path = net_sub.add_parser("path", help="plan a route (§5.2); prints JSON waypoints")
    path.add_argument("network", type=Path)
    path.add_argument("--to", type=int, help="target straight element (default: last added)")
    path.add_argument("--method", choices=("thesis", "shortest"), default="thesis")
    path.add_argument("--png", type=Path, help="also draw the route (fig. 5.7)")
    path.set_defaults(func=_cmd_path)

    show = net_sub.add_parser("show", help="draw a network file")
    show.add_argument("network", type=Path)
    show.add_argument("-o", "--output", type=Path, required=True, help="PNG to write")
    show.add_argument("--graph-png", type=Path, help="also draw its graph (fig. 5.3)")
    show.add_argument("--stl", type=Path, help="also export STL")
    show.set_defaults(func=_cmd_show)

    from piratenav.pipes.presets import PRESETS

    scripted = sub.add_parser("scripted", help="the operator's scripted moves (§3.5) through a "
                                               "preset or a network file")
    src = scripted.add_mutually_exclusive_group(required=True)
    src.add_argument("--preset", choices=tuple(PRESETS))
    src.add_argument("--network", type=Path, help="network JSON")
    scripted.add_argument("--goal", help="at the first bend: left, right (§4.3.3), a Table 4.1 "
                                         "direction 0-5 or +x/-x/+y/-y/+z/-z")
    scripted.add_argument("--seed", type=int, default=0, help="seed of the random start roll")
    scripted.add_argument("--wide", action="store_true", help="preset: start in the wide pipe")
    scripted.add_argument("--rotation", type=int, default=0, choices=(0, 1, 2, 3),
                          help="preset: corner / longitudinal-tee rotation")
    scripted.add_argument("--video", type=Path, help="write a video (.mp4 or .gif)")
    scripted.add_argument("--frame-every", type=int, default=10,
                          help="record a frame every N control steps of 0.01 s (10)")
    scripted.add_argument("--speedup", type=float, default=2.0, help="video speed-up (2x)")
    scripted.add_argument("--json", action="store_true", help="last line: one JSON object")
    scripted.set_defaults(func=_cmd_scripted)

    bench = sub.add_parser("bench", help="simulator speed figures on this machine (one core)")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--segments", type=int, default=10, help="segments of the network (10)")
    bench.add_argument("--seed", type=int, default=0)
    bench.set_defaults(func=_cmd_bench)

    view = sub.add_parser("view", help="open MuJoCo's interactive viewer (needs a display)")
    view.add_argument("--network", type=Path, help="network JSON (default: generate from the flags)")
    add_network_options(view)
    view.set_defaults(func=_cmd_view)

    add_rl_parsers(sub)
    add_tune_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except InputError as err:
        print(f"piratenav: error: {err.field}: {err.message}", file=sys.stderr)
    except GenerationError as err:
        print(f"piratenav: error: generator: {err}", file=sys.stderr)
    except PirateNavError as err:
        print(f"piratenav: error: {err}", file=sys.stderr)
    except OSError as err:
        print(f"piratenav: error: {getattr(err, 'filename', '') or ''}: {err.strerror or err}", file=sys.stderr)
    return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
