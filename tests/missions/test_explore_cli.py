"""``piratenav explore``: bad input in one line; a short run ends in one JSON object."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from piratenav.cli.main import main
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate


@pytest.fixture(scope="module")
def network_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    net = generate(NetworkConfig.from_options(closed=True, loops=1, p_transversal=0.75),
                   np.random.default_rng(1))
    return net.save(tmp_path_factory.mktemp("net") / "net.json")


def test_missing_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["explore", str(tmp_path / "none.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("piratenav: error:") and "\n" not in err


def test_bad_time_limit_names_the_flag(network_file: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    assert main(["explore", str(network_file), "--max-sim-time", "-1"]) == 2
    assert "--max-sim-time" in capsys.readouterr().err


def test_short_run_maps_the_first_tee(network_file: Path, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "map.json"
    assert main(["explore", str(network_file), "--max-sim-time", "4", "--map", str(out),
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("explored_percent", "elements", "visited", "sim_time", "distance",
                "recoveries", "map"):
        assert key in data
    assert data["reason"] == "timeout" and data["elements"] == 21
    kinds = [n["kind"] for n in data["map"]["nodes"]]
    assert kinds == ["end", "tee"]
    assert json.loads(out.read_text())["format"] == "piratenav.map"


def test_video_of_a_short_run(network_file: Path, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    import imageio.v3 as iio

    video = tmp_path / "explore.gif"
    assert main(["explore", str(network_file), "--max-sim-time", "1", "--video", str(video),
                 "--frame-every", "20", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["sim_time"] <= 1.1
    frames = iio.imread(video)
    assert frames.ndim == 4 and frames.shape[0] >= 3 and frames.shape[-1] == 3


def test_bad_video_path_is_refused_before_running(network_file: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["explore", str(network_file), "--video", str(tmp_path / "v.txt")]) == 2
    assert "--video" in capsys.readouterr().err

