"""The frontier explorer (§4.5's task with a classical top level): drive to the nearest
unexplored opening of the robot's own map until every opening is explored.

The explorer sees the network only through a :class:`~piratenav.missions.robot_view.RobotView`
(camera, joints, wheels, odometry; commands along legs it builds from its map). From the start
port it drives on; when the camera shows a junction ahead (:func:`detect_junction`) it stops,
maps it (a new node, or a node it mapped before: a loop closes) and picks the outlet to take:
an unexplored one if the junction has one, else the first step of the shortest way on the map
(no turning back, never into the pipe to the start port) to a junction that has one. Stuck
(jammed, slipping, sliding back) it backs up and tries the same leg again, a few times.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import Callable, Generator, Protocol

import numpy as np

from piratenav.missions.mapping import (
    Catalogue,
    Detection,
    Dir,
    Leg,
    LegBend,
    MapNode,
    Observation,
    TopoMap,
    detect_junction,
    hit_points,
)

__all__ = ["Chooser", "Decisions", "ExploreOutcome", "FrontierExplorer", "View"]

#: Decide on a junction once its centre is this close ahead of the camera (m): nearer, every
#: opening fills enough pixels.
DECIDE_WITHIN = 0.3
#: A corner only this close: farther, a tee's opening on the camera's side of the axis (the
#: camera rides a few centimetres off it) can fill too few pixels, and the tee looks like one.
CORNER_WITHIN = 0.22
#: Cosine of the largest angle between the camera and the pipe axis at which it looks.
LOOKING_ALONG = 0.97
#: Stop reasons the explorer recovers from (backs up, tries again).
RECOVERABLE = ("jammed", "fell")


class View(Protocol):
    """What the explorer uses of :class:`~piratenav.missions.robot_view.RobotView`."""

    catalogue: Catalogue

    @property
    def time(self) -> float: ...

    def start(self) -> tuple[np.ndarray, Dir]: ...

    def begin(self) -> None: ...

    def follow(self, leg: Leg, look: Callable[[Observation], np.ndarray | None]) -> str: ...

    def recover(self, back: float = 0.08) -> bool: ...


def _neg(d: Dir) -> Dir:
    return (-d[0], -d[1], -d[2])


@dataclass
class ExploreOutcome:
    """How an exploration ended and what it built."""

    map: TopoMap
    reason: str
    recoveries: int
    legs: int
    log: list[str] = field(default_factory=list)


#: Picks the outlet at a mapped junction, arrived through the entry port (None: stop).
Chooser = Callable[[MapNode, Dir], "Dir | None"]


#: :meth:`FrontierExplorer.decisions`: yields (node, entry), is sent the outlet, returns the
#: outcome.
Decisions = Generator[tuple[MapNode, Dir], "Dir | None", ExploreOutcome]


class FrontierExplorer:
    """Frontier exploration on the robot's own map (see module doc)."""

    def __init__(self, view: View, *, match_tolerance: float = 0.1, retries: int = 3) -> None:
        self.view = view
        self.map = TopoMap(match_tolerance)
        self.retries = retries
        self.recoveries = 0
        self.start: MapNode | None = None
        self.log: list[str] = []

    # ---- seeing ---------------------------------------------------------------------------
    def _looker(self, node: MapNode, leaving: Dir, found: list[Detection]
                ) -> Callable[[Observation], np.ndarray | None]:
        t = np.array(leaving, float)
        cat = self.view.catalogue
        skip = 0.0 if node.kind == "end" else max(cat.tee_arm, cat.bend_radius) + 0.05

        def look(obs: Observation) -> np.ndarray | None:
            if float(np.dot(obs.forward, t)) < LOOKING_ALONG:
                return None  # still turning: the image does not look down the outlet
            cam_a = float(np.dot(obs.camera - node.position, t))
            tip_a = float(np.dot(obs.tip - node.position, t))
            pts = hit_points(obs.depth, obs.camera, obs.rays, obs.far)
            seen = detect_junction(pts, node.position, leaving, max(skip, tip_a), cat)
            if seen is None:
                return None
            ahead = float(np.dot(seen.centre - node.position, t)) - cam_a
            if ahead > (CORNER_WITHIN if seen.kind == "corner" else DECIDE_WITHIN):
                return None
            found.append(seen)
            # decide when two looks in a row agree (a glimpse of a wall is no opening)
            last = found[-2] if len(found) > 1 else None
            agree = (last is not None and last.kind == seen.kind
                     and set(last.outlets) == set(seen.outlets)
                     and np.allclose(last.centre, seen.centre))
            return seen.centre if agree else None
        return look

    # ---- deciding -------------------------------------------------------------------------
    def _options(self, node: MapNode, entry: Dir) -> list[Dir]:
        """Ports the robot may leave ``node`` by, arrived through ``entry``: not back, not into
        the pipe to the start port."""
        out = []
        for p in node.ports:
            if p == entry:
                continue
            nxt = self.map.edge_from(node, p)
            if nxt is not None and nxt[0].kind == "end":
                continue
            out.append(p)
        return out

    def options(self, node: MapNode, entry: Dir) -> list[Dir]:
        """The outlets a chooser may pick at ``node`` arrived through ``entry``."""
        return self._options(node, entry)

    def frontier_distance(self, node: MapNode, entry: Dir, port: Dir) -> float | None:
        """Length of the shortest way on the map that leaves ``node`` by ``port`` and ends at a
        junction with an unexplored outlet (0: ``port`` is unexplored; None: none that way)."""
        if node.ports.get(port, 0) is None:
            return 0.0
        if self.map.edge_from(node, port) is None:
            return None
        found = self._nearest_unexplored(node, [port])
        return None if found is None else found[0]

    def choose(self, node: MapNode, entry: Dir) -> Dir | None:
        """The outlet to take at ``node`` (None: nothing left to explore that can be reached)."""
        first = [p for p in self._options(node, entry) if node.ports[p] is None]
        if first:
            return first[0]
        found = self._nearest_unexplored(node, self._options(node, entry))
        return None if found is None else found[1]

    def _nearest_unexplored(self, node: MapNode, ports: list[Dir]) -> tuple[float, Dir] | None:
        """(length, first port) of the shortest way on the map that leaves ``node`` by one of
        ``ports`` (all mapped) and ends at a junction with an unexplored outlet (Dijkstra's
        search; no turning back, never into the pipe to the start port)."""
        queue: list[tuple[float, int, int, Dir, Dir]] = []
        tie = 0
        for p in ports:
            nxt = self.map.edge_from(node, p)
            assert nxt is not None
            heapq.heappush(queue, (float(np.linalg.norm(nxt[0].position - node.position)), tie,
                                   nxt[0].id, nxt[1], p))
            tie += 1
        done: set[tuple[int, Dir]] = set()
        while queue:
            cost, _, nid, ent, first_step = heapq.heappop(queue)
            if (nid, ent) in done:
                continue
            done.add((nid, ent))
            n = self.map.nodes[nid]
            opts = self._options(n, ent)
            if any(n.ports[p] is None for p in opts):
                return cost, first_step
            for p in opts:
                nxt = self.map.edge_from(n, p)
                assert nxt is not None
                step = float(np.linalg.norm(nxt[0].position - n.position))
                tie += 1
                heapq.heappush(queue, (cost + step, tie, nxt[0].id, nxt[1], first_step))
        return None

    # ---- acting ---------------------------------------------------------------------------
    def _drive(self, leg: Leg, node: MapNode, leaving: Dir) -> tuple[str, Detection | None]:
        for attempt in range(self.retries + 1):
            found: list[Detection] = []
            reason = self.view.follow(leg, self._looker(node, leaving, found))
            if reason == "seen":
                return reason, found[-1]
            self.log.append(f"{self.view.time:.1f}s {reason} leaving node {node.id} "
                            f"towards {list(leaving)}")
            if reason not in RECOVERABLE or attempt == self.retries:
                return reason, None
            self.recoveries += 1
            if not self.view.recover():
                self.log.append(f"{self.view.time:.1f}s recovery failed: "
                                f"{getattr(self.view, 'failure', '')}")
                return reason, None
        return "stuck", None

    def run(self, chooser: Chooser | None = None) -> ExploreOutcome:
        """Explore until every opening is mapped, the robot is stuck or time is up; ``chooser``
        picks the outlet at each mapped junction (default: :meth:`choose`, the frontier)."""
        choose = chooser or self.choose
        steps = self.decisions()
        try:
            node, entry = next(steps)
            while True:
                node, entry = steps.send(choose(node, entry))
        except StopIteration as done:
            return done.value  # type: ignore[no-any-return]

    def decisions(self) -> Decisions:
        """The exploration loop as a generator: it yields ``(node, entry)`` at every mapped
        junction that is not the last one, is sent the outlet to take there (None: stop,
        nothing reachable left) and returns the :class:`ExploreOutcome` (the step-able form
        :meth:`run` and the learned top level's environment share, §4.5)."""
        view = self.view
        origin, travel = view.start()
        self.start = node = self.map.add_node("end", origin, [travel])
        leaving: Dir = travel
        leg = Leg(origin, travel)
        log = self.log
        legs = 0
        try:
            view.begin()
        except Exception as err:  # noqa: BLE001 - a run stopped while settling
            return ExploreOutcome(self.map, str(getattr(err, "reason", err)), 0, 0, log)
        while True:
            reason, seen = self._drive(leg, node, leaving)
            legs += 1
            if seen is None:
                return ExploreOutcome(self.map, reason, self.recoveries, legs, log)
            node, new = self.map.observe(node, leaving, seen)
            log.append(f"{view.time:.1f}s {'new' if new else 'again'} {node.kind} {node.id} "
                       f"at {np.round(node.position, 3).tolist()}")
            if self.map.complete:
                return ExploreOutcome(self.map, "explored", self.recoveries, legs, log)
            entry = _neg(leaving)
            out = yield node, entry
            if out is None:
                return ExploreOutcome(self.map, "nothing reachable left", self.recoveries, legs,
                                      log)
            branch = None
            if out == leaving:
                branch = next(p for p in node.ports if p not in (entry, out))
            along_run = node.kind == "tee" and leaving in node.ports
            leg = Leg(node.position, leaving, LegBend(node.kind, node.position, out, branch,
                                                     node.diameter, along_run))
            leaving = out
