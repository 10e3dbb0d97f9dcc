"""The independent validator accepts valid networks and finds deliberate corruptions; each
corruption is also rejected by the package's own loader (a cross-check of the two)."""

from __future__ import annotations

import ast
import copy
import importlib.util
import json
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piratenav.errors import InputError
from piratenav.pipes.elements import make_corner, make_reducer, make_straight, make_tee
from piratenav.pipes.network import PipeNetwork

HERE = Path(__file__).parent
_spec = importlib.util.spec_from_file_location("independent_validator",
                                               HERE / "independent_validator.py")
iv = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(iv)

X, Y, Z = np.eye(3)
D = 0.1


def hand_network() -> PipeNetwork:
    """Straight, smooth corner, straight, longitudinal tee (branch up), reducer, sharp corner."""
    e = [make_straight(0, np.zeros(3), X, 1.0, D)]
    e.append(make_corner(1, e[0].ports[1].pos, X, Y, 0.15, D, False))
    e.append(make_straight(2, e[1].ports[1].pos, Y, 0.8, D))
    e.append(make_tee(3, e[2].ports[1].pos, Y, Z, 0.15, D, "longitudinal"))
    e.append(make_straight(4, e[3].ports[1].pos, Y, 0.6, D))
    e.append(make_straight(5, e[3].ports[2].pos, Z, 0.6, D))
    e.append(make_reducer(6, e[4].ports[1].pos, Y, 0.2, D, 1.2 * D))
    e.append(make_straight(7, e[6].ports[1].pos, Y, 0.5, 1.2 * D))
    e.append(make_corner(8, e[5].ports[1].pos, Z, -X, 0.1, D, True))
    e.append(make_straight(9, e[8].ports[1].pos, -X, 0.7, D))
    c = (((0, 1), (1, 0)), ((1, 1), (2, 0)), ((2, 1), (3, 0)), ((3, 1), (4, 0)),
         ((3, 2), (5, 0)), ((4, 1), (6, 0)), ((6, 1), (7, 0)), ((5, 1), (8, 0)), ((8, 1), (9, 0)))
    return PipeNetwork(D, tuple(e), c, (0, 0))


def spiral_network() -> dict[str, Any]:
    """A flat square spiral whose last straight crosses the first one."""
    e = [make_straight(0, np.zeros(3), X, 1.0, D)]
    e.append(make_corner(1, e[-1].ports[1].pos, X, Y, 0.15, D, False))
    e.append(make_straight(2, e[-1].ports[1].pos, Y, 0.4, D))
    e.append(make_corner(3, e[-1].ports[1].pos, Y, -X, 0.15, D, False))
    e.append(make_straight(4, e[-1].ports[1].pos, -X, 0.5, D))
    e.append(make_corner(5, e[-1].ports[1].pos, -X, -Y, 0.15, D, False))
    e.append(make_straight(6, e[-1].ports[1].pos, -Y, 1.0, D))
    c = tuple(((k, 1), (k + 1, 0)) for k in range(6))
    return PipeNetwork(D, tuple(e), c, (0, 0)).to_dict()


@pytest.fixture
def doc() -> dict[str, Any]:
    return json.loads(json.dumps(hand_network().to_dict()))


def test_accepts_hand_built_network(doc: dict[str, Any]) -> None:
    assert iv.validate(doc) == []
    PipeNetwork.from_dict(doc)  # the package agrees


