"""Route geometry and the angle conventions (piratenav.pipes.route): the route's centreline and
bends, goals, the roll angle θ of §4.2, angle wrapping, the roll a bend asks for."""

from __future__ import annotations

import math

import numpy as np
import pytest

from piratenav.pipes.presets import preset
from piratenav.pipes.route import (
    Polyline,
    bend_roll,
    plan_scripted_route,
    roll_angle,
    route_line,
    wrap_angle,
)


def test_polyline_projection_respects_its_window() -> None:
    line = Polyline(np.stack([np.linspace(0, 1, 101), np.zeros(101)], axis=1))
    assert line.project(np.array([0.5, 0.3])) == pytest.approx(0.5)
    assert line.project(np.array([0.5, 0.0]), lo=0.7, hi=0.9) == pytest.approx(0.7)


def test_goals_pick_the_outlet_and_the_last_straight_down_it() -> None:
    net = preset("tee-horizontal")
    left = plan_scripted_route(net, "left")
    right = plan_scripted_route(net, "right")
    assert left[2] == {4: 1} and right[2] == {4: 0}
    assert left[1] == 12 and right[1] == 8
    assert left[0][-1] == 12 and 4 in left[0]
    # the natural route of the longitudinal tee is its branch
    order, target, outlets = plan_scripted_route(preset("tee-longitudinal"))
    assert outlets == {4: 2} and target == preset("tee-longitudinal").last_straight
    line = route_line(net, left[0])
    assert [b.element for b in line.bends] == [4]
    assert line.line.length == pytest.approx(4 * 0.15 + 0.15 + 0.15 + 4 * 0.15, abs=0.01)


def test_roll_angle_conventions() -> None:
    x, y, z = np.eye(3)
    assert roll_angle(x, z) == pytest.approx(0.0)
    assert roll_angle(x, -y) == pytest.approx(np.pi / 2)  # +90° about +X takes +Z to −Y
    assert abs(roll_angle(x, -z)) == pytest.approx(np.pi)
    assert roll_angle(z, x) == pytest.approx(0.0)  # vertical pipe: reference is +X
    assert roll_angle(x, 3.0 * x + 2.0 * z) == pytest.approx(0.0)  # only the part across counts
    assert roll_angle(x, x) == 0.0


@pytest.mark.parametrize("angle", [-7.0, -math.pi, -1.0, 0.0, 2.0, math.pi, 3 * math.pi, 10.0])
def test_wrap_angle_lands_in_minus_pi_exclusive_to_pi(angle: float) -> None:
    w = wrap_angle(angle)
    assert -math.pi < w <= math.pi
    assert math.cos(w) == pytest.approx(math.cos(angle)) and \
        math.sin(w) == pytest.approx(math.sin(angle), abs=1e-12)


def test_bend_roll_puts_the_apex_towards_the_outlet_or_across_the_branch() -> None:
    net = preset("tee-longitudinal")  # entered along the run, leaves by the branch
    bend = route_line(net, plan_scripted_route(net)[0]).bends[0]
    assert bend.exit == 2 and bend.entry in (0, 1)
    assert bend_roll(net, bend.element, bend.t_in, 2) == pytest.approx(
        roll_angle(bend.t_in, bend.t_out))
    across = bend_roll(net, bend.element, bend.t_in, 1 - bend.entry)  # straight on
    # the apex direction at that roll is perpendicular to the branch
    ref = np.array([0.0, 0.0, 1.0]) if abs(bend.t_in[2]) < 0.5 else np.array([1.0, 0.0, 0.0])
    ref = ref - np.dot(ref, bend.t_in) * bend.t_in
    ref /= np.linalg.norm(ref)
    up = math.cos(across) * ref + math.sin(across) * np.cross(bend.t_in, ref)
    assert abs(float(np.dot(up, net.elements[bend.element].ports[2].dir))) < 1e-9
