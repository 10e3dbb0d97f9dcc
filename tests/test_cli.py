"""The command line: every documented command runs, and bad input gives one clear line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from piratenav.cli import main
from piratenav.pipes.network import PipeNetwork


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "piratenav.cli", *args], capture_output=True,
                          text=True, timeout=120)


def test_generate_path_show(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    net = tmp_path / "net.json"
    assert main(["network", "generate", "--seed", "3", "--segments", "4", "--p-tee", "1",
                 "-o", str(net), "--png", str(tmp_path / "net.png"), "--stl", str(tmp_path / "net.stl"),
                 "--graph-png", str(tmp_path / "graph.png")]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["tees"] == 4
    assert PipeNetwork.load(net).summary()["tees"] == 4
    for name in ("net.png", "net.stl", "graph.png"):
        assert (tmp_path / name).stat().st_size > 1000
    assert main(["network", "path", str(net), "--method", "shortest", "--png", str(tmp_path / "p.png")]) == 0
    route = json.loads(capsys.readouterr().out)
    assert route["waypoints"][0]["index"] == 0 and route["method"] == "shortest"
    assert main(["network", "show", str(net), "-o", str(tmp_path / "show.png")]) == 0


@pytest.mark.parametrize("args", [
    ["network", "generate", "--preset", "tee-longitudinal"],
    ["network", "generate", "--closed", "--loops", "2"],
    ["network", "generate", "--static", "0,1,3"],
    ["network", "generate", "--start", "up", "--sharp-corners"],
])
def test_generate_variants_print_valid_json(args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(args) == 0
    PipeNetwork.from_json(capsys.readouterr().out)


@pytest.mark.parametrize("args, needle", [
    (["network", "generate", "--p-tee", "1.5"], "--p-tee"),
    (["network", "generate", "--p-reducer", "abc"], "--p-reducer"),
    (["network", "generate", "--min-length", "5", "--max-length", "2"], "--max-length"),
    (["network", "generate", "--static", "0,7"], "--static"),
    (["network", "generate", "--start", "sideways"], "--start"),
    (["network", "generate", "--bogus"], "--bogus"),
    (["network", "path", "missing.json"], "missing.json"),
    (["frobnicate"], "frobnicate"),
])
def test_bad_input_is_one_line_and_exit_2(args: list[str], needle: str) -> None:
    proc = run(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_malformed_file_keeps_existing_output(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "piratenav.network", "version": 1, "nominal_diameter": 0.1,
                               "elements": [], "connections": [], "start": [0, 0]}))
    picture = tmp_path / "keep.png"
    picture.write_bytes(b"precious")
    proc = run("network", "show", str(bad), "-o", str(picture))
    assert proc.returncode == 2 and "elements" in proc.stderr
    assert picture.read_bytes() == b"precious"


def test_demo_writes_its_outputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--segments", "1", "--first-length", "4", "--seed", "2",
                 "--no-video"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["elements"] > 3 and summary["success"] is True
    assert summary["elements_visited"] >= 3 and summary["distance"] > 0.5
    # the top level: the shipped clamp-drive policy, the scripted moves for the rest
    assert summary["controller"] == "hierarchy"
    assert summary["option_choice"] == {"clamp_drive": "clamp_drive(learned)",
                                        "rotate": "rotate(scripted)", "turn": "turn(scripted)"}
    assert summary["options"]["clamp_drive(learned)"]["steps"] > 0
    assert "turn(scripted)" in summary["options"] and summary["fallbacks"] == 0
    assert 0.0 < summary["learned_distance"] <= summary["distance"]
    for name in ("network.json", "network.png", "graph.png", "network.stl", "summary.json"):
        assert (out / name).exists()
    detail = json.loads((out / "summary.json").read_text())
    assert [r["option"] for r in detail["log"]][0] == "clamp_drive(learned)"


def test_demo_scripted_baseline_has_no_learned_option(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--preset", "straight", "--scripted",
                 "--no-video"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["success"] is True and summary["learned_distance"] == 0.0
    assert set(summary["option_choice"].values()) == {"clamp_drive(scripted)",
                                                      "rotate(scripted)", "turn(scripted)"}
    assert list(summary["options"]) == ["clamp_drive(scripted)"]


def test_scripted_straight_json_and_video(tmp_path: Path) -> None:
    video = tmp_path / "run.gif"
    proc = run("scripted", "--preset", "straight", "--seed", "1", "--json", "--video", str(video),
               "--frame-every", "100")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["success"] is True and result["reason"] == "reached target"
    assert {"sim_time", "distance", "elements_visited"} <= set(result)
    assert result["distance"] > 0.5
    assert video.stat().st_size > 0


@pytest.mark.parametrize("args, needle", [
    (["scripted", "--preset", "corner", "--goal", "sideways"], "goal"),
    (["scripted", "--preset", "corner", "--video", "x.avi"], "--video"),
    (["scripted"], "--preset"),
    (["bench", "--segments", "x"], "--segments"),
])
def test_scripted_and_bench_bad_input(args: list[str], needle: str) -> None:
    proc = run(*args)
    assert proc.returncode == 2 and needle in proc.stderr and "Traceback" not in proc.stderr


def test_bench_smoke(capsys: pytest.CaptureFixture[str]) -> None:
    from piratenav.sim.bench import run_benchmark

    figures = run_benchmark(segments=1, control_steps=5, builds=1)
    for key in ("physics_steps_per_s", "physics_steps_per_control_step", "control_steps_per_s",
                "camera_ms", "build_ms", "control_overhead"):
        assert figures[key] > 0
    from piratenav.sim.world import TIMESTEP

    assert figures["physics_steps_per_control_step"] == round(0.05 / TIMESTEP)


def test_view_without_a_display_says_so() -> None:
    import os

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "piratenav.cli", "view", "--preset", "corner"],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2 and "no display" in proc.stderr
