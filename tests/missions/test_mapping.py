"""Mapping from what the robot sees: junction detection on depth images, loop closure, the map
file; and the explorer's isolation from the network."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np
import pytest

from piratenav.missions.explore import FrontierExplorer
from piratenav.missions.mapping import Catalogue, Detection, TopoMap, detect_junction, hit_points
from piratenav.missions.score import map_errors, true_map
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate
from piratenav.pipes.network import PipeNetwork
from piratenav.sim.camera import CameraConfig, DepthCamera

SRC = Path(__file__).resolve().parents[2] / "src" / "piratenav" / "missions"


@pytest.fixture(scope="module")
def loop() -> PipeNetwork:
    """One transversal tee closed by a loop: tee at (0.75, 0, 0), run along ±y."""
    net = generate(NetworkConfig.from_options(closed=True, loops=1, p_transversal=0.75),
                   np.random.default_rng(1))
    tee = next(e for e in net.elements if e.kind == "tee")
    assert tee.orientation == "transversal"
    return net


def _look(net: PipeNetwork, position: tuple[float, ...] | np.ndarray,
          forward: tuple[float, ...], up: tuple[float, ...] = (0.0, 0.0, 1.0)) -> np.ndarray:
    cam = DepthCamera(net, CameraConfig(far=2.0))
    pos, fwd, upv = (np.asarray(v, float) for v in (position, forward, up))
    depth = cam.render(pos, fwd, upv)
    return hit_points(depth, pos, cam.world_directions(fwd, upv), 2.0)


def test_detects_a_transversal_tee_ahead(loop: PipeNetwork) -> None:
    pts = _look(loop, (0.5, 0.0, -0.02), (1.0, 0.0, 0.0))
    seen = detect_junction(pts, np.zeros(3), (1, 0, 0), 0.5, Catalogue())
    assert seen is not None and seen.kind == "tee"
    assert np.allclose(seen.centre, [0.75, 0.0, 0.0])
    assert set(seen.outlets) == {(0, 1, 0), (0, -1, 0)}


def test_detects_a_smooth_corner_and_nothing_in_a_plain_pipe(loop: PipeNetwork) -> None:
    tee = np.array([0.75, 0.0, 0.0])
    vertices = [n["position"] for n in true_map(loop)["nodes"] if n["kind"] == "corner"]
    vertex = np.array([0.75, 0.45, 0.0])
    assert any(np.allclose(v, vertex) for v in vertices)
    pts = _look(loop, tee + np.array([0.0, 0.2, 0.0]), (0.0, 1.0, 0.0))
    seen = detect_junction(pts, tee, (0, 1, 0), 0.2, Catalogue())
    assert seen is not None and seen.kind == "corner"
    assert np.allclose(seen.centre, vertex)
    # looking back down the start pipe from the tee's entry: no junction ahead
    pts = _look(loop, (0.55, 0.0, 0.0), (-1.0, 0.0, 0.0))
    assert detect_junction(pts, np.array([0.75, 0, 0]), (-1, 0, 0), 0.25, Catalogue()) is None


def test_loop_closes_at_a_mapped_junction_and_map_file_format(tmp_path: Path) -> None:
    m = TopoMap(match_tolerance=0.1)
    start = m.add_node("end", np.zeros(3), [(1, 0, 0)])
    tee, new = m.observe(start, (1, 0, 0), Detection("tee", np.array([0.75, 0, 0]),
                                                      ((0, 1, 0), (0, -1, 0))))
    assert new and m.match(np.array([0.8, 0.03, 0.0])) is tee
    a, _ = m.observe(tee, (0, 1, 0), Detection("corner", np.array([0.75, 0.45, 0]), ((1, 0, 0),)))
    b, _ = m.observe(a, (1, 0, 0), Detection("corner", np.array([1.5, 0.45, 0]), ((0, -1, 0),)))
    c, _ = m.observe(b, (0, -1, 0), Detection("corner", np.array([1.5, -0.45, 0]), ((-1, 0, 0),)))
    d, _ = m.observe(c, (-1, 0, 0), Detection("corner", np.array([0.75, -0.45, 0]), ((0, 1, 0),)))
    assert not m.complete
    again, new = m.observe(d, (0, 1, 0), Detection("tee", np.array([0.76, 0.0, 0.0]),
                                                    ((0, 1, 0), (-1, 0, 0))))
    assert again is tee and not new and m.complete
    data = json.loads(m.save(tmp_path / "m.json").read_text())
    assert data["format"] == "piratenav.map" and data["version"] == 1
    assert [n["kind"] for n in data["nodes"]] == ["end", "tee", "corner", "corner", "corner",
                                                   "corner"]
    assert len(data["edges"]) == 6 and data["edges"][0] == [0, 1, 0.75]


def test_true_map_and_map_errors(loop: PipeNetwork) -> None:
    truth = true_map(loop)
    assert sorted(n["kind"] for n in truth["nodes"]) == ["corner"] * 4 + ["end", "tee"]
    assert len(truth["edges"]) == 6
    found = {"nodes": [dict(n, position=list(map(float, n["position"]))) for n in truth["nodes"]],
             "edges": [[a, b, 0.0] for a, b in truth["edges"]]}
    assert map_errors(found, truth) == []
    found["nodes"][0]["position"] = [9.0, 9.0, 9.0]
    found["edges"] = found["edges"][1:]
    errors = map_errors(found, truth)
    assert any("missing" in e for e in errors) and any("adjacency" in e for e in errors)


def test_frontier_prefers_unexplored_and_never_heads_for_the_start() -> None:
    m = TopoMap()
    start = m.add_node("end", np.zeros(3), [(1, 0, 0)])
    tee, _ = m.observe(start, (1, 0, 0), Detection("tee", np.array([0.75, 0, 0]),
                                                    ((0, 1, 0), (0, -1, 0))))
    ex = FrontierExplorer.__new__(FrontierExplorer)
    ex.map = m
    assert ex.choose(tee, (-1, 0, 0)) == (0, 1, 0)
    # explored one outlet and came back through it: the other, never back to the start
    a = m.add_node("corner", np.array([0.75, 0.45, 0]), [(0, -1, 0), (1, 0, 0)])
    m.connect(tee, (0, 1, 0), a, (0, -1, 0))
    assert ex.choose(tee, (0, 1, 0)) == (0, -1, 0)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


@pytest.mark.parametrize("module", ["explore.py", "mapping.py"])
def test_explorer_and_mapper_cannot_read_the_network(module: str) -> None:
    """The explorer and the mapper import nothing that holds the network: no pipes, no
    simulator, no controller; they get a RobotView and build their own geometry."""
    names = _imports(SRC / module)
    assert not any(n.startswith(("piratenav.pipes", "piratenav.sim", "piratenav.control",
                                 "piratenav.missions.robot_view", "piratenav.missions.score"))
                   for n in names), names


def test_every_junction_is_recognised_on_the_way_in() -> None:
    """From each port of every tee and corner of three closed networks, looking in from 0.3 to
    0.21 m before the centre with the camera off the axis (as the clamped robot holds it): the
    junction is recognised (kind, centre, outlets) from some distance, and almost never
    recognised wrongly."""
    cat = Catalogue()
    rng = np.random.default_rng(0)
    wrong = missed = total = 0
    for seed in (1000, 1002, 1005):
        net = generate(NetworkConfig.from_options(closed=True, loops=1 + seed % 2,
                                                  p_transversal=0.75), np.random.default_rng(seed))
        cam = DepthCamera(net, CameraConfig(far=2.0))
        for node in true_map(net)["nodes"]:
            if node["kind"] == "end":
                continue
            centre = np.asarray(node["position"])
            e = next(el for el in net.elements if el.kind == node["kind"]
                     and np.allclose(el.centre if el.kind == "tee" else
                                     el.ports[0].pos - el.bend_radius * el.ports[0].dir, centre))
            for p, port in enumerate(e.ports):
                t = -port.dir
                want = {tuple(int(v) for v in q.dir) for k, q in enumerate(e.ports) if k != p}
                got = []
                for dist in (0.3, 0.27, 0.24, 0.21):
                    off = rng.normal(size=3)
                    off -= off.dot(t) * t
                    off *= 0.026 / np.linalg.norm(off)
                    pos = centre - dist * t + off
                    loc = net.locate(pos)
                    if net.elements[loc.element].kind != "straight":
                        continue
                    up = np.cross(t, off) / np.linalg.norm(np.cross(t, off))
                    pts = hit_points(cam.render(pos, t, up), pos, cam.world_directions(t, up), 2.0)
                    seen = detect_junction(pts, centre - 0.9 * t, tuple(int(v) for v in t),
                                           0.9 - dist, cat)
                    got.append(seen is not None and seen.kind == node["kind"]
                               and set(seen.outlets) == want
                               and bool(np.allclose(seen.centre, centre, atol=0.01)))
                    wrong += seen is not None and not got[-1]
                if got:
                    total += 1
                    missed += not any(got)
    assert total > 30
    assert missed == 0
    assert wrong <= 0.05 * 4 * total


def _closed(seed: int, loops: int) -> PipeNetwork:
    return generate(NetworkConfig.from_options(closed=True, loops=loops, p_transversal=0.75),
                    np.random.default_rng(seed))


def test_a_corner_seen_from_a_tilted_camera_is_no_tee() -> None:
    """Looking up from just past a tee's outlet, tilted 4° as the robot leaves the turn, with
    the corner's outer wall crossing the axis just before its outlet: one corner, at its
    vertex (the wall across the axis is no bore to judge openings by)."""
    net = _closed(1000, 1)
    vertex = np.array([0.75, 0.0, 0.6])
    assert any(np.allclose(n["position"], vertex) for n in true_map(net)["nodes"]
               if n["kind"] == "corner")
    pts = _look(net, (0.7694, -0.0157, 0.2579), (-0.0397, -0.0542, 0.9977),
                (-0.9991, 0.0171, -0.0388))
    seen = detect_junction(pts, np.array([0.75, 0.0, 0.0]), (0, 0, 1), 0.257, Catalogue())
    assert seen is not None and seen.kind == "corner" and seen.outlets == ((1, 0, 0),)
    assert np.allclose(seen.centre, vertex)


def test_a_reducer_ahead_of_the_camera_is_no_opening() -> None:
    """In a reducer (wide to nominal) climbing to a tee 0.58 m ahead: the wide wall at the
    camera does not open against the narrower bore far ahead; nothing nearer than that tee."""
    net = _closed(1007, 2)
    tee = np.array([0.75, 0.0, 1.05])
    assert any(np.allclose(n["position"], tee) for n in true_map(net)["nodes"]
               if n["kind"] == "tee")
    pts = _look(net, (0.781, 0.011, 0.4707), (-0.0409, 0.0137, 0.9991), (-0.9978, -0.0521, -0.0402))
    seen = detect_junction(pts, np.array([0.75, 0.0, 0.0]), (0, 0, 1), 0.4697, Catalogue())
    assert seen is None or np.allclose(seen.centre, tee)



def test_a_longitudinal_tee_before_a_corner_is_seen_without_the_corner() -> None:
    """A longitudinal tee (its branch up) with a corner 0.6 m past it turning up as well: the
    tee is the junction ahead; the corner's outlet, seen through the run, is not its branch."""
    net = _closed(1014, 1)
    tee = np.array([0.75, 0.0, 0.0])
    assert any(np.allclose(n["position"], tee) for n in true_map(net)["nodes"]
               if n["kind"] == "tee")
    for x, off in ((0.45, (0.0, 0.02, -0.015)), (0.5, (0.0, -0.01, -0.02))):
        pts = _look(net, np.array([x, 0.0, 0.0]) + np.array(off), (1.0, 0.0, 0.0))
        seen = detect_junction(pts, np.zeros(3), (1, 0, 0), x, Catalogue())
        assert seen is not None and seen.kind == "tee", (x, seen)
        assert np.allclose(seen.centre, tee) and set(seen.outlets) == {(1, 0, 0), (0, 0, 1)}
