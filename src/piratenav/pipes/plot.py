"""Pictures of a pipe network: the 3D view of fig. 5.2 (with the waypoints of fig. 5.7 and the
visited/unvisited colouring of §5.1.4) and the index graph of fig. 5.3.

Figures are built with the object API on an Agg canvas (no pyplot, no global figure registry,
never shown) and written atomically.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Iterable

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.art3d import Line3DCollection  # also registers the "3d" projection

from piratenav.io import atomic_write_bytes
from piratenav.pipes.network import PipeNetwork

KIND_COLOURS = {
    "straight": "#4c72b0",
    "corner": "#dd8452",
    "reducer": "#8172b3",
    "tee": "#55a868",
}
VISITED_COLOUR = "#2ca02c"
UNVISITED_COLOUR = "#f4a6c9"
WAYPOINT_COLOUR = "red"
#: Centreline sampling used for drawing (metres).
PLOT_SPACING = 0.02
_DPI = 120


# ---- helpers -----------------------------------------------------------------------------


def _save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Render ``fig`` and write it atomically (format from the suffix, PNG by default)."""
    target = Path(path)
    fmt = target.suffix.lstrip(".").lower() or "png"
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format=fmt, dpi=_DPI, bbox_inches="tight")
    finally:
        fig.clear()
    return atomic_write_bytes(target, buf.getvalue())


