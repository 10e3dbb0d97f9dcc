"""README.md's commands run as typed, so the README cannot drift from the CLI.

Every ``piratenav`` line of a ```bash block must parse; the cheap ones run by default, the ones
that train or evaluate run (``slow``) with their budgets shrunk. Each runs with this interpreter
in a temporary folder that sees the repository's files the line names (``results/...``), so
outputs such as ``runs/cd`` land in the temporary folder.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from piratenav.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PROGRAMS = ("piratenav", ".venv/bin/piratenav")

#: Commands that run as typed in the default suite (seconds each).
CHEAP = {"network", "scripted"}
#: Commands that run in the slow suite, after :data:`BUDGET` (minutes as typed).
SLOW = {"train", "eval", "export", "plot", "demo", "bench", "demos", "explore", "traverse"}
#: Commands that only parse, and why.
PARSE_ONLY = {
    "tune": "starts Ray and trains a population of PPO trials: minutes even at two trials of two "
            "iterations (tests/rl/test_tune.py runs it small, with a fake Tuner)",
    "tune-compare": "trains both configs on several seeds, then evaluates every policy "
                    "(tests/rl/test_tune.py covers it)",
    "view": "opens MuJoCo's interactive window: needs a display and a person to close it",
}
#: Flag -> the value a slow run takes instead of the README's.
BUDGET = {"--timesteps": "128", "--episodes": "2", "--envs": "1"}
#: Added to a ``train`` that starts a new run: one short PPO iteration.
TINY_TRAIN = ["--set", "ppo.n_steps=64", "--set", "ppo.batch_size=32", "--set", "ppo.n_epochs=1",
              "--set", "train.checkpoint_every=64", "--set", "env.max_episode_seconds=4"]


def readme_commands(text: str) -> list[list[str]]:
    """The argument lists (program dropped) of the ``piratenav`` lines in ```bash blocks;
    ``\\`` continuations joined, ``#`` comments dropped."""
    commands = []
    for block in re.findall(r"^```bash\n(.*?)^```", text, flags=re.M | re.S):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words and words[0] in PROGRAMS:
                commands.append(words[1:])
    return commands


COMMANDS = readme_commands(README.read_text(encoding="utf-8"))


def _kind(argv: list[str]) -> str:
    command = argv[0] if argv else ""
    for kind, names in (("cheap", CHEAP), ("slow", SLOW), ("parse", PARSE_ONLY)):
        if command in names:
            return kind
    raise AssertionError(f"README command {shlex.join(argv)!r}: add {command!r} to CHEAP, SLOW "
                         f"or PARSE_ONLY in tests/test_readme.py")


def _shrunk(argv: list[str]) -> list[str]:
    out = [BUDGET.get(prev, word) if i else word
           for i, (prev, word) in enumerate(zip(["", *argv], argv))]
    if out[0] == "train" and "--resume" not in out:
        out += TINY_TRAIN
    return out


def _tracked() -> set[str]:
    """The repository's tracked files (none outside a git checkout)."""
    proc = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True, text=True)
    return set(proc.stdout.splitlines()) if proc.returncode == 0 else set()


TRACKED = _tracked()


def _run_in(cwd: Path, argv: list[str]) -> None:
    """Run ``argv`` in ``cwd``, where the tracked files it names (inputs such as
    ``results/.../best_config.json``) are reached through a link to their top folder."""
    for word in argv:
        top = Path(word).parts[0] if word in TRACKED else ""
        if top and not (cwd / top).exists():
            (cwd / top).symlink_to(ROOT / top)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT / "src"), *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.run([sys.executable, "-m", "piratenav", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"piratenav {shlex.join(argv)}: exit {proc.returncode}\n" \
                                 f"{proc.stderr[-2000:]}"


def test_readme_has_commands_of_every_kind() -> None:
    kinds = {_kind(argv) for argv in COMMANDS}
    assert {"cheap", "slow"} <= kinds, kinds


@pytest.mark.parametrize("argv", COMMANDS, ids=shlex.join)
def test_readme_command_parses(argv: list[str]) -> None:
    _kind(argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:
        raise AssertionError(f"piratenav {shlex.join(argv)} does not parse") from stop
    assert callable(args.func)


def test_cheap_readme_commands_run_as_typed(tmp_path: Path) -> None:
    for argv in COMMANDS:
        if _kind(argv) == "cheap":
            _run_in(tmp_path, argv)


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_readme_commands_run_on_small_budgets(tmp_path: Path) -> None:
    for argv in COMMANDS:
        if _kind(argv) in ("cheap", "slow"):
            _run_in(tmp_path, _shrunk(argv) if _kind(argv) == "slow" else argv)
