"""The analytic depth camera (piratenav.sim.camera): exact values, a brute-force ray marcher,
MuJoCo's mj_multiRay against the box wall of piratenav.pipes.collision, colour coding."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piratenav.pipes.elements import make_corner, make_reducer, make_straight, make_tee
from piratenav.pipes.network import PipeNetwork, validate_network
from piratenav.sim.camera import (
    FAR_COLOUR,
    NEAR_COLOUR,
    CameraConfig,
    DepthCamera,
    camera_basis,
    colorize,
)

X, Y, Z = np.eye(3)
D = 0.1
R_PIPE = D / 2.0


# ---- networks ------------------------------------------------------------------------------


def _net(elements, connections) -> PipeNetwork:
    net = PipeNetwork(D, tuple(elements), tuple(connections), (0, 0))
    validate_network(net)
    return net


def _end(e, k=1) -> np.ndarray:
    return np.array(e.ports[k].position)


def straight_net() -> PipeNetwork:
    return _net([make_straight(0, np.zeros(3), X, 0.6, D)], [])


def chain_net() -> PipeNetwork:
    """Three collinear straights, the middle one reversed (one segment for the camera)."""
    e0 = make_straight(0, np.zeros(3), X, 0.2, D)
    e1 = make_straight(1, 0.4 * X, -X, 0.2, D)
    e2 = make_straight(2, 0.4 * X, X, 0.2, D)
    return _net([e0, e1, e2], [((0, 1), (1, 1)), ((1, 0), (2, 0))])


def reducer_net() -> PipeNetwork:
    e0 = make_straight(0, np.zeros(3), X, 0.3, D)
    e1 = make_reducer(1, _end(e0), X, 0.15, D, 1.2 * D)
    e2 = make_straight(2, _end(e1), X, 0.3, 1.2 * D)
    return _net([e0, e1, e2], [((0, 1), (1, 0)), ((1, 1), (2, 0))])


def corner_net(sharp: bool) -> PipeNetwork:
    e0 = make_straight(0, np.zeros(3), X, 0.3, D)
    e1 = make_corner(1, _end(e0), X, Y, 0.15, D, sharp)
    e2 = make_straight(2, _end(e1), Y, 0.3, D)
    return _net([e0, e1, e2], [((0, 1), (1, 0)), ((1, 1), (2, 0))])


def tee_net(orientation: str) -> PipeNetwork:
    e0 = make_straight(0, np.zeros(3), X, 0.3, D)
    e1 = make_tee(1, _end(e0), X, Y, 0.15, D, orientation)
    entry = 0 if orientation == "longitudinal" else 2
    elements, connections = [e0, e1], [((0, 1), (1, entry))]
    for p in (k for k in range(3) if k != entry):
        port = e1.ports[p]
        elements.append(make_straight(len(elements), np.array(port.position),
                                      np.array(port.direction), 0.25, D))
        connections.append(((1, p), (len(elements) - 1, 0)))
    return _net(elements, connections)


NETWORKS = {
    "straight": straight_net,
    "reducer": reducer_net,
    "corner": lambda: corner_net(False),
    "mitre": lambda: corner_net(True),
    "tee-longitudinal": lambda: tee_net("longitudinal"),
    "tee-transversal": lambda: tee_net("transversal"),
}

#: Camera poses (position, forward, up) inside each network: along, oblique, backwards, across.
POSES = {
    "straight": [((0.3, 0.0, 0.0), X, Z), ((0.1, 0.02, -0.01), X + 0.4 * Y, Z),
                 ((0.5, -0.01, 0.02), -X + 0.2 * Z, Y), ((0.3, 0.0, 0.0), Y, Z)],
    "reducer": [((0.2, 0.01, 0.0), X, Z), ((0.37, 0.0, 0.01), X + 0.3 * Z, Y),
                ((0.55, 0.02, 0.0), -X, Z), ((0.4, 0.0, -0.02), -X + 0.5 * Y, Z)],
    "corner": [((0.2, 0.0, 0.0), X, Z), ((0.38, 0.03, 0.0), X + Y, Z),
               ((0.42, 0.1, 0.01), Y, Z), ((0.45, 0.35, 0.0), -Y + 0.2 * X, Z),
               ((0.36, 0.02, -0.02), -X, Z)],
    "mitre": [((0.2, 0.0, 0.0), X, Z), ((0.4, 0.0, 0.0), X + 0.5 * Y, Z),
              ((0.45, 0.05, 0.01), Y, Z), ((0.45, 0.3, 0.0), -Y, Z), ((0.44, 0.0, 0.02), X, Y)],
    "tee-longitudinal": [((0.2, 0.0, 0.0), X, Z), ((0.45, 0.0, 0.0), Y, Z),
                         ((0.45, 0.1, 0.01), -Y + 0.3 * X, Z), ((0.5, -0.01, 0.0), X + 0.2 * Y, Z),
                         ((0.7, 0.0, 0.0), -X, Z)],
    "tee-transversal": [((0.2, 0.0, 0.0), X, Z), ((0.42, 0.0, 0.0), X, Z),
                        ((0.45, 0.05, 0.0), -Y, Z), ((0.45, -0.3, 0.01), Y + 0.2 * X, Z)],
}


# ---- an independent reference: march each ray through "inside the network" ----------------------


def _inside(net: PipeNetwork, pts: np.ndarray) -> np.ndarray:
    """Whether each point (N, 3) lies in the bore of some element (within its port planes)."""
    out = np.zeros(len(pts), dtype=bool)
    for e in net.elements:
        p = [q.pos for q in e.ports]
        d = [q.dir for q in e.ports]
        half = np.ones(len(pts), dtype=bool)
        for k in range(len(p)):
            half &= (pts - p[k]) @ d[k] <= 0.0
        r = e.ports[0].diameter / 2.0

        def bore(origin, axis, radius, pts=pts):
            w = pts - origin
            s = w @ axis
            return np.einsum("ij,ij->i", w, w) - s * s < radius ** 2, s

        if e.kind in ("straight", "reducer"):
            length = np.linalg.norm(p[1] - p[0])
            w = pts - p[0]
            s = w @ d[1]
            rad = r + (e.ports[1].diameter / 2.0 - r) * s / length
            inb = np.einsum("ij,ij->i", w, w) - s * s < rad ** 2
        elif e.kind == "tee":
            centre = (p[0] + p[1]) / 2.0
            in_run, _ = bore(centre, d[1], r)
            in_branch, sb = bore(centre, d[2], r)
            inb = in_run | (in_branch & (sb >= 0.0))
        elif e.sharp:
            t_in, t_out = -d[0], d[1]
            vertex = p[0] + e.bend_radius * t_in
            m = (t_in + t_out) / np.sqrt(2.0)
            side = (pts - vertex) @ m
            inb = ((bore(p[0], t_in, r)[0] & (side <= 0.0))
                   | (bore(vertex, t_out, r)[0] & (side >= 0.0)))
        else:
            t_in, t_out = -d[0], d[1]
            c = p[0] + e.bend_radius * t_out
            w = pts - c
            z = w @ np.cross(t_in, t_out)
            rho = np.sqrt(np.maximum(np.einsum("ij,ij->i", w, w) - z * z, 0.0))
            inb = (rho - e.bend_radius) ** 2 + z * z < r ** 2
        out |= half & inb
    return out


def reference_depth(net: PipeNetwork, o: np.ndarray, dirs: np.ndarray, far: float,
                    step: float = 0.001) -> np.ndarray:
    """First exit from the network's bore along each ray (march + bisection); inf beyond far or
    out through an open port."""
    o = np.asarray(o, dtype=float)
    dirs = np.asarray(dirs, dtype=float)
    ts = np.arange(0.0, far + step, step)
    m = dirs.shape[1]
    pts = o[None, None, :] + ts[None, :, None] * dirs.T[:, None, :]
    inside = _inside(net, pts.reshape(-1, 3)).reshape(m, len(ts))
    assert inside[:, 0].all(), "camera outside the network"
    first_out = np.argmax(~inside, axis=1)
    has_exit = (~inside).any(axis=1)
    lo = ts[np.maximum(first_out - 1, 0)]
    hi = ts[first_out]
    for _ in range(40):
        mid = (lo + hi) / 2.0
        ins = _inside(net, o[None, :] + mid[:, None] * dirs.T)
        lo, hi = np.where(ins, mid, lo), np.where(ins, hi, mid)
    t = np.where(has_exit, (lo + hi) / 2.0, np.inf)
    x = o[None, :] + np.where(has_exit, t, 0.0)[:, None] * dirs.T
    for ref in net.open_ports:
        port = net.port(ref)
        on_plane = np.abs((x - port.pos) @ port.dir) < 1e-6
        in_disc = np.linalg.norm(x - port.pos, axis=1) <= port.diameter / 2.0 + 1e-6
        t = np.where(on_plane & in_disc & has_exit, np.inf, t)
    return np.where(t <= far, t, np.inf)


# ---- MuJoCo: the same rays against the box wall --------------------------------------------------


def mujoco_wall(net: PipeNetwork):  # noqa: ANN201 - mujoco types
    """An MjModel/MjData of the network's inner wall: the boxes of
    ``piratenav.pipes.collision.network_piece_arrays`` (24 a ring, inner faces on the wall)."""
    mujoco = pytest.importorskip("mujoco")
    from piratenav.pipes.collision import network_piece_arrays

    pos, quat, half, _ = network_piece_arrays(net)
    spec = mujoco.MjSpec()
    for p, q, h in zip(pos, quat, half):
        g = spec.worldbody.add_geom()
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size, g.pos, g.quat = h, p, q
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def multiray_depth(model, data, o: np.ndarray, dirs: np.ndarray,  # noqa: ANN001
                   far: float) -> np.ndarray:
    import mujoco

    n = dirs.shape[1]
    geomid = np.zeros(n, dtype=np.int32)
    dist = np.zeros(n)
    vec = np.ascontiguousarray(np.asarray(dirs, dtype=float).T).ravel()
    mujoco.mj_multiRay(model, data, np.asarray(o, dtype=float), vec, None, 1, -1, geomid, dist,
                       None, n, far)
    return np.where(dist < 0.0, np.inf, dist)


# ---- tests ---------------------------------------------------------------------------------------


def test_config_defaults_and_validation() -> None:
    cfg = CameraConfig()
    assert (cfg.width, cfg.height, cfg.fovy_deg, cfg.near, cfg.far, cfg.noise_std) == (
        64, 64, 90.0, 0.005, 1.0, 0.0)
    for bad in ({"width": 0}, {"fovy_deg": 180.0}, {"near": 1.0, "far": 0.5}, {"noise_std": -1.0}):
        with pytest.raises(ValueError):
            CameraConfig(**bad)


def test_ray_directions_pinhole() -> None:
    cfg = CameraConfig(width=4, height=2, fovy_deg=90.0)
    d = cfg.ray_directions()
    assert d.shape == (3, 8)
    np.testing.assert_allclose(np.linalg.norm(d, axis=0), 1.0)
    img = d.reshape(3, 2, 4)
    assert (img[1, 0] > 0).all() and (img[1, 1] < 0).all()      # row 0 looks up
    assert (img[0, :, 0] < 0).all() and (img[0, :, 3] > 0).all()  # column 0 looks left
    # vertical: pixel centres at ±tan(45°)/2 → elevation atan(0.5)
    np.testing.assert_allclose(img[1, 0] / img[2, 0], 0.5)


def test_camera_basis_right_handed() -> None:
    b = camera_basis(X, Z + 0.3 * X)
    np.testing.assert_allclose(b, np.column_stack([-Y, Z, X]), atol=1e-12)
    with pytest.raises(ValueError):
        camera_basis(X, 2.0 * X)


def test_straight_is_exact() -> None:
    """From the axis, every ray meets a cylinder of radius r at r / |d⊥| (before the ends)."""
    cam = DepthCamera(straight_net())
    o = np.array([0.3, 0.0, 0.0])
    dirs = cam.world_directions(Y, Z).astype(float)
    depth = cam.render(o, Y, Z).ravel()
    expected = R_PIPE / np.sqrt(1.0 - dirs[0] ** 2)
    np.testing.assert_allclose(depth, expected, rtol=2e-6, atol=1e-6)
    # the centre pixels look straight at the wall
    assert abs(float(cam.render(o, Y, Z)[31, 31]) - R_PIPE) < 5e-4


def test_open_ends_show_far() -> None:
    cam = DepthCamera(straight_net())
    img = cam.render(np.array([0.3, 0.0, 0.0]), X, Z)
    assert img[31:33, 31:33].min() == pytest.approx(1.0)       # out through the open end
    assert img[0, 0] < 0.2                                     # the corner pixels see wall
    img = cam.render(np.array([0.3, 0.0, 0.0]), -X, Z)
    assert img[31:33, 31:33].min() == pytest.approx(1.0)


def test_far_and_near_clipping() -> None:
    cam = DepthCamera(chain_net(), CameraConfig(far=0.4))
    img = cam.render(np.array([0.05, 0.0, 0.0]), X, Z)
    assert img.max() == pytest.approx(0.4)                     # the wall further than far
    assert (img <= 0.4).all()
    near_wall = np.array([0.3, R_PIPE - 0.002, 0.0])           # 2 mm from the wall
    img = DepthCamera(straight_net()).render(near_wall, Y, Z)
    assert img.min() == pytest.approx(0.005)


def test_merged_straights_match_a_single_straight() -> None:
    """The chain of three straights (one segment) looks like one straight of their length."""
    one, three = DepthCamera(straight_net()), DepthCamera(chain_net())
    assert three.segments == [[0, 1, 2]]
    for o, f, u in POSES["straight"]:
        np.testing.assert_allclose(three.render(np.array(o), f, u), one.render(np.array(o), f, u),
                                   atol=2e-5)


@pytest.mark.parametrize("name", list(NETWORKS))
def test_matches_reference_marcher(name: str) -> None:
    """Against a brute-force march through the network's bore (1 mm steps, bisection)."""
    net = NETWORKS[name]()
    cfg = CameraConfig(width=16, height=16)
    cam = DepthCamera(net, cfg)
    for o, f, u in POSES[name]:
        o = np.array(o, dtype=float)
        dirs = cam.world_directions(f, u)
        ours = cam.depth_along_rays(o, dirs)
        ref = reference_depth(net, o, dirs.astype(float), cfg.far)
        assert np.mean(np.isfinite(ours) == np.isfinite(ref)) >= 0.99, (name, o)
        both = np.isfinite(ours) & np.isfinite(ref)
        diff = np.abs(ours[both] - ref[both])
        assert np.median(diff) < 2e-5, (name, o)
        assert np.mean(diff < 2e-4) >= 0.99, (name, o, np.sort(diff)[-5:])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(list(NETWORKS)), where=st.floats(0.02, 0.98),
       radial=st.floats(0.0, 0.7), angle=st.floats(0.0, 2 * np.pi),
       look=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
       backwards=st.booleans())
