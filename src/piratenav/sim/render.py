"""Pictures of a running world: a chase camera and the robot's own view, written as MP4 or GIF
(streamed, :class:`VideoWriter`), and the frame size and rate a video is made at.

Rendering uses ``mujoco.Renderer`` with the OpenGL backend ``MUJOCO_GL`` named when ``mujoco``
was first imported (the CLI picks EGL or OSMesa on a machine without a display); a backend that
cannot make a context is one :class:`InputError` naming ``MUJOCO_GL``.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from piratenav.errors import InputError
from piratenav.robot import names as N
from piratenav.sim.world import World

VIDEO_SUFFIXES = (".mp4", ".gif")
#: Simulated seconds of one control step (the runs' ``frame_every`` counts these).
CONTROL_DT = 0.01


@dataclass(frozen=True)
class VideoSettings:
    """Frame size (pixels) and frame rate; ``speedup``: simulated seconds per video second."""

    width: int = 512
    height: int = 240
    fps: int = 10
    speedup: float = 2.0

    @property
    def frame_every(self) -> int:
        """Control steps between frames for ``fps`` at ``speedup``."""
        return max(1, round(self.speedup / (self.fps * CONTROL_DT)))


#: 1280 × 720 at 30 frames per second.
HD = VideoSettings(1280, 720, 30)
MIN_SIZE = (256, 144)


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` → (width, height): each a multiple of 8 (the video codec's block), at least
    :data:`MIN_SIZE`; else an :class:`InputError` on ``--video-size``."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if m is None:
        raise InputError("--video-size", f"expected WIDTHxHEIGHT such as 1280x720, got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if w % 8 or h % 8 or w < MIN_SIZE[0] or h < MIN_SIZE[1]:
        raise InputError("--video-size", f"width and height must be multiples of 8, at least "
                                         f"{MIN_SIZE[0]}x{MIN_SIZE[1]}, got {w}x{h}")
    return w, h


def video_settings(hd: bool = False, size: str | None = None, fps: int | None = None,
                   speedup: float | None = None, default: VideoSettings = VideoSettings()
                   ) -> VideoSettings:
    """The settings the flags ask for: ``default``, or :data:`HD` with ``hd``, then the size,
    frame rate and speed-up given."""
    base = HD if hd else default
    w, h = parse_size(size) if size is not None else (base.width, base.height)
    if fps is not None and not 1 <= fps <= 120:
        raise InputError("--fps", f"must be between 1 and 120, got {fps}")
    if speedup is not None and not (math.isfinite(speedup) and speedup > 0):
        raise InputError("--speedup", f"must be a positive number, got {speedup}")
    return VideoSettings(w, h, fps or base.fps, speedup or default.speedup)


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """``mujoco.Renderer``, or an :class:`InputError` on ``MUJOCO_GL`` when no OpenGL context
    can be made (no display for GLFW, no EGL/OSMesa library, no device)."""
    try:
        with warnings.catch_warnings():  # GLFW warns before it fails
            warnings.simplefilter("ignore")
            return mujoco.Renderer(model, height=height, width=width)
    except Exception as err:  # FatalError, ImportError, GLError, ...: all mean the same here
        backend = os.environ.get("MUJOCO_GL") or "unset (GLFW, needs a display)"
        reason = re.split(r"[.,;](?:\s|$)", str(err).strip())[0] or type(err).__name__
        raise InputError("MUJOCO_GL", f"no OpenGL context for rendering with MUJOCO_GL={backend} "
                                      f"({reason}); set MUJOCO_GL to egl, osmesa or glfw "
                                      f"(glfw needs a display)") from None


def check_rendering() -> None:
    """Make (and drop) a tiny context now, so a video run fails before it simulates anything."""
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    make_renderer(model, height=8, width=8).close()


def check_video_path(path: str | os.PathLike[str]) -> Path:
    """Validate a video output path before any simulation runs."""
    p = Path(path)
    if p.suffix.lower() not in VIDEO_SUFFIXES:
        raise InputError("--video", f"must end in {' or '.join(VIDEO_SUFFIXES)}, got {p.name!r}")
    return p


class FrameRecorder:
    """Collects frames: a chase view of the robot (the pipe drawn translucent) beside the
    robot's colour-coded depth view (§2.8), upscaled to the same height."""

    def __init__(self, world: World, width: int = 480, height: int = 360,
                 pipe_alpha: float = 0.25, distance: float = 0.9) -> None:
        self.world = world
        self.width, self.height = width, height
        self.pipe_alpha = pipe_alpha
        self._generation = -1
        self.renderer: mujoco.Renderer | None = None
        self._refresh()
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = distance
        self.camera.azimuth = 135.0
        self.camera.elevation = -25.0
        self.frames: list[np.ndarray] = []
        self._middle = world.sites[N.MIDDLE_SITE]

    def _refresh(self) -> None:
        """(Re)create the renderer for the world's current model (a windowed world rebuilds)."""
        world = self.world
        for g in world.pipe_geoms:
            world.model.geom_rgba[g] = (0.55, 0.6, 0.7, self.pipe_alpha)
        world.model.vis.headlight.ambient[:] = (0.5, 0.5, 0.5)
        offscreen = world.model.vis.global_
        offscreen.offwidth = max(offscreen.offwidth, self.width)
        offscreen.offheight = max(offscreen.offheight, self.height)
        if self.renderer is not None:
            self.renderer.close()
        self.renderer = make_renderer(world.model, height=self.height, width=self.width)
        self._generation = world.generation

    def chase(self) -> np.ndarray:
        """The chase view now (height × width × 3 uint8), not recorded."""
        if self.world.generation != self._generation:
            self._refresh()
        assert self.renderer is not None
        self.camera.lookat[:] = self.world.data.site_xpos[self._middle]
        self.renderer.update_scene(self.world.data, self.camera)
        return self.renderer.render()

    def capture(self, robot_view: np.ndarray | None = None) -> np.ndarray:
        """Render the chase view now; ``robot_view`` (H, W, 3 uint8) is placed beside it."""
        frame = self.chase()
        if robot_view is not None:
            scale = max(1, self.height // robot_view.shape[0])
            big = np.repeat(np.repeat(robot_view, scale, axis=0), scale, axis=1)
            pad = np.zeros((self.height, big.shape[1], 3), dtype=np.uint8)
            pad[: big.shape[0]] = big[: self.height]
            frame = np.concatenate([frame, pad], axis=1)
        self.frames.append(frame)
        return frame

    def save(self, path: str | os.PathLike[str], fps: int = 20) -> Path:
        """Write the frames (MP4 or GIF by suffix) atomically."""
        return write_video(self.frames, path, fps)

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()


class VideoWriter:
    """Frames streamed to an MP4 or GIF (by suffix) through a temporary file beside ``path``,
    renamed into place by :meth:`close`; :meth:`abort` drops it. Nothing is kept in memory
    (MP4), so long HD videos cost no RAM."""

    def __init__(self, path: str | os.PathLike[str], fps: float) -> None:
        import imageio.v2 as imageio

        self.target = check_video_path(path)
        self.fps = fps
        self.count = 0
        self.target.parent.mkdir(parents=True, exist_ok=True)
        fd, self._tmp = tempfile.mkstemp(dir=self.target.parent, prefix=f".{self.target.stem}.",
                                         suffix=self.target.suffix)
        os.close(fd)
        self._gif: list[np.ndarray] | None = None
        self._writer: Any = None
        if self.target.suffix.lower() == ".gif":
            self._gif = []  # written at close (GIFs are short)
        else:
            self._writer = imageio.get_writer(self._tmp, fps=fps, codec="libx264", quality=7,
                                              macro_block_size=8)

    def append(self, frame: np.ndarray) -> None:
        if self._gif is not None:
            self._gif.append(frame)
        else:
            self._writer.append_data(frame)
        self.count += 1

    def close(self) -> Path:
        """Finish the file and move it into place; an :class:`InputError` when it is empty."""
        if self.count == 0:
            self.abort()
            raise InputError("--video", "no frames were recorded")
        try:
            if self._gif is not None:
                import imageio.v2 as imageio

                imageio.mimsave(self._tmp, self._gif, duration=1.0 / self.fps, loop=0)
            else:
                self._writer.close()
            os.chmod(self._tmp, 0o644)
            os.replace(self._tmp, self.target)
        except BaseException:
            self.abort()
            raise
        return self.target

    def abort(self) -> None:
        if self._writer is not None:
            with contextlib.suppress(Exception):
                self._writer.close()
        Path(self._tmp).unlink(missing_ok=True)


def write_video(frames: list[np.ndarray], path: str | os.PathLike[str], fps: float = 20) -> Path:
    """Write ``frames`` to ``path`` through a temporary file and an atomic rename."""
    check_video_path(path)
    if not frames:
        raise InputError("--video", "no frames were recorded")
    writer = VideoWriter(path, fps)
    try:
        for f in frames:
            writer.append(f)
    except BaseException:
        writer.abort()
        raise
    return writer.close()
