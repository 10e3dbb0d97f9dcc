"""Collision boxes of the pipe elements (thesis §5.1.1)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from piratenav.errors import InputError
from piratenav.pipes.collision import (
    BoxPiece,
    GeometryConfig,
    collision_pieces,
    element_piece_arrays,
    network_collision_pieces,
    network_piece_arrays,
)
from piratenav.pipes.elements import (
    Element,
    make_corner,
    make_reducer,
    make_straight,
    make_tee,
)
from piratenav.pipes.network import WALL_THICKNESS
from tests.pipes.geometry_helpers import (
    AXES,
    FAST,
    diameters,
    frames,
    small_network,
    tee_element,
)

W = WALL_THICKNESS
CFG = GeometryConfig()
UNMERGED = GeometryConfig(merge_tee_slices=False)


# ---- box helpers (written independently of the module under test) -----------------------


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """(N,4) w,x,y,z -> (N,3,3); columns are the box's local axes in world coordinates."""
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def boxes(e: Element, cfg: GeometryConfig = CFG) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pos, quat, half, ids = element_piece_arrays(e, cfg)
    assert len(pos) > 0 and np.all(ids == e.index)
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0)
    assert np.all(half > 0)
    assert np.allclose(half[:, 2], cfg.wall_thickness / 2)
    return pos, quat_to_mat(quat), half


def inner_faces(pos: np.ndarray, rot: np.ndarray, half: np.ndarray) -> np.ndarray:
    return pos - half[:, 2:3] * rot[:, :, 2]