def test_random_poses_match_reference(name: str, where: float, radial: float, angle: float,
                                      look: tuple[float, float, float], backwards: bool) -> None:
    net = NETWORKS[name]()
    paths = [c for e in net.elements for c in e.centreline(0.005)]
    lengths = np.array([c.length for c in paths])
    k = int(np.searchsorted(np.cumsum(lengths) / lengths.sum(), where))
    c = paths[min(k, len(paths) - 1)]
    i = int(np.clip(round(where * (len(c.points) - 1)), 1, len(c.points) - 2))
    t = c.tangents[i]
    u = np.cross(t, Z if abs(t[2]) < 0.9 else X)
    u /= np.linalg.norm(u)
    v = np.cross(t, u)
    o = c.points[i] + radial * c.diameters[i] / 2.0 * (np.cos(angle) * u + np.sin(angle) * v)
    f = (-t if backwards else t) + 0.8 * np.array(look)
    up = np.cross(f, u) if np.linalg.norm(np.cross(f, u)) > 1e-3 else np.cross(f, v)
    cam = DepthCamera(net, CameraConfig(width=8, height=8))
    dirs = cam.world_directions(f, up)
    ours = cam.depth_along_rays(o, dirs)
    ref = reference_depth(net, o, dirs.astype(float), 1.0)
    agree = np.isfinite(ours) == np.isfinite(ref)
    both = np.isfinite(ours) & np.isfinite(ref)
    close = np.abs(ours[both] - ref[both]) < 2e-4
    assert agree.sum() >= len(agree) - 1
    assert close.sum() >= both.sum() - 1


