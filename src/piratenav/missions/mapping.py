"""The robot's own map of a pipe network it has never seen (exploration, §4.5; mapping is the
thesis's future work), built only from what the robot senses.

Prior knowledge, as a real operator has it (:class:`Catalogue`): pipes are axis-aligned, bends
are 90° corners or tees of the catalogue's sizes, and every straight is a whole number of
catalogue lengths, so junction centres lie on a lattice along each pipe axis.

* :func:`detect_junction` reads the depth image's hit points (world frame from odometry) around
  the pipe the robot is in: points reaching far past its bore on one side lie in an opening
  (a tee's branch, the pipe after a corner); a wall across the axis tells whether the pipe
  goes on (a tee's run) or ends (a corner).
* :class:`TopoMap` holds nodes (tee, corner, end) with their ports and edges with lengths;
  a junction seen again within ``match_tolerance`` is the same node (loops close there).

The map file is ``{"format": "piratenav.map", "version": 1, "nodes": [{"id", "kind",
"position"}], "edges": [[a, b, length_m]]}``; positions in metres: a tee's junction centre, a
corner's point where its port axes meet, an end's port centre.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Literal

import numpy as np

__all__ = ["Catalogue", "Detection", "Dir", "Leg", "LegBend", "MapNode", "Observation", "TopoMap",
           "axis_dir", "detect_junction", "hit_points"]

NodeKind = Literal["tee", "corner", "end"]
#: An axis direction as a tuple of three integers (one ±1), hashable.
Dir = tuple[int, int, int]
FORMAT, VERSION = "piratenav.map", 1


@dataclass(frozen=True)
class Catalogue:
    """What the operator knows of the pipe before entering it: element sizes (the defaults of
    the generator's catalogue, §5.1.1) and whether corners are mitred."""

    element_length: float = 0.15
    tee_arm: float = 0.15
    bend_radius: float = 0.15
    nominal_diameter: float = 0.1
    wide_diameter: float = 0.12
    sharp_corners: bool = False

    @property
    def lattice(self) -> float:
        """Spacing of the lattice junction centres lie on along a pipe axis (the largest
        length every catalogue size is a whole multiple of; millimetre resolution)."""
        mm = [round(v * 1000) for v in (self.element_length, self.tee_arm, self.bend_radius)]
        return math.gcd(*mm) / 1000.0

    def snap(self, x: float) -> float:
        return round(x / self.lattice) * self.lattice


def axis_dir(v: Iterable[float]) -> Dir:
    """The axis direction nearest ``v``."""
    a = np.asarray(list(v), dtype=float)
    k = int(np.argmax(np.abs(a)))
    out = [0, 0, 0]
    out[k] = 1 if a[k] > 0 else -1
    return (out[0], out[1], out[2])


def _perpendiculars(t: Dir) -> list[Dir]:
    k = int(np.argmax(np.abs(t)))
    out: list[Dir] = []
    for j in range(3):
        if j != k:
            for s in (1, -1):
                d = [0, 0, 0]
                d[j] = s
                out.append((d[0], d[1], d[2]))
    return out


def hit_points(depth: np.ndarray, position: np.ndarray, directions: np.ndarray, far: float
               ) -> np.ndarray:
    """World points (n, 3) where the rays ``directions`` (3, H·W) from ``position`` met a wall
    (pixels reading ``far`` met none and are left out)."""
    d = np.asarray(depth, dtype=float).ravel()
    keep = d < far * 0.999
    return np.asarray(position, float)[None, :] + (directions[:, keep].T * d[keep, None])


@dataclass(frozen=True)
class Detection:
    """A junction seen ahead: its kind, its centre (on the lattice) and its outlets other than
    the way the robot comes in."""

    kind: NodeKind
    centre: np.ndarray
    outlets: tuple[Dir, ...]
    #: Inner diameter just before it, the nearer of the catalogue's two (m).
    diameter: float = 0.1


def _open_points(reach: np.ndarray, rho: np.ndarray, slab: np.ndarray, front: np.ndarray,
                 floor: float, few_sides: float) -> np.ndarray:
    """(sides, n) mask of the points open on each side: per slice, reaching more than 4 mm
    past the larger of the slice's second-shortest reach and ``floor`` (``few_sides`` where
    fewer than three sides are in view)."""
    open_pts = np.zeros_like(reach, dtype=bool)
    for k in np.unique(slab[front]):
        idx = np.flatnonzero(front & (slab == k))
        lying = reach[:, idx] > 0.9 * rho[idx][None, :]
        far = np.array([reach[j, idx][lying[j]].max() if lying[j].any() else np.nan
                        for j in range(len(reach))])
        seen = np.sort(far[~np.isnan(far)])
        ref = max(seen[1], floor) if len(seen) >= 3 else few_sides
        open_pts[:, idx] = lying & (reach[:, idx] > ref + 0.004)
    return open_pts


def detect_junction(points: np.ndarray, origin: np.ndarray, travel: Dir, ahead_of: float,
                    catalogue: Catalogue, *, min_points: int = 6) -> Detection | None:
    """The junction ahead of arclength ``ahead_of`` on the pipe line through ``origin`` along
    ``travel``, from wall hit points (:func:`hit_points`), or None when none is seen.

    The hit points are cut into slices 2 cm thick along the axis. In each slice, the wall's
    reach towards each of the four axis directions across ``travel`` is the farthest point lying
    that way; a side reaching more than 4 mm past the slice's second-shortest reach (and past
    the bore just before the first opening) is open there (a tee's branch or run, the pipe after
    a corner; with fewer than three sides in view, past the bore radius just ahead). Comparing
    within a slice keeps wide pipes, reducers and a corner's offset cross-sections from looking
    like openings. The far wall of every opening faces the camera at ``centre + r`` along the
    axis, so the centre is the farthest open point minus the bore radius ``r`` (of the wall just
    ahead), snapped to the catalogue lattice; a side counts only where it opens within the
    junction's width of that point. The pipe goes on straight (a tee's run) when no wall crosses the
    axis (points within half the bore radius of it) before well past the opening; where one
    does, that wall (its median point) places the junction better (seen from afar, only the near
    part of a corner's outlet shows): a tee's far wall lies ``r`` past its centre, a mitred
    corner's too, a smooth corner's outer wall crosses the axis ``√((R + r)² − R²) − R`` from
    it.
    """
    t = np.array(travel, dtype=float)
    rel = np.asarray(points, float) - np.asarray(origin, float)[None, :]
    a = rel @ t
    perp = rel - a[:, None] * t[None, :]
    rho = np.linalg.norm(perp, axis=1)
    front = a > ahead_of
    near = front & (a < ahead_of + 0.08)
    radius = (float(np.median(rho[near])) if near.sum() >= min_points
              else catalogue.nominal_diameter / 2.0)
    sides = _perpendiculars(travel)
    reach = np.stack([perp @ np.array(w, float) for w in sides])  # (4, n)
    slab = np.floor((a - ahead_of) / 0.02).astype(int)
    open_pts = _open_points(reach, rho, slab, front, catalogue.nominal_diameter / 2.0, radius)
    if open_pts.any():
        # again against the bore just before the first opening (not the one at the camera)
        first = float(np.min(a[open_pts.any(axis=0)]))
        # a wall crossing the axis there (a corner's outer wall) is no bore
        before = front & (a > first - 0.1) & (a < first - 0.02) & (rho > 0.8 * radius)
        if before.sum() >= min_points:
            bore = float(np.median(rho[before]))
            again = _open_points(reach, rho, slab, front, bore - 0.002, bore)
            # nothing opens before the first opening: a wider pipe there (a reducer) has a
            # bore of its own
            open_pts = again & (open_pts | (a >= first)[None, :])
    counts = open_pts.sum(axis=1)
    if counts.max() < min_points:
        return None
    # the nearest junction only: its openings start where a side's third open point lies and
    # span at most a smooth corner's outlet; the next junction's lie beyond
    starts = [float(np.sort(a[open_pts[j]])[2]) for j in range(len(sides)) if counts[j] >= min_points]
    open_pts = open_pts & (a < min(starts) + catalogue.bend_radius + radius + 0.05)[None, :]
    counts = open_pts.sum(axis=1)
    if counts.max() < min_points:
        return None
    far_a = max(float(np.max(a[open_pts[j]])) for j in range(len(sides)) if counts[j] >= min_points)
    # an outlet opens beside the junction: stray glimpses far before it do not count
    beside = (a > far_a - 2.0 * radius - 0.03)[None, :] & open_pts
    outlets = [w for j, w in enumerate(sides) if beside[j].sum() >= max(2, min_points // 2)]
    if not outlets:
        return None
    axial = a[front & (rho < 0.5 * radius)]
    wall_ahead = float(np.median(axial)) if len(axial) >= min_points else math.inf
    centre_a = catalogue.snap(far_a - radius)
    goes_on = wall_ahead > centre_a + 3.0 * radius
    if goes_on:
        outlets.append(travel)
    elif len(outlets) == 1 and not catalogue.sharp_corners:
        big = catalogue.bend_radius
        centre_a = catalogue.snap(wall_ahead + big - math.sqrt((big + radius) ** 2 - big ** 2))
    else:
        centre_a = catalogue.snap(wall_ahead - radius)
    if len(outlets) == 1:
        kind: NodeKind = "corner"
    elif len(outlets) == 2:
        kind = "tee"
    else:
        return None  # a cross: not in the catalogue, look again closer
    centre = np.asarray(origin, float) + centre_a * t
    before = front & (a > centre_a - 0.15) & (a < centre_a - 0.07)
    bore = float(np.median(rho[before])) if before.sum() >= min_points else radius
    diameter = min((catalogue.nominal_diameter, catalogue.wide_diameter),
                   key=lambda d: abs(d - 2.0 * bore))
    return Detection(kind, centre, tuple(outlets), diameter)


@dataclass
class MapNode:
    """A node of the map: ``ports`` maps each outward direction to the edge through it (None:
    not explored yet)."""

    id: int
    kind: NodeKind
    position: np.ndarray
    ports: dict[Dir, int | None] = field(default_factory=dict)
    diameter: float = 0.1

    def unexplored(self) -> list[Dir]:
        return [d for d, e in self.ports.items() if e is None]


@dataclass(frozen=True)
class MapEdge:
    a: int
    a_port: Dir
    b: int
    b_port: Dir
    length: float


class TopoMap:
    """Nodes and edges the robot has found (see module doc)."""

    def __init__(self, match_tolerance: float = 0.1) -> None:
        self.nodes: list[MapNode] = []
        self.edges: list[MapEdge] = []
        self.match_tolerance = match_tolerance

    def add_node(self, kind: NodeKind, position: np.ndarray, ports: Iterable[Dir]) -> MapNode:
        node = MapNode(len(self.nodes), kind, np.asarray(position, float).copy(),
                       {p: None for p in ports})
        self.nodes.append(node)
        return node

    def match(self, position: np.ndarray) -> MapNode | None:
        """The mapped node within ``match_tolerance`` of ``position`` (a loop closes), if any."""
        best = min(self.nodes, key=lambda n: float(np.linalg.norm(n.position - position)),
                   default=None)
        if best is not None and np.linalg.norm(best.position - position) <= self.match_tolerance:
            return best
        return None

    def connect(self, a: MapNode, a_port: Dir, b: MapNode, b_port: Dir) -> MapEdge:
        """The pipe from ``a`` (leaving by ``a_port``) to ``b`` (entered by ``b_port``)."""
        edge = MapEdge(a.id, a_port, b.id, b_port,
                       float(np.linalg.norm(b.position - a.position)))
        self.edges.append(edge)
        a.ports[a_port] = len(self.edges) - 1
        b.ports.setdefault(b_port, None)
        b.ports[b_port] = len(self.edges) - 1
        return edge

    def observe(self, came_from: MapNode, leaving: Dir, seen: Detection) -> tuple[MapNode, bool]:
        """Record the junction ``seen`` at the end of the pipe that leaves ``came_from`` by
        ``leaving``: (its node, whether it was new)."""
        entry = (-leaving[0], -leaving[1], -leaving[2])
        node = self.match(seen.centre)
        new = node is None
        if node is None:
            node = self.add_node(seen.kind, seen.centre, (entry, *seen.outlets))
            node.diameter = seen.diameter
        if came_from.ports.get(leaving) is None:
            self.connect(came_from, leaving, node, entry)
        return node, new

    def edge_from(self, node: MapNode, port: Dir) -> tuple[MapNode, Dir] | None:
        """The node at the other end of ``port`` and the port it is entered by (None: not
        explored)."""
        k = node.ports.get(port)
        if k is None:
            return None
        e = self.edges[k]
        if e.a == node.id and e.a_port == port:
            return self.nodes[e.b], e.b_port
        return self.nodes[e.a], e.a_port

    @property
    def complete(self) -> bool:
        return all(not n.unexplored() for n in self.nodes)

    def to_dict(self) -> dict[str, Any]:
        return {"format": FORMAT, "version": VERSION,
                "nodes": [{"id": n.id, "kind": n.kind,
                           "position": [round(float(v), 4) for v in n.position]}
                          for n in self.nodes],
                "edges": [[e.a, e.b, round(e.length, 4)] for e in self.edges]}

    def save(self, path: str | os.PathLike[str]) -> Path:
        p = Path(path)
        p.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        return p


@dataclass(frozen=True)
class LegBend:
    """A mapped junction on a leg: its kind, centre, the outlet taken and, for a tee passed
    straight on, its branch direction (the roll keeps the wheels off the opening).
    ``along_run``: a tee the leg comes to along its run (to pass it or to turn into its side
    opening), so the pipe ahead stays whole up to the opening."""

    kind: str
    centre: np.ndarray
    t_out: Dir
    branch: Dir | None = None
    diameter: float = 0.1
    along_run: bool = False


@dataclass(frozen=True)
class Leg:
    """A pipe line to drive (odometry frame): along ``travel`` through ``through`` — the
    junction centre of ``bend`` when there is one — then on along the outlet for ``length``."""

    through: np.ndarray
    travel: Dir
    bend: LegBend | None = None
    length: float = 6.0


@dataclass(frozen=True)
class Observation:
    """One reading of the robot's sensors; positions in the odometry frame (metres)."""

    time: float
    tip: np.ndarray
    rear: np.ndarray
    camera: np.ndarray
    #: Unit ray directions of the depth image's pixels, (3, H·W), and the depth (H, W).
    rays: np.ndarray
    depth: np.ndarray
    far: float
    joint_angles: np.ndarray
    wheel_speeds: np.ndarray

    @property
    def forward(self) -> np.ndarray:
        """The camera's viewing direction (unit)."""
        f = self.rays.mean(axis=1)
        return f / np.linalg.norm(f)

    @property
    def centre_depth(self) -> float:
        """Depth the central pixels read (inf when they see no wall within ``far``)."""
        h, w = self.depth.shape
        d = float(np.min(self.depth[h // 2 - 1:h // 2 + 1, w // 2 - 1:w // 2 + 1]))
        return math.inf if d >= self.far * 0.999 else d
