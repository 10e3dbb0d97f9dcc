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


def _cmd_demo(args: argparse.Namespace) -> int:
    """A seeded random network, its route (§5.2), and the best controller available driving it:
    today the scripted moves everywhere (no trained sub-policy ships yet)."""
    from piratenav.pipes.planning import plan_route
    from piratenav.robot.scripted import run_scripted
    from piratenav.sim.camera import DepthCamera
    from piratenav.sim.render import FrameRecorder, check_video_path

    out = Path(args.out)
    video = out / "demo.mp4"
    check_video_path(video)
    if args.segments is None:
        args.segments = 3
    net = network_from_args(args)
    route = plan_route(net)
    net.save(out / "network.json")
    _write_pictures(net, out / "network.png", out / "network.stl", out / "graph.png",
                    waypoints=[w.index for w in route.waypoints])
    recorder: dict[str, Any] = {}

    def on_frame(world: Any) -> None:
        if "rec" not in recorder:
            recorder["rec"] = FrameRecorder(world, width=320, height=240)
            recorder["cam"] = DepthCamera(world.network)
        recorder["rec"].capture(recorder["cam"].render_rgb(*world.camera_pose()))

    result = run_scripted(net, seed=args.seed, on_frame=None if args.no_video else on_frame,
                          frame_every=20)
    if "rec" in recorder:
        recorder["rec"].save(video, fps=10)
        recorder["rec"].close()
    summary = {
        "out": str(out), "seed": args.seed, "controller": "scripted", **net.summary(),
        "route_to": route.target, "route_elements": len(route.elements),
        "success": result.success, "reason": result.reason,
        "sim_time": round(result.sim_time, 2), "distance": round(result.distance, 3),
        "elements_visited": len(result.elements_visited),
        "video": None if args.no_video else str(video),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary))
    return 0 if result.success else 1


def _cmd_scripted(args: argparse.Namespace) -> int:
    from piratenav.pipes.goals import parse_goal
    from piratenav.pipes.network import PipeNetwork
    from piratenav.pipes.presets import preset
    from piratenav.robot.scripted import run_scripted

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
