"""Generator properties (§5.1): geometry of connections, collisions, reachability, loops,
probabilities, determinism and errors."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piratenav.errors import GenerationError, InputError
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate
from piratenav.pipes.network import PipeNetwork, find_intersections
from piratenav.pipes.presets import PRESETS, preset

configs = st.builds(
    NetworkConfig.from_options,
    start=st.sampled_from(["horizontal", "up", "down", "random"]),
    first_length=st.integers(1, 6),
    min_length=st.integers(1, 3),
    max_length=st.integers(3, 6),
    segments=st.integers(0, 12),
    sharp_corners=st.booleans(),
    p_tee=st.floats(0, 1),
    p_transversal=st.floats(0, 1),
    p_reducer=st.floats(0, 1),
    p_wide_start=st.floats(0, 1),
    closed=st.booleans(),
    loops=st.sampled_from([1, 2, "random"]),
)
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _check_connections(net: PipeNetwork) -> None:
    for a, b in net.connections:
        pa, pb = net.port(a), net.port(b)
        assert np.allclose(pa.pos, pb.pos, atol=1e-9)
        assert np.allclose(pa.dir, -pb.dir, atol=1e-12)
        assert pa.diameter == pb.diameter
    for e in net.elements:
        for p in e.ports:
            assert sorted(np.abs(p.dir).tolist()) == [0.0, 0.0, 1.0], "axis-aligned directions only"


@SETTINGS
@given(config=configs, seed=st.integers(0, 2**32 - 1))
def test_generated_networks_are_consistent(config: NetworkConfig, seed: int) -> None:
    net = generate(config, np.random.default_rng(seed))
    _check_connections(net)
    assert find_intersections(net.elements, net.connections) == []
    assert set(net.depth) == set(range(len(net.elements))), "every element reachable"
    assert net.elements[0].kind == "straight" and net.start == (0, 0)
    if config.closed:
        assert net.open_ports == (net.start,)
        assert net.summary()["loops"] in ((1, 2) if config.loops == "random" else (config.loops,))
    else:
        assert sum(e.kind in ("corner", "tee") for e in net.elements) == config.segments
    # JSON round-trips exactly and validates on load
    again = PipeNetwork.from_json(net.to_json())
    assert again == net
    assert again.to_json() == net.to_json()


@SETTINGS
@given(config=configs, seed=st.integers(0, 2**32 - 1))
def test_same_seed_same_json(config: NetworkConfig, seed: int) -> None:
    a = generate(config, np.random.default_rng(seed)).to_json()
    b = generate(config, np.random.default_rng(seed)).to_json()
    assert a == b


def test_different_seeds_differ() -> None:
    cfg = NetworkConfig(segments=6)
    jsons = {generate(cfg, np.random.default_rng(s)).to_json() for s in range(20)}
    assert len(jsons) == 20


@pytest.mark.parametrize("p_transversal", [0.0, 0.25, 0.75, 1.0])
def test_tee_orientation_follows_probability(p_transversal: float) -> None:
    cfg = NetworkConfig(segments=10, p_tee=1.0, p_transversal=p_transversal, p_reducer=0.0)
    tees = [e for s in range(60) for e in generate(cfg, np.random.default_rng(s)).elements
            if e.kind == "tee"]
    n = len(tees)
    share = sum(e.orientation == "transversal" for e in tees) / n
    # four standard errors of a binomial proportion, plus exact ends
    assert abs(share - p_transversal) <= 4 * math.sqrt(p_transversal * (1 - p_transversal) / n) + 1e-9


def test_all_six_tee_and_four_corner_configurations_appear() -> None:
    cfg = NetworkConfig(segments=10, p_tee=0.5, p_transversal=0.5)
    tee_shapes: Counter[tuple[str, int]] = Counter()
    corner_turns: Counter[int] = Counter()
    for s in range(30):
        for e in generate(cfg, np.random.default_rng(s)).elements:
            if e.kind == "tee":
                # a transversal tee's rotations k and k+2 give the same shape (§5.1.1)
                key = e.rotation % 2 if e.orientation == "transversal" else e.rotation
                tee_shapes[(e.orientation, key)] += 1
            elif e.kind == "corner":
                corner_turns[e.rotation] += 1
    assert len(tee_shapes) == 6
    assert set(corner_turns) == {0, 1, 2, 3}


def test_p_tee_zero_and_one() -> None:
    for p, kind in ((0.0, "tee"), (1.0, "corner")):
        net = generate(NetworkConfig(segments=8, p_tee=p), np.random.default_rng(3))
        assert not any(e.kind == kind for e in net.elements)


@pytest.mark.parametrize("length, before", [(4, 2), (5, 3), (2, 1), (3, 2)])
def test_reducer_sits_in_the_middle_of_its_segment(length: int, before: int) -> None:
    net = generate(NetworkConfig(first_length=length, segments=0, p_reducer=1.0, p_wide_start=0.0),
                   np.random.default_rng(0))
    kinds = [e.kind for e in net.elements]
    assert kinds.index("reducer") == before
    assert kinds.count("straight") == length
    red = net.elements[before]
    assert red.ports[1].diameter == pytest.approx(1.2 * red.ports[0].diameter)


def test_reducer_returns_wide_pipe_to_nominal() -> None:
    net = generate(NetworkConfig(first_length=4, segments=0, p_reducer=1.0, p_wide_start=1.0),
                   np.random.default_rng(0))
    red = next(e for e in net.elements if e.kind == "reducer")
    assert red.ports[0].diameter == pytest.approx(0.12)
    assert red.ports[1].diameter == pytest.approx(0.1)


@pytest.mark.parametrize("start, axis", [("horizontal", (1, 0, 0)), ("up", (0, 0, 1)), ("down", (0, 0, -1))])
def test_start_orientation(start: str, axis: tuple[int, int, int]) -> None:
    net = generate(NetworkConfig(start=start, segments=1), np.random.default_rng(0))
    assert np.allclose(net.elements[0].axis, axis)


def test_wide_start_probability() -> None:
    cfg = NetworkConfig(segments=0, p_wide_start=0.5)
    wide = sum(generate(cfg, np.random.default_rng(s)).elements[0].ports[0].diameter > 0.11
               for s in range(400))
    assert 160 <= wide <= 240


def test_static_network_is_fixed_and_follows_numbers() -> None:
    cfg = NetworkConfig(static=(1, 0, 1), first_length=3)
    a = generate(cfg, np.random.default_rng(0))
    b = generate(cfg, np.random.default_rng(99))
    assert a.to_json() == b.to_json()
    assert np.allclose(a.elements[0].axis, (0, 0, 1)), "first number 1 = upwards"
    tees = [e for e in a.elements if e.kind == "tee"]
    assert [t.rotation for t in tees] == [0, 1]
    assert all(t.orientation == "transversal" for t in tees)


@pytest.mark.parametrize("name", list(PRESETS))
def test_presets_are_valid(name: str) -> None:
    for wide in (False, True):
        net = preset(name, wide=wide)
        PipeNetwork.from_json(net.to_json())
        _check_connections(net)


def test_tee_presets_have_the_named_orientation() -> None:
    def tee_of(name: str):
        return next(e for e in preset(name).elements if e.kind == "tee")

    assert tee_of("tee-horizontal").orientation == "transversal"
    assert abs(tee_of("tee-horizontal").axis[2]) < 1e-9  # run horizontal
    assert abs(tee_of("tee-horizontal-vertical").axis[2]) == pytest.approx(1.0)
    assert np.allclose(preset("tee-upwards").elements[0].axis, (0, 0, 1))
    assert np.allclose(preset("tee-downwards").elements[0].axis, (0, 0, -1))
    lon = tee_of("tee-longitudinal")
    assert lon.orientation == "longitudinal" and abs(lon.ports[2].dir[2]) < 1e-9


# ---- errors -------------------------------------------------------------------------------


@pytest.mark.parametrize("options, field", [
    ({"p_tee": 1.5}, "p_tee"),
    ({"p_reducer": -0.1}, "p_reducer"),
    ({"p_transversal": 2}, "p_transversal"),
    ({"p_wide_start": 7}, "p_wide_start"),
    ({"min_length": 5, "max_length": 2}, "max_length"),
    ({"start": "sideways"}, "start"),
    ({"segments": -1}, "segments"),
    ({"static": (0, 4)}, "static"),
    ({"closed": True, "tee_arm": 0.1}, "closed"),
    ({"bend_radius": 0.01}, "bend_radius"),
    ({"colour": "red"}, "colour"),
])
def test_bad_config_names_the_field(options: dict, field: str) -> None:
    with pytest.raises(InputError) as err:
        NetworkConfig.from_options(**options)
    assert err.value.field == field


def test_unsatisfiable_generation_is_a_clear_error() -> None:
    # a self-avoiding walk of 500 one-element segments and corners only traps itself
    cfg = NetworkConfig(segments=500, min_length=1, max_length=1, first_length=1, p_tee=0.0,
                        max_attempts=3)
    with pytest.raises(GenerationError, match="max_attempts"):
        generate(cfg, np.random.default_rng(0))


def test_unknown_preset() -> None:
    with pytest.raises(InputError, match="preset"):
        preset("spiral")
