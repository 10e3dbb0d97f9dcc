"""Route geometry on a known network: a route's centreline, its bends, the planned route of a
run (§5.2), and the angle conventions of a robot in a pipe — computed from the network alone.

Angles (one definition each, used by the sensors, the tasks and the controllers):

* :func:`wrap_angle` wraps to (−π, π];
* :func:`roll_angle` is θ of §4.2, the robot's roll about the pipe axis, counted from the pipe's
  reference perpendicular (:func:`~piratenav.pipes.elements.reference_perpendicular`: up in a
  horizontal pipe, +X in a vertical one) to the robot's wall-B direction;
* :func:`bend_roll` is the roll a bend asks for.

:func:`plan_scripted_route` picks the elements in driving order (to a target straight, or down
the outlet a goal selects at the first bend, §4.3.3); :func:`route_line` samples their
centreline from the start port to the far end of the target, with a :class:`Bend` for every
corner and tee on the way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from piratenav.errors import InputError
from piratenav.pipes.goals import DIRECTIONS, Goal, parse_goal, resolve_goal
from piratenav.pipes.network import PipeNetwork, PortRef
from piratenav.pipes.planning import first_bend, plan_route

__all__ = ["Bend", "Polyline", "RouteLine", "bend_roll", "plan_scripted_route", "roll_angle",
           "route_line", "wrap_angle"]


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to (−π, π]."""
    a = math.remainder(float(angle), 2.0 * math.pi)
    return math.pi if a == -math.pi else a


def roll_angle(axis: Sequence[float], up: Sequence[float]) -> float:
    """θ of §4.2 (rad, (−π, π]): the angle about the unit pipe ``axis`` from the pipe's reference
    perpendicular to ``up`` (the robot's wall-B direction; only its part across the axis
    counts; 0 when it has none).

    Plain-float arithmetic: the sensors call it every control step, and numpy's per-call cost
    on 3-vectors was most of their time."""
    ax, ay, az = (float(v) for v in axis)
    ux, uy, uz = (float(v) for v in up)
    if abs(az) < 0.5:  # reference_perpendicular: +Z for horizontal axes, +X for vertical ones
        rx, ry, rz = -az * ax, -az * ay, 1.0 - az * az
    else:
        rx, ry, rz = 1.0 - ax * ax, -ax * ay, -ax * az
    rn = math.sqrt(rx * rx + ry * ry + rz * rz)
    rx, ry, rz = rx / rn, ry / rn, rz / rn
    k = ux * ax + uy * ay + uz * az
    ux, uy, uz = ux - k * ax, uy - k * ay, uz - k * az
    if ux * ux + uy * uy + uz * uz < 1e-18:
        return 0.0
    cx, cy, cz = ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux
    return math.atan2(cx * ax + cy * ay + cz * az, rx * ux + ry * uy + rz * uz)


def bend_roll(network: PipeNetwork, element: int, t_in: np.ndarray, exit_port: int) -> float:
    """The roll (θ of §4.2) that a corner or tee ``element``, entered travelling along ``t_in``,
    asks for to leave by ``exit_port``: the bending plane in the turn's plane with the apex
    wheels (wall B) towards the outlet, i.e. on the inner wall (the other way round the turn
    jams); for an outlet straight on, the plane across the branch, so no wheel runs over the
    opening. The same plane upside down (θ + π) also passes a smooth corner."""
    e = network.elements[element]
    out = e.ports[exit_port].dir
    if abs(float(np.dot(t_in, out))) > 0.5:
        return roll_angle(t_in, np.cross(t_in, e.ports[2].dir))
    return roll_angle(t_in, out)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@dataclass
