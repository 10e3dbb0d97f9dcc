"""Triangle meshes of the pipe elements (thesis §5.1.1) and their STL export."""

from __future__ import annotations

import os

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from piratenav.pipes.elements import make_corner, make_reducer, make_straight
from piratenav.pipes.mesh import element_mesh, export_stl, network_mesh
from piratenav.pipes.network import WALL_THICKNESS
from tests.pipes.geometry_helpers import FAST, diameters, frames, small_network, tee_element

W = WALL_THICKNESS


def contains(m: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Inside the closed mesh, by the winding number (no rtree needed)."""
    tri = m.triangles[None, :, :, :] - points[:, None, None, :]
    a, b, c = tri[:, :, 0], tri[:, :, 1], tri[:, :, 2]
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    num = np.einsum("pti,pti->pt", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("pti,pti->pt", a, b) * lc
           + np.einsum("pti,pti->pt", a, c) * lb + np.einsum("pti,pti->pt", b, c) * la)
    return np.abs((2 * np.arctan2(num, den)).sum(axis=1) / (4 * np.pi)) > 0.5


def shell(r: float) -> float:
    return np.pi * ((r + W) ** 2 - r**2)


@FAST
@given(frames(), diameters, st.floats(0.05, 0.4))
def test_straight_mesh(frame, d, length) -> None:
    start, travel, _ = frame
    m = element_mesh(make_straight(0, start, travel, length, d))
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume == pytest.approx(shell(d / 2) * length, rel=0.05)
    assert m.volume < shell(d / 2) * length  # a polygon inscribed in the circle
    assert np.allclose(m.bounds, np.sort(np.stack([start, start + length * travel]), axis=0)
                       + np.array([[-1], [1]]) * (d / 2 + W) * (1 - np.abs(travel)), atol=1e-9)


@FAST
@given(frames(), diameters, st.booleans(), st.floats(0.65, 2.5))
def test_other_meshes(frame, d, sharp, factor) -> None:
    # bend radii above 0.6 d, as NetworkConfig requires of smooth corners (more than half the
    # wide pipe): at 0.55 d the wall's outer surface meets itself on the inside of the bend
    start, travel, other = frame
    r = d / 2
    red = element_mesh(make_reducer(0, start, travel, 0.2, d, 1.2 * d))
    r1 = 1.2 * r
    frustum = lambda a, c: np.pi * 0.2 / 3 * (a * a + a * c + c * c)  # noqa: E731
    assert red.is_watertight
    assert red.volume == pytest.approx(frustum(r + W, r1 + W) - frustum(r, r1), rel=0.05)
    big_r = factor * d
    corner = element_mesh(make_corner(0, start, travel, other, big_r, d, sharp=sharp))
    assert corner.is_watertight and corner.is_winding_consistent
    expected = shell(r) * (2 * big_r if sharp else big_r * np.pi / 2)  # Pappus for the torus
    assert corner.volume == pytest.approx(expected, rel=0.05)


@settings(max_examples=4, deadline=None)
@given(frames(), diameters, st.booleans())
def test_tee_mesh(frame, d, transversal) -> None:
    e = tee_element(frame, d, 1.5, transversal)
    m = element_mesh(e)
    r = d / 2
    p0, p1, p2 = (p.pos for p in e.ports)
    centre = (p0 + p1) / 2
    arm = 1.5 * d
    assert m.is_watertight and m.volume > 0
    # run shell + the branch shell outside the run, less the hole the branch cuts in the run
    expected = shell(r) * (2 * arm + arm - r)
    assert m.volume == pytest.approx(expected, rel=0.10)
    t_br = e.ports[2].dir
    t_run = (p1 - p0) / (2 * arm)
    # the branch bore opens into the run: its axis is hollow from the run's far wall to port 2
    axis_pts = centre + np.linspace(-r + 1e-3, arm - 1e-3, 50)[:, None] * t_br
    assert not contains(m, axis_pts).any()
    # ... but the walls are solid, the run's wall opposite the branch included
    side = np.cross(t_run, t_br)
    mid = r + W / 2
    wall_pts = np.array([centre - mid * t_br, centre + 0.5 * arm * t_br + mid * side,
                         centre + 0.8 * arm * t_run + mid * t_br])
    assert contains(m, wall_pts).all()


# ---- networks ----------------------------------------------------------------------------


def test_network_mesh_and_stl(tmp_path) -> None:
    net = small_network()
    m = network_mesh(net, segments=16)
    assert len(m.faces) == sum(len(element_mesh(e, 16).faces) for e in net.elements)
    out = export_stl(net, tmp_path / "sub" / "net.stl", segments=16)
    assert out == tmp_path / "sub" / "net.stl"
    assert os.listdir(tmp_path / "sub") == ["net.stl"]  # no temporary file left behind
    back = trimesh.load(out, file_type="stl")
    assert len(back.faces) == len(m.faces)
    assert np.allclose(back.bounds, m.bounds, atol=1e-5)
