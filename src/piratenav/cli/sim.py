"""``piratenav scripted | bench | view``: the simulator with the operator's scripted moves, its
speed figures, and MuJoCo's interactive viewer."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from piratenav.cli.args import add_network_options, network_from_args, print_result
from piratenav.errors import InputError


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
    hook = None
    if args.video is not None:
        from piratenav.sim.render import VideoHook, check_rendering

        check_rendering()
        hook = VideoHook()
    result = run_scripted(net, goal=goal, seed=args.seed, on_frame=hook,
                          frame_every=args.frame_every)
    if hook is not None:
        hook.save(args.video, fps=max(1, round(100 / args.frame_every / args.speedup)))
    print_result(args.json, result.to_dict(),
                 f"{'success' if result.success else 'failed'}: {result.reason}; "
                 f"{result.sim_time:.1f} s simulated, {result.distance:.2f} m, "
                 f"{len(result.elements_visited)} elements visited")
    return 0 if result.success else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    from piratenav.sim.bench import run_benchmark

    figures = run_benchmark(segments=args.segments, seed=args.seed)
    print_result(args.json, figures,
                 "\n".join(f"{key:>32}: {value}" for key, value in figures.items()))
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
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


def add_parsers(sub: Any, parser_class: type[argparse.ArgumentParser]) -> None:
    """``scripted``, ``bench`` and ``view``."""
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
