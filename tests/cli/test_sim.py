"""``piratenav scripted | bench | view``, and rendering on a machine without a display."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.cli.helpers import assert_one_line_error, headless_env, run


def test_scripted_video_headless_without_mujoco_gl(tmp_path: Path) -> None:
    """No ``MUJOCO_GL``, no display: the command picks a headless backend itself."""
    video = tmp_path / "run.gif"
    proc = run("scripted", "--preset", "straight", "--seed", "1", "--json", "--video", str(video),
               "--frame-every", "100", env=headless_env())
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["success"] is True and result["reason"] == "reached target"
    assert {"sim_time", "distance", "elements_visited"} <= set(result)
    assert result["distance"] > 0.5
    assert video.stat().st_size > 1000


@pytest.mark.parametrize("backend, needle", [("glfw", "no OpenGL context"),
                                             ("bogus", "unknown OpenGL backend")])
def test_unusable_backend_is_one_line(backend: str, needle: str, tmp_path: Path) -> None:
    proc = run("scripted", "--preset", "straight", "--video", str(tmp_path / "v.gif"),
               env=headless_env(MUJOCO_GL=backend))
    line = assert_one_line_error(proc, "MUJOCO_GL")
    assert needle in line and "egl, osmesa" in line
    assert not (tmp_path / "v.gif").exists()


@pytest.mark.parametrize("args, needle", [
    (["scripted", "--preset", "corner", "--goal", "sideways"], "goal"),
    (["scripted", "--preset", "corner", "--video", "x.avi"], "--video"),
    (["scripted"], "--preset"),
    (["bench", "--segments", "x"], "--segments"),
])
def test_scripted_and_bench_bad_input(args: list[str], needle: str) -> None:
    assert_one_line_error(run(*args), needle)


def test_bench_smoke() -> None:
    from piratenav.sim.bench import run_benchmark

    figures = run_benchmark(segments=1, control_steps=5, builds=1)
    for key in ("physics_steps_per_s", "physics_steps_per_control_step", "control_steps_per_s",
                "camera_ms", "build_ms", "control_overhead"):
        assert figures[key] > 0
    from piratenav.sim.world import TIMESTEP

    assert figures["physics_steps_per_control_step"] == round(0.05 / TIMESTEP)


def test_view_without_a_display_says_so() -> None:
    proc = run("view", "--preset", "corner", env=headless_env())
    assert_one_line_error(proc, "no display")
