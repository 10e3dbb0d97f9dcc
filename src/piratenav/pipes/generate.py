"""Procedural pipe networks (§5.1.1), static networks (§5.1.2) and closed networks (§5.1.3).

:func:`generate` is a pure function of a :class:`NetworkConfig` and a ``numpy`` Generator. Every
element is checked for collision with the network as it is added; a segment that collides is
retried with fresh random choices a few times, and then the whole network is regenerated from
zero, as in the thesis, up to ``max_attempts`` times.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any, Sequence

import numpy as np

from piratenav.errors import GenerationError
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.elements import (
    Element,
    TeeOrientation,
    make_corner,
    make_reducer,
    make_straight,
    make_tee,
    reference_perpendicular,
    rotate_quarter,
)
from piratenav.pipes.network import (
    WALL_THICKNESS,
    Connection,
    PipeNetwork,
    PortRef,
    clash,
    element_samples,
)

X, Z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
START_DIRECTIONS = {"horizontal": X, "up": Z, "down": -Z}
#: §5.1.2: the first static number is the start direction in quarter turns from +X towards +Z.
STATIC_START_DIRECTIONS = {0: X, 1: Z, 2: -X, 3: -Z}
#: Fresh random choices for one colliding segment before the network is regenerated.
SEGMENT_RETRIES = 8


class Collision(Exception):
    """A new element would intersect the network."""


class NetworkBuilder:
    """Appends elements port to port, checking each new one against the network (§5.1.1)."""

    def __init__(self, nominal_diameter: float, wall: float = WALL_THICKNESS) -> None:
        self.nominal_diameter = nominal_diameter
        self.wall = wall
        self.elements: list[Element] = []
        self.connections: list[Connection] = []
        self.start: PortRef = (0, 0)
        self._samples: list[np.ndarray] = []
        self._radius: list[float] = []
        self._cells: list[set[tuple[int, int, int]]] = []
        self._grid: dict[tuple[int, int, int], set[int]] = defaultdict(set)
        self._cell = 0.2

    @property
    def next_index(self) -> int:
        return len(self.elements)

    def port_frame(self, ref: PortRef) -> tuple[np.ndarray, np.ndarray, float]:
        """(position, outward direction, diameter) of an element's port."""
        port = self.elements[ref[0]].ports[ref[1]]
        return port.pos, port.dir, port.diameter

    def open_ends(self) -> list[PortRef]:
        """Open ports other than the start, in order of creation."""
        used = {ref for c in self.connections for ref in c}
        return [
            (e.index, p) for e in self.elements for p in range(len(e.ports))
            if (e.index, p) not in used and (e.index, p) != self.start
        ]

    def mark(self) -> int:
        return len(self.elements)

    def rollback(self, mark: int) -> None:
        """Remove every element added after :meth:`mark` returned ``mark``."""
        while len(self.elements) > mark:
            k = len(self.elements) - 1
            for cell in self._cells.pop():
                self._grid[cell].discard(k)
            self.elements.pop()
            self._samples.pop()
            self._radius.pop()
        self.connections = [c for c in self.connections if c[0][0] < mark and c[1][0] < mark]

    def add(self, element: Element, attach: PortRef | None,
            extra: Sequence[tuple[int, PortRef]] = ()) -> Element:
        """Add ``element``; its entry port joins ``attach``, and each ``(own port, ref)`` in
        ``extra`` joins too (closing a loop). Raises :class:`Collision` on intersection."""
        assert element.index == len(self.elements)
        points, radius = element_samples(element, self.wall)
        touching = {ref[0] for _, ref in extra} | ({attach[0]} if attach is not None else set())
        # elements joined to ours through a shared neighbour meet it near that neighbour's ports
        joints = np.array([p.pos for t in touching for p in self.elements[t].ports]).reshape(-1, 3)
        cells = {tuple(c) for c in np.floor(points / self._cell).astype(int).tolist()}
        candidates: set[int] = set()
        for cx, cy, cz in cells:
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        candidates |= self._grid.get((cx + dx, cy + dy, cz + dz), set())
        for j in sorted(candidates - touching):
            if clash(points, radius, self._samples[j], self._radius[j], joints):
                raise Collision(f"element {element.index} hits element {j}")
        self.elements.append(element)
        self._samples.append(points)
        self._radius.append(radius)
        self._cells.append(cells)
        for cell in cells:
            self._grid[cell].add(element.index)
        if attach is not None:
            self.connections.append((attach, (element.index, element.entry_port)))
        for own, ref in extra:
            self.connections.append((ref, (element.index, own)))
        return element

    # ---- composite pieces ----------------------------------------------------------------
    def first_straight(self, direction: np.ndarray, length: float, diameter: float) -> PortRef:
        self.add(make_straight(0, np.zeros(3), direction, length, diameter), None)
        self.start = (0, 0)
        return (0, 1)

    def straights(self, ref: PortRef, count: int, length: float, *, reducer_after: int | None = None,
                  reducer_diameter: float | None = None, extra_last: Sequence[tuple[int, PortRef]] = ()
                  ) -> PortRef:
        """``count`` straights from the open port ``ref``, with a reducer after ``reducer_after``
        of them; ``extra_last`` connects the last straight's far port (closing a loop)."""
        for k in range(count + (reducer_after is not None)):
            pos, travel, diameter = self.port_frame(ref)
            if reducer_after is not None and k == reducer_after:
                assert reducer_diameter is not None
                el = make_reducer(self.next_index, pos, travel, length, diameter, reducer_diameter)
            else:
                el = make_straight(self.next_index, pos, travel, length, diameter)
            last = k == count + (reducer_after is not None) - 1
            self.add(el, ref, extra_last if last else ())
            ref = (el.index, 1)
        return ref

    def corner(self, ref: PortRef, travel_out: np.ndarray, radius: float, sharp: bool,
               rotation: int | None = None) -> PortRef:
        pos, travel, diameter = self.port_frame(ref)
        el = make_corner(self.next_index, pos, travel, travel_out, radius, diameter, sharp, rotation)
        self.add(el, ref)
        return (el.index, 1)

    def tee(self, ref: PortRef, orientation: TeeOrientation, rotation: int, arm: float
            ) -> list[PortRef]:
        """A tee rotated ``rotation`` quarter turns about the travel axis; returns its outlets."""
        pos, travel, diameter = self.port_frame(ref)
        other = rotate_quarter(reference_perpendicular(travel), travel, rotation)
        el = make_tee(self.next_index, pos, travel, other, arm, diameter, orientation, rotation)
        self.add(el, ref)
        if orientation == "transversal":
            return [(el.index, 0), (el.index, 1)]
        return [(el.index, 1), (el.index, 2)]

    def network(self, meta: dict[str, Any] | None = None) -> PipeNetwork:
        return PipeNetwork(
            nominal_diameter=self.nominal_diameter,
            elements=tuple(self.elements),
            connections=tuple(self.connections),
            start=self.start,
            meta=tuple(sorted((meta or {}).items())),
        )