def _random_pose(net: PipeNetwork, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    paths = [c for e in net.elements for c in e.centreline(0.01)]
    c = paths[rng.integers(len(paths))]
    i = rng.integers(1, len(c.points) - 1)
    t = c.tangents[i]
    u = np.cross(t, Z if abs(t[2]) < 0.9 else X)
    u /= np.linalg.norm(u)
    a = rng.uniform(0.0, 2.0 * np.pi)
    o = c.points[i] + 0.6 * c.diameters[i] / 2.0 * np.sqrt(rng.uniform()) * (
        np.cos(a) * u + np.sin(a) * np.cross(t, u))
    f = t * rng.choice([-1.0, 1.0]) + 0.5 * rng.normal(size=3)
    return o, f, np.cross(f, rng.normal(size=3))


@pytest.mark.parametrize("closed,sharp", [(False, False), (True, False), (False, True)])
def test_generated_networks_match_reference(closed: bool, sharp: bool) -> None:
    generate = pytest.importorskip("piratenav.pipes.generate").generate
    from piratenav.pipes.config import NetworkConfig

    net = generate(NetworkConfig(closed=closed, sharp_corners=sharp), np.random.default_rng(7))
    cam = DepthCamera(net, CameraConfig(width=10, height=10))
    rng = np.random.default_rng(1)
    for _ in range(4):
        o, f, u = _random_pose(net, rng)
        dirs = cam.world_directions(f, u)
        ours = cam.depth_along_rays(o, dirs)
        ref = reference_depth(net, o, dirs.astype(float), 1.0)
        assert (np.isfinite(ours) != np.isfinite(ref)).sum() <= 1
        both = np.isfinite(ours) & np.isfinite(ref)
        assert (np.abs(ours[both] - ref[both]) > 2e-4).sum() <= 1


@pytest.mark.parametrize("name", list(NETWORKS))
def test_matches_mujoco_multiray(name: str) -> None:
    """The same rays with mj_multiRay against the MuJoCo box wall (24 flat boxes a ring, so
    up to ~0.4 mm radial faceting, more along grazing rays): medians of 0.1–0.3 mm."""
    net = NETWORKS[name]()
    cam = DepthCamera(net)
    model, data = mujoco_wall(net)
    for o, f, u in POSES[name]:
        o = np.array(o, dtype=float)
        dirs = cam.world_directions(f, u)
        ours = cam.depth_along_rays(o, dirs)
        theirs = multiray_depth(model, data, o, dirs, cam.config.far)
        both = np.isfinite(ours) & np.isfinite(theirs)
        assert both.mean() > 0.5, (name, o)
        assert np.median(np.abs(ours[both] - theirs[both])) < 1e-3, (name, o)
        assert np.mean(np.isfinite(ours) == np.isfinite(theirs)) > 0.99, (name, o)


def test_camera_across_a_joint_is_continuous() -> None:
    """Moving the camera through the port between a straight and the corner changes little."""
    net = corner_net(False)
    cam = DepthCamera(net)
    before = cam.render(np.array([0.3 - 1e-7, 0.01, 0.0]), X + 0.2 * Y, Z)
    after = cam.render(np.array([0.3 + 1e-7, 0.01, 0.0]), X + 0.2 * Y, Z)
    assert cam.segment_elements(np.array([0.3 + 1e-7, 0.01, 0.0])) == [1]
    assert np.mean(np.abs(before - after) < 1e-4) > 0.995


def test_render_shapes_and_types() -> None:
    cam = DepthCamera(corner_net(False), CameraConfig(width=48, height=32))
    img = cam.render(np.array([0.38, 0.03, 0.0]), X + Y, Z)
    assert img.shape == (32, 48) and img.dtype == np.float32
    rgb = cam.render_rgb(np.array([0.38, 0.03, 0.0]), X + Y, Z)
    assert rgb.shape == (32, 48, 3) and rgb.dtype == np.uint8


def test_noise_is_seeded_and_clipped() -> None:
    net = straight_net()
    cfg = CameraConfig(noise_std=0.01)
    o = np.array([0.3, 0.0, 0.0])
    a = DepthCamera(net, cfg, rng=3).render(o, X, Z)
    b = DepthCamera(net, cfg, rng=3).render(o, X, Z)
    clean = DepthCamera(net).render(o, X, Z)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, clean)
    assert a.min() >= cfg.near and a.max() <= cfg.far
    assert 0.005 < float(np.std((a - clean)[clean < 0.5])) < 0.015


