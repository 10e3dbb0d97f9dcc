"""A pipe network: elements, their connections, the start port, the §5.1.1 graph, and JSON I/O.

The JSON interchange format (``piratenav.network`` version 1) is documented in the README.
Loading validates everything a hand-written file can get wrong and reports the first problem as
an :class:`~piratenav.errors.InputError` naming the field (``elements[3].ports[1].position``).
"""

from __future__ import annotations

import json
import os
from collections import deque
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Iterable, Literal

import networkx as nx
import numpy as np
from pydantic import ConfigDict, Field, Strict, ValidationError
from scipy.spatial import cKDTree

from piratenav.errors import InputError
from piratenav.io import atomic_write_text
from piratenav.pipes.elements import (
    ANGLE_TOLERANCE,
    POSITION_TOLERANCE,
    Element,
    Port,
    TeeOrientation,
    vec,
)
from piratenav.validation import FrozenModel, input_error

FORMAT_NAME = "piratenav.network"
FORMAT_VERSION = 1
PortRef = tuple[int, int]
Connection = tuple[PortRef, PortRef]
PORT_COUNT = {"straight": 2, "corner": 2, "reducer": 2, "tee": 3}

#: Sampling step of centrelines for point lookup (metres).
LOOKUP_SPACING = 0.005
#: Sampling step of centrelines for the intersection check (metres).
CLEARANCE_SPACING = 0.02
#: Pipe wall thickness assumed by the intersection check and the geometry (metres).
WALL_THICKNESS = 0.005


# ---- the file format, as pydantic models -------------------------------------------------


class _FileModel(FrozenModel):
    """A model of the network file: every number must be finite."""

    model_config = ConfigDict(allow_inf_nan=False)


class PortModel(_FileModel):
    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    diameter: float = Field(gt=0.0)


class ElementModel(_FileModel):
    index: int = Field(ge=0)
    kind: Literal["straight", "corner", "reducer", "tee"]
    ports: list[PortModel]
    name: str | None = None
    sharp: bool = False
    rotation: int | None = Field(default=None, ge=0, le=3)
    orientation: TeeOrientation | None = None
    entry_port: int = Field(default=0, ge=0, le=2)


class NetworkModel(_FileModel):
    format: Literal["piratenav.network"]
    version: Annotated[int, Strict()] = Field(ge=1, le=1)
    nominal_diameter: float = Field(gt=0.0)
    elements: list[ElementModel] = Field(min_length=1)
    connections: list[tuple[tuple[int, int], tuple[int, int]]]
    start: tuple[int, int]
    meta: dict[str, Any] = Field(default_factory=dict)


# ---- the network -------------------------------------------------------------------------


@dataclass(frozen=True)
class Location:
    """Where a point is: the element whose centreline is nearest, which path of it (a tee's run
    is 0, its branch 1), the arclength along that path, and the distance from the centreline."""

    element: int
    path: int
    s: float
    distance: float