def test_accepts_a_closed_loop() -> None:
    """Four corners and four straights in a square, back to a tee: a closed network."""
    e = [make_straight(0, np.zeros(3), X, 0.5, D)]
    e.append(make_tee(1, e[0].ports[1].pos, X, Y, 0.15, D, "transversal"))
    # transversal: entered through the branch, the run is along ±Y
    e.append(make_straight(2, e[1].ports[1].pos, Y, 0.3, D))
    e.append(make_corner(3, e[2].ports[1].pos, Y, X, 0.15, D, False))
    e.append(make_straight(4, e[3].ports[1].pos, X, 0.3, D))
    e.append(make_corner(5, e[4].ports[1].pos, X, -Y, 0.15, D, False))
    e.append(make_straight(6, e[5].ports[1].pos, -Y, 0.9, D))
    e.append(make_corner(7, e[6].ports[1].pos, -Y, -X, 0.15, D, False))
    e.append(make_straight(8, e[7].ports[1].pos, -X, 0.3, D))
    e.append(make_corner(9, e[8].ports[1].pos, -X, Y, 0.15, D, False))
    e.append(make_straight(10, e[9].ports[1].pos, Y, 0.3, D))
    c = (((0, 1), (1, 2)), ((1, 1), (2, 0)), ((2, 1), (3, 0)), ((3, 1), (4, 0)), ((4, 1), (5, 0)),
         ((5, 1), (6, 0)), ((6, 1), (7, 0)), ((7, 1), (8, 0)), ((8, 1), (9, 0)), ((9, 1), (10, 0)),
         ((10, 1), (1, 0)))
    d = PipeNetwork(D, tuple(e), c, (0, 0)).to_dict()
    assert iv.validate(d) == []
    PipeNetwork.from_dict(d)


def _set(path: list[Any], value: Any) -> Callable[[dict[str, Any]], None]:
    def apply(d: dict[str, Any]) -> None:
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value(node[path[-1]]) if callable(value) else value
    return apply


def _flip(v: list[float]) -> list[float]:
    return [-x for x in v]


def _two(d: dict[str, Any]) -> None:
    for p in d["elements"][9]["ports"]:
        p["diameter"] = 0.12


CORRUPTIONS: dict[str, tuple[Callable[[dict[str, Any]], None], list[str]]] = {
    "moved port": (_set(["elements", 2, "ports", 1, "position"], lambda v: [v[0], v[1], v[2] + 0.01]),
                   ["elements[2].ports[1].position", "connections[2]: ports [2, 1] and [3, 0] are 0.01 m apart"]),
    "moved along axis": (_set(["elements", 2, "ports", 1, "position"], lambda v: [v[0], v[1] + 0.001, v[2]]),
                         ["connections[2]: ports [2, 1] and [3, 0] are 0.001 m apart"]),
    "flipped direction": (_set(["elements", 4, "ports", 0, "direction"], _flip),
                          ["elements[4].ports[1].direction: not opposite", "do not face each other"]),
    "straight diameter mismatch": (_set(["elements", 2, "ports", 1, "diameter"], 0.12),
                                   ["a straight keeps its diameter", "differ in diameter"]),
    "connection diameter mismatch": (_two, ["connections[8]: ports [8, 1] and [9, 0] differ in diameter"]),
    "reducer without change": (_set(["elements", 6, "ports", 1, "diameter"], D),
                               ["a reducer must change the diameter"]),
    "dangling connection": (lambda d: d["connections"].append([[9, 1], [42, 0]]),
                            ["connections[9][1]: element 42 has no port 0"]),
    "missing port": (lambda d: d["connections"].append([[9, 1], [7, 2]]),
                     ["connections[9][1]: element 7 has no port 2"]),
    "port used twice": (lambda d: d["connections"].append([[3, 0], [9, 1]]),
                        ["already used by connections[2]"]),
    "self connection": (lambda d: d["connections"].append([[9, 1], [9, 0]]),
                        ["joins element 9 to itself"]),
    "start port connected": (_set(["start"], [0, 1]), ["start: port [0, 1] is connected"]),
    "unreachable element": (lambda d: d["connections"].remove([[8, 1], [9, 0]]),
                            ["elements [9]: not reachable from the start element 0"]),
    "corner off its arc": (_set(["elements", 1, "ports", 1, "position"], lambda v: [v[0] + 0.02, v[1], v[2]]),
                           ["elements[1].ports[1].position: not port 0 + r(-dir0 + dir1)"]),
    "corner not perpendicular": (_set(["elements", 1, "ports", 1, "direction"], [1.0, 0.0, 0.0]),
                                 ["elements[1].ports[1].direction: not perpendicular"]),
    "tee branch off centre": (_set(["elements", 3, "ports", 2, "position"], lambda v: [v[0], v[1] + 0.01, v[2]]),
                              ["elements[3].ports[2].position: the branch does not leave"]),
    "tee branch diameter": (_set(["elements", 3, "ports", 2, "diameter"], 0.12),
                            ["a tee's three diameters must be equal"]),
    "not a unit vector": (_set(["elements", 0, "ports", 0, "direction"], [-2.0, 0.0, 0.0]),
                          ["elements[0].ports[0].direction: not a unit vector"]),
    "index out of order": (_set(["elements", 5, "index"], 6), ["elements[5].index: is 6, expected 5"]),
    "wrong port count": (lambda d: d["elements"][4]["ports"].append(d["elements"][4]["ports"][0]),
                         ["elements[4].ports: a straight has 2 ports, found 3"]),
    "unknown kind": (_set(["elements", 4, "kind"], "elbow"), ["elements[4].kind: 'elbow'"]),
    "wrong format": (_set(["format"], "other"), ["format: 'other'"]),
    "wrong version": (_set(["version"], 2), ["version: 2, expected 1"]),
    "overlapping elements": (lambda d: d.update(spiral_network()),
                             ["elements 0 and 6: intersect"]),
}