def _new_figure(size: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def _polylines(network: PipeNetwork, index: int) -> list[tuple[np.ndarray, float]]:
    """An element's centrelines as (points, diameter) polylines; a tapering path (a reducer)
    is cut into a few pieces of stepped diameter."""
    out = []
    for path in network.elements[index].centreline(PLOT_SPACING):
        pts, dia = path.points, path.diameters
        if np.ptp(dia) == 0.0:
            out.append((pts, float(dia[0])))
            continue
        cuts = np.unique(np.linspace(0, len(pts) - 1, 7).round().astype(int))
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            out.append((pts[lo:hi + 1], float(dia[lo:hi + 1].mean())))
    return out


def _all_points(network: PipeNetwork) -> np.ndarray:
    return np.vstack([c.points for e in network.elements for c in e.centreline(PLOT_SPACING)])


def _node_position(network: PipeNetwork, index: int) -> np.ndarray:
    if not 0 <= index < len(network.elements):
        raise ValueError(f"waypoint {index} is not an element of the network "
                         f"(0..{len(network.elements) - 1})")
    g = network.graph
    if index in g.nodes:
        return np.asarray(g.nodes[index]["position"], dtype=float)
    return np.asarray(network.elements[index].centre, dtype=float)


def _waypoint_points(network: PipeNetwork, waypoints: Iterable[int] | None) -> np.ndarray | None:
    if waypoints is None:
        return None
    pts = [_node_position(network, int(i)) for i in waypoints]
    return np.array(pts, dtype=float).reshape(-1, 3)


def _open_ends(network: PipeNetwork) -> np.ndarray:
    pts = [network.port(ref).pos for ref in network.open_ports if ref != tuple(network.start)]
    return np.array(pts, dtype=float).reshape(-1, 3)


# ---- the 3D view (fig. 5.2, 5.7) ---------------------------------------------------------


def plot_network(network: PipeNetwork, path: str | os.PathLike[str], *,
                 waypoints: list[int] | None = None, visited: set[int] | None = None,
                 title: str | None = None) -> Path:
    """Draw the network in 3D (fig. 5.2) and write it to ``path``.

    Centrelines are coloured by element kind, or green/pink for visited/unvisited elements
    when ``visited`` is given; ``waypoints`` (element indices) are red dots joined in order.
    """
    pts = _all_points(network)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    max_d = max(e.max_diameter for e in network.elements)
    pad = max_d
    span = np.maximum(hi - lo + 2 * pad, 0.25 * float(np.max(hi - lo + 2 * pad)))
    mid = (lo + hi) / 2.0
    # line width in points roughly matching the pipe diameter at this scale, kept visible
    points_per_metre = 0.55 * 8.0 * 72.0 / float(np.max(span))

    def width(d: np.ndarray) -> np.ndarray:
        return np.clip(d * points_per_metre, 1.2, 16.0)

    fig = _new_figure((8.0, 7.0))
    ax = fig.add_subplot(projection="3d")
    ax.computed_zorder = False  # markers stay on top of the pipes
    groups: dict[str, tuple[list[np.ndarray], list[float]]] = {}
    for e in network.elements:
        if visited is not None:
            key = "visited" if e.index in visited else "unvisited"
        else:
            key = e.kind
        lines, dias = groups.setdefault(key, ([], []))
        for pts, dia in _polylines(network, e.index):
            lines.append(pts)
            dias.append(dia)

    handles: list[Line2D] = []
    n_visited = sum(1 for e in network.elements if visited is not None and e.index in visited)
    order = (("visited", "unvisited") if visited is not None else tuple(KIND_COLOURS))
    for key in order:
        if key not in groups:
            continue
        lines, dias = groups[key]
        colour = (VISITED_COLOUR if key == "visited" else UNVISITED_COLOUR) if visited is not None \
            else KIND_COLOURS[key]
        ax.add_collection3d(Line3DCollection(lines, colors=colour,
                                             linewidths=width(np.asarray(dias)),
                                             capstyle="butt", joinstyle="round", zorder=1))
        if visited is not None:
            count = n_visited if key == "visited" else len(network.elements) - n_visited
            label = f"{key} ({count}/{len(network.elements)})"
        else:
            label = f"{key} ({sum(1 for e in network.elements if e.kind == key)})"
        handles.append(Line2D([], [], color=colour, lw=4, label=label))

    ends = _open_ends(network)
    if len(ends):
        ax.scatter(ends[:, 0], ends[:, 1], ends[:, 2], s=40, facecolors="white",
                   edgecolors="black", linewidths=1.2, depthshade=False, zorder=5)
        handles.append(Line2D([], [], ls="", marker="o", mfc="white", mec="black",
                              label=f"open end ({len(ends)})"))
    start = network.start_port
    sp = start.pos
    ax.scatter([sp[0]], [sp[1]], [sp[2]], s=160, marker="*", color="gold", edgecolors="black",
               depthshade=False, zorder=6)
    arrow = -start.dir * max(3.0 * max_d, 0.1 * float(np.max(span)))
    ax.quiver(sp[0] - arrow[0], sp[1] - arrow[1], sp[2] - arrow[2], arrow[0], arrow[1], arrow[2],
              color="black", linewidth=1.5, arrow_length_ratio=0.3, zorder=6)
    handles.append(Line2D([], [], ls="", marker="*", ms=12, mfc="gold", mec="black",
                          label=f"start {list(network.start)}"))

    wp = _waypoint_points(network, waypoints)
    if wp is not None and len(wp):
        ax.plot(wp[:, 0], wp[:, 1], wp[:, 2], color=WAYPOINT_COLOUR, lw=1.0, zorder=7)
        ax.scatter(wp[:, 0], wp[:, 1], wp[:, 2], s=30, color=WAYPOINT_COLOUR,
                   depthshade=False, zorder=8)
        handles.append(Line2D([], [], color=WAYPOINT_COLOUR, marker="o", lw=1.0,
                              label=f"waypoints ({len(wp)})"))

    ax.set_xlim(mid[0] - span[0] / 2, mid[0] + span[0] / 2)
    ax.set_ylim(mid[1] - span[1] / 2, mid[1] + span[1] / 2)
    ax.set_zlim(mid[2] - span[2] / 2, mid[2] + span[2] / 2)
    ax.set_box_aspect(tuple(float(s) for s in span))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.8)
    ax.set_title(title if title is not None else
                 f"pipe network: {len(network.elements)} elements, "
                 f"{sum(e.length for e in network.elements):.2f} m")
    return _save(fig, path)


# ---- the index graph (fig. 5.3, 5.7) -----------------------------------------------------


#: The third (least spread) axis is drawn obliquely at this angle and scale (cabinet view).
OBLIQUE_ANGLE_DEG = 35.0
OBLIQUE_SCALE = 0.5


class _Projection:
    """Onto the plane of the two coordinate axes with the largest spread; the third axis, if
    the network extends along it, is added obliquely so vertical pipes do not collapse."""

    def __init__(self, points: np.ndarray) -> None:
        spread = points.max(axis=0) - points.min(axis=0)
        a, b = sorted(int(k) for k in np.argsort(-spread, kind="stable")[:2])
        self.a, self.b = a, b
        self.c = 3 - a - b
        self.oblique = bool(spread[self.c] > 1e-3)
        phi = np.radians(OBLIQUE_ANGLE_DEG)
        k = OBLIQUE_SCALE if self.oblique else 0.0
        self.matrix = np.zeros((3, 2))
        self.matrix[a, 0] = 1.0
        self.matrix[b, 1] = 1.0
        self.matrix[self.c] = (k * np.cos(phi), k * np.sin(phi))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=float) @ self.matrix

    def describe(self) -> str:
        names = "xyz"
        text = f"{names[self.a]}{names[self.b]} projection"
        if self.oblique:
            text += (f", {names[self.c]} drawn at {OBLIQUE_ANGLE_DEG:g}\N{DEGREE SIGN}"
                     f" \N{MULTIPLICATION SIGN}{OBLIQUE_SCALE:g}")
        return text


