"""``piratenav traverse NETWORK.json``: drive a network file along its planned route (§5.2) with
the top level of §4.1/§4.4 over the options (:func:`piratenav.hierarchy.run_hierarchy`)."""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path
from typing import Any

from piratenav.cli.args import positive_int, print_result, seed_int
from piratenav.errors import InputError


def positive_seconds(text: str) -> float:
    """An argparse type: a positive, finite number of seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected seconds > 0, got {text!r}")
    return value


def traverse_summary(result: Any, top: str, options: str, fallback: bool) -> dict[str, Any]:
    """The JSON line of a traversal: the outcome, the counts and the per-option figures."""
    return {
        "success": result.success, "reason": result.reason,
        "sim_time": round(result.sim_time, 2), "distance": round(result.distance, 3),
        "elements_visited": result.elements_visited, "route": result.route,
        "target": result.target, "fallbacks": result.fallbacks,
        "learned_share": round(result.learned_share, 3), "recoveries": result.recoveries,
        "substitutes": result.substitutes, "options": result.options(),
        "top": top, "option_source": options, "fallback": fallback, "seed": result.seed,
        "option_choice": result.registry, "wall_time": round(result.wall_time, 1),
    }


def video_recorder(path: Path | None, frame_every: int) -> Any:
    """The annotated video of a run (:class:`~piratenav.apps.video.VideoRecorder`, twice real
    time: a frame every ``frame_every`` control steps of 0.01 s), or None without ``path``."""
    if path is None:
        return None
    from piratenav.apps.video import VideoRecorder
    from piratenav.sim.render import check_rendering, video_settings

    check_rendering()
    return VideoRecorder(path, video_settings(fps=max(1, round(100 / frame_every / 2.0))))


def _run(args: argparse.Namespace, net: Any, hook: Any) -> Any:
    from piratenav.hierarchy import build_registry, run_hierarchy
    from piratenav.hierarchy.traverse_env import require_top_policy

    if args.top == "learned":
        from piratenav.hierarchy.traverse_env import run_learned_top

        result = run_learned_top(net, require_top_policy(), seed=args.seed, target=args.to,
                                 options=args.options, fallback=not args.no_fallback,
                                 max_sim_time=args.max_sim_time, on_frame=hook,
                                 frame_every=args.frame_every, deterministic=not args.sample)
    else:
        registry = build_registry(learned=args.options == "learned")
        if hook is not None:
            from piratenav.apps.video import narrate

            registry = narrate(registry, hook)
        result = run_hierarchy(net, target=args.to, seed=args.seed, registry=registry,
                               max_sim_time=args.max_sim_time, on_frame=hook,
                               frame_every=args.frame_every, fallback=not args.no_fallback)
    return result


def _cmd_traverse(args: argparse.Namespace) -> int:
    from piratenav.hierarchy.traverse_env import require_top_policy
    from piratenav.pipes.network import PipeNetwork
    from piratenav.robot.clamping import check_clamping_range

    if args.video is not None:
        from piratenav.sim.render import check_video_path

        check_video_path(args.video)
    net = PipeNetwork.load(args.network)
    check_clamping_range(net)
    if args.top == "learned":
        require_top_policy()
    elif args.sample:
        raise InputError("--sample", "samples the learned top level's actions; give --top learned")
    if args.to is not None:
        if not 0 <= args.to < len(net.elements) or net.elements[args.to].kind != "straight":
            raise InputError("--to", f"must be a straight element of the network (0-"
                                     f"{len(net.elements) - 1}), got {args.to}")
    hook = video_recorder(args.video, args.frame_every)
    with hook if hook is not None else contextlib.nullcontext():
        result = _run(args, net, hook)
    summary = traverse_summary(result, args.top, args.options, not args.no_fallback)
    print_result(args.json, summary,
                 f"{'success' if result.success else 'failed'}: {result.reason}; "
                 f"{result.sim_time:.1f} s simulated, {result.distance:.2f} m, "
                 f"{len(result.elements_visited)} elements visited, {result.fallbacks} "
                 f"fallbacks, {result.recoveries} recoveries, learned share "
                 f"{result.learned_share:.0%}")
    return 0 if result.success else 1


def add_parsers(sub: Any, parser_class: type[argparse.ArgumentParser]) -> None:
    """``traverse``."""
    p = sub.add_parser("traverse", help="drive a network file along its planned route with "
                                        "the top level over the options (§4.4)")
    p.add_argument("network", type=Path, metavar="NETWORK.json", help="network file")
    p.add_argument("--to", type=int, metavar="ELEMENT",
                   help="target straight (default: the last straight added, §5.2)")
    p.add_argument("--top", choices=("rules", "learned"), default="rules",
                   help="top level: the route-walking rules (default) or the shipped trained "
                        "policy (agent traverse)")
    p.add_argument("--sample", action="store_true",
                   help="--top learned: sample the option and subgoal from the policy (seeded "
                        "by --seed) instead of taking the most likely ones")
    p.add_argument("--options", choices=("learned", "scripted"), default="learned",
                   help="learned options where a policy ships, scripted elsewhere (default); "
                        "or the scripted moves only")
    p.add_argument("--no-fallback", action="store_true",
                   help="no scripted take-over of a failed learned option (back up and retry, "
                        "then stop with the reason)")
    p.add_argument("--seed", type=seed_int, default=0,
                   help="seed of the start roll and the learned options' noise (default 0)")
    p.add_argument("--max-sim-time", type=positive_seconds,
                   help="simulated-time limit, s (default 60 + 60 per bend)")
    p.add_argument("--video", type=Path, help="write a video (.mp4 or .gif)")
    p.add_argument("--frame-every", type=positive_int, default=10,
                   help="record a frame every N control steps of 0.01 s (10)")
    p.add_argument("--json", action="store_true", help="last line: one JSON object")
    p.set_defaults(func=_cmd_traverse)
