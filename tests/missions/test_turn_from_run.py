"""The explorer's turn from a tee's run into its side opening with a corner just behind: the
corner leaves no room for the whole robot in the straight before the tee (the two failures of
the 8-network exploration table, seeds 1001 and 1007)."""

from __future__ import annotations

import numpy as np
import pytest

from piratenav.missions.mapping import Dir, Leg, LegBend, Observation
from piratenav.missions.robot_view import Simulation
from piratenav.missions.score import true_map
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.elements import reference_perpendicular, rotate_quarter
from piratenav.pipes.generate import NetworkBuilder
from piratenav.pipes.network import PipeNetwork

X, Y, Z = np.eye(3)


def _corner_then_tee(start: np.ndarray, corner_to: np.ndarray, gap: int, branch: np.ndarray,
                     wide: bool) -> PipeNetwork:
    """Three straights along ``start``, a smooth corner to ``corner_to``, ``gap`` straights,
    a longitudinal tee whose branch points along ``branch``, four straights on each outlet."""
    cfg = NetworkConfig()
    b = NetworkBuilder(cfg.nominal_diameter)
    ref = b.first_straight(start, cfg.element_length,
                           cfg.wide_diameter if wide else cfg.nominal_diameter)
    ref = b.straights(ref, 2, cfg.element_length)
    ref = b.corner(ref, corner_to, cfg.bend_radius, False)
    ref = b.straights(ref, gap, cfg.element_length)
    rotation = next(k for k in range(4) if np.allclose(
        rotate_quarter(reference_perpendicular(corner_to), corner_to, k), branch))
    for outlet in b.tee(ref, "longitudinal", rotation, cfg.tee_arm):
        b.straights(outlet, 4, cfg.element_length)
    return b.network({"test": "corner then tee"})


def _dir(v: np.ndarray) -> Dir:
    return (int(v[0]), int(v[1]), int(v[2]))


@pytest.mark.parametrize("start, corner_to, gap, wide, seed", [
    # 1001: down a vertical pipe, a corner to the horizontal, one straight, the tee's branch
    # down again (an S in one plane), 1.2× pipe: the back V in the corner could not hold
    (-Z, Y, 1, True, 0),
    # 1007: a horizontal corner, two straights, the branch down: the roll the turn needs
    # waited with the back half still in the corner
    (Y, X, 2, False, 2),
])
def test_turn_down_into_a_side_opening_from_the_run(start: np.ndarray, corner_to: np.ndarray,
                                                    gap: int, wide: bool, seed: int) -> None:
    net = _corner_then_tee(start, corner_to, gap, -Z, wide)
    nodes = true_map(net)["nodes"]
    corner = next(n["position"] for n in nodes if n["kind"] == "corner")
    tee = next(n["position"] for n in nodes if n["kind"] == "tee")
    diameter = 0.12 if wide else 0.1
    sim = Simulation(net, seed=seed, max_sim_time=120.0)
    view = sim.view()
    view.begin()

    def see_tee(obs: Observation) -> np.ndarray | None:
        # what the explorer's camera decides: looking along the pipe, the tee 0.3 m ahead
        along = float(np.dot(obs.forward, corner_to)) > 0.97
        return tee if along and float(np.dot(tee - obs.tip, corner_to)) < 0.3 else None

    assert view.follow(Leg(corner, _dir(start), LegBend("corner", corner, _dir(corner_to),
                                                        diameter=diameter)), see_tee) == "seen"
    turn = LegBend("tee", tee, _dir(-Z), diameter=diameter, along_run=True)
    assert view.follow(Leg(tee, _dir(corner_to), turn, 0.55), lambda _: None) == "end"
    ctl = sim.ctl
    depth = lambda p: float(np.dot(p - tee, -Z))  # noqa: E731
    assert depth(ctl.rear()) > diameter / 2.0  # the whole robot is in the branch
    held = ctl.tip()
    ctl.wait(1.0)
    assert np.linalg.norm(ctl.tip() - held) < 0.005  # and it holds there