# ---- the generator -----------------------------------------------------------------------


def generate(config: NetworkConfig, rng: np.random.Generator,
             meta: dict[str, Any] | None = None) -> PipeNetwork:
    """A random (or static, or closed) network for ``config``, drawing only from ``rng``."""
    info = {"generator": "piratenav.pipes.generate", "config": config.model_dump(mode="json")}
    info.update(meta or {})
    if config.static is not None:
        return _static(config).network(info)
    for _ in range(config.max_attempts):
        try:
            builder = _closed(config, rng) if config.closed else _open(config, rng)
        except Collision:
            continue
        return builder.network(info)
    raise GenerationError(
        f"no collision-free network in {config.max_attempts} attempts (max_attempts); "
        "use fewer or shorter segments, or longer elements")


def _start(config: NetworkConfig, rng: np.random.Generator) -> tuple[NetworkBuilder, PortRef, float]:
    name = config.start
    if name == "random":
        name = ("horizontal", "up", "down")[int(rng.integers(3))]
    wide = rng.random() < config.p_wide_start
    diameter = config.wide_diameter if wide else config.nominal_diameter
    builder = NetworkBuilder(config.nominal_diameter)
    ref = builder.first_straight(START_DIRECTIONS[name], config.element_length, diameter)
    return builder, ref, diameter