@pytest.mark.parametrize("name", sorted(CORRUPTIONS))
def test_finds_corruption(doc: dict[str, Any], name: str) -> None:
    corrupt, expected = CORRUPTIONS[name]
    corrupt(doc)
    problems = iv.validate(doc)
    for text in expected:
        assert any(text in p for p in problems), (text, problems)
    with pytest.raises(InputError):  # the package's loader rejects it too
        PipeNetwork.from_dict(doc)


def test_overlap_is_the_only_problem_of_the_spiral() -> None:
    problems = iv.validate(spiral_network())
    assert len(problems) == 1 and problems[0].startswith("elements 0 and 6: intersect")


def test_short_reducer_between_straights_is_not_a_clash() -> None:
    """Two straights joined end to end through a 5 cm reducer do not touch."""
    e = (make_straight(0, np.zeros(3), X, 0.5, D),
         make_reducer(1, 0.5 * X, X, 0.05, D, 1.2 * D),
         make_straight(2, 0.55 * X, X, 0.5, 1.2 * D))
    d = PipeNetwork(D, e, (((0, 1), (1, 0)), ((1, 1), (2, 0))), (0, 0)).to_dict()
    assert iv.validate(d) == []


def test_axis_alignment_is_optional(doc: dict[str, Any]) -> None:
    c, s = math.cos(0.3), math.sin(0.3)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    for el in doc["elements"]:
        for p in el["ports"]:
            p["position"] = (rot @ p["position"]).tolist()
            p["direction"] = (rot @ p["direction"]).tolist()
    assert iv.validate(doc, axis_aligned=False) == []
    problems = iv.validate(doc)
    assert problems and all("is not along ±X, ±Y or ±Z" in p for p in problems)


@pytest.mark.parametrize("garbage", [
    [], {}, {"elements": []}, {"elements": ["x"], "connections": "y", "start": None},
    {"elements": [{"index": [0], "kind": ["tee"], "ports": {}}, {"index": 1, "kind": "corner",
                   "ports": [1, 2], "sharp": "no", "rotation": 7, "orientation": "up",
                   "entry_port": 5}], "connections": [[[0, 0], [1, 0]]], "start": [1, 1]},
    {"elements": [{"index": 0, "kind": "tee", "ports": [{"position": [0, 0], "direction": None}] * 3}],
     "connections": [[1, 2], [[0, 0]]], "start": [0, 9]},
    {"format": "piratenav.network", "version": True, "nominal_diameter": float("nan"),
     "elements": [{"index": 0, "kind": "straight", "ports": [
         {"position": [0, 0, 0], "direction": [-1, 0, 0], "diameter": -1},
         {"position": [1, 0, 0], "direction": [1, 0, 0], "diameter": "0.1"}]}],
     "connections": [], "start": [0, 0]},
])
def test_garbage_is_reported_not_raised(garbage: Any) -> None:
    assert iv.validate(garbage)


