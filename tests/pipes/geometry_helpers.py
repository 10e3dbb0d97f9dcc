"""Shared pieces of the pipe-geometry tests (test_collision.py, test_mesh.py): hypothesis
strategies of axis-aligned frames and a small hand-built network."""

from __future__ import annotations

import os

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from piratenav.pipes.elements import (
    Element,
    make_corner,
    make_reducer,
    make_straight,
    make_tee,
)
from piratenav.pipes.network import PipeNetwork, validate_network

AXES = [np.array(v, dtype=float) for v in
        [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]]
#: More examples for a stress run: GEOMETRY_EXAMPLES=200 pytest tests/pipes/test_collision.py
EXAMPLES = int(os.environ.get("GEOMETRY_EXAMPLES", "12"))
FAST = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ---- strategies --------------------------------------------------------------------------


@st.composite
def frames(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(start, travel, a perpendicular axis), axis-aligned like generated networks."""
    travel = AXES[draw(st.integers(0, 5))]
    perp = [a for a in AXES if abs(float(a @ travel)) < 0.5]
    other = perp[draw(st.integers(0, 3))]
    start = np.array(draw(st.tuples(*[st.floats(-1.0, 1.0)] * 3)))
    return start, travel, other


diameters = st.floats(0.07, 0.12)


def tee_element(frame, d: float, arm_factor: float, transversal: bool) -> Element:
    start, travel, other = frame
    return make_tee(0, start, travel, other, arm_factor * d, d,
                    "transversal" if transversal else "longitudinal")



def small_network() -> PipeNetwork:
    """straight -> smooth corner -> straight -> tee (longitudinal) -> straights, mitred corner."""
    X, Y, Z = AXES[0], AXES[2], AXES[4]
    d = 0.1
    els: list[Element] = []
    conns = []

    def add(e: Element, attach: tuple[int, int] | None) -> None:
        els.append(e)
        if attach is not None:
            conns.append((attach, (e.index, e.entry_port)))

    add(make_straight(0, np.zeros(3), X, 0.3, d), None)
    add(make_corner(1, els[0].ports[1].pos, X, Z, 0.15, d, sharp=False), (0, 1))
    add(make_straight(2, els[1].ports[1].pos, Z, 0.3, d), (1, 1))
    add(make_tee(3, els[2].ports[1].pos, Z, Y, 0.15, d, "longitudinal"), (2, 1))
    add(make_straight(4, els[3].ports[1].pos, Z, 0.2, d), (3, 1))
    add(make_straight(5, els[3].ports[2].pos, Y, 0.2, d), (3, 2))
    add(make_corner(6, els[5].ports[1].pos, Y, -X, 0.15, d, sharp=True), (5, 1))
    add(make_reducer(7, els[6].ports[1].pos, -X, 0.1, d, 1.2 * d), (6, 1))
    net = PipeNetwork(nominal_diameter=d, elements=tuple(els), connections=tuple(conns),
                      start=(0, 0))
    validate_network(net)
    return net
