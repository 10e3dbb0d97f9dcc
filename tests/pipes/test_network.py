"""The network file format, its validation, the §5.1.1 graph and point lookup."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from piratenav.errors import InputError
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate
from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.presets import preset


@pytest.fixture(scope="module")
def tee_doc() -> dict:
    return preset("tee-horizontal").to_dict()


def _corrupt(doc: dict, edit) -> dict:
    bad = copy.deepcopy(doc)
    edit(bad)
    return bad


CORRUPTIONS = {
    "moved port": (lambda d: d["elements"][3]["ports"][1]["position"].__setitem__(1, 0.05),
                   "elements[3].ports[1].position"),
    "flipped direction": (lambda d: d["elements"][1]["ports"][0].__setitem__("direction", [1.0, 0.0, 0.0]),
                          "elements[1].ports[1].direction"),
    "not unit": (lambda d: d["elements"][0]["ports"][0].__setitem__("direction", [-2.0, 0.0, 0.0]),
                 "elements[0].ports[0].direction"),
    "diameter mismatch": (lambda d: [p.__setitem__("diameter", 0.12) for p in d["elements"][2]["ports"]],
                          "connections[1]"),
    "negative diameter": (lambda d: d["elements"][0]["ports"][0].__setitem__("diameter", -1),
                          "elements[0].ports[0].diameter"),
    "dangling connection": (lambda d: d["connections"].append([[8, 1], [99, 0]]), "connections[12][1]"),
    "port twice": (lambda d: d["connections"].append([[0, 1], [2, 0]]), "connections[12][0]"),
    "start connected": (lambda d: d.__setitem__("start", [0, 1]), "start"),
    "unreachable": (lambda d: d["connections"].pop(1), "elements[2]"),
    "wrong format": (lambda d: d.__setitem__("format", "stl"), "format"),
    "wrong version": (lambda d: d.__setitem__("version", 2), "version"),
    "unknown kind": (lambda d: d["elements"][0].__setitem__("kind", "valve"), "elements[0].kind"),
    "bad index": (lambda d: d["elements"][0].__setitem__("index", 5), "elements[0].index"),
    "unknown key": (lambda d: d.__setitem__("colour", "red"), "colour"),
    "tee ports": (lambda d: d["elements"][4]["ports"].pop(), "elements[4].ports"),
}


@pytest.mark.parametrize("name", list(CORRUPTIONS))
def test_malformed_documents_name_the_field(tee_doc: dict, name: str) -> None:
    edit, field = CORRUPTIONS[name]
    with pytest.raises(InputError) as err:
        PipeNetwork.from_dict(_corrupt(tee_doc, edit))
    assert err.value.field == field, str(err.value)


def test_overlapping_elements_are_rejected() -> None:
    doc = preset("straight", lead_in=2, lead_out=1).to_dict()
    # a second, disconnected-but-reachable pipe would need a connection; instead fold a straight
    # back over the first one by hand: straight 2 placed on top of straight 0
    doc["elements"].append({"index": 3, "kind": "straight", "ports": [
        {"position": [0.45, 0.0, 0.0], "direction": [-1.0, 0.0, 0.0], "diameter": 0.1},
        {"position": [0.6, 0.0, 0.0], "direction": [1.0, 0.0, 0.0], "diameter": 0.1}]})
    doc["elements"][3]["ports"][0]["position"] = [0.45, 0.0, 0.0]
    doc["connections"].append([[2, 1], [3, 0]])
    PipeNetwork.from_dict(doc)  # a proper continuation is fine
    doc["elements"][3]["ports"] = [
        {"position": [0.45, 0.0, 0.0], "direction": [0.0, 0.0, -1.0], "diameter": 0.1},
        {"position": [0.45, 0.0, 0.0001], "direction": [0.0, 0.0, 1.0], "diameter": 0.1}]
    with pytest.raises(InputError):
        PipeNetwork.from_dict(doc)


def test_intersection_detected() -> None:
    net = preset("corner", lead_in=2, lead_out=2)
    doc = net.to_dict()
    # a straight hanging off the corner exit, turned back down onto the lead-in
    last = doc["elements"][-1]
    end = last["ports"][1]["position"]
    doc["elements"].append({"index": len(doc["elements"]), "kind": "corner", "sharp": True, "ports": [
        {"position": end, "direction": [0.0, 0.0, -1.0], "diameter": 0.1},
        {"position": [end[0] - 0.15, end[1], end[2] + 0.15], "direction": [-1.0, 0.0, 0.0], "diameter": 0.1}]})
    n = len(doc["elements"])
    doc["connections"].append([[n - 2, 1], [n - 1, 0]])
    doc["elements"].append({"index": n, "kind": "corner", "sharp": True, "ports": [
        {"position": [end[0] - 0.15, end[1], end[2] + 0.15], "direction": [1.0, 0.0, 0.0], "diameter": 0.1},
        {"position": [end[0] - 0.30, end[1], end[2]], "direction": [0.0, 0.0, -1.0], "diameter": 0.1}]})
    doc["connections"].append([[n - 1, 1], [n, 0]])
    doc["elements"].append({"index": n + 1, "kind": "straight", "ports": [
        {"position": [end[0] - 0.30, end[1], end[2]], "direction": [0.0, 0.0, 1.0], "diameter": 0.1},
        {"position": [end[0] - 0.30, end[1], end[2] - 0.45], "direction": [0.0, 0.0, -1.0], "diameter": 0.1}]})
    doc["connections"].append([[n, 1], [n + 1, 0]])
    with pytest.raises(InputError, match="intersects"):
        PipeNetwork.from_dict(doc)


def test_not_json() -> None:
    with pytest.raises(InputError, match="not valid JSON"):
        PipeNetwork.from_json("{nope")


def test_save_is_atomic_and_loads(tmp_path) -> None:
    net = preset("tee-longitudinal")
    path = net.save(tmp_path / "n.json")
    assert PipeNetwork.load(path) == net
    assert [p.name for p in tmp_path.iterdir()] == ["n.json"]
    assert json.loads(path.read_text())["format"] == "piratenav.network"


def test_graph_across_a_tee() -> None:
    """§5.1.1: the straight before a tee neighbours both branch straights, which are not
    neighbours of each other."""
    net = preset("tee-horizontal", lead_in=2, lead_out=2)
    tee = next(e for e in net.elements if e.kind == "tee")
    before = net.partner[(tee.index, tee.entry_port)][0]
    outlets = [net.partner[(tee.index, p)][0] for p in (0, 1)]
    g = net.graph
    assert set(g.neighbors(before)) >= set(outlets)
    assert not g.has_edge(*outlets)
    assert net.routing_graph.has_edge(*outlets)
    assert all(net.elements[n].kind == "straight" for n in g.nodes)
    node = g.nodes[before]
    assert {"position", "orientation", "name", "index", "neighbours"} <= set(node)
    assert node["neighbours"] == sorted(g.neighbors(before))


def test_graph_skips_corners_and_reducers() -> None:
    net = preset("reducer", lead_in=2, lead_out=2)
    red = next(e for e in net.elements if e.kind == "reducer")
    a, b = net.neighbours(red.index)
    assert net.graph.has_edge(a, b)
    assert net.graph.edges[a, b]["via"] == [red.index]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10**6), closed=st.booleans())
def test_locate_finds_the_element_under_centreline_points(seed: int, closed: bool) -> None:
    net = generate(NetworkConfig(segments=6, closed=closed), np.random.default_rng(seed))
    rng = np.random.default_rng(seed)
    for e in net.elements:
        path = e.centreline()[0]
        # a point in the middle third of the element, pushed off-axis by up to a third of the radius
        k = int(rng.integers(len(path.points) // 3, 2 * len(path.points) // 3 + 1))
        offset = rng.normal(size=3)
        offset -= offset.dot(path.tangents[k]) * path.tangents[k]
        offset *= (e.ports[0].diameter / 6) / np.linalg.norm(offset)
        loc = net.locate(path.points[k] + offset)
        assert loc.element == e.index
        if e.kind != "tee":  # a tee's junction is also the start of its branch path
            assert loc.s == pytest.approx(path.arclength[k], abs=0.01)


def test_summary_counts() -> None:
    net = generate(NetworkConfig(closed=True, loops=2, p_transversal=1.0), np.random.default_rng(1))
    s = net.summary()
    assert s["open_ports"] == 1 and s["loops"] == 2 and s["tees"] == 3
