"""The explored network (§5.1.4: visited elements green, the rest pink) with the robot's map
drawn over it: nodes by kind, edges as dashed lines."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.lines import Line2D

from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.plot import UNVISITED_COLOUR, VISITED_COLOUR, _new_figure, _save

__all__ = ["plot_explored"]

NODE_STYLE = {"tee": ("s", "tab:blue"), "corner": ("o", "tab:orange"), "end": ("*", "gold")}


def plot_explored(network: PipeNetwork, visited: set[int], found: dict[str, Any],
                  path: str | os.PathLike[str]) -> Path:
    """Draw ``network`` coloured by ``visited`` and the map dict ``found`` over it."""
    fig = _new_figure((8.0, 7.0))
    ax = fig.add_subplot(projection="3d")
    for e in network.elements:
        colour = VISITED_COLOUR if e.index in visited else UNVISITED_COLOUR
        for c in e.centreline(0.01):
            p = c.points
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=colour, lw=5, solid_capstyle="butt")
    pos = {n["id"]: np.asarray(n["position"], float) for n in found["nodes"]}
    for a, b, _ in found["edges"]:
        seg = np.array([pos[a], pos[b]])
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="black", lw=1.2, ls="--")
    handles = [Line2D([], [], color=VISITED_COLOUR, lw=4,
                      label=f"visited ({len(visited)}/{len(network.elements)})"),
               Line2D([], [], color=UNVISITED_COLOUR, lw=4, label="not visited"),
               Line2D([], [], color="black", ls="--", label="mapped edge")]
    for kind, (marker, colour) in NODE_STYLE.items():
        pts = np.array([pos[n["id"]] for n in found["nodes"] if n["kind"] == kind]).reshape(-1, 3)
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], marker=marker, s=70, color=colour,
                       edgecolors="black", depthshade=False)
        handles.append(Line2D([], [], ls="", marker=marker, mfc=colour, mec="black",
                              label=f"mapped {kind} ({len(pts)})"))
    ax.legend(handles=handles, loc="upper left", fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    return _save(fig, path)
