"""The watchable video: frame size, the heads-up line, the overview panel (§5.1.4), the
narrated options, and the video flags."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from piratenav.apps.overview import _GREEN, _PINK, OverviewPanel
from piratenav.apps.video import NarratedOption, VideoRecorder, hud_text, narrate
from piratenav.errors import InputError
from piratenav.hierarchy import build_registry
from piratenav.apps.network import make_network
from piratenav.pipes.presets import preset
from piratenav.sim.render import HD, VideoSettings, video_settings
from piratenav.sim.world import build_world
from tests.cli.helpers import assert_one_line_error, run


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[VideoRecorder, list[np.ndarray]]:
    """Three frames of a robot in a corner preset, 0.3 s of sim time apart."""
    world = build_world(preset("corner"))
    path = tmp_path_factory.mktemp("video") / "clip.mp4"
    frames = []
    with VideoRecorder(path, VideoSettings(320, 176), option="turn(scripted)",
                       subgoal="left") as rec:
        for _ in range(3):
            world.step(n=150)
            rec(world)
            assert rec.last_frame is not None
            frames.append(rec.last_frame)
    return rec, frames


def test_frames_have_the_requested_size_and_the_file_is_written(recorded) -> None:
    rec, frames = recorded
    assert all(f.shape == (176, 320, 3) and f.dtype == np.uint8 for f in frames)
    assert rec.frames == 3 and rec.path.stat().st_size > 1000
    import imageio.v2 as imageio

    assert imageio.get_reader(rec.path).get_data(0).shape == (176, 320, 3)


def test_the_heads_up_line_changes_with_sim_time(recorded) -> None:
    rec, frames = recorded
    band = rec.band
    assert not np.array_equal(frames[0][:band], frames[1][:band])
    assert hud_text("rotate(scripted)", "roll +90°", 12.34, 0.5) == \
        "rotate(scripted)  subgoal roll +90°   t   12.3 s   explored  50%"
    # white text on the darkened strip
    assert frames[0][:band].max() > 200


def test_visited_elements_are_green_in_the_panel() -> None:
    net = make_network(3, {})
    panel = OverviewPanel(net, 240, 160)
    img = panel.draw({2}, robot=None)
    two = panel.labels == 2
    other = (panel.labels >= 0) & ~two
    assert two.any() and other.any()
    assert (img[two] == _GREEN).all() and (img[other] == _PINK).all()
    assert (img[panel.labels < 0] != _GREEN).any(axis=-1).all()
    # the robot dot lands where its element is drawn
    r, c = panel.pixel(net.elements[2].centre)
    assert np.abs(np.argwhere(two) - (r, c)).sum(axis=1).min() <= 2


def test_narrated_registry_keeps_identities_and_labels() -> None:
    registry = build_registry(learned=False)
    rec = VideoRecorder(Path("unused.mp4"))
    told = narrate(registry, rec)
    assert told.describe() == registry.describe()
    assert all(isinstance(o, NarratedOption) for o in told.options.values())
    assert told["rotate"] is told.fallback("rotate")  # learned off: the choice is the fallback


def test_video_settings() -> None:
    assert VideoSettings().frame_every == 20  # 10 fps at 2x: a frame every 0.2 s
    assert HD.width == 1280 and HD.height == 720 and HD.frame_every == 7
    assert video_settings(hd=True, fps=24) == VideoSettings(1280, 720, 24)
    assert video_settings(size="640x360") == VideoSettings(640, 360, 10)
    for size in ("640", "641x360", "64x64"):
        with pytest.raises(InputError, match="--video-size"):
            video_settings(size=size)
    with pytest.raises(InputError, match="--fps"):
        video_settings(fps=1000)


def test_scripted_video_size_and_rate_flags(tmp_path: Path) -> None:
    video = tmp_path / "run.mp4"
    proc = run("scripted", "--preset", "straight", "--seed", "1", "--json", "--video", str(video),
               "--video-size", "256x144", "--fps", "2")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1])["success"] is True
    import imageio.v2 as imageio

    reader = imageio.get_reader(video)
    assert reader.get_meta_data()["fps"] == 2
    assert reader.get_data(0).shape == (144, 256, 3)


def test_bad_video_size_is_one_line(tmp_path: Path) -> None:
    proc = run("demo", "--out", str(tmp_path), "--video-size", "100x100")
    assert_one_line_error(proc, "--video-size")


def test_subgoals_read_as_words() -> None:
    import math

    from piratenav.apps.video import describe_subgoal
    from piratenav.hierarchy.options import Situation

    assert describe_subgoal(Situation("drive", 1.234)) == "stop at 1.23 m"
    assert describe_subgoal(Situation("rotate", 1.0, subgoal=-math.pi / 2)) == "roll -90°"
    assert describe_subgoal(Situation("turn", 1.0, subgoal="left")) == "left"
    assert describe_subgoal(Situation("turn", 1.0, subgoal=4)) == "direction 4"


def test_demo_video_with_the_narrated_options(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from piratenav.cli import main

    assert main(["demo", "--out", str(tmp_path), "--preset", "straight", "--scripted",
                 "--video-size", "256x144", "--fps", "4"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["success"] and summary["option_choice"]["clamp_drive"] == "clamp_drive(scripted)"
    import imageio.v2 as imageio

    reader = imageio.get_reader(tmp_path / "demo.mp4")
    assert reader.get_meta_data()["fps"] == 4 and reader.get_data(0).shape == (144, 256, 3)
