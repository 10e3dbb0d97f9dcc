"""Argument types, option groups and the result printer shared by the command groups: one line
per bad value."""

from __future__ import annotations

import argparse
import contextlib
import json
from collections.abc import Callable, Iterator
from typing import Any

from piratenav.errors import InputError


def probability(text: str) -> float:
    """An argparse type: a float in [0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1], got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in [0, 1], got {value:g}")
    return value


def static_list(text: str) -> tuple[int, ...]:
    """An argparse type: the static network's bend numbers 0-3, comma separated (§5.1.2)."""
    try:
        values = tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers 0-3 separated by commas, got {text!r}") from None
    if not values or any(v not in (0, 1, 2, 3) for v in values):
        raise argparse.ArgumentTypeError(f"expected numbers 0-3 separated by commas, got {text!r}")
    return values


def int_at_least(low: int, what: str) -> Callable[[str], int]:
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


positive_int = int_at_least(1, "a positive integer")
seed_int = int_at_least(0, "an integer >= 0")


def agent_name(text: str) -> str:
    """An argparse type: an agent in any spelling (``clamp_drive``, ``Clamp-Drive``)."""
    from piratenav.rl.config import AGENTS

    name = text.replace("_", "-").lower()
    if name not in AGENTS:
        raise argparse.ArgumentTypeError(f"unknown agent {text!r} (allowed: {', '.join(AGENTS)})")
    return name


def assignments(items: list[str] | None, flag: str = "--set", prefix: str | None = None,
                command: str = "") -> dict[str, Any]:
    """``KEY=VALUE`` items -> {key: parsed value}; errors name ``flag``. With ``prefix`` (e.g.
    ``env.``) every key must start with it (``command`` names who says so), and the prefix is
    dropped."""
    from piratenav.rl.config import parse_assignment

    out: dict[str, Any] = {}
    for text in items or []:
        try:
            key, value = parse_assignment(text)
        except InputError as err:
            raise InputError(flag, err.message) from None
        if prefix is not None:
            if not key.startswith(prefix) or key == prefix:
                said = f"{command} takes {prefix}<option>=VALUE only, got {key!r}"
                raise InputError(flag, said.lstrip())
            key = key[len(prefix):]
        out[key] = value
    return out


def print_result(as_json: bool, data: Any, text: str) -> None:
    """``--json``: ``data`` as one JSON line; else the human ``text``."""
    print(json.dumps(data) if as_json else text)


def add_network_options(p: argparse.ArgumentParser) -> None:
    """The generator's flags (shared by ``network generate``, ``demo`` and ``view``)."""
    from piratenav.pipes.presets import PRESETS

    g = p.add_argument_group("network")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--segments", type=int, help="number of segments, each ending in a bend (default 5)")
    g.add_argument("--first-length", type=int, help="straights in the first segment (default 4)")
    g.add_argument("--min-length", type=int, help="minimum straights in later segments (default 2)")
    g.add_argument("--max-length", type=int, help="maximum straights in later segments (default 5)")
    g.add_argument("--p-tee", type=probability, help="probability a bend is a tee (default 0.5)")
    g.add_argument("--p-transversal", type=probability, help="probability a tee is transversal (default 0.5)")
    g.add_argument("--p-reducer", type=probability, help="probability a segment has a reducer (default 0.2)")
    g.add_argument("--p-wide-start", type=probability, help="probability the start is 1.2x wide (default 0.5)")
    g.add_argument("--start", choices=("horizontal", "up", "down", "random"), help="start orientation")
    g.add_argument("--sharp-corners", action="store_true", default=None, help="mitred corners")
    g.add_argument("--closed", action="store_true", default=None, help="closed (looping) network, §5.1.3")
    g.add_argument("--loops", choices=("1", "2", "random"), help="loops of a closed network (default random)")
    g.add_argument("--diameter", type=float, dest="nominal_diameter", help="nominal inner diameter, m (0.1)")
    g.add_argument("--preset", choices=tuple(PRESETS), help="a named single-element network")
    g.add_argument("--wide", action="store_true", help="preset: start in the wide pipe")
    g.add_argument("--rotation", type=int, default=0, choices=(0, 1, 2, 3),
                   help="preset: rotation of the corner or longitudinal tee branch")
    g.add_argument("--static", type=static_list, help="static network: numbers 0-3, e.g. 0,1,3 (§5.1.2)")


_OPTION_KEYS = ("segments", "first_length", "min_length", "max_length", "p_tee", "p_transversal",
                "p_reducer", "p_wide_start", "start", "sharp_corners", "closed", "nominal_diameter",
                "static")
_FLAG_OF = {"nominal_diameter": "--diameter"}
_NETWORK_FLAGS = {
    "--segments", "--first-length", "--min-length", "--max-length", "--p-tee", "--p-transversal",
    "--p-reducer", "--p-wide-start", "--start", "--sharp-corners", "--closed", "--loops", "--static"}


def network_options(args: argparse.Namespace) -> dict[str, Any]:
    """The generator options the flags give (``None``: the default), as
    ``NetworkConfig.from_options`` takes them."""
    options = {key: getattr(args, key) for key in _OPTION_KEYS}
    if args.loops is not None:
        options["loops"] = args.loops if args.loops == "random" else int(args.loops)
    return options


@contextlib.contextmanager
def network_flags() -> Iterator[None]:
    """Name the flag, not the config field, in a generator option's error."""
    try:
        yield
    except InputError as err:
        flag = "--" + err.field.replace("_", "-")
        flag = _FLAG_OF.get(err.field, flag if flag in _NETWORK_FLAGS else err.field)
        raise InputError(flag, err.message) from None


def network_from_args(args: argparse.Namespace) -> Any:
    """Generate (or build the preset of) the network the flags describe."""
    from piratenav.apps.network import make_network

    with network_flags():
        return make_network(args.seed, network_options(args), preset=args.preset,
                            wide=args.wide, rotation=args.rotation)


def add_video_options(p: argparse.ArgumentParser, what: str) -> None:
    """``--hd``, ``--video-size WxH`` and ``--fps N`` of a command that writes a video."""
    g = p.add_argument_group("video")
    g.add_argument("--hd", action="store_true", help=f"{what} in HD: 1280x720 at 30 fps")
    g.add_argument("--video-size", metavar="WxH", help="frame size, multiples of 8 "
                                                       "(default 512x240; --hd 1280x720)")
    g.add_argument("--fps", type=positive_int, help="frames per second (default 10; --hd 30)")


def video_settings_from_args(args: argparse.Namespace, speedup: float | None = None) -> Any:
    """The :class:`~piratenav.sim.render.VideoSettings` the video flags give."""
    from piratenav.sim.render import video_settings

    return video_settings(args.hd, args.video_size, args.fps, speedup)