def test_validator_imports_nothing_of_the_package() -> None:
    tree = ast.parse((HERE / "independent_validator.py").read_text())
    names = {a.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
             for a in node.names}
    names |= {node.module.split(".")[0] for node in ast.walk(tree)
              if isinstance(node, ast.ImportFrom) and node.module}
    assert names <= {"__future__", "json", "math", "numpy", "os", "sys"}, names


def test_command_line(doc: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = tmp_path / "good.json"
    good.write_text(json.dumps(doc))
    assert iv._main([str(good)]) == 0
    bad = tmp_path / "more" / "bad.json"
    bad.parent.mkdir()
    broken = copy.deepcopy(doc)
    broken["start"] = [0, 1]
    bad.write_text(json.dumps(broken))
    (tmp_path / "more" / "junk.json").write_text("{not json")
    assert iv._main([str(good), str(bad.parent)]) == 1
    out = capsys.readouterr().out
    assert "start: port [0, 1] is connected" in out and "cannot read" in out and "1/3 valid" in out


# ---- properties ---------------------------------------------------------------------------

_BASE = hand_network().to_dict()
_PORTS = [(i, j) for i, el in enumerate(_BASE["elements"]) for j in range(len(el["ports"]))]
_SIGNED_PERMUTATIONS = [(perm, signs) for perm in
                        [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]
                        for signs in [(a, b, c) for a in (1, -1) for b in (1, -1) for c in (1, -1)]]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(_PORTS), st.floats(1e-4, 0.05), st.floats(0.0, 2 * math.pi))
def test_any_sideways_move_of_a_port_is_found(ref: tuple[int, int], size: float, angle: float) -> None:
    d = copy.deepcopy(_BASE)
    port = d["elements"][ref[0]]["ports"][ref[1]]
    axis = np.array(port["direction"])
    u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.5 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    port["position"] = (np.array(port["position"]) + size * (math.cos(angle) * u
                                                              + math.sin(angle) * w)).tolist()
    assert iv.validate(d)


@settings(max_examples=12, deadline=None)
@given(st.sampled_from(_SIGNED_PERMUTATIONS), st.lists(st.floats(-5, 5), min_size=3, max_size=3))
def test_validity_survives_axis_symmetries(sym: tuple[tuple[int, ...], tuple[int, ...]],
                                           shift: list[float]) -> None:
    perm, signs = sym
    m = np.zeros((3, 3))
    for row, (col, sign) in enumerate(zip(perm, signs)):
        m[row, col] = sign
    d = copy.deepcopy(_BASE)
    for el in d["elements"]:
        for p in el["ports"]:
            p["position"] = (m @ p["position"] + np.array(shift)).tolist()
            p["direction"] = (m @ p["direction"] + 0.0).tolist()
    assert iv.validate(d) == []


def test_generated_networks_pass() -> None:
    gen = pytest.importorskip("piratenav.pipes.generate")
    config = pytest.importorskip("piratenav.pipes.config")
    for seed, kw in enumerate([{}, {"sharp_corners": True}, {"closed": True}, {"p_tee": 1.0}]):
        net = gen.generate(config.NetworkConfig(segments=6, **kw), np.random.default_rng(seed))
        assert iv.validate(json.loads(net.to_json())) == [], kw


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    kw=st.fixed_dictionaries({
        "segments": st.integers(0, 10),
        "closed": st.booleans(),
        "sharp_corners": st.booleans(),
        "start": st.sampled_from(["horizontal", "up", "down", "random"]),
        "p_tee": st.floats(0, 1),
        "p_transversal": st.floats(0, 1),
        "p_reducer": st.floats(0, 1),
        "loops": st.sampled_from([1, 2, "random"]),
    }),
)
def test_the_independent_validator_accepts_every_generated_network(seed: int, kw: dict) -> None:
    """The issue's bar: a validator written by someone else, fed our JSON for many seeds."""
    from piratenav.pipes.config import NetworkConfig
    from piratenav.pipes.generate import generate

    net = generate(NetworkConfig(**kw), np.random.default_rng(seed))
    assert iv.validate(json.loads(net.to_json())) == []