def _segment(builder: NetworkBuilder, config: NetworkConfig, rng: np.random.Generator,
             ref: PortRef, length: int, done: int) -> PortRef:
    """Extend ``ref`` to a segment of ``length`` straights (``done`` already laid), with a
    reducer in the middle with probability ``p_reducer`` (§5.1.1: length 4 → after 2, 5 → after 3)."""
    with_reducer = rng.random() < config.p_reducer and length >= 2
    after = math.ceil(length / 2) - done if with_reducer else None
    diameter = builder.port_frame(ref)[2]
    widened = config.nominal_diameter if diameter > config.nominal_diameter + 1e-12 else config.wide_diameter
    return builder.straights(ref, length - done, config.element_length,
                             reducer_after=after, reducer_diameter=widened)


def _bend(builder: NetworkBuilder, config: NetworkConfig, rng: np.random.Generator,
          ref: PortRef, force_tee: bool = False) -> list[PortRef]:
    """A corner or tee (probability ``p_tee``) in a random rotation, each outlet given a straight."""
    is_tee = force_tee or rng.random() < config.p_tee
    rotation = int(rng.integers(4))
    if is_tee:
        orientation: TeeOrientation = "transversal" if rng.random() < config.p_transversal else "longitudinal"
        outlets = builder.tee(ref, orientation, rotation, config.tee_arm)
    else:
        _, travel, _ = builder.port_frame(ref)
        out = rotate_quarter(reference_perpendicular(travel), travel, rotation)
        outlets = [builder.corner(ref, out, config.bend_radius, config.sharp_corners, rotation)]
    return [builder.straights(o, 1, config.element_length) for o in outlets]


def _open(config: NetworkConfig, rng: np.random.Generator) -> NetworkBuilder:
    builder, ref, _ = _start(config, rng)
    ref = _segment(builder, config, rng, ref, config.first_length, done=1)
    if config.segments >= 1:
        _bend(builder, config, rng, ref)
    for _ in range(config.segments - 1):
        for _try in range(SEGMENT_RETRIES):
            mark = builder.mark()
            ends = builder.open_ends()
            end = ends[int(rng.integers(len(ends)))]
            length = int(rng.integers(config.min_length, config.max_length + 1))
            try:
                tip = _segment(builder, config, rng, end, length, done=1)
                _bend(builder, config, rng, tip)
                break
            except Collision:
                builder.rollback(mark)
        else:
            raise Collision("segment retries exhausted")
    return builder


def _closed(config: NetworkConfig, rng: np.random.Generator) -> NetworkBuilder:
    """§5.1.3: a tee whose two outlets are joined by a loop, or which branches into further
    tees first (two loops); tees outside loops are ``p_transversal`` transversal (§5.3.4)."""
    builder, ref, _ = _start(config, rng)
    ref = _segment(builder, config, rng, ref, config.first_length, done=1)
    orientation, loops = first_tee(config, rng)
    _branch_or_close(builder, config, rng, ref, loops, orientation)
    return builder


def first_tee(config: NetworkConfig, rng: np.random.Generator) -> tuple[TeeOrientation, int]:
    """(orientation of the first tee, number of loops) of a closed network (§5.1.3, §5.3.4): a
    longitudinal first tee closes a single loop, a transversal one one or two; ``loops=2``
    asks for a transversal first tee, ``loops="random"`` draws the count after the tee."""
    if config.loops == 2:
        return "transversal", 2
    orientation: TeeOrientation = "transversal" if rng.random() < config.p_transversal else "longitudinal"
    if orientation == "longitudinal" or config.loops == 1:
        return orientation, 1
    return orientation, int(rng.integers(1, 3))


