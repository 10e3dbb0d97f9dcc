"""``piratenav demo``: the job's outputs through the CLI, and the job as a function."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from piratenav.cli import main
from tests.cli.helpers import assert_one_line_error, run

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
    assert summary["learned_share"] == pytest.approx(
        summary["learned_distance"] / summary["distance"], abs=2e-3)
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
    assert summary["learned_share"] == 0.0
    assert set(summary["option_choice"].values()) == {"clamp_drive(scripted)",
                                                      "rotate(scripted)", "turn(scripted)"}
    assert list(summary["options"]) == ["clamp_drive(scripted)"]




def test_run_demo_is_the_cli_demo(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from piratenav.apps.demo import DemoOptions, run_demo

    assert main(["demo", "--out", str(tmp_path / "cli"), "--preset", "straight", "--scripted",
                 "--no-video"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    result = run_demo(DemoOptions(out=tmp_path / "fn", preset="straight", scripted=True,
                                  video=False))
    assert result.success and result.summary["out"] == str(tmp_path / "fn")
    assert {**printed, "out": None} == {**result.summary, "out": None}
    assert json.loads((tmp_path / "fn" / "summary.json").read_text()) == json.loads(
        json.dumps(result.detail))


def test_demo_defaults_fill_only_what_is_missing() -> None:
    from piratenav.apps.demo import DEMO_LENGTHS, DEMO_SEGMENTS, demo_network_options

    assert demo_network_options({}) == {"segments": DEMO_SEGMENTS, **DEMO_LENGTHS}
    assert demo_network_options({"segments": 7, "max_length": 4}) == {"segments": 7,
                                                                      "max_length": 4}


def test_demo_bad_network_flag_names_the_flag(tmp_path: Path) -> None:
    assert_one_line_error(run("demo", "--out", str(tmp_path), "--min-length", "5",
                              "--max-length", "2", "--no-video"), "--max-length")