def plot_graph(network: PipeNetwork, path: str | os.PathLike[str], *,
               waypoints: list[int] | None = None) -> Path:
    """Draw the straight-element graph (fig. 5.3) and write it to ``path``.

    The view is the plane of largest spread with the third axis drawn obliquely. Nodes are
    black dots labelled with their index; routing edges that are not thesis edges (branch to
    branch across a tee) are dashed; ``waypoints`` are red dots joined in order.
    """
    g = network.routing_graph
    proj = _Projection(_all_points(network))
    names = "xyz"

    fig = _new_figure((8.0, 7.0))
    ax = fig.add_subplot()
    # the pipes themselves, faintly, for orientation
    pipes = [proj(pts) for e in network.elements for pts, _ in _polylines(network, e.index)]
    ax.add_collection(LineCollection(pipes, colors="0.85", linewidths=4.0, capstyle="round",
                                     joinstyle="round", zorder=1))
    pos = {n: proj(np.asarray(d["position"], dtype=float)) for n, d in g.nodes(data=True)}
    solid, dashed = [], []
    for u, v, d in g.edges(data=True):
        (solid if d.get("thesis", True) else dashed).append([pos[u], pos[v]])
    if solid:
        ax.add_collection(LineCollection(solid, colors="black", linewidths=1.2, zorder=2))
    if dashed:
        ax.add_collection(LineCollection(dashed, colors="0.35", linewidths=1.2,
                                         linestyles="dashed", zorder=2))

    handles: list[Line2D] = [Line2D([], [], ls="", marker="o", color="black",
                                    label=f"straight element ({g.number_of_nodes()})"),
                             Line2D([], [], color="black", lw=1.2,
                                    label=f"graph edge ({len(solid)})")]
    if dashed:
        handles.append(Line2D([], [], color="0.35", lw=1.2, ls="--",
                              label=f"routing-only edge across a tee ({len(dashed)})"))
    if pos:
        xy = np.array([pos[n] for n in g.nodes])
        ax.scatter(xy[:, 0], xy[:, 1], s=22, color="black", zorder=4)
        # nodes that coincide in this view share one label
        labels: dict[tuple[float, float], list[int]] = {}
        for n in sorted(g.nodes):
            key = (round(float(pos[n][0]), 3), round(float(pos[n][1]), 3))
            labels.setdefault(key, []).append(n)
        for (x, y), nodes in labels.items():
            ax.annotate(",".join(str(n) for n in nodes), (x, y), xytext=(4, 4),
                        textcoords="offset points", fontsize=8, zorder=6)

    sp = proj(network.start_port.pos)
    ax.scatter([sp[0]], [sp[1]], s=140, marker="*", color="gold", edgecolors="black", zorder=5)
    handles.append(Line2D([], [], ls="", marker="*", ms=12, mfc="gold", mec="black",
                          label=f"start {list(network.start)}"))
    wp = _waypoint_points(network, waypoints)
    if wp is not None and len(wp):
        wxy = proj(wp)
        ax.plot(wxy[:, 0], wxy[:, 1], color=WAYPOINT_COLOUR, lw=1.0, zorder=5)
        ax.scatter(wxy[:, 0], wxy[:, 1], s=60, color=WAYPOINT_COLOUR, zorder=5)
        handles.append(Line2D([], [], color=WAYPOINT_COLOUR, marker="o", lw=1.0,
                              label=f"waypoints ({len(wp)})"))

    every = np.vstack(pipes)
    lo, hi = every.min(axis=0), every.max(axis=0)
    big = float(max(np.max(hi - lo), 0.2))
    half = np.maximum(hi - lo, 0.4 * big) / 2.0 + 0.06 * big
    mid = (lo + hi) / 2.0
    ax.set_xlim(mid[0] - half[0], mid[0] + half[0])
    ax.set_ylim(mid[1] - half[1], mid[1] + half[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"{names[proj.a]} [m]")
    ax.set_ylabel(f"{names[proj.b]} [m]")
    ax.legend(handles=handles, loc="best", fontsize=8, framealpha=0.8)
    ax.set_title(f"graph of straight elements ({proj.describe()})")
    return _save(fig, path)