def distance_to_boxes(points: np.ndarray, pos: np.ndarray, rot: np.ndarray,
                      half: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest box (0 inside one)."""
    out = np.empty(len(points))
    for k in range(0, len(points), 256):
        rel = points[k:k + 256, None, :] - pos[None, :, :]
        local = np.einsum("pmi,mij->pmj", rel, rot)
        gap = np.maximum(np.abs(local) - half[None, :, :], 0.0)
        out[k:k + 256] = np.linalg.norm(gap, axis=-1).min(axis=1)
    return out


def inside_boxes(points: np.ndarray, pos: np.ndarray, rot: np.ndarray, half: np.ndarray,
                 margin: float = 1e-6) -> np.ndarray:
    """Whether each point is inside some box by more than ``margin``."""
    out = np.zeros(len(points), dtype=bool)
    for k in range(0, len(points), 256):
        rel = points[k:k + 256, None, :] - pos[None, :, :]
        local = np.einsum("pmi,mij->pmj", rel, rot)
        out[k:k + 256] = np.all(np.abs(local) < half[None, :, :] - margin, axis=-1).any(axis=1)
    return out


def perp_frame(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.cross(t, [0.3, 0.5, 0.7])
    a /= np.linalg.norm(a)
    return a, np.cross(t, a)


def circle(t: np.ndarray, theta: np.ndarray) -> np.ndarray:
    a, b = perp_frame(t)
    return np.cos(theta)[:, None] * a + np.sin(theta)[:, None] * b


def radial(points: np.ndarray, origin: np.ndarray,
           axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(axial coordinate, distance from the axis line)."""
    rel = points - origin
    s = rel @ axis
    return s, np.linalg.norm(rel - s[:, None] * axis, axis=1)


def assert_covered(points: np.ndarray, normals: np.ndarray, b: tuple[np.ndarray, ...],
                   deep: np.ndarray | None = None) -> None:
    """Points on the inner wall are on a box (within 1 mm); 2 mm into the wall (``deep``,
    by default the points moved 2 mm along their outward ``normals``), inside one."""
    d = distance_to_boxes(points, *b)
    assert d.max() <= 1e-3, (
        f"wall point {points[d.argmax()]} is {d.max() * 1000:.2f} mm from any box")
    if deep is None:
        deep = points + 0.002 * normals
    ins = inside_boxes(deep, *b)
    assert ins.all(), (
        f"{(~ins).sum()} points 2 mm inside the wall are in no box, e.g. {deep[~ins][0]}")


def assert_bore_clear(points: np.ndarray, b: tuple[np.ndarray, ...], what: str) -> None:
    ins = inside_boxes(points, *b)
    assert not ins.any(), f"{ins.sum()} {what} points are inside a box, e.g. {points[ins][0]}"


# ---- config ------------------------------------------------------------------------------


@pytest.mark.parametrize("kw, field", [
    ({"boxes_per_ring": 4}, "boxes_per_ring"),
    ({"boxes_per_ring": 12.5}, "boxes_per_ring"),
    ({"slice_length": 0.0}, "slice_length"),
    ({"junction_slice": -1.0}, "junction_slice"),
    ({"junction_slice": 0.05}, "junction_slice"),
    ({"wall_thickness": float("nan")}, "wall_thickness"),
    ({"overlap": -0.1}, "overlap"),
    ({"slice_length": "0.03"}, "slice_length"),
])
def test_config_rejects_bad_values(kw: dict, field: str) -> None:
    with pytest.raises(InputError) as err:
        GeometryConfig(**kw)
    assert err.value.field == field


def test_pieces_as_objects_match_arrays() -> None:
    e = make_straight(3, np.zeros(3), AXES[0], 0.2, 0.1)
    pieces = collision_pieces(e)
    pos, quat, half, ids = element_piece_arrays(e)
    assert all(isinstance(p, BoxPiece) and p.element == 3 for p in pieces)
    assert np.allclose([p.position for p in pieces], pos)
    assert np.allclose([p.quat for p in pieces], quat)
    assert np.allclose([p.half_size for p in pieces], half)
    # a straight's wall is an exact prism: one ring of 24 boxes spans the whole element
    assert len(pieces) == 24
    sliced = collision_pieces(e, GeometryConfig(straight_slice_length=0.03))
    assert len(sliced) == 7 * 24  # 0.2 m in 0.03 m slices


def test_boxes_translate_with_the_element() -> None:
    """Element shapes are cached relative to port 0; a moved element's boxes move with it."""
    a = make_tee(0, np.zeros(3), AXES[2], AXES[0], 0.12, 0.1, "transversal")
    shift = np.array([1.25, -0.5, 3.0])
    b = make_tee(1, shift, AXES[2], AXES[0], 0.12, 0.1, "transversal")
    pa, qa, ha, _ = element_piece_arrays(a)
    pb, qb, hb, ids = element_piece_arrays(b)
    assert np.allclose(pb, pa + shift, atol=1e-9) and np.array_equal(qa, qb)
    assert np.array_equal(ha, hb) and np.all(ids == 1)
    ha[:] = 0.0  # callers get their own arrays, not the cache's
    assert np.all(element_piece_arrays(a)[2] > 0)


# ---- straight ----------------------------------------------------------------------------


@FAST
@given(frames(), diameters, st.floats(0.05, 0.4))
def test_straight_boxes(frame, d, length) -> None:
    rng = np.random.default_rng(7)
    start, travel, _ = frame
    e = make_straight(0, start, travel, length, d)
    r = d / 2
    b = boxes(e)
    s, rad = radial(inner_faces(*b), start, travel)
    assert np.abs(rad - r).max() < 1e-3
    assert s.min() > 0 and s.max() < length
    assert np.abs(b[1][:, :, 2] @ travel).max() < 1e-9  # wall normals are radial
    n = 300
    theta = rng.uniform(0, 2 * np.pi, n)
    nrm = circle(travel, theta)
    pts = start + rng.uniform(0, length, n)[:, None] * travel + r * nrm
    assert_covered(pts, nrm, b)
    bore = start + rng.uniform(0, length, n)[:, None] * travel + (
        rng.uniform(0, r - 1e-3, n)[:, None] * nrm)
    assert_bore_clear(bore, b, "bore")


def test_coverage_detects_a_missing_box() -> None:
    """The coverage check is able to fail: remove one box and its patch of wall is bare."""
    e = make_straight(0, np.zeros(3), AXES[0], 0.3, 0.1)
    pos, rot, half = boxes(e)
    gone = 3
    face = inner_faces(pos, rot, half)[gone]
    keep = np.arange(len(pos)) != gone
    d = distance_to_boxes(face[None], pos[keep], rot[keep], half[keep])
    assert d[0] > 1e-3


# ---- reducer -----------------------------------------------------------------------------


@FAST
@given(frames(), diameters, st.booleans(), st.floats(0.05, 0.3))
def test_reducer_boxes(frame, d, widen, length) -> None:
    rng = np.random.default_rng(7)
    start, travel, _ = frame
    d1 = d * 1.2 if widen else d / 1.2
    e = make_reducer(0, start, travel, length, d, d1)
    r0, r1 = d / 2, d1 / 2
    r_at = lambda s: r0 + (r1 - r0) * np.clip(s, 0, length) / length  # noqa: E731
    b = boxes(e)
    s, rad = radial(inner_faces(*b), start, travel)
    assert np.abs(rad - r_at(s)).max() < 1e-3
    # boxes tilt with the cone: their long axis follows the cone's generator
    slope = (r1 - r0) / length
    assert np.allclose(np.abs(b[1][:, :, 0] @ travel), 1 / np.sqrt(1 + slope**2), atol=1e-9)
    n = 300
    theta = rng.uniform(0, 2 * np.pi, n)
    nrm = circle(travel, theta)
    sw = rng.uniform(0, length, n)
    pts = start + sw[:, None] * travel + r_at(sw)[:, None] * nrm
    assert_covered(pts, nrm, b)
    depth = (r_at(sw) - 1.5e-3) * rng.uniform(0, 1, n)
    bore = start + sw[:, None] * travel + depth[:, None] * nrm
    assert_bore_clear(bore, b, "bore")


# ---- corners -----------------------------------------------------------------------------


@FAST
@given(frames(), diameters, st.floats(0.55, 2.5))
def test_smooth_corner_boxes(frame, d, radius_factor) -> None:
    rng = np.random.default_rng(7)
    start, t_in, t_out = frame
    big_r = radius_factor * d
    e = make_corner(0, start, t_in, t_out, big_r, d, sharp=False)
    r = d / 2
    b = boxes(e)
    centre = start + big_r * t_out
    axis = np.cross(t_in, t_out)

    def torus(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rel = points - centre
        h = rel @ axis
        plane = rel - h[:, None] * axis
        return (np.hypot(np.linalg.norm(plane, axis=1) - big_r, h),
                np.arctan2(plane @ t_in, -(plane @ t_out)))

    dist, phi = torus(inner_faces(*b))
    assert np.abs(dist - r).max() < 1e-3
    assert phi.min() > 0 and phi.max() < np.pi / 2
    # arc slices of at most slice_length on the centreline
    n_rings = len(b[0]) // CFG.boxes_per_ring
    assert big_r * np.pi / 2 / n_rings <= CFG.slice_length + 1e-9
    n = 400
    phi = rng.uniform(0, np.pi / 2, n)[:, None]
    theta = rng.uniform(0, 2 * np.pi, n)[:, None]
    e_out = -np.cos(phi) * t_out + np.sin(phi) * t_in
    nrm = np.cos(theta) * e_out + np.sin(theta) * axis
    pts = centre + big_r * e_out + r * nrm
    assert_covered(pts, nrm, b)
    bore = centre + big_r * e_out + rng.uniform(0, r - 1.5e-3, (n, 1)) * nrm
    assert_bore_clear(bore, b, "bore")


def mitre_wall(rng: np.random.Generator, start: np.ndarray, t_in: np.ndarray,
               t_out: np.ndarray, leg: float, rho: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points at distance ``rho`` from a mitred corner's axes, each up to the mitre plane."""
    vertex = start + leg * t_in
    end = vertex + leg * t_out
    side = np.cross(t_in, t_out)
    pts, nrm = [], []
    for port, heading, turn in ((start, t_in, t_out), (end, -t_out, -t_in)):
        theta = rng.uniform(0, 2 * np.pi, n)[:, None]
        u = np.cos(theta) * turn + np.sin(theta) * side
        reach = leg - rho * np.cos(theta)[:, 0]  # the mitre plane at this lateral offset
        ok = reach > 0
        x = rng.uniform(0, 1, n) * reach
        pts.append((port + x[:, None] * heading + rho * u)[ok])
        nrm.append(u[ok])
    return np.vstack(pts), np.vstack(nrm)


@FAST
@given(frames(), diameters, st.floats(0.55, 2.5))
def test_mitred_corner_boxes(frame, d, leg_factor) -> None:
    rng = np.random.default_rng(7)
    start, t_in, t_out = frame
    leg = leg_factor * d
    e = make_corner(0, start, t_in, t_out, leg, d, sharp=True)
    r = d / 2
    b = boxes(e)
    faces = inner_faces(*b)
    along_in = np.abs(b[1][:, :, 0] @ t_in) > 1 - 1e-9
    along_out = np.abs(b[1][:, :, 0] @ t_out) > 1 - 1e-9
    assert np.all(along_in | along_out) and along_in.any() and along_out.any()
    _, rad_in = radial(faces[along_in], start, t_in)
    _, rad_out = radial(faces[along_out], e.ports[1].pos, t_out)
    assert np.abs(rad_in - r).max() < 1e-3 and np.abs(rad_out - r).max() < 1e-3
    pts, nrm = mitre_wall(rng, start, t_in, t_out, leg, r, 250)
    # 2 mm into the wall, each leg only up to the mitre (beyond it is the other leg's bore)
    deep, _ = mitre_wall(rng, start, t_in, t_out, leg, r + 0.002, 250)
    assert_covered(pts, nrm, b, deep)
    # the mitre's inner corner is closed with a little overlap: nothing juts more than 0.05 r
    # (3 mm at most) into the bore
    core, _ = mitre_wall(rng, start, t_in, t_out, leg, 0.95 * r, 400)
    assert_bore_clear(core, b, "mitre bore")
    vertex = start + leg * t_in
    u = np.linspace(0, leg, 21)[:, None]
    line = np.vstack([vertex - u * t_in, vertex + u * t_out])
    assert_bore_clear(line, b, "mitre centreline")


# ---- tees --------------------------------------------------------------------------------


@FAST
@given(frames(), diameters, st.floats(0.6, 2.0), st.booleans())
def test_tee_boxes(frame, d, arm_factor, transversal) -> None:
    rng = np.random.default_rng(7)
    e = tee_element(frame, d, arm_factor, transversal)
    p0, p1, p2 = (p.pos for p in e.ports)
    r = d / 2
    centre = (p0 + p1) / 2
    t_run = (p1 - p0) / np.linalg.norm(p1 - p0)
    t_br = e.ports[2].dir
    arm = float(np.linalg.norm(p2 - centre))
    b = boxes(e)
    faces = inner_faces(*b)
    on_run = np.abs(b[1][:, :, 0] @ t_run) > 1 - 1e-9
    on_br = np.abs(b[1][:, :, 0] @ t_br) > 1 - 1e-9
    assert np.all(on_run | on_br) and on_run.any() and on_br.any()
    _, rad_run = radial(faces[on_run], centre, t_run)
    h, rad_br = radial(faces[on_br], centre, t_br)
    assert np.abs(rad_run - r).max() < 1e-3 and np.abs(rad_br - r).max() < 1e-3
    assert h.min() > 0  # the branch starts at the run's wall, not inside the run
    # finer slices near the junction (before merging the kept ones at each ring angle)
    fine = boxes(e, UNMERGED)
    on_run_f = np.abs(fine[1][:, :, 0] @ t_run) > 1 - 1e-9
    s_run, _ = radial(fine[0][on_run_f], centre, t_run)
    near = np.abs(s_run) < d / 2
    assert np.all(fine[2][on_run_f][near, 0] <= CFG.junction_slice * (1 + CFG.overlap) / 2 + 1e-9)

    # coverage away from the openings: the 5-of-9 rule leaves stair steps at the rim, measured
    # up to 4.5 mm on the run and 8 mm on the branch (where the rim is steep, at its sides)
    margin, margin_b = 0.006, 0.010
    n = 600
    theta = rng.uniform(0, 2 * np.pi, n)
    nrm = circle(t_run, theta)
    pts = p0 + rng.uniform(0, 2 * arm, n)[:, None] * t_run + r * nrm
    _, to_branch = radial(pts, centre, t_br)
    away = (to_branch > r + margin) | ((pts - centre) @ t_br < -margin)
    nrm_b = circle(t_br, theta)
    hh = r * np.abs(nrm_b @ t_run) + margin_b + rng.uniform(0, 1, n) * (arm - r - margin_b)
    pts_b = centre + hh[:, None] * t_br + r * nrm_b
    ok_b = hh < arm
    assert_covered(np.vstack([pts[away], pts_b[ok_b]]), np.vstack([nrm[away], nrm_b[ok_b]]), b)

    # nothing blocks the branch opening: its axis from inside the run out to port 2, and a
    # wide core of its bore, are clear
    axis_pts = centre + np.linspace(-r + 2e-3, arm, 200)[:, None] * t_br
    assert_bore_clear(axis_pts, b, "branch axis")
    core = centre + rng.uniform(0, arm, (n, 1)) * t_br + (
        rng.uniform(0, 0.6 * r, (n, 1)) * circle(t_br, theta))
    assert_bore_clear(core, b, "branch core")
    # and the run's bore is clear along its axis
    run_axis = p0 + np.linspace(0, 2 * arm, 200)[:, None] * t_run
    assert_bore_clear(run_axis, b, "run axis")


@FAST
@given(frames(), diameters, st.floats(0.6, 2.0), st.booleans())
def test_merged_tee_slices_are_the_same_wall(frame, d, arm_factor, transversal) -> None:
    """Joining a tee's kept slices changes the box count, not the wall: every point of either
    tiling's inner faces lies in the other's boxes (or on their surface), and far fewer boxes."""
    rng = np.random.default_rng(3)
    e = tee_element(frame, d, arm_factor, transversal)
    merged, fine = boxes(e), boxes(e, UNMERGED)
    assert len(merged[0]) < len(fine[0]) / 2

    def face_points(b: tuple[np.ndarray, np.ndarray, np.ndarray], n: int) -> np.ndarray:
        pos, rot, half = b
        k = rng.integers(0, len(pos), n)
        uv = rng.uniform(-1, 1, (n, 2)) * half[k, :2] / (1 + CFG.overlap)
        return (pos[k] - half[k, 2:3] * rot[k, :, 2] + uv[:, :1] * rot[k, :, 0]
                + uv[:, 1:] * rot[k, :, 1])

    for a, b in ((fine, merged), (merged, fine)):
        assert distance_to_boxes(face_points(a, 400), *b).max() < 1e-9


def test_tee_drop_rule_leaves_run_wall_opposite_branch() -> None:
    """The run's wall opposite the branch stays closed, the wall under the branch is open."""
    e = make_tee(0, np.zeros(3), AXES[0], AXES[4], 0.15, 0.1, "longitudinal")
    b = boxes(e)
    r = 0.05
    centre = np.array([0.15, 0, 0])
    # wall points (x along the run, angle phi from straight down/up) around the junction
    grid = np.meshgrid(np.linspace(-0.03, 0.03, 7), np.linspace(-0.4, 0.4, 7))
    x, phi = (g.ravel() for g in grid)

    def wall(rho: float, up: bool) -> np.ndarray:
        z = rho * np.cos(phi) * (1 if up else -1)
        return centre + np.stack([x, rho * np.sin(phi), z], axis=1)

    assert distance_to_boxes(wall(r, up=False), *b).max() <= 1e-3
    assert inside_boxes(wall(r + 0.002, up=False), *b).all()
    assert_bore_clear(wall(r + 0.002, up=True), b, "opening")


# ---- networks ----------------------------------------------------------------------------


def test_network_pieces() -> None:
    net = small_network()
    pos, quat, half, ids = network_piece_arrays(net)
    n = len(ids)
    assert pos.shape == (n, 3) and quat.shape == (n, 4) and half.shape == (n, 3)
    assert set(ids.tolist()) == set(range(len(net.elements)))
    for e in net.elements:
        p, q, h, _ = element_piece_arrays(e)
        assert np.allclose(pos[ids == e.index], p) and np.allclose(quat[ids == e.index], q)
        assert np.allclose(half[ids == e.index], h)
    pieces = network_collision_pieces(net)
    assert len(pieces) == len(ids)
    assert [p.element for p in pieces] == ids.tolist()
    coarse = network_piece_arrays(net, GeometryConfig(boxes_per_ring=12, slice_length=0.06))
    assert len(coarse[0]) < len(ids) / 2
