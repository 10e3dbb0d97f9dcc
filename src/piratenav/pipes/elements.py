"""Pipe elements of §5.1.1 (fig. 5.1): straight, 90° corner, reducer and tee.

An element is described only by its ports (opening centre, outward unit axis, inner diameter)
plus the few facts the ports cannot tell (a corner being mitred). Everything else — bend radius,
centreline, length — is derived, so a hand-written network file cannot contradict itself.

Port order (the interchange format's contract):
  straight, reducer: 0 -> 1 along the flow of generation;
  corner: 0 = in, 1 = out;
  tee: 0 and 1 the run (collinear pair), 2 the branch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np

ElementKind = Literal["straight", "corner", "reducer", "tee"]
ELEMENT_KINDS: tuple[ElementKind, ...] = ("straight", "corner", "reducer", "tee")
TeeOrientation = Literal["longitudinal", "transversal"]
Vec3 = tuple[float, float, float]

#: Ports meeting each other, or derived points, may disagree by this much (metres).
POSITION_TOLERANCE = 1e-6
#: Dot-product tolerance for "parallel", "opposite" and "perpendicular".
ANGLE_TOLERANCE = 1e-6
#: Generated coordinates are rounded to this many decimals, so JSON stays readable.
_DECIMALS = 9


def vec(values: np.ndarray | tuple[float, ...] | list[float]) -> Vec3:
    """A rounded, hashable 3-vector (``-0.0`` normalised to ``0.0``)."""
    arr = np.round(np.asarray(values, dtype=float), _DECIMALS) + 0.0
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def rotate_quarter(u: np.ndarray, axis: np.ndarray, turns: int) -> np.ndarray:
    """Rotate ``u`` (perpendicular to unit ``axis``) by ``turns`` × 90° about ``axis``, exactly."""
    turns %= 4
    if turns == 0:
        return u.copy()
    if turns == 2:
        return -u
    w = np.cross(axis, u)
    return w if turns == 1 else -w


def reference_perpendicular(axis: np.ndarray) -> np.ndarray:
    """The fixed perpendicular from which rotations about ``axis`` are counted.

    Up (+Z) for horizontal axes, +X for vertical ones, so rotation 0 of a corner after a
    horizontal straight always bends upwards.
    """
    a = np.asarray(axis, dtype=float)
    ref = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.5 else np.array([1.0, 0.0, 0.0])
    ref = ref - np.dot(ref, a) * a
    return ref / np.linalg.norm(ref)


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` scaled to length 1 (along the last axis)."""
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def perpendicular_frame(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit a, b with (a, b, t) right-handed (a × b = t) for a unit axis ``t``, a being
    :func:`reference_perpendicular`."""
    a = reference_perpendicular(t)
    return a, np.cross(t, a)


@dataclass(frozen=True)
class Port:
    """One opening of an element: centre of the opening, outward unit axis, inner diameter."""

    position: Vec3
    direction: Vec3
    diameter: float

    @property
    def pos(self) -> np.ndarray:
        return np.asarray(self.position, dtype=float)

    @property
    def dir(self) -> np.ndarray:
        return np.asarray(self.direction, dtype=float)


@dataclass(frozen=True)
class CentrelinePath:
    """A sampled centreline: points, unit tangents, arclength from the path start, diameters."""

    points: np.ndarray
    tangents: np.ndarray
    arclength: np.ndarray
    diameters: np.ndarray

    @property
    def length(self) -> float:
        return float(self.arclength[-1])


@dataclass(frozen=True)
class Element:
    """A pipe element. ``rotation``/``orientation``/``entry_port`` record how it was generated."""

    index: int
    kind: ElementKind
    ports: tuple[Port, ...]
    sharp: bool = False
    rotation: int | None = None
    orientation: TeeOrientation | None = None
    entry_port: int = 0
    name: str = field(default="")

    def __post_init__(self) -> None:
        if not self.name:
            object.__setattr__(self, "name", f"{self.kind}_{self.index}")

    # ---- derived geometry -------------------------------------------------------------
    @cached_property
    def centre(self) -> np.ndarray:
        """Straight/reducer: midpoint; corner: midpoint of its centreline; tee: junction centre."""
        p = [port.pos for port in self.ports]
        if self.kind == "corner":
            path = self.centreline()[0]
            return path.points[len(path.points) // 2].copy()
        return (p[0] + p[1]) / 2.0

    @cached_property
    def axis(self) -> np.ndarray:
        """Unit axis along the flow of generation (port 0 -> port 1; a tee's run)."""
        a = self.ports[1].pos - self.ports[0].pos
        if self.kind == "corner":
            a = self.ports[1].dir
        return a / np.linalg.norm(a)

    @property
    def length(self) -> float:
        """Centreline length (a tee: its run)."""
        return self.centreline()[0].length

    @property
    def bend_radius(self) -> float:
        """Corner only: radius of a smooth bend's centreline, or leg length of a mitred one."""
        if self.kind != "corner":
            raise AttributeError(f"{self.kind} has no bend radius")
        return float(np.linalg.norm(self.ports[1].pos - self.ports[0].pos) / np.sqrt(2.0))

    @property
    def max_diameter(self) -> float:
        return max(port.diameter for port in self.ports)

    def centreline(self, spacing: float = 0.005) -> tuple[CentrelinePath, ...]:
        """Sampled centrelines; one path except for a tee (run 0->1, then branch centre->2)."""
        key = round(spacing, 9)
        if key not in self._centreline_cache:
            self._centreline_cache[key] = _centreline(self, key)
        return self._centreline_cache[key]

    @cached_property
    def _centreline_cache(self) -> dict[float, tuple[CentrelinePath, ...]]:
        return {}


def _line(a: np.ndarray, b: np.ndarray, d_a: float, d_b: float, spacing: float) -> CentrelinePath:
    length = float(np.linalg.norm(b - a))
    n = max(2, int(np.ceil(length / spacing)) + 1)
    s = np.linspace(0.0, length, n)
    t = (b - a) / length
    pts = a[None, :] + s[:, None] * t[None, :]
    return CentrelinePath(pts, np.repeat(t[None, :], n, axis=0), s, np.linspace(d_a, d_b, n))


def _centreline(element: Element, spacing: float) -> tuple[CentrelinePath, ...]:
    p = [port.pos for port in element.ports]
    d = [port.diameter for port in element.ports]
    if element.kind in ("straight", "reducer"):
        return (_line(p[0], p[1], d[0], d[1], spacing),)
    if element.kind == "tee":
        centre = (p[0] + p[1]) / 2.0
        return (_line(p[0], p[1], d[0], d[1], spacing), _line(centre, p[2], d[2], d[2], spacing))
    # corner
    t_in = -element.ports[0].dir
    t_out = element.ports[1].dir
    radius = element.bend_radius
    if element.sharp:
        vertex = p[0] + radius * t_in
        a = _line(p[0], vertex, d[0], d[0], spacing)
        b = _line(vertex, p[1], d[1], d[1], spacing)
        pts = np.vstack([a.points, b.points[1:]])
        tan = np.vstack([a.tangents, b.tangents[1:]])
        s = np.concatenate([a.arclength, a.length + b.arclength[1:]])
        return (CentrelinePath(pts, tan, s, np.full(len(s), d[0])),)
    centre = p[0] + radius * t_out
    arc = radius * np.pi / 2.0
    n = max(3, int(np.ceil(arc / spacing)) + 1)
    phi = np.linspace(0.0, np.pi / 2.0, n)
    # position(phi) = centre - R cos(phi) t_out + R sin(phi) t_in
    pts = (
        centre[None, :]
        - radius * np.cos(phi)[:, None] * t_out[None, :]
        + radius * np.sin(phi)[:, None] * t_in[None, :]
    )
    tan = np.sin(phi)[:, None] * t_out[None, :] + np.cos(phi)[:, None] * t_in[None, :]
    return (CentrelinePath(pts, tan, radius * phi, np.full(n, d[0])),)


# ---- constructors used by the generator and presets --------------------------------------


def make_straight(index: int, start: np.ndarray, travel: np.ndarray, length: float,
                  diameter: float) -> Element:
    """A straight whose port 0 sits at ``start`` and which runs along ``travel``."""
    end = start + length * travel
    return Element(index, "straight", (
        Port(vec(start), vec(-travel), diameter),
        Port(vec(end), vec(travel), diameter),
    ))


def make_reducer(index: int, start: np.ndarray, travel: np.ndarray, length: float,
                 diameter_in: float, diameter_out: float) -> Element:
    """A conical reducer from ``diameter_in`` to ``diameter_out`` (×1.2 or back, §5.1.1)."""
    end = start + length * travel
    return Element(index, "reducer", (
        Port(vec(start), vec(-travel), diameter_in),
        Port(vec(end), vec(travel), diameter_out),
    ))


def make_corner(index: int, start: np.ndarray, travel_in: np.ndarray, travel_out: np.ndarray,
                radius: float, diameter: float, sharp: bool, rotation: int | None = None) -> Element:
    """A 90° corner entered at ``start``; smooth of centreline radius ``radius`` or mitred."""
    end = start + radius * (travel_in + travel_out)
    return Element(index, "corner", (
        Port(vec(start), vec(-travel_in), diameter),
        Port(vec(end), vec(travel_out), diameter),
    ), sharp=sharp, rotation=rotation)


def make_tee(index: int, start: np.ndarray, travel_in: np.ndarray, other: np.ndarray,
             arm: float, diameter: float, orientation: TeeOrientation,
             rotation: int | None = None) -> Element:
    """A tee entered at ``start``; every arm is ``arm`` long from the junction centre.

    Transversal: entered through the branch (port 2), ``other`` is the run axis.
    Longitudinal: entered through run port 0, ``other`` is the branch direction.
    """
    centre = start + arm * travel_in
    if orientation == "transversal":
        run, branch, entry = other, -travel_in, 2
    else:
        run, branch, entry = travel_in, other, 0
    return Element(index, "tee", (
        Port(vec(centre - arm * run), vec(-run), diameter),
        Port(vec(centre + arm * run), vec(run), diameter),
        Port(vec(centre + arm * branch), vec(branch), diameter),
    ), rotation=rotation, orientation=orientation, entry_port=entry)
