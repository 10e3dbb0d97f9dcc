"""The ``piratenav`` command line: :func:`main` and one module per command group (``network``,
``demo``, ``sim``: scripted/bench/view, ``rl``: train/eval/plot, ``tune``); shared argument
types in :mod:`piratenav.cli.args`."""

from piratenav.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
