"""The overview panel of a video: the network's centrelines seen from an oblique angle, visited
elements green and the rest pink (§5.1.4), and a dot where the robot is.

The picture is drawn once with matplotlib (each element in its own label colour, no
antialiasing) and decoded into a per-pixel element index; every frame then only paints pixels
with numpy.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure

from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.plot import UNVISITED_COLOUR, VISITED_COLOUR, _polylines, _Projection

BACKGROUND = np.array((18, 20, 28), dtype=np.uint8)
ROBOT_COLOUR = np.array((255, 235, 60), dtype=np.uint8)
_GREEN = (np.array(to_rgb(VISITED_COLOUR)) * 255).astype(np.uint8)
_PINK = (np.array(to_rgb(UNVISITED_COLOUR)) * 255).astype(np.uint8)


class OverviewPanel:
    """A ``width`` × ``height`` picture of ``network``; :meth:`draw` paints it for a set of
    visited elements and the robot's position."""

    def __init__(self, network: PipeNetwork, width: int, height: int) -> None:
        self.network = network
        self.width, self.height = int(width), int(height)
        pieces = [(i, pts) for i in range(len(network.elements))
                  for pts, _ in _polylines(network, i)]
        self.project = _Projection(np.vstack([p for _, p in pieces]))
        flat = [(i, self.project(p)) for i, p in pieces]
        xy = np.vstack([p for _, p in flat])
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        margin = 0.08 * float(np.max(hi - lo)) + 1e-3
        lo, hi = lo - margin, hi + margin
        # equal scale on both axes: widen the short side to the panel's aspect
        scale = min(self.width / (hi[0] - lo[0]), self.height / (hi[1] - lo[1]))
        mid = (lo + hi) / 2.0
        half = np.array((self.width, self.height)) / scale / 2.0
        self._lo, self._scale = mid - half, scale
        self.labels = self._label_image(flat, mid - half, mid + half)
        self._element_pixels = [np.flatnonzero(self.labels.ravel() == i)
                                for i in range(len(network.elements))]

    def _label_image(self, flat: list[tuple[int, np.ndarray]], lo: np.ndarray,
                     hi: np.ndarray) -> np.ndarray:
        """Per pixel: the element drawn there, −1 for none."""
        dpi = 100
        fig = Figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi)
        canvas = FigureCanvasAgg(fig)
        fig.patch.set_facecolor("black")
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.set_axis_off()
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        line_width = max(1.5, self.height / 90.0)
        for i, pts in flat:
            code = i + 1  # black (0) is the background
            colour = ((code & 255) / 255.0, ((code >> 8) & 255) / 255.0, 0.0)
            ax.plot(pts[:, 0], pts[:, 1], color=colour, linewidth=line_width,
                    antialiased=False, solid_capstyle="round")
        canvas.draw()
        rgb = np.asarray(canvas.buffer_rgba())[..., :3].astype(np.int64)
        return rgb[..., 0] + 256 * rgb[..., 1] - 1

    def pixel(self, point: np.ndarray | Iterable[float]) -> tuple[int, int]:
        """(row, column) of a world point in the panel."""
        x, y = (self.project(np.asarray(point, dtype=float)[None, :])[0] - self._lo) * self._scale
        return int(round(self.height - 1 - y)), int(round(x))

    def draw(self, visited: Iterable[int], robot: np.ndarray | None = None) -> np.ndarray:
        """The panel (H, W, 3 uint8) with ``visited`` elements green, the rest pink, and the
        robot at world point ``robot`` as a yellow dot."""
        img = np.empty((self.height, self.width, 3), dtype=np.uint8)
        img[:] = BACKGROUND
        flat = img.reshape(-1, 3)
        seen = set(visited)
        for i, pixels in enumerate(self._element_pixels):
            flat[pixels] = _GREEN if i in seen else _PINK
        if robot is not None:
            r, c = self.pixel(robot)
            rad = max(2, self.height // 40)
            rr, cc = np.ogrid[: self.height, : self.width]
            img[(rr - r) ** 2 + (cc - c) ** 2 <= rad * rad] = ROBOT_COLOUR
        return img
