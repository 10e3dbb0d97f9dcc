"""Running the command line in a child process, and the one-line error check."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Mapping


def run(*args: str, env: Mapping[str, str] | None = None, cwd: str | None = None,
        timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """``python -m piratenav ARGS`` with this interpreter."""
    return subprocess.run([sys.executable, "-m", "piratenav", *args], capture_output=True,
                          text=True, timeout=timeout, env=None if env is None else dict(env),
                          cwd=cwd)


def headless_env(**extra: str) -> dict[str, str]:
    """This process's environment without a display and without a chosen OpenGL backend."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}
    env.update(extra)
    return env


def assert_one_line_error(proc: subprocess.CompletedProcess[str], needle: str) -> str:
    """Exit 2 and exactly one stderr line, naming ``needle``; no traceback, no warning."""
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr and "Warning" not in proc.stderr, proc.stderr
    return lines[0]
