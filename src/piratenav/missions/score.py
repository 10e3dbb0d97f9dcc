"""Scoring an exploration against the network it ran in (the simulator's side: this module
reads the network, the explorer never does).

:func:`true_map` is the network's junction graph in the map file's terms; :func:`map_errors`
lists how a robot's map differs from it (a node missing or of the wrong kind, farther than the
tolerance, an extra node, a different adjacency); :func:`run_explore` runs the frontier
explorer (or the learned or a random chooser, :data:`TOPS`) in a simulation and reports what
§5.1.4 measures.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from piratenav.errors import InputError
from piratenav.missions.choice import policy_slot_chooser, random_slot_chooser, run_with_slots
from piratenav.missions.explore import FrontierExplorer
from piratenav.missions.mapping import Catalogue
from piratenav.missions.robot_view import Simulation
from piratenav.pipes.network import PipeNetwork

__all__ = ["TOPS", "ExploreResult", "map_errors", "run_explore", "true_map"]


def _node_position(net: PipeNetwork, index: int) -> np.ndarray:
    e = net.elements[index]
    if e.kind == "tee":
        return (e.ports[0].pos + e.ports[1].pos) / 2.0
    return e.ports[0].pos - e.bend_radius * e.ports[0].dir


def true_map(net: PipeNetwork) -> dict[str, Any]:
    """The junction graph of ``net`` as a map dict: tees, corners and open ends are nodes
    (the start port is an end); the straights and reducers between them are edges."""
    nodes: list[dict[str, Any]] = []
    node_of: dict[tuple[int, int], int] = {}  # (element, port) -> node id
    for e in net.elements:
        if e.kind in ("tee", "corner"):
            nid = len(nodes)
            nodes.append({"id": nid, "kind": e.kind, "position": _node_position(net, e.index)})
            for p in range(len(e.ports)):
                node_of[(e.index, p)] = nid
    for ref in net.open_ports:
        nid = len(nodes)
        nodes.append({"id": nid, "kind": "end", "position": net.port(ref).pos})
        node_of[ref] = nid
    edges: set[tuple[int, int]] = set()
    for ref, a in node_of.items():
        nxt = net.partner.get(ref)
        while nxt is not None and nxt not in node_of:
            far_end = (nxt[0], 1 - nxt[1])  # through a straight or reducer
            nxt = far_end if far_end in node_of else net.partner.get(far_end)
        if nxt is not None and node_of[nxt] != a:
            b = node_of[nxt]
            edges.add((min(a, b), max(a, b)))
    return {"nodes": nodes, "edges": sorted(edges)}


def map_errors(found: dict[str, Any], truth: dict[str, Any], tolerance: float = 0.1
               ) -> list[str]:
    """How the map ``found`` differs from ``truth`` (empty: every node found within
    ``tolerance`` with its kind, no extra node, the same adjacency)."""
    errors: list[str] = []
    match: dict[int, int] = {}
    for t in truth["nodes"]:
        near = [n for n in found["nodes"]
                if np.linalg.norm(np.asarray(n["position"]) - np.asarray(t["position"]))
                <= tolerance
                and n["id"] not in match.values()]
        if not near:
            errors.append(f"missing {t['kind']} at {np.round(t['position'], 3).tolist()}")
            continue
        if near[0]["kind"] != t["kind"]:
            errors.append(f"{t['kind']} at {np.round(t['position'], 3).tolist()} mapped as "
                          f"{near[0]['kind']}")
        match[t["id"]] = near[0]["id"]
    extra = len(found["nodes"]) - len(match)
    if extra > 0:
        errors.append(f"{extra} extra node(s)")
    back = {v: k for k, v in match.items()}
    mapped = {tuple(sorted((back.get(a, -1 - a), back.get(b, -1 - b))))
              for a, b, _ in found["edges"]}
    want = {tuple(e) for e in truth["edges"]}
    if mapped != want:
        errors.append(f"adjacency differs: {len(want - mapped)} edge(s) missing, "
                      f"{len(mapped - want)} extra")
    return errors


@dataclass
class ExploreResult:
    """What an exploration did and how good its map is."""

    reason: str
    explored_percent: float
    elements: int
    visited: list[int]
    sim_time: float
    distance: float
    recoveries: int
    map: dict[str, Any]
    map_errors: list[str]
    wall_time: float
    log: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"reason": self.reason, "explored_percent": round(self.explored_percent, 2),
                "elements": self.elements, "visited": self.visited,
                "sim_time": round(self.sim_time, 2), "distance": round(self.distance, 3),
                "recoveries": self.recoveries, "map": self.map, "map_errors": self.map_errors,
                "map_correct": not self.map_errors, "wall_time": round(self.wall_time, 1)}


#: The top levels :func:`run_explore` explores with (§4.5): the frontier explorer, the learned
#: chooser of ``piratenav/Explore-v0`` and a uniformly random chooser (chance).
TOPS = ("frontier", "learned", "random")


def run_explore(network: PipeNetwork, *, seed: int = 0, max_sim_time: float = 600.0,
                catalogue: Catalogue | None = None, drift: float = 0.0,
                on_frame: Any = None, frame_every: int = 4, top: str = "frontier",
                policy: str | Path | None = None) -> tuple[ExploreResult, Any]:
    """Explore ``network`` from its start port with the ``top`` level of :data:`TOPS`
    (``learned``: the policy at ``policy``, default the shipped one; ``random``: seeded by
    ``seed``); ``seed`` draws the start roll (and the drift). Returns the result and the robot's
    map (a :class:`~piratenav.missions.mapping.TopoMap`)."""
    if top not in TOPS:
        raise InputError("--top", f"unknown top level {top!r}; allowed: {', '.join(TOPS)}")
    chooser = None
    if top == "learned":
        from piratenav.missions.explore_env import require_explore_policy

        chooser = policy_slot_chooser(policy if policy is not None else require_explore_policy())
    elif top == "random":
        chooser = random_slot_chooser(seed)
    t0 = time.perf_counter()
    sim = Simulation(network, seed=seed, max_sim_time=max_sim_time, catalogue=catalogue,
                     drift=drift, on_frame=on_frame, frame_every=frame_every)
    explorer = FrontierExplorer(sim.view())
    outcome = (explorer.run() if chooser is None
               else run_with_slots(explorer, chooser, max_sim_time))
    visited = sorted(set(sim.visited))
    found = outcome.map.to_dict()
    result = ExploreResult(
        reason=outcome.reason, explored_percent=100.0 * len(visited) / len(network.elements),
        elements=len(network.elements), visited=visited, sim_time=sim.ctl.time,
        distance=sim.distance, recoveries=outcome.recoveries, map=found,
        map_errors=map_errors(found, true_map(network)), wall_time=time.perf_counter() - t0,
        log=outcome.log)
    return result, outcome.map
