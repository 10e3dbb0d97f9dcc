"""Videos people want to watch: the chase view filling the frame, a heads-up line (the option
running, its subgoal, sim time, explored share, §5.1.4), the overview panel of the network
(visited green, the rest pink) and the robot's own colour-coded depth view (§2.8) as an inset.

:class:`VideoRecorder` is an ``on_frame`` hook of a run; it streams each frame to the video
file, so an HD video of a long run costs no memory. :func:`narrate` wraps a registry's options
so the heads-up line names the option running and its subgoal.
"""

from __future__ import annotations

import math
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from piratenav.hierarchy.options import Option, OptionContext, Outcome, Registry, Situation
from piratenav.pipes.planning import ExplorationTracker
from piratenav.robot import names as N
from piratenav.sim.render import VideoSettings
from piratenav.sim.world import World


@lru_cache(maxsize=8)
def _font(size: int) -> Any:
    from matplotlib import font_manager
    from PIL import ImageFont

    path = font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans Mono"))
    return ImageFont.truetype(path, size)


def hud_text(option: str, subgoal: str, sim_time: float, explored: float) -> str:
    """The heads-up line: option, subgoal, sim time (s), explored share (0..1)."""
    goal = f"  subgoal {subgoal}" if subgoal else ""
    return f"{option}{goal}   t {sim_time:6.1f} s   explored {100.0 * explored:3.0f}%"


def describe_subgoal(situation: Situation) -> str:
    """A short subgoal for the heads-up line: the stop point of a drive (route metres), the
    roll of a rotate (degrees, §4.2), the outlet or direction of a turn (§4.3.3)."""
    if situation.kind == "drive":
        return f"stop at {situation.s_goal:.2f} m"
    if isinstance(situation.subgoal, float):
        return f"roll {math.degrees(situation.subgoal):+.0f}\N{DEGREE SIGN}"
    if isinstance(situation.subgoal, int):
        return f"direction {situation.subgoal}"  # Table 4.1
    return "" if situation.subgoal is None else str(situation.subgoal)


class VideoRecorder:
    """An ``on_frame`` hook writing an annotated video to ``path`` (see module doc); the
    renderers start with the first call's world. Use it as a context manager around the run
    (or call :meth:`close` / :meth:`abort`)."""

    def __init__(self, path: str | os.PathLike[str], settings: VideoSettings = VideoSettings(),
                 option: str = "", subgoal: str = "") -> None:
        from piratenav.sim.render import check_video_path

        self.path = check_video_path(path)
        self.settings = settings
        self.option, self.subgoal = option, subgoal
        self.frames = 0
        self.last_frame: np.ndarray | None = None
        self._ready = False

    def status(self, option: str, subgoal: str = "") -> None:
        """What the heads-up line says is running."""
        self.option, self.subgoal = option, subgoal

    def _start(self, world: World) -> None:
        from piratenav.apps.overview import OverviewPanel
        from piratenav.sim.camera import DepthCamera
        from piratenav.sim.render import FrameRecorder, VideoWriter

        s = self.settings
        self.band = max(16, round(s.height / 20))
        self.font = _font(max(10, round(self.band * 0.62)))
        self.chase = FrameRecorder(world, width=s.width, height=s.height)
        self.camera = DepthCamera(world.network)
        self.panel = OverviewPanel(world.network, round(s.width * 0.3), round(s.height * 0.36))
        self.inset = round(s.height * 0.36)
        self.tracker = ExplorationTracker(world.network)
        self.writer = VideoWriter(self.path, s.fps)
        self._tip = world.sites[N.FRONT_TIP]
        self._middle = world.sites[N.MIDDLE_SITE]
        self._ready = True

    def __call__(self, world: World) -> None:
        if not self._ready:
            self._start(world)
        frame = self.compose(world)
        self.writer.append(frame)
        self.last_frame = frame
        self.frames += 1

    def compose(self, world: World) -> np.ndarray:
        """One frame of ``world`` now (also updates the explored elements)."""
        net = world.network
        tip = world.data.site_xpos[self._tip]
        loc = net.locate(tip)
        if loc.distance < 0.5 * net.elements[loc.element].max_diameter:
            self.tracker.mark(loc.element)
        frame = self.chase.chase().copy()
        h, w = frame.shape[:2]
        margin = max(4, self.band // 4)
        # the robot's view, bottom right
        view = self.camera.render_rgb(*world.camera_pose())
        idx = np.arange(self.inset) * view.shape[0] // self.inset
        frame[h - margin - self.inset: h - margin, w - margin - self.inset: w - margin] = \
            view[np.ix_(idx, idx)]
        # the overview, top right under the heads-up line
        panel = self.panel.draw(self.tracker.visited, world.data.site_xpos[self._middle])
        ph, pw = panel.shape[:2]
        top = self.band + margin
        region = frame[top: top + ph, w - margin - pw: w - margin]
        region[:] = (0.2 * region + 0.8 * panel).astype(np.uint8)
        self._draw_hud(frame, hud_text(self.option, self.subgoal, float(world.data.time),
                                       self.tracker.fraction))
        return frame

    def _draw_hud(self, frame: np.ndarray, text: str) -> None:
        from PIL import Image, ImageDraw

        w = frame.shape[1]
        strip = Image.fromarray((frame[: self.band] * 0.3).astype(np.uint8))
        ImageDraw.Draw(strip).text((self.band // 3, self.band // 2), text, font=self.font,
                                   fill=(255, 255, 255), anchor="lm")
        frame[: self.band, :w] = np.asarray(strip)

    def close(self) -> Path | None:
        """Finish the video file and free the renderers; ``None`` when no frame was recorded."""
        if not self._ready:
            return None
        self.chase.close()
        return self.writer.close()

    def abort(self) -> None:
        """Drop the unfinished video (a run that raised)."""
        if self._ready:
            self.chase.close()
            self.writer.abort()

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, kind: type[BaseException] | None, *_: object) -> None:
        """Finish the video after the run, or drop it when the run raised."""
        if kind is None:
            self.close()
        else:
            self.abort()


class NarratedOption(Option):
    """An option that tells a :class:`VideoRecorder` it runs (and with what subgoal)."""

    def __init__(self, inner: Option, recorder: VideoRecorder) -> None:
        self.inner, self.recorder = inner, recorder
        self.name, self.source = inner.name, inner.source

    def can_start(self, ctx: OptionContext, situation: Situation) -> bool:
        return self.inner.can_start(ctx, situation)

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        self.recorder.status(self.inner.label, describe_subgoal(situation))
        try:
            return self.inner.run(ctx, situation)
        finally:
            self.recorder.status("top level")

    def __getattr__(self, key: str) -> Any:
        if key == "inner":
            raise AttributeError(key)
        return getattr(self.inner, key)


def narrate(registry: Registry, recorder: VideoRecorder) -> Registry:
    """``registry`` with every option wrapped in a :class:`NarratedOption` (one wrapper per
    option object, so a registry whose choice *is* its fallback stays so)."""
    wrapped: dict[int, Option] = {}

    def wrap(option: Option) -> Option:
        return wrapped.setdefault(id(option), NarratedOption(option, recorder))

    return Registry({k: wrap(o) for k, o in registry.options.items()},
                    {k: wrap(o) for k, o in registry.scripted.items()}, dict(registry.why))
