"""Pictures of a running world: a chase camera and the robot's own view, written as MP4 or GIF.

Rendering uses ``mujoco.Renderer`` with the OpenGL backend ``MUJOCO_GL`` named when ``mujoco``
was first imported (the CLI picks EGL or OSMesa on a machine without a display); a backend that
cannot make a context is one :class:`InputError` naming ``MUJOCO_GL``.
"""

from __future__ import annotations

import os
import re
import tempfile
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from piratenav.errors import InputError
from piratenav.robot import names as N
from piratenav.sim.world import World

if TYPE_CHECKING:
    from piratenav.sim.camera import DepthCamera

VIDEO_SUFFIXES = (".mp4", ".gif")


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
        if self.renderer is not None:
            self.renderer.close()
        self.renderer = make_renderer(world.model, height=self.height, width=self.width)
        self._generation = world.generation

    def capture(self, robot_view: np.ndarray | None = None) -> np.ndarray:
        """Render the chase view now; ``robot_view`` (H, W, 3 uint8) is placed beside it."""
        if self.world.generation != self._generation:
            self._refresh()
        assert self.renderer is not None
        self.camera.lookat[:] = self.world.data.site_xpos[self._middle]
        self.renderer.update_scene(self.world.data, self.camera)
        frame = self.renderer.render()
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


class VideoHook:
    """An ``on_frame`` hook for a run: each call adds a frame of the chase view beside the
    robot's depth view; the recorder starts with the first call's world."""

    def __init__(self, width: int = 480, height: int = 360) -> None:
        self.width, self.height = width, height
        self.recorder: FrameRecorder | None = None
        self.camera: DepthCamera | None = None

    def __call__(self, world: World) -> None:
        if self.recorder is None or self.camera is None:
            from piratenav.sim.camera import DepthCamera

            self.recorder = FrameRecorder(world, width=self.width, height=self.height)
            self.camera = DepthCamera(world.network)
        self.recorder.capture(self.camera.render_rgb(*world.camera_pose()))

    def save(self, path: str | os.PathLike[str], fps: int) -> Path | None:
        """Write the video (``None`` when no frame was recorded) and free the renderer."""
        if self.recorder is None:
            return None
        target = self.recorder.save(path, fps=fps)
        self.recorder.close()
        return target


def write_video(frames: list[np.ndarray], path: str | os.PathLike[str], fps: int = 20) -> Path:
    """Write ``frames`` to ``path`` through a temporary file and an atomic rename."""
    import imageio.v2 as imageio

    target = check_video_path(path)
    if not frames:
        raise InputError("--video", "no frames were recorded")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.", suffix=target.suffix)
    os.close(fd)
    try:
        if target.suffix.lower() == ".gif":
            imageio.mimsave(tmp, frames, duration=1.0 / fps, loop=0)
        else:
            with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7,
                                    macro_block_size=8) as writer:
                for f in frames:
                    writer.append_data(f)
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target
