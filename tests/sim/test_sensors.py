"""Sensors (§4.2, §5.1.4, §2.8), frames and video, and the benchmark entry point."""

from __future__ import annotations

import numpy as np
import pytest

from piratenav.errors import InputError
from piratenav.pipes.presets import preset
from piratenav.sim.render import FrameRecorder, check_video_path
from piratenav.sim.sensors import Sensors
from piratenav.sim.world import build_world


@pytest.fixture(scope="module")
def straight_world():
    return build_world(preset("straight"), start=(3, 0.075, 0.6))


def test_reading_in_a_straight(straight_world) -> None:
    sensors = Sensors(straight_world)
    straight_world.step(n=50)
    r = sensors.read()
    assert r.joint_angles.shape == (6,) and r.wheel_positions.shape == (6, 3)
    assert r.module_quats.shape == (7, 4)
    assert r.front.roll == pytest.approx(0.6, abs=0.1)
    assert np.allclose(np.abs(r.front.axis), (1, 0, 0), atol=1e-6)
    assert r.front.off_axis < 0.05
    assert 0.05 < r.clamp_back < 0.3 and 0.05 < r.clamp_front < 0.3
    assert r.image is not None and r.image.shape == (64, 64, 3) and r.image.dtype == np.uint8
    assert r.depth is not None and r.depth.max() > r.depth.min()
    assert r.exploration == pytest.approx(len(r.visited) / len(straight_world.network.elements))
    assert r.front.element in r.visited


def test_exploration_grows_as_the_robot_drives() -> None:
    world = build_world(preset("straight"))
    sensors = Sensors(world, camera=None)
    first = sensors.read(with_image=False).exploration
    world.set_wheel_speeds(6.0)
    for _ in range(40):
        world.step(n=25)
        sensors.read(with_image=False)
    assert sensors.tracker.fraction > first


def test_frames_and_video(tmp_path, straight_world) -> None:
    sensors = Sensors(straight_world)
    rec = FrameRecorder(straight_world, width=160, height=120)
    for _ in range(3):
        straight_world.step(n=10)
        rec.capture(sensors.read().image)
    assert rec.frames[0].shape == (120, 160 + 64, 3)
    assert rec.frames[0].std() > 0
    out = rec.save(tmp_path / "clip.gif")
    assert out.stat().st_size > 0
    rec.close()
    with pytest.raises(InputError, match="--video"):
        check_video_path(tmp_path / "clip.avi")
