"""``piratenav demo``: parse the flags and run :func:`piratenav.apps.demo.run_demo`."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from piratenav.cli.args import (
    add_network_options,
    add_video_options,
    network_flags,
    network_options,
    video_settings_from_args,
)


def _cmd_demo(args: argparse.Namespace) -> int:
    from piratenav.apps.demo import DemoOptions, run_demo

    options = DemoOptions(out=Path(args.out), seed=args.seed, network=network_options(args),
                          preset=args.preset, wide=args.wide, rotation=args.rotation,
                          video=not args.no_video, scripted=args.scripted,
                          video_settings=video_settings_from_args(args))
    with network_flags():
        result = run_demo(options)
    print(json.dumps(result.summary))
    return 0 if result.success else 1


def add_parsers(sub: Any, parser_class: type[argparse.ArgumentParser]) -> None:
    """``demo``."""
    demo = sub.add_parser("demo", help="the main job on its defaults: a random network, its "
                                       "route, and the robot driving it, with a video")
    add_network_options(demo)
    demo.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    demo.add_argument("--no-video", action="store_true", help="skip the video (faster)")
    add_video_options(demo, "the video")
    demo.add_argument("--scripted", action="store_true",
                      help="the scripted moves everywhere (the baseline; no learned options)")
    demo.set_defaults(func=_cmd_demo)
