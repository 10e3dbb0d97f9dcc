"""``piratenav network``: every sub-command runs, and bad input gives one clear line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from piratenav.cli import main
from piratenav.pipes.network import PipeNetwork
from tests.cli.helpers import assert_one_line_error, run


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
    assert_one_line_error(run(*args), needle)


def test_malformed_file_keeps_existing_output(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "piratenav.network", "version": 1, "nominal_diameter": 0.1,
                               "elements": [], "connections": [], "start": [0, 0]}))
    picture = tmp_path / "keep.png"
    picture.write_bytes(b"precious")
    proc = run("network", "show", str(bad), "-o", str(picture))
    assert proc.returncode == 2 and "elements" in proc.stderr
    assert picture.read_bytes() == b"precious"




def test_binary_network_file_is_one_line(tmp_path: Path) -> None:
    blob = tmp_path / "blob.json"
    blob.write_bytes(bytes(range(256)) * 4)
    line = assert_one_line_error(run("network", "show", str(blob), "-o", str(tmp_path / "x.png")),
                                 "network file")
    assert str(blob) in line and "UTF-8" in line
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("value, text", [(math.inf, "Infinity"), (-math.inf, "-Infinity"),
                                         (math.nan, "NaN"), (math.inf, "1e999")])
def test_non_finite_port_position_is_one_line(value: float, text: str, tmp_path: Path) -> None:
    from piratenav.apps.network import make_network

    data = json.loads(make_network(1, {"segments": 1}).to_json())
    data["elements"][1]["ports"][0]["position"][0] = value
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data).replace(json.dumps(value), text))
    assert text in bad.read_text()
    line = assert_one_line_error(run("network", "path", str(bad)), "elements[1].ports[0].position")
    assert "finite" in line