class Polyline:
    """A densely sampled curve (n, d) with cumulative arclength; nearest-point and chord
    look-ups for follow-the-leader."""

    points: np.ndarray
    s: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def nearest(self, p: np.ndarray, lo: float = -np.inf, hi: float = np.inf) -> int:
        """Index of the sample nearest ``p`` with arclength in [lo, hi]."""
        i0 = int(np.searchsorted(self.s, lo)) if np.isfinite(lo) else 0
        i1 = int(np.searchsorted(self.s, hi, side="right")) if np.isfinite(hi) else len(self.s)
        i1 = max(i1, i0 + 1)
        d = np.linalg.norm(self.points[i0:i1] - p, axis=1)
        return i0 + int(np.argmin(d))

    def project(self, p: np.ndarray, lo: float = -np.inf, hi: float = np.inf) -> float:
        return float(self.s[self.nearest(p, lo, hi)])

    def chord(self, p: np.ndarray, length: float, forward: bool = True) -> np.ndarray:
        """The point of the curve ahead of (behind) ``p``'s projection at distance ``length``
        from ``p`` (the end of the curve when none is that far)."""
        i = self.nearest(p)
        pts = self.points[i:] if forward else self.points[i::-1]
        d = np.linalg.norm(pts - p, axis=1)
        k = int(np.argmax(d >= length))
        if d[k] < length:
            return pts[-1].copy()
        if k == 0:
            return pts[0].copy()
        # linear interpolation between samples k-1 and k
        t = (length - d[k - 1]) / max(d[k] - d[k - 1], 1e-12)
        return pts[k - 1] + t * (pts[k] - pts[k - 1])


@dataclass(frozen=True)
class Bend:
    """A corner or tee on the route: where it is entered and left, and its turn frame."""

    element: int
    kind: str
    entry: int
    exit: int
    #: Incoming and outgoing travel directions (equal when a tee is passed straight on).
    t_in: np.ndarray
    t_out: np.ndarray
    #: Where the incoming and outgoing axes cross (a tee's junction centre, a corner's vertex).
    centre: np.ndarray
    diameter: float
    #: Arclength of the route's centreline at the bend's entry and exit ports.
    s_entry: float
    s_exit: float

    @property
    def straight_on(self) -> bool:
        return float(np.dot(self.t_in, self.t_out)) > 0.5


@dataclass
class RouteLine:
    """The route's centreline in driving order, its bends and the element of every sample."""

    line: Polyline
    elements: np.ndarray
    bends: list[Bend]
    order: list[int]

    def tangent(self, s: float) -> np.ndarray:
        i = int(np.clip(np.searchsorted(self.line.s, s), 1, len(self.line.s) - 1))
        return _unit(self.line.points[i] - self.line.points[i - 1])


def _ports_between(network: PipeNetwork, order: Sequence[int]) -> list[tuple[int, int]]:
    """(entry port, exit port) of every element of a walk, the first entered by the start."""
    out = []
    for k, idx in enumerate(order):
        e = network.elements[idx]
        if k == 0:
            entry = network.start[1]
        else:
            entry = next(p for p in range(len(e.ports))
                         if network.partner.get((idx, p), (None,))[0] == order[k - 1])
        if k + 1 < len(order):
            exit_ = next(p for p in range(len(e.ports)) if p != entry
                         and network.partner.get((idx, p), (None,))[0] == order[k + 1])
        else:
            exit_ = next(p for p in range(len(e.ports)) if p != entry
                         and (e.kind != "tee" or p != 2 or entry == 2))
        out.append((entry, exit_))
    return out


