"""``piratenav network generate | path | show``: generate, plan through and draw networks."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from piratenav.cli.args import add_network_options, network_from_args


def _cmd_generate(args: argparse.Namespace) -> int:
    from piratenav.apps.network import write_pictures

    net = network_from_args(args)
    if args.output is None:
        print(net.to_json())
    else:
        net.save(args.output)
    write_pictures(net, args.png, args.stl, args.graph_png)
    if args.output is not None:
        print(json.dumps({"network": str(args.output), **net.summary()}))
    return 0


def _cmd_path(args: argparse.Namespace) -> int:
    from piratenav.apps.network import write_pictures
    from piratenav.pipes.network import PipeNetwork
    from piratenav.pipes.planning import plan_route

    net = PipeNetwork.load(args.network)
    route = plan_route(net, target=args.to, method=args.method)
    if args.png is not None:
        write_pictures(net, args.png, None, waypoints=[w.index for w in route.waypoints])
    print(json.dumps(route.to_dict()))
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from piratenav.apps.network import write_pictures
    from piratenav.pipes.network import PipeNetwork

    net = PipeNetwork.load(args.network)
    write_pictures(net, args.output, args.stl, args.graph_png)
    print(json.dumps({"network": str(args.network), **net.summary()}))
    return 0


def add_parsers(sub: Any, parser_class: type[argparse.ArgumentParser]) -> None:
    """``network`` and its sub-commands."""
    net = sub.add_parser("network", help="generate, plan through and draw pipe networks")
    net_sub = net.add_subparsers(dest="network_command", required=True, parser_class=parser_class)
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
