"""Path planning through a known network (§5.2) and exploration bookkeeping (§5.1.4)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Literal

import networkx as nx
import numpy as np

from piratenav.errors import InputError
from piratenav.pipes.elements import vec
from piratenav.pipes.network import PipeNetwork

PlanningMethod = Literal["thesis", "shortest"]
PLANNING_METHODS: tuple[PlanningMethod, ...] = ("thesis", "shortest")


@dataclass(frozen=True)
class Waypoint:
    """A straight element on the route and the centre of it (the thesis's red dots, fig. 5.7)."""

    index: int
    position: tuple[float, float, float]


@dataclass(frozen=True)
class Route:
    """Waypoints from the start element to the target, and every element passed on the way
    (corners, reducers and tees included, in driving order)."""

    method: PlanningMethod
    target: int
    waypoints: tuple[Waypoint, ...]
    elements: tuple[int, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "target": self.target,
            "waypoints": [{"index": w.index, "position": list(w.position)} for w in self.waypoints],
            "elements": list(self.elements),
        }


def plan_route(network: PipeNetwork, target: int | None = None,
               method: PlanningMethod = "thesis") -> Route:
    """Plan from the start element to straight element ``target`` (default: the last straight
    added, §5.2).

    ``thesis``: from the target, repeatedly step to the neighbour of smaller index, the lowest
    such index first, until the start element (§5.2; on the §5.1.1 graph). ``shortest``: the
    shortest path in metres on the routing graph (which also links a tee's two outlets).
    """
    if method not in PLANNING_METHODS:
        raise InputError("method", f"must be one of {', '.join(PLANNING_METHODS)}, got {method!r}")
    start = network.start[0]
    if network.elements[start].kind != "straight":
        raise InputError("start", "planning needs the start port on a straight element")
    goal = network.last_straight if target is None else target
    if not (0 <= goal < len(network.elements)) or network.elements[goal].kind != "straight":
        raise InputError("target", f"must be the index of a straight element, got {goal}")
    if method == "thesis":
        g = network.graph
        path = [goal]
        while path[-1] != start:
            smaller = [n for n in g.neighbors(path[-1]) if n < path[-1]]
            if not smaller:
                raise InputError("method", f"the thesis rule finds no smaller-index neighbour of "
                                           f"element {path[-1]}; use method 'shortest'")
            path.append(min(smaller))
        path.reverse()
        g_used = g
    else:
        g_used = network.routing_graph
        try:
            path = nx.shortest_path(g_used, start, goal, weight="length")
        except nx.NetworkXNoPath:
            raise InputError("target", f"element {goal} cannot be reached from the start") from None
    elements = [path[0]]
    for a, b in zip(path, path[1:]):
        via = list(g_used.edges[a, b]["via"])
        elements.extend(_oriented_via(network, a, b, via))
        elements.append(b)
    waypoints = tuple(Waypoint(i, vec(network.elements[i].centre)) for i in path)
    return Route(method, goal, waypoints, tuple(elements))


def _oriented_via(network: PipeNetwork, a: int, b: int, via: list[int]) -> list[int]:
    """The elements between straights ``a`` and ``b``, ordered from ``a`` towards ``b``."""
    if not via:
        return []
    if via[0] in network.neighbours(a):
        return via
    return via[::-1]


def first_bend(network: PipeNetwork) -> int | None:
    """The first corner or tee met walking from the start through straights and reducers."""
    idx, port = network.start
    seen: set[int] = set()
    while idx not in seen:
        seen.add(idx)
        e = network.elements[idx]
        if e.kind in ("corner", "tee"):
            return idx
        nxt = network.partner.get((idx, 1 - port))
        if nxt is None:
            return None
        idx, port = nxt
    return None


def is_walk(network: PipeNetwork, elements: Iterable[int]) -> bool:
    """True when consecutive elements share a port (a route a robot can drive)."""
    seq = list(elements)
    return all(b in network.neighbours(a) for a, b in zip(seq, seq[1:]))


@dataclass
class ExplorationTracker:
    """Which elements the robot's front has reached (§5.1.4). An element counts once, however
    often it is revisited."""

    network: PipeNetwork
    visited: set[int] = field(default_factory=set)
    order: list[int] = field(default_factory=list)

    def visit(self, point: np.ndarray | Iterable[float]) -> bool:
        """Mark the element nearest ``point``; True when it had not been visited before."""
        return self.mark(self.network.locate(point).element)

    def mark(self, index: int) -> bool:
        """Mark element ``index`` visited; True when it had not been before."""
        if index in self.visited:
            return False
        self.visited.add(index)
        self.order.append(index)
        return True

    @property
    def fraction(self) -> float:
        """Share of the network's elements visited, 0..1."""
        return len(self.visited) / len(self.network.elements)

    @property
    def percentage(self) -> float:
        return 100.0 * self.fraction