@dataclass(frozen=True)
class PipeNetwork:
    """Elements, connections between their ports, and the open port where the robot starts."""

    nominal_diameter: float
    elements: tuple[Element, ...]
    connections: tuple[Connection, ...]
    start: PortRef
    meta: tuple[tuple[str, Any], ...] = ()

    # ---- topology ----------------------------------------------------------------------
    @cached_property
    def partner(self) -> dict[PortRef, PortRef]:
        """Port -> the port it is connected to."""
        out: dict[PortRef, PortRef] = {}
        for a, b in self.connections:
            out[a] = b
            out[b] = a
        return out

    @cached_property
    def open_ports(self) -> tuple[PortRef, ...]:
        """Ports connected to nothing (the start included)."""
        return tuple(
            (e.index, p) for e in self.elements for p in range(len(e.ports))
            if (e.index, p) not in self.partner
        )

    def port(self, ref: PortRef) -> Port:
        return self.elements[ref[0]].ports[ref[1]]

    def neighbours(self, index: int) -> list[int]:
        """Elements sharing a port with element ``index``."""
        e = self.elements[index]
        return [self.partner[(index, p)][0] for p in range(len(e.ports)) if (index, p) in self.partner]

    @cached_property
    def depth(self) -> dict[int, int]:
        """Breadth-first distance of each element from the start element."""
        first = self.start[0]
        dist = {first: 0}
        queue = deque([first])
        while queue:
            i = queue.popleft()
            for j in self.neighbours(i):
                if j not in dist:
                    dist[j] = dist[i] + 1
                    queue.append(j)
        return dist

    def tee_entry_port(self, index: int) -> int:
        """The port of a tee facing the start (ties broken by the recorded ``entry_port``)."""
        e = self.elements[index]
        best = None
        for p in range(3):
            other = self.partner.get((index, p))
            if other is None:
                continue
            key = (self.depth.get(other[0], 10**9), p != e.entry_port, p)
            if best is None or key < best[0]:
                best = (key, p)
        return e.entry_port if best is None else best[1]

    # ---- the §5.1.1 graph ----------------------------------------------------------------
    def _straight_links(self) -> Iterable[tuple[int, int, bool, tuple[int, ...]]]:
        """(straight a, straight b, thesis_edge, elements between) for straights joined through
        corners, reducers and tees only."""
        seen: set[tuple[int, int, tuple[int, ...]]] = set()
        for e in self.elements:
            if e.kind != "straight":
                continue
            for p in range(2):
                other = self.partner.get((e.index, p))
                if other is None:
                    continue
                # walk through non-straight elements; each step remembers the port we came in by
                stack: list[tuple[PortRef, tuple[int, ...], bool]] = [(other, (), True)]
                while stack:
                    (j, q), between, thesis = stack.pop()
                    el = self.elements[j]
                    if el.kind == "straight":
                        key = (min(e.index, j), max(e.index, j), between if e.index < j else between[::-1])
                        if key not in seen and j != e.index:
                            seen.add(key)
                            yield e.index, j, thesis, between
                        continue
                    if j in between:
                        continue
                    entry = self.tee_entry_port(j) if el.kind == "tee" else None
                    for r in range(len(el.ports)):
                        if r == q or (j, r) not in self.partner:
                            continue
                        through_run = el.kind == "tee" and entry not in (q, r)
                        stack.append((self.partner[(j, r)], between + (j,), thesis and not through_run))

    @cached_property
    def routing_graph(self) -> nx.Graph:
        """Every physical link between straights, including branch-to-branch across a tee
        (edge attribute ``thesis`` False there). Shortest paths and exploration use this one."""
        g = nx.Graph()
        for e in self.elements:
            if e.kind == "straight":
                g.add_node(
                    e.index, index=e.index, name=e.name,
                    position=vec(e.centre),
                    orientation=tuple(float(x) for x in e.axis),
                )
        for a, b, thesis, between in self._straight_links():
            length = sum(self.elements[k].length for k in between) + (
                self.elements[a].length + self.elements[b].length) / 2.0
            if g.has_edge(a, b) and g.edges[a, b]["length"] <= length:
                continue
            g.add_edge(a, b, thesis=thesis, via=list(between), length=length)
        for n in g.nodes:
            g.nodes[n]["neighbours"] = sorted(g.neighbors(n))
        return g

    @cached_property
    def graph(self) -> nx.Graph:
        """The graph of §5.1.1: a node per straight element (position, orientation, name, index,
        neighbours); across a tee the straight before it neighbours both branch straights, which
        are not neighbours of each other."""
        full = self.routing_graph
        g = nx.Graph()
        g.add_nodes_from((n, dict(d)) for n, d in full.nodes(data=True))
        g.add_edges_from((a, b, dict(d)) for a, b, d in full.edges(data=True) if d["thesis"])
        for n in g.nodes:
            g.nodes[n]["neighbours"] = sorted(g.neighbors(n))
        return g

    # ---- point lookup (called every simulation step) -----------------------------------------
    @cached_property
    def _lookup(self) -> tuple[cKDTree, np.ndarray, np.ndarray, np.ndarray]:
        pts, elem, path, s = [], [], [], []
        for e in self.elements:
            for k, c in enumerate(e.centreline(LOOKUP_SPACING)):
                pts.append(c.points)
                elem.append(np.full(len(c.points), e.index))
                path.append(np.full(len(c.points), k))
                s.append(c.arclength)
        return (cKDTree(np.vstack(pts)), np.concatenate(elem), np.concatenate(path),
                np.concatenate(s))

    def locate(self, point: np.ndarray | Iterable[float]) -> Location:
        """The element whose centreline is nearest ``point`` and the position along it."""
        tree, elem, path, s = self._lookup
        dist, i = tree.query(np.asarray(point, dtype=float))
        return Location(int(elem[i]), int(path[i]), float(s[i]), float(dist))

    def locate_tangent(self, point: np.ndarray | Iterable[float]
                       ) -> tuple[Location, np.ndarray, float]:
        """:meth:`locate`, plus the unit centreline tangent at the nearest sample (pointing from
        the path's start to its end) and that path's length: one k-d tree query for the
        per-step sensors."""
        tree, elem, path, s = self._lookup
        tangents, lengths = self._lookup_frames
        dist, i = tree.query(point)
        return (Location(int(elem[i]), int(path[i]), float(s[i]), float(dist)), tangents[i],
                float(lengths[i]))

    @cached_property
    def _lookup_frames(self) -> tuple[np.ndarray, np.ndarray]:
        """Tangent (n, 3) and path length (n,) of each :attr:`_lookup` sample."""
        tangents, lengths = [], []
        for e in self.elements:
            for c in e.centreline(LOOKUP_SPACING):
                tangents.append(c.tangents)
                lengths.append(np.full(len(c.points), c.length))
        return np.vstack(tangents), np.concatenate(lengths)

    def locate_many(self, points: np.ndarray) -> np.ndarray:
        """Element index for each row of ``points`` (vectorised :meth:`locate`)."""
        tree, elem, _, _ = self._lookup
        _, i = tree.query(np.asarray(points, dtype=float))
        return elem[i]

    # ---- summaries ---------------------------------------------------------------------
    @property
    def start_port(self) -> Port:
        return self.port(self.start)

    @property
    def last_straight(self) -> int:
        """Index of the last straight element added: the default planning target (§5.2)."""
        return max(e.index for e in self.elements if e.kind == "straight")

    def counts(self) -> dict[str, int]:
        out = {k: 0 for k in PORT_COUNT}
        for e in self.elements:
            out[e.kind] += 1
        return out

    def summary(self) -> dict[str, Any]:
        tees = [e for e in self.elements if e.kind == "tee"]
        return {
            "elements": len(self.elements),
            **{f"{k}s": v for k, v in self.counts().items()},
            "transversal_tees": sum(e.orientation == "transversal" for e in tees),
            "longitudinal_tees": sum(e.orientation == "longitudinal" for e in tees),
            "open_ports": len(self.open_ports),
            "loops": len(self.connections) - len(self.elements) + 1,
            "length_m": round(sum(e.length for e in self.elements), 6),
            "start": list(self.start),
        }

    # ---- JSON --------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        elements = []
        for e in self.elements:
            d: dict[str, Any] = {
                "index": e.index, "kind": e.kind, "name": e.name,
                "ports": [
                    {"position": list(p.position), "direction": list(p.direction),
                     "diameter": p.diameter} for p in e.ports
                ],
            }
            if e.kind == "corner":
                d["sharp"] = e.sharp
            if e.rotation is not None:
                d["rotation"] = e.rotation
            if e.kind == "tee":
                d["orientation"] = e.orientation
                d["entry_port"] = e.entry_port
            elements.append(d)
        return {
            "format": FORMAT_NAME, "version": FORMAT_VERSION,
            "nominal_diameter": self.nominal_diameter,
            "elements": elements,
            "connections": [[list(a), list(b)] for a, b in self.connections],
            "start": list(self.start),
            "meta": dict(self.meta),
        }

    def to_json(self, indent: int | None = 1) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write atomically: a reader never sees a half-written file."""
        return atomic_write_text(path, self.to_json() + "\n")

    @classmethod
    def from_dict(cls, data: Any) -> PipeNetwork:
        """Parse and validate (see :func:`validate_network`)."""
        try:
            model = NetworkModel.model_validate(data)
        except ValidationError as err:
            raise input_error(err, "network", brackets=True) from None
        elements = []
        for i, em in enumerate(model.elements):
            if em.index != i:
                raise InputError(f"elements[{i}].index", f"must be {i} (elements are listed in index order)")
            ports = tuple(Port(vec(p.position), tuple(map(float, p.direction)), float(p.diameter))
                          for p in em.ports)
            elements.append(Element(
                em.index, em.kind, ports, sharp=em.sharp, rotation=em.rotation,
                orientation=em.orientation, entry_port=em.entry_port, name=em.name or "",
            ))
        net = cls(
            nominal_diameter=model.nominal_diameter,
            elements=tuple(elements),
            connections=tuple((tuple(a), tuple(b)) for a, b in model.connections),  # type: ignore[misc]
            start=tuple(model.start),  # type: ignore[arg-type]
            meta=tuple(sorted(model.meta.items())),
        )
        validate_network(net)
        return net

    @classmethod
    def from_json(cls, text: str) -> PipeNetwork:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise InputError("network", f"not valid JSON (line {err.lineno}, column {err.colno}: {err.msg})") from None
        return cls.from_dict(data)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> PipeNetwork:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as err:
            raise InputError("network file", f"cannot read {path}: {err.strerror}") from None
        except UnicodeDecodeError as err:
            raise InputError("network file", f"{path} is not a network JSON file (not UTF-8 text: "
                                             f"byte {err.object[err.start]:#04x} at offset "
                                             f"{err.start})") from None
        return cls.from_json(text)


# ---- validation --------------------------------------------------------------------------


def _close(a: np.ndarray, b: np.ndarray, tol: float = POSITION_TOLERANCE) -> bool:
    return bool(np.linalg.norm(a - b) <= tol)


def _same(a: float, b: float) -> bool:
    """Diameters agree to a micrometre (hand-typed 0.12 against a computed 0.12000000000000001)."""
    return abs(a - b) <= POSITION_TOLERANCE


def _check_element(e: Element) -> None:
    where = f"elements[{e.index}]"
    if len(e.ports) != PORT_COUNT[e.kind]:
        raise InputError(f"{where}.ports", f"a {e.kind} has {PORT_COUNT[e.kind]} ports, got {len(e.ports)}")
    for k, p in enumerate(e.ports):
        if abs(np.linalg.norm(p.dir) - 1.0) > 1e-6:
            raise InputError(f"{where}.ports[{k}].direction", "must be a unit vector")
    p = [port.pos for port in e.ports]
    d = [port.dir for port in e.ports]
    dia = [port.diameter for port in e.ports]
    if e.kind in ("straight", "reducer", "tee"):
        if np.dot(d[0], d[1]) > -1.0 + ANGLE_TOLERANCE:
            raise InputError(f"{where}.ports[1].direction", "must be opposite to port 0's direction")
        gap = p[1] - p[0]
        length = float(np.linalg.norm(gap))
        if length <= POSITION_TOLERANCE or not _close(gap / length, d[1], 1e-6):
            raise InputError(f"{where}.ports[1].position",
                             "must lie ahead of port 0 along port 1's direction")
    if e.kind == "straight" and not _same(dia[0], dia[1]):
        raise InputError(f"{where}.ports[1].diameter", "a straight keeps its diameter (use a reducer)")
    if e.kind == "reducer" and _same(dia[0], dia[1]):
        raise InputError(f"{where}.ports[1].diameter", "a reducer changes the diameter")
    if e.kind == "corner":
        if abs(float(np.dot(d[0], d[1]))) > ANGLE_TOLERANCE:
            raise InputError(f"{where}.ports[1].direction", "a 90° corner's port directions are perpendicular")
        radius = e.bend_radius
        if not _close(p[1], p[0] + radius * (-d[0] + d[1])):
            raise InputError(f"{where}.ports[1].position",
                             "must be port 0 + r·(−dir0 + dir1) for the bend radius r")
        if not _same(dia[0], dia[1]):
            raise InputError(f"{where}.ports[1].diameter", "a corner keeps its diameter")
        if not e.sharp and radius <= dia[0] / 2.0:
            raise InputError(f"{where}.ports", f"bend radius {radius:.4g} m must exceed half the diameter")
    if e.kind == "tee":
        if not (_same(dia[0], dia[1]) and _same(dia[0], dia[2])):
            raise InputError(f"{where}.ports[2].diameter", "a tee's three ports share one diameter")
        centre = (p[0] + p[1]) / 2.0
        arm = p[2] - centre
        arm_len = float(np.linalg.norm(arm))
        if abs(float(np.dot(d[2], d[1]))) > ANGLE_TOLERANCE or arm_len <= dia[0] / 2.0 or not _close(
                arm / arm_len, d[2], 1e-6):
            raise InputError(f"{where}.ports[2]",
                             "the branch leaves the run's midpoint perpendicularly, longer than the radius")
        if np.linalg.norm(p[1] - p[0]) / 2.0 <= dia[0] / 2.0:
            raise InputError(f"{where}.ports[1].position", "the run must be longer than the diameter")


def clash(points_a: np.ndarray, radius_a: float, points_b: np.ndarray, radius_b: float,
          joints: np.ndarray | None = None) -> bool:
    """True when two centreline samplings come closer than the sum of the outer radii.

    Sample pairs that both lie near a ``joint`` (a port of an element the two share as a
    neighbour) are ignored: elements joined through a short reducer or a tight corner meet there
    by construction.
    """
    limit = radius_a + radius_b - CLEARANCE_SPACING / 2.0
    close = np.linalg.norm(points_a[:, None, :] - points_b[None, :, :], axis=2) < limit
    if not close.any():
        return False
    if joints is not None and len(joints):
        near_a = (np.linalg.norm(points_a[:, None, :] - joints[None], axis=2) < limit).any(axis=1)
        near_b = (np.linalg.norm(points_b[:, None, :] - joints[None], axis=2) < limit).any(axis=1)
        close &= ~(near_a[:, None] & near_b[None, :])
    return bool(close.any())


def element_samples(element: Element, wall: float = WALL_THICKNESS) -> tuple[np.ndarray, float]:
    """Centreline samples and outer radius used by the intersection check."""
    points = np.vstack([c.points for c in element.centreline(CLEARANCE_SPACING)])
    return points, element.max_diameter / 2.0 + wall


def find_intersections(elements: tuple[Element, ...], connections: Iterable[Connection],
                       wall: float = WALL_THICKNESS) -> list[tuple[int, int]]:
    """Pairs of elements whose pipe walls overlap.

    Two elements are apart when their centrelines keep at least the sum of their outer radii
    between them (see :func:`clash`); elements sharing a port are exempt.
    """
    adjacent: dict[int, set[int]] = {e.index: set() for e in elements}
    for (i, _), (j, _) in connections:
        adjacent[i].add(j)
        adjacent[j].add(i)
    samples = [element_samples(e, wall) for e in elements]
    pts = np.vstack([s for s, _ in samples])
    owner = np.concatenate([np.full(len(s), k) for k, (s, _) in enumerate(samples)])
    tree = cKDTree(pts)
    reach = 2 * max(r for _, r in samples)
    hits = []
    for k, (s, r) in enumerate(samples):
        near = {int(owner[m]) for idxs in tree.query_ball_point(s, reach) for m in idxs}
        for j in sorted(near):
            if j <= k or j in adjacent[k]:
                continue
            common = adjacent[k] & adjacent[j]
            joints = np.array([p.pos for c in common for p in elements[c].ports]).reshape(-1, 3)
            if clash(s, r, samples[j][0], samples[j][1], joints):
                hits.append((k, j))
    return hits


def validate_network(net: PipeNetwork) -> None:
    """Raise :class:`InputError` on the first inconsistency: element shapes, connections (ports
    that meet coincide, face each other and agree in diameter), the start port, reachability and
    overlapping elements."""
    n = len(net.elements)
    for e in net.elements:
        _check_element(e)
    used: set[PortRef] = set()
    for c, (a, b) in enumerate(net.connections):
        for side, ref in enumerate((a, b)):
            i, p = ref
            if not (0 <= i < n) or not (0 <= p < len(net.elements[i].ports)):
                raise InputError(f"connections[{c}][{side}]", f"no port {p} on element {i}")
            if ref in used:
                raise InputError(f"connections[{c}][{side}]", f"port {list(ref)} is connected twice")
            used.add(ref)
        if a[0] == b[0]:
            raise InputError(f"connections[{c}]", "an element cannot connect to itself")
        pa, pb = net.port(a), net.port(b)
        if not _close(pa.pos, pb.pos):
            raise InputError(f"connections[{c}]", f"ports {list(a)} and {list(b)} do not coincide")
        if float(np.dot(pa.dir, pb.dir)) > -1.0 + ANGLE_TOLERANCE:
            raise InputError(f"connections[{c}]", f"ports {list(a)} and {list(b)} do not face each other")
        if not _same(pa.diameter, pb.diameter):
            raise InputError(f"connections[{c}]",
                             f"ports {list(a)} and {list(b)} differ in diameter ({pa.diameter} vs {pb.diameter})")
    i, p = net.start
    if not (0 <= i < n) or not (0 <= p < len(net.elements[i].ports)):
        raise InputError("start", f"no port {p} on element {i}")
    if net.start in used:
        raise InputError("start", "the start port must be open (connected to nothing)")
    unreachable = sorted(set(range(n)) - set(net.depth))
    if unreachable:
        raise InputError(f"elements[{unreachable[0]}]", "is not reachable from the start port")
    clashes = find_intersections(net.elements, net.connections)
    if clashes:
        a, b = clashes[0]
        raise InputError(f"elements[{b}]", f"intersects element {a}")
