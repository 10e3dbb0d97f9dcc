"""``piratenav explore NETWORK.json``: explore a closed network the robot has never seen and
map it (the frontier explorer of :mod:`piratenav.missions`, or with ``--top learned`` the
shipped ``piratenav/Explore-v0`` policy choosing the outlets, §4.5; ``--top random``: chance)."""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path
from typing import Any

from piratenav.cli.args import positive_int
from piratenav.cli.traverse import video_recorder
from piratenav.errors import InputError


def _cmd_explore(args: argparse.Namespace) -> int:
    from piratenav.missions.score import run_explore
    from piratenav.pipes.network import PipeNetwork

    if args.max_sim_time <= 0:
        raise InputError("--max-sim-time", f"must be positive, got {args.max_sim_time}")
    if args.drift < 0:
        raise InputError("--drift", f"must be >= 0, got {args.drift}")
    if args.policy is not None and args.top != "learned":
        raise InputError("--policy", "needs --top learned")
    if args.policy is not None and not args.policy.is_file():
        raise InputError("--policy", f"no such file: {args.policy}")
    if args.top == "learned" and args.policy is None:
        from piratenav.missions.explore_env import require_explore_policy

        require_explore_policy()  # before loading anything: one line when none ships
    if args.video is not None:
        from piratenav.sim.render import check_video_path

        check_video_path(args.video)
    net = PipeNetwork.load(args.network)
    hook = video_recorder(args.video, args.frame_every)
    if hook is not None:
        hook.status(f"explore ({args.top})")
    with hook if hook is not None else contextlib.nullcontext():
        result, topo = run_explore(net, seed=args.seed, max_sim_time=args.max_sim_time,
                                   drift=args.drift, top=args.top, policy=args.policy,
                                   on_frame=hook, frame_every=args.frame_every)
    if args.map is not None:
        topo.save(args.map)
    if args.png is not None:
        from piratenav.missions.plot import plot_explored

        plot_explored(net, set(result.visited), result.map, args.png)
    data = result.to_dict()
    if not args.json:
        for line in result.log:
            print(line)
        print(f"{result.reason}: explored {data['explored_percent']}% "
              f"({len(result.visited)}/{result.elements} elements) in {data['sim_time']} s, "
              f"{result.recoveries} recoveries; map "
              f"{'correct' if not result.map_errors else '; '.join(result.map_errors)}")
    else:
        print(json.dumps(data))
    return 0


def add_parsers(sub: Any, parser_class: type[argparse.ArgumentParser]) -> None:
    """``explore``."""
    p = sub.add_parser("explore", help="explore and map a closed network from its start port")
    p.add_argument("network", type=Path)
    p.add_argument("--top", choices=("frontier", "learned", "random"), default="frontier",
                   help="the top level that picks the outlet at a junction: the frontier "
                        "explorer, the shipped learned policy (piratenav/Explore-v0) or chance")
    p.add_argument("--policy", type=Path,
                   help="with --top learned: a policy zip instead of the shipped one")
    p.add_argument("--max-sim-time", type=float, default=600.0, help="simulated seconds")
    p.add_argument("--seed", type=int, default=0, help="start roll")
    p.add_argument("--drift", type=float, default=0.0,
                   help="odometry drift (m per m driven; default exact)")
    p.add_argument("--map", type=Path, help="map JSON to write (piratenav.map)")
    p.add_argument("--png", type=Path, help="draw the map over the true network")
    p.add_argument("--video", type=Path, help="write a video of the run (.mp4 or .gif)")
    p.add_argument("--frame-every", type=positive_int, default=10,
                   help="record a frame every N control steps of 0.01 s (10)")
    p.add_argument("--json", action="store_true", help="one JSON object as the last line")
    p.set_defaults(func=_cmd_explore)