def route_line(network: PipeNetwork, order: Sequence[int], spacing: float = 0.002) -> RouteLine:
    """Sample the centreline of the walk ``order`` from its start port to the far end."""
    pts: list[np.ndarray] = []
    elem: list[np.ndarray] = []
    bends: list[Bend] = []
    s_done = 0.0
    for idx, (entry, exit_) in zip(order, _ports_between(network, order)):
        e = network.elements[idx]
        p_in, p_out = e.ports[entry].pos, e.ports[exit_].pos
        if e.kind == "corner":
            path = e.centreline(spacing)[0].points
            piece = path if entry == 0 else path[::-1]
        elif e.kind == "tee":
            c = (e.ports[0].pos + e.ports[1].pos) / 2.0
            a = np.linspace(p_in, c, max(2, int(np.linalg.norm(c - p_in) / spacing)))
            b = np.linspace(c, p_out, max(2, int(np.linalg.norm(p_out - c) / spacing)))
            piece = np.vstack([a, b[1:]])
        else:
            piece = np.linspace(p_in, p_out, max(2, int(np.linalg.norm(p_out - p_in) / spacing)))
        if pts:
            piece = piece[1:]
        seg_len = float(np.sum(np.linalg.norm(np.diff(
            np.vstack([pts[-1][-1:], piece]) if pts else piece, axis=0), axis=1)))
        if e.kind in ("corner", "tee"):
            t_in, t_out = -e.ports[entry].dir, e.ports[exit_].dir
            if e.kind == "tee":
                centre = (e.ports[0].pos + e.ports[1].pos) / 2.0
            else:
                centre = p_in + e.bend_radius * t_in
            bends.append(Bend(idx, e.kind, entry, exit_, t_in, t_out, centre,
                              e.ports[entry].diameter, s_done, s_done + seg_len))
        s_done += seg_len
        pts.append(piece)
        elem.append(np.full(len(piece), idx))
    return RouteLine(Polyline(np.vstack(pts)), np.concatenate(elem), bends, list(order))


def _walk_out(network: PipeNetwork, ref: PortRef) -> tuple[list[int], int]:
    """Elements from outlet ``ref`` on through straights, reducers and corners to the next tee or
    an open end; and the last straight among them."""
    out: list[int] = []
    last = -1
    nxt = network.partner.get(ref)
    while nxt is not None:
        idx, port = nxt
        e = network.elements[idx]
        if e.kind == "tee" or idx in out:
            break
        out.append(idx)
        if e.kind == "straight":
            last = idx
        nxt = network.partner.get((idx, 1 - port))
    return out, last


def _normalise_goal(goal: Goal | str) -> Goal:
    if isinstance(goal, (bool, np.bool_)):
        raise InputError("goal", f"must be left, right or a direction 0-5, got {goal!r}")
    if isinstance(goal, (int, np.integer)):
        if int(goal) not in DIRECTIONS:
            raise InputError("goal", f"direction must be 0-5 (Table 4.1), got {goal}")
        return int(goal)
    if isinstance(goal, str):
        return parse_goal(goal)
    raise InputError("goal", f"must be left, right or a direction 0-5, got {goal!r}")


def plan_scripted_route(network: PipeNetwork, goal: Goal | str | None = None,
                        target: int | None = None) -> tuple[list[int], int, dict[int, int]]:
    """(elements in driving order, target straight, tee -> outlet port) for :func:`run_scripted`.

    Without ``goal``: :func:`~piratenav.pipes.planning.plan_route` to ``target`` (default the
    last straight added). With ``goal``: it is resolved at the first bend met from the start
    (:func:`~piratenav.pipes.goals.resolve_goal`) and the target is the last straight down the
    chosen outlet. Raises :class:`InputError` for a goal that selects nothing.
    """
    if goal is not None:
        g = _normalise_goal(goal)
        bend = first_bend(network)
        if bend is None:
            raise InputError("goal", "the network has no corner or tee to apply a goal at")
        outlet = resolve_goal(network, bend, g)
        _, last = _walk_out(network, outlet)
        if last < 0:
            raise InputError("goal", f"outlet {list(outlet)} of element {bend} leads to no "
                                     "straight")
        if target is not None and target != last:
            raise InputError("target", f"conflicts with goal {goal!r} (which leads to {last})")
        target = last
    if target is not None and not isinstance(target, (int, np.integer)):
        raise InputError("target", f"must be a straight element's index, got {target!r}")
    route = plan_route(network, target, "shortest" if goal is not None else "thesis")
    order = list(route.elements)
    outlets: dict[int, int] = {}
    for k, (entry, exit_) in zip(order, _ports_between(network, order)):
        if network.elements[k].kind == "tee":
            outlets[k] = exit_
    if goal is not None:
        bend = first_bend(network)
        assert bend is not None
        want = resolve_goal(network, bend, _normalise_goal(goal))
        if outlets.get(bend, want[1]) != want[1]:
            raise InputError("goal", f"the route to {target} does not take outlet {list(want)}")
    return order, route.target, outlets