def test_colorize() -> None:
    depth = np.array([[0.005, 1.0], [0.0, 2.0], [0.5025, 0.25]], dtype=np.float32)
    rgb = colorize(depth, 0.005, 1.0)
    assert rgb.dtype == np.uint8 and rgb.shape == (3, 2, 3)
    assert tuple(rgb[0, 0]) == NEAR_COLOUR == (255, 255, 0)
    assert tuple(rgb[0, 1]) == FAR_COLOUR == (0, 0, 255)
    assert tuple(rgb[1, 0]) == NEAR_COLOUR and tuple(rgb[1, 1]) == FAR_COLOUR  # clipped
    r, g, b = (int(x) for x in rgb[2, 0])
    assert r == g and abs(r - 128) <= 1 and r + b == 255
    assert rgb[2, 1, 0] > rgb[2, 0, 0]                          # nearer is more yellow


def test_presets_render() -> None:
    presets = pytest.importorskip("piratenav.pipes.presets")
    for name in presets.PRESETS:
        net = presets.preset(name)
        cam = DepthCamera(net)
        port = net.start_port
        path = net.elements[net.last_straight].centreline()[0]
        poses = [(port.pos - 0.05 * port.dir, -port.dir)] + [
            (path.points[i], path.tangents[i]) for i in (1, len(path.points) // 2)]
        for o, f in poses:
            img = cam.render(o, f, Z if abs(f[2]) < 0.9 else X)
            assert np.isfinite(img).all() and img.min() >= 0.005 and img.max() <= 1.0, name
            assert img.min() < 0.2, name                        # some wall in view


@pytest.mark.parametrize("name", ["corner", "tee-transversal"])
def test_compiled_torus_loop_matches_the_array_code(name: str, monkeypatch: pytest.MonkeyPatch
                                                    ) -> None:
    """The numba per-ray loop (camera_kernels) gives the numpy array code's image bit for bit,
    from many poses along and across a corner, grazing rays included."""
    import piratenav.sim.camera as camera_module

    net = NETWORKS[name]()
    cam = DepthCamera(net)
    rng = np.random.default_rng(5)
    poses = list(POSES[name])
    for _ in range(30):  # jittered poses: more rays graze the torus
        o, f, u = poses[rng.integers(len(poses))]
        f = np.asarray(f, float) + rng.normal(0.0, 0.3, 3)
        poses.append((tuple(np.asarray(o, float) + rng.normal(0.0, 0.005, 3)), f, u))
    for o, f, u in poses:
        f = np.asarray(f, float)
        u = np.asarray(u, float) - np.dot(u, f) / np.dot(f, f) * f
        monkeypatch.setattr(camera_module, "USE_KERNELS", False)
        a = cam.render(np.array(o), f, u)
        monkeypatch.setattr(camera_module, "USE_KERNELS", True)
        b = cam.render(np.array(o), f, u)
        np.testing.assert_array_equal(a.view(np.uint32), b.view(np.uint32))


def test_compiled_torus_loop_follows_numpy_on_degenerate_rays() -> None:
    """Zero divisions (ρ = 0) and NaNs give numpy's inf/NaN in the compiled loop, never an
    exception, and the same outcome as the array code."""
    from piratenav.sim.camera import _gap_fn, _majorant
    from piratenav.sim.camera_kernels import torus_march

    f32 = np.float32
    rng = np.random.default_rng(2)
    n = 64
    b = rng.normal(0, 1, n).astype(f32)
    alpha = rng.uniform(0, 1, n).astype(f32)
    beta = rng.normal(0, 1, n).astype(f32)
    alpha[:8], beta[:8] = 0.0, 0.0          # ρ(τ) = 0 all along: 0/0 in the first step
    t0 = np.zeros(n, f32)
    hi = np.full(n, 4.0, f32)
    out, lower = np.empty(n, f32), np.empty(n, f32)
    gamma, k0, tol = f32(0.0), f32(1.0), f32(1e-5)
    torus_march(t0, b, alpha, beta, gamma, k0, hi, tol, 5, 0, out, lower)
    with np.errstate(all="ignore"):
        t = _majorant(t0, b, alpha, beta, gamma, k0, 5)
        on_wall = np.abs(_gap_fn(t, b, alpha, beta, gamma, k0)) <= tol
    rim = np.isnan(t)
    t = np.where(rim, t0, t)
    expect = np.where((t < hi) & (on_wall | rim), t, np.inf)
    decided = np.isnan(lower)
    np.testing.assert_array_equal(out[decided], expect[decided])
