"""The ``piratenav`` command line. Every user error ends in one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn, Sequence

from piratenav.errors import GenerationError, InputError, PirateNavError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad flag in one line instead of usage plus message."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command group."""
    from piratenav import __version__
    from piratenav.cli import demo, explore, network, rl, sim, traverse, tune

    parser = _Parser(prog="piratenav", description=__doc__)
    parser.add_argument("--version", action="version", version=f"piratenav {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for group in (demo, network, sim, rl, tune, traverse, explore):
        group.add_parsers(sub, _Parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; user errors are one line on stderr and exit code 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from piratenav.apps.gl import select_gl_backend

        select_gl_backend()  # before any command imports mujoco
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
