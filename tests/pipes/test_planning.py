"""Route planning (§5.2) and exploration bookkeeping (§5.1.4)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from piratenav.errors import InputError
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate
from piratenav.pipes.planning import ExplorationTracker, is_walk, plan_route
from piratenav.pipes.presets import preset


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10**6), closed=st.booleans(), method=st.sampled_from(["thesis", "shortest"]))
def test_routes_are_walks_from_start_to_target(seed: int, closed: bool, method: str) -> None:
    net = generate(NetworkConfig(segments=7, closed=closed), np.random.default_rng(seed))
    straights = [e.index for e in net.elements if e.kind == "straight"]
    target = straights[int(np.random.default_rng(seed).integers(len(straights)))]
    for goal in (None, target):
        route = plan_route(net, target=goal, method=method)
        assert route.elements[0] == net.start[0]
        assert route.elements[-1] == route.target == (net.last_straight if goal is None else goal)
        assert is_walk(net, route.elements)
        assert len(set(route.elements)) == len(route.elements), "no element twice"
        assert [w.index for w in route.waypoints] == [i for i in route.elements
                                                      if net.elements[i].kind == "straight"]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10**6))
def test_thesis_rule_steps_to_the_lowest_smaller_neighbour(seed: int) -> None:
    net = generate(NetworkConfig(segments=8), np.random.default_rng(seed))
    route = plan_route(net, method="thesis")
    nodes = [w.index for w in route.waypoints][::-1]
    for here, nxt in zip(nodes, nodes[1:]):
        assert nxt == min(n for n in net.graph.neighbors(here) if n < here)


def test_shortest_is_no_longer_than_thesis() -> None:
    for seed in range(15):
        net = generate(NetworkConfig(segments=8, closed=seed % 2 == 0), np.random.default_rng(seed))
        g = net.routing_graph
        lengths = {}
        for m in ("thesis", "shortest"):
            w = [p.index for p in plan_route(net, method=m).waypoints]
            lengths[m] = nx.path_weight(g, w, weight="length")
        assert lengths["shortest"] <= lengths["thesis"] + 1e-9


def test_bad_target_and_method() -> None:
    net = preset("corner")
    corner = next(e.index for e in net.elements if e.kind == "corner")
    with pytest.raises(InputError, match="target"):
        plan_route(net, target=corner)
    with pytest.raises(InputError, match="target"):
        plan_route(net, target=999)
    with pytest.raises(InputError, match="method"):
        plan_route(net, method="astar")  # type: ignore[arg-type]


def test_exploration_counts_each_element_once() -> None:
    net = generate(NetworkConfig(segments=5, closed=True), np.random.default_rng(4))
    tracker = ExplorationTracker(net)
    assert tracker.percentage == 0.0
    first = net.elements[0].centre
    assert tracker.visit(first) is True
    assert tracker.visit(first + 1e-3) is False
    assert tracker.fraction == pytest.approx(1 / len(net.elements))
    for e in net.elements:
        tracker.visit(e.centreline()[0].points[len(e.centreline()[0].points) // 2])
    assert tracker.percentage == pytest.approx(100.0)
    assert sorted(tracker.order) == list(range(len(net.elements)))
