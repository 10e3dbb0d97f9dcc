"""Closed networks as §5.1.3/§5.3.4 build them: the first tee decides how many loops there are."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate


def _first_tee(net):  # type: ignore[no-untyped-def]
    return next(e for e in net.elements if e.kind == "tee")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), loops=st.sampled_from([1, 2, "random"]),
       p_transversal=st.sampled_from([0.0, 0.5, 0.75, 1.0]))
def test_longitudinal_first_tee_gives_one_loop(seed: int, loops: object, p_transversal: float
                                               ) -> None:
    config = NetworkConfig.from_options(closed=True, loops=loops, p_transversal=p_transversal)
    net = generate(config, np.random.default_rng(seed))
    first = _first_tee(net)
    count = net.summary()["loops"]
    if first.orientation == "longitudinal":
        assert count == 1
    if loops == 2:
        assert first.orientation == "transversal" and count == 2
    elif loops == 1:
        assert count == 1
    assert net.open_ports == (net.start,)


def test_random_loops_follow_the_first_tee() -> None:
    """With loops drawn, a longitudinal first tee never gives two loops; transversal ones give
    one or two."""
    config = NetworkConfig.from_options(closed=True, loops="random", p_transversal=0.5)
    seen: set[tuple[str, int]] = set()
    for seed in range(40):
        net = generate(config, np.random.default_rng(seed))
        seen.add((str(_first_tee(net).orientation), int(net.summary()["loops"])))
    assert ("longitudinal", 2) not in seen
    assert {("longitudinal", 1), ("transversal", 1), ("transversal", 2)} <= seen
