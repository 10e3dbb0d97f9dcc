"""``piratenav traverse NETWORK.json``: the JSON line, the option sources, the refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from piratenav.cli import main
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.presets import preset
from tests.cli.helpers import assert_one_line_error, run

_KEYS = {"success", "reason", "sim_time", "distance", "elements_visited", "fallbacks",
         "learned_share", "recoveries", "options"}


@pytest.fixture(scope="module")
def corner_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("traverse") / "corner.json"
    preset("corner", lead_out=2).save(path)
    return path


def test_scripted_options_drive_a_network_file_to_its_target(
        corner_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["traverse", str(corner_file), "--options", "scripted", "--seed", "1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert _KEYS <= set(out)
    assert out["success"] is True and out["reason"] == "reached target"
    assert out["learned_share"] == 0.0 and out["fallbacks"] == 0 and out["recoveries"] == 0
    assert out["options"]["turn(scripted)"]["count"] == 1
    assert out["options"]["clamp_drive(scripted)"]["count"] >= 1
    # every metre is some option's
    assert sum(o["distance"] for o in out["options"].values()) == pytest.approx(
        out["distance"], abs=0.02)
    assert out["elements_visited"][-1] == out["target"]
    assert out["option_choice"]["clamp_drive"] == "clamp_drive(scripted)"


def test_the_learned_clamp_drive_drives_a_straight_without_fallback(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "straight.json"
    preset("straight").save(path)
    assert main(["traverse", str(path), "--no-fallback", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["success"] is True and out["fallback"] is False
    # the policy stops clamped short of the open end (where its segments end); the finish
    # drives the last centimetres
    assert out["learned_share"] > 0.7 and out["fallbacks"] == 0
    assert out["options"]["clamp_drive(learned)"]["count"] == 1


def test_a_learned_top_level_that_does_not_ship_is_one_line(
        corner_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    from piratenav import policies

    monkeypatch.setattr(policies, "ROOT", tmp_path)  # no policy ships there
    assert main(["traverse", str(corner_file), "--top", "learned"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("piratenav: error: --top: learned: no trained "
                                               "top-level policy ships")


def test_a_pipe_outside_the_clamping_range_is_refused_before_the_run(tmp_path: Path) -> None:
    path = tmp_path / "wide.json"
    # nominal 0.12 m: its wide pipe (0.144 m) is wider than the V's can clamp
    preset("tee-horizontal", wide=True, config=NetworkConfig(nominal_diameter=0.12)).save(path)
    line = assert_one_line_error(run("traverse", str(path)), "diameter")
    assert "outside the robot's clamping range [0.0766, 0.1257] m" in line
    assert "0.144 m" in line


def test_a_target_that_is_no_straight_is_one_line(corner_file: Path) -> None:
    assert_one_line_error(run("traverse", str(corner_file), "--to", "99"), "--to")
    assert_one_line_error(run("traverse", str(corner_file), "--max-sim-time", "0"),
                          "--max-sim-time")


def test_the_demo_and_the_scripted_run_refuse_an_out_of_range_network_too(tmp_path: Path) -> None:
    wide_start = ["--diameter", "0.12", "--p-wide-start", "1"]
    line = assert_one_line_error(run("demo", *wide_start, "--no-video", "--segments", "1",
                                     "--out", str(tmp_path / "demo")), "diameter")
    assert "clamping range" in line
    assert not (tmp_path / "demo" / "network.json").exists()  # refused before writing anything
    path = tmp_path / "wide.json"
    preset("straight", wide=True, config=NetworkConfig(nominal_diameter=0.12)).save(path)
    assert "clamping range" in assert_one_line_error(
        run("scripted", "--network", str(path)), "diameter")


def test_traverse_video_of_a_short_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    import imageio.v3 as iio

    net = preset("straight").save(tmp_path / "straight.json")
    video = tmp_path / "traverse.gif"
    main(["traverse", str(net), "--max-sim-time", "1", "--video", str(video), "--frame-every",
          "20", "--json"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["sim_time"] <= 1.1
    assert iio.imread(video).shape[0] >= 3