def _branch_or_close(builder: NetworkBuilder, config: NetworkConfig, rng: np.random.Generator,
                     ref: PortRef, loops: int, orientation: TeeOrientation | None = None) -> None:
    if orientation is None:
        orientation = "transversal" if rng.random() < config.p_transversal else "longitudinal"
    outlets = builder.tee(ref, orientation, int(rng.integers(4)), config.tee_arm)
    if loops == 1:
        _close_loop(builder, config, rng, outlets[0], outlets[1])
        return
    first = int(rng.integers(1, loops))
    for outlet, share in zip(outlets, (first, loops - first)):
        for _try in range(SEGMENT_RETRIES):
            mark = builder.mark()
            try:
                length = int(rng.integers(config.min_length, config.max_length + 1))
                tip = _segment(builder, config, rng, outlet, length, done=0)
                _branch_or_close(builder, config, rng, tip, share)
                break
            except Collision:
                builder.rollback(mark)
        else:
            raise Collision("branch retries exhausted")


def _close_loop(builder: NetworkBuilder, config: NetworkConfig, rng: np.random.Generator,
                a: PortRef, b: PortRef) -> None:
    """Join two outlets of one tee with straights and corners (a rectangle in space)."""
    pos_a, u, _ = builder.port_frame(a)
    pos_b, v, _ = builder.port_frame(b)
    step, radius, sharp = config.element_length, config.bend_radius, config.sharp_corners
    gap = pos_b - pos_a
    if np.dot(u, v) < -0.5:  # collinear outlets (a transversal tee): four corners
        sides = [rotate_quarter(reference_perpendicular(u), u, k) for k in range(4)]
    else:  # perpendicular outlets (a longitudinal tee): three corners, one way round
        sides = [v]
    for _try in range(SEGMENT_RETRIES * 2):
        w = sides[int(rng.integers(len(sides)))]
        k = int(rng.integers(1, 3))
        m = int(rng.integers(config.min_length, config.max_length + 1))
        mark = builder.mark()
        try:
            if len(sides) == 4:
                j = k
                n = round(k + j - float(np.dot(gap, u)) / step)
                legs = [(k, w), (m, -u), (n, -w), (m, u), (j, None)]
            else:
                n = round(k - (float(np.dot(gap, u)) + radius) / step)
                j = round(m + (radius - float(np.dot(gap, v))) / step)
                legs = [(k, v), (m, -u), (n, -v), (j, None)]
            if min(count for count, _ in legs) < 1:
                continue
            ref = a
            for count, turn in legs:
                closing = [(1, b)] if turn is None else []
                ref = builder.straights(ref, count, step, extra_last=closing)
                if turn is not None:
                    ref = builder.corner(ref, turn, radius, sharp)
            return
        except Collision:
            builder.rollback(mark)
    raise Collision("loop retries exhausted")


def _static(config: NetworkConfig) -> NetworkBuilder:
    """§5.1.2: equal segments of ``first_length``, tees rotated by the given numbers; the next
    tee follows the first outlet. Uses no randomness."""
    assert config.static is not None
    builder = NetworkBuilder(config.nominal_diameter)
    ref = builder.first_straight(STATIC_START_DIRECTIONS[config.static[0]], config.element_length,
                                 config.nominal_diameter)
    ref = builder.straights(ref, config.first_length - 1, config.element_length)
    try:
        for rotation in config.static[1:]:
            outlets = builder.tee(ref, config.static_tee, rotation, config.tee_arm)
            tips = [builder.straights(o, config.first_length, config.element_length) for o in outlets]
            ref = tips[0]
    except Collision as err:
        raise GenerationError(f"static: the tees {list(config.static)} make the network intersect itself") from err
    return builder
