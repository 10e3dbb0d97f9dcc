"""Analytic depth camera inside a pipe network (thesis §2.8: a 64×64 colour-coded depth image).

The camera casts one ray per pixel and intersects it with the exact inner wall of the network:
cylinders (straights, mitred legs, a tee's run and branch), cones (reducers) and torus quarters
(smooth corners). It is pure numpy, vectorised over all rays, and replaces ``mujoco.mj_multiRay``
against rings of boxes (2–13 ms per frame) — see ``benchmarks/bench_camera.py``.

Conventions
-----------
* **Depth is the distance along each ray** (the range, in metres), not the z-depth. This is what
  ``mj_multiRay`` returns for unit direction vectors. Pixels whose ray meets no wall within
  ``far`` — or that leave the network through an open (unconnected) port first — read ``far``.
  Hits closer than ``near`` read ``near``.
* Pinhole model, square pixels, vertical field of view ``fovy_deg`` (90° by default: in a pipe of
  0.09 m bore the camera then sees the wall around it and openings of tees and bends a few
  diameters ahead, while the central rays still look down the pipe to ``far``). Row 0 is the top
  of the image (towards ``up``), column 0 the left (``forward × up`` points right).

How the first hit is found
--------------------------
Every wall surface is clipped to its own element (by the element's port planes, the mitre plane,
and a tee's bore-minus-bore rules). A ray starts in free space, so the first crossing of any
clipped surface is the first hit; only the *exit* root of a cylinder/cone can be that crossing
(a ray cannot enter a bore through its wall from free space), which leaves one root per
cylinder. For the torus all real roots of the quartic are found in closed form (Ferrari with the
largest resolvent root, then one Newton step) and the smallest inside the corner's wedge wins.

Work is kept small in two stages: (1) all rays against the element holding the camera; the rays
that leave it through a connected port before hitting its wall go on to (2) the surfaces of the
elements near the camera (precomputed per element: elements whose bounding spheres come within
``far`` of its own; at render time those within ``far`` of the camera), batched over elements.
Open ports of those elements are discs that end a ray at ``far``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piratenav.pipes.elements import Element
from piratenav.pipes.network import PipeNetwork

__all__ = ["CameraConfig", "DepthCamera", "colorize", "NEAR_COLOUR", "FAR_COLOUR"]

#: Colour of the nearest depth (yellow) and of ``far`` (blue), thesis §2.8.
NEAR_COLOUR = (255, 255, 0)
FAR_COLOUR = (0, 0, 255)

_BIG = 1e30  # stands in for "no exclusion" / "no plane" (finite, so products stay finite)


@dataclass(frozen=True)
class CameraConfig:
    """Image size, field of view (degrees, vertical), clipping range (m) and depth noise (m)."""

    width: int = 64
    height: int = 64
    fovy_deg: float = 90.0
    near: float = 0.005
    far: float = 1.0
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise ValueError("image width and height must be positive")
        if not 0.0 < self.fovy_deg < 180.0:
            raise ValueError("fovy_deg must lie in (0, 180)")
        if not 0.0 <= self.near < self.far:
            raise ValueError("need 0 <= near < far")
        if self.noise_std < 0.0:
            raise ValueError("noise_std must be >= 0")

    def ray_directions(self) -> np.ndarray:
        """Unit ray directions in the camera frame (x right, y up, z forward), shape (3, H·W),
        row-major over the image (row 0 = top)."""
        ty = np.tan(np.radians(self.fovy_deg) / 2.0)
        tx = ty * self.width / self.height
        x = (2.0 * (np.arange(self.width) + 0.5) / self.width - 1.0) * tx
        y = (1.0 - 2.0 * (np.arange(self.height) + 0.5) / self.height) * ty
        xx, yy = np.meshgrid(x, y)
        d = np.stack([xx.ravel(), yy.ravel(), np.ones(xx.size)])
        return d / np.linalg.norm(d, axis=0)


def camera_basis(forward: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Columns right, up, forward (orthonormal; ``up`` is made perpendicular to ``forward``)."""
    f = np.asarray(forward, dtype=float)
    f = f / np.linalg.norm(f)
    u = np.asarray(up, dtype=float)
    u = u - np.dot(u, f) * f
    nu = np.linalg.norm(u)
    if nu < 1e-9:
        raise ValueError("up must not be parallel to forward")
    u = u / nu
    return np.column_stack([np.cross(f, u), u, f])


def colorize(depth: np.ndarray, near: float, far: float) -> np.ndarray:
    """Colour-code a depth image (thesis §2.8): ``near`` yellow (255,255,0) → ``far`` blue (0,0,255),
    linear in depth. Returns uint8 of shape (H, W, 3)."""
    s = np.clip((np.asarray(depth, dtype=np.float32) - near) / (far - near), 0.0, 1.0)
    lo = np.asarray(NEAR_COLOUR, dtype=np.float32)
    hi = np.asarray(FAR_COLOUR, dtype=np.float32)
    rgb = lo + s[..., None] * (hi - lo)
    return np.rint(rgb).astype(np.uint8)


# ---- surface tables ------------------------------------------------------------------------


@dataclass
class _Cone:
    """A cylinder (k = 0) or cone wall: radius r0 + k·s at axial coordinate s = (x - c)·a.

    Valid where x·n1 <= o1 and x·n2 <= o2, and not (inside the bore of axis (ce, ae), radius re,
    with (x - ce)·ae > se)."""

    element: int
    c: np.ndarray
    a: np.ndarray
    r0: float
    k: float
    n1: np.ndarray
    o1: float
    n2: np.ndarray
    o2: float
    ce: np.ndarray
    ae: np.ndarray
    re: float = 0.0
    se: float = _BIG


@dataclass
class _Torus:
    """A quarter torus: centre c, axis ez, centreline radius R, tube radius r; valid where
    x·n1 <= o1 and x·n2 <= o2 (the corner's port half-spaces)."""

    element: int
    c: np.ndarray
    ez: np.ndarray
    R: float
    r: float
    n1: np.ndarray
    o1: float
    n2: np.ndarray
    o2: float


def _port_plane(element: Element, k: int) -> tuple[np.ndarray, float]:
    p = element.ports[k]
    return p.dir, float(np.dot(p.dir, p.pos))


def _element_surfaces(e: Element) -> tuple[list[_Cone], list[_Torus]]:
    p = [port.pos for port in e.ports]
    d = [port.dir for port in e.ports]
    zero = np.zeros(3)
    if e.kind in ("straight", "reducer"):
        length = float(np.linalg.norm(p[1] - p[0]))
        r0, r1 = e.ports[0].diameter / 2.0, e.ports[1].diameter / 2.0
        n1, o1 = _port_plane(e, 0)
        n2, o2 = _port_plane(e, 1)
        return [_Cone(e.index, p[0], d[1], r0, (r1 - r0) / length, n1, o1, n2, o2, zero, zero)], []
    if e.kind == "tee":
        r = e.ports[0].diameter / 2.0
        centre = (p[0] + p[1]) / 2.0
        run, branch = d[1], d[2]
        n1, o1 = _port_plane(e, 0)
        n2, o2 = _port_plane(e, 1)
        n3, o3 = _port_plane(e, 2)
        run_wall = _Cone(e.index, p[0], run, r, 0.0, n1, o1, n2, o2,
                         centre, branch, r, 0.0)           # open where the branch's bore is
        branch_wall = _Cone(e.index, centre, branch, r, 0.0,
                            -branch, -float(np.dot(branch, centre)), n3, o3,
                            centre, run, r, -_BIG)         # open inside the run's bore
        return [run_wall, branch_wall], []
    # corner
    r = e.ports[0].diameter / 2.0
    radius = e.bend_radius
    t_in, t_out = -d[0], d[1]
    n1, o1 = _port_plane(e, 0)
    n2, o2 = _port_plane(e, 1)
    if e.sharp:
        vertex = p[0] + radius * t_in
        m = (t_in + t_out) / np.sqrt(2.0)                  # mitre plane normal, leg 1's side
        om = float(np.dot(m, vertex))
        leg0 = _Cone(e.index, p[0], t_in, r, 0.0, n1, o1, m, om, zero, zero)
        leg1 = _Cone(e.index, vertex, t_out, r, 0.0, -m, -om, n2, o2, zero, zero)
        return [leg0, leg1], []
    centre = p[0] + radius * t_out
    ez = np.cross(t_in, t_out)
    return [], [_Torus(e.index, centre, ez, radius, r, n1, o1, n2, o2)]


class _ConeTable:
    def __init__(self, cones: list[_Cone]) -> None:
        self.n = len(cones)
        v = lambda name: np.array([getattr(c, name) for c in cones], dtype=float).reshape(self.n, 3)
        s = lambda name: np.array([getattr(c, name) for c in cones], dtype=float).reshape(self.n)
        self.element = np.array([c.element for c in cones], dtype=np.int64)
        self.c, self.a, self.ce, self.ae = v("c"), v("a"), v("ce"), v("ae")
        self.n1, self.n2 = v("n1"), v("n2")
        self.r0, self.k, self.o1, self.o2 = s("r0"), s("k"), s("o1"), s("o2")
        self.re, self.se = s("re"), s("se")
        self.has_excl = self.re > 0.0


class _TorusTable:
    def __init__(self, tori: list[_Torus]) -> None:
        self.n = len(tori)
        v = lambda name: np.array([getattr(t, name) for t in tori], dtype=float).reshape(self.n, 3)
        s = lambda name: np.array([getattr(t, name) for t in tori], dtype=float).reshape(self.n)
        self.element = np.array([t.element for t in tori], dtype=np.int64)
        self.c, self.ez, self.n1, self.n2 = v("c"), v("ez"), v("n1"), v("n2")
        self.R, self.r, self.o1, self.o2 = s("R"), s("r"), s("o1"), s("o2")


# ---- intersections (all vectorised over rays; K surfaces × M rays) -----------------------------


def _cones_first_hit(tab: _ConeTable, rows: np.ndarray, o: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Smallest valid exit root over cone/cylinder rows ``rows`` for rays o + t·dirs[:, j]."""
    c, a = tab.c[rows], tab.a[rows]
    k, r0 = tab.k[rows], tab.r0[rows]
    w = o - c
    wa = np.einsum("ij,ij->i", w, a)
    rs = r0 + k * wa                                   # radius at the camera's axial coordinate
    cc = np.einsum("ij,ij->i", w, w) - wa * wa - rs * rs
    kk = 1.0 + k * k
    s1 = tab.o1[rows] - tab.n1[rows] @ o
    s2 = tab.o2[rows] - tab.n2[rows] @ o
    excl = tab.has_excl[rows]
    nk = len(rows)
    vecs = [w, a, tab.n1[rows], tab.n2[rows]]
    if excl.any():
        we = o - tab.ce[rows]
        vecs += [tab.ae[rows], 2.0 * we]
    prod = (np.vstack(vecs) @ dirs).reshape(len(vecs), nk, -1)
    dw, da, dn1, dn2 = prod[0], prod[1], prod[2], prod[3]
    qa = 1.0 - kk[:, None] * (da * da)
    qb = dw - da * (wa + k * rs)[:, None]
    disc = qb * qb - qa * cc[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (np.sqrt(disc) - qb) / qa
        ok = (t > 0.0) & (t * dn1 <= s1[:, None]) & (t * dn2 <= s2[:, None])
        if excl.any():
            ae, we = tab.ae[rows], o - tab.ce[rows]
            dae, dwe2 = prod[4], prod[5]
            e = np.einsum("ij,ij->i", we, ae)[:, None] + t * dae
            q = t * (t + dwe2) + np.einsum("ij,ij->i", we, we)[:, None] - e * e
            inside = (q < (tab.re[rows] ** 2)[:, None]) & (e > tab.se[rows][:, None])
            ok &= ~inside
    t = np.where(ok, t, np.inf)
    return t[0] if nk == 1 else t.min(axis=0)


def _cbrt_sum(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.cbrt(x) + np.cbrt(y)


def _tori_first_hit(tab: _TorusTable, rows: np.ndarray, o: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Smallest root of the torus quartic inside the corner's wedge, t > 0, over ``rows``."""
    R, r = tab.R[rows], tab.r[rows]
    w = (o - tab.c[rows]) / R[:, None]                 # camera in units of R, torus at origin
    nk = len(rows)
    s1 = tab.o1[rows] - tab.n1[rows] @ o
    s2 = tab.o2[rows] - tab.n2[rows] @ o
    prod = (np.vstack([w, tab.ez[rows], tab.n1[rows], tab.n2[rows]]) @ dirs).reshape(4, nk, -1)
    b, dz, dn1, dn2 = prod[0], prod[1], prod[2], prod[3]
    ww = np.einsum("ij,ij->i", w, w)[:, None]
    oz = np.einsum("ij,ij->i", w, tab.ez[rows])[:, None]
    rr = ((r / R) ** 2)[:, None]
    # y = t/R + b; |x|² = y² + e; F(y) = y⁴ + P y² + Q y + S
    e = ww - b * b
    h = e + (1.0 - rr)
    g = oz - b * dz
    dz2 = dz * dz
    P = 2.0 * e + 4.0 * dz2 - 2.0 - 2.0 * rr
    Q = 8.0 * g * dz
    S = h * h - 4.0 * (e - g * g)
    # Ferrari: (y² + λ)² = (2λ − P) y² − Q y + λ² − S, λ the largest root of
    # λ³ − (P/2) λ² − S λ + (4PS − Q²)/8 = 0.
    P2 = P * P
    p = -S - P2 / 12.0
    q = P * (S / 3.0 - P2 / 108.0) - Q * Q / 8.0
    with np.errstate(invalid="ignore", divide="ignore"):
        delta = 0.25 * q * q + p * p * p / 27.0
        sd = np.sqrt(np.maximum(delta, 0.0))
        z1 = _cbrt_sum(-0.5 * q + sd, -0.5 * q - sd)
        mp = np.sqrt(np.maximum(-p / 3.0, 0.0))
        cos3 = np.clip(-0.5 * q / np.maximum(mp * mp * mp, 1e-300), -1.0, 1.0)
        z2 = 2.0 * mp * np.cos(np.arccos(cos3.astype(np.float32)) / np.float32(3.0))
        lam = np.where(delta > 0.0, z1, z2) + P / 6.0
        # one Newton step on the resolvent (the trig branch was evaluated in float32)
        hp = 0.5 * P
        f = ((lam - hp) * lam - S) * lam + (0.5 * P * S - 0.125 * Q * Q)
        fp = (3.0 * lam - P) * lam - S
        step = f / fp
        lam = np.where(np.abs(step) < 1e-2 * (1.0 + np.abs(lam)), lam - step, lam)
        m2 = np.maximum(2.0 * lam - P, 0.0)
        m = np.sqrt(m2)
        n = np.copysign(np.sqrt(np.maximum(lam * lam - S, 0.0)), -Q)
        # y² − m y + (λ − n) = 0 and y² + m y + (λ + n) = 0
        r1 = np.sqrt(m2 - 4.0 * (lam - n))
        r2 = np.sqrt(m2 - 4.0 * (lam + n))
        # crossings of the wedge planes (in units of R): valid t range (lo, hi)
        t1 = (s1 / R)[:, None] / dn1
        t2 = (s2 / R)[:, None] / dn2
        hi = np.minimum(np.where(dn1 > 0.0, t1, np.inf), np.where(dn2 > 0.0, t2, np.inf))
        lo = np.maximum(np.maximum(np.where(dn1 < 0.0, t1, 0.0), np.where(dn2 < 0.0, t2, 0.0)), 0.0)
        lo_y = lo + b
        best = np.full_like(b, np.inf)
        for y in (0.5 * (m - r1), 0.5 * (m + r1), 0.5 * (-m - r2), 0.5 * (-m + r2)):
            best = np.minimum(best, np.where(y > lo_y, y, np.inf))
        # one Newton step on the quartic, small steps only (near-tangent rays keep their root)
        y = best
        y2 = y * y
        fq = (y2 + P) * y2 + Q * y + S
        fqp = (4.0 * y2 + 2.0 * P) * y + Q
        step = fq / fqp
        y = np.where(np.abs(step) < 1e-3, y - step, y)
        t = (y - b) * R[:, None]
        t = np.where((y < hi + b) & (t > 0.0), t, np.inf)
    return t[0] if nk == 1 else t.min(axis=0)


# ---- the camera --------------------------------------------------------------------------------


class DepthCamera:
    """Depth images of the inner wall of ``network`` (see the module docstring)."""

    def __init__(self, network: PipeNetwork, config: CameraConfig | None = None,
                 rng: np.random.Generator | int | None = None) -> None:
        self.network = network
        self.config = config or CameraConfig()
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._dirs_cam = self.config.ray_directions()
        cones: list[_Cone] = []
        tori: list[_Torus] = []
        n_el = len(network.elements)
        self._cone_rows: list[np.ndarray] = []
        self._torus_rows: list[np.ndarray] = []
        for e in network.elements:
            cs, ts = _element_surfaces(e)
            self._cone_rows.append(np.arange(len(cones), len(cones) + len(cs)))
            self._torus_rows.append(np.arange(len(tori), len(tori) + len(ts)))
            cones += cs
            tori += ts
        self._cones = _ConeTable(cones)
        self._tori = _TorusTable(tori)
        # ports: planes, partners, and the open ones as discs
        self._port_n = [np.array([p.dir for p in e.ports]) for e in network.elements]
        self._port_off = [np.array([np.dot(p.dir, p.pos) for p in e.ports]) for e in network.elements]
        self._partner = [np.array([network.partner.get((e.index, k), (-1, -1))[0]
                                   for k in range(len(e.ports))]) for e in network.elements]
        open_ports = [(i, k) for i, k in network.open_ports]
        self._disc_element = np.array([i for i, _ in open_ports], dtype=np.int64)
        self._disc_c = np.array([network.port(ref).pos for ref in open_ports]).reshape(-1, 3)
        self._disc_n = np.array([network.port(ref).dir for ref in open_ports]).reshape(-1, 3)
        self._disc_r2 = np.array([(network.port(ref).diameter / 2.0) ** 2 for ref in open_ports])
        # bounding spheres and neighbourhoods (elements that can be seen from inside element i)
        centres, radii = [], []
        for e in network.elements:
            pts = np.vstack([c.points for c in e.centreline(0.01)])
            mid = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
            centres.append(mid)
            radii.append(float(np.max(np.linalg.norm(pts - mid, axis=1))) + e.max_diameter / 2.0)
        self._centre = np.array(centres)
        self._radius = np.array(radii)
        far = self.config.far
        gap = (np.linalg.norm(self._centre[:, None] - self._centre[None], axis=2)
               - self._radius[:, None] - self._radius[None])
        self.neighbourhoods: list[np.ndarray] = [
            np.array([j for j in range(n_el) if j != i and gap[i, j] < far], dtype=np.int64)
            for i in range(n_el)
        ]
        self._has_cone = np.array([len(r) > 0 for r in self._cone_rows])

    # ---- helpers ---------------------------------------------------------------------------
    def containing_element(self, position: np.ndarray) -> int:
        """The element whose region holds ``position``: nearest centreline, corrected across ports."""
        o = np.asarray(position, dtype=float)
        i = self.network.locate(o).element
        for _ in range(len(self.network.elements)):
            excess = self._port_n[i] @ o - self._port_off[i]
            k = int(np.argmax(excess))
            if excess[k] <= 1e-9 or self._partner[i][k] < 0:
                break
            i = int(self._partner[i][k])
        return i

    def world_directions(self, forward: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Unit ray directions in the world frame, shape (3, H·W)."""
        return camera_basis(forward, up) @ self._dirs_cam

    # ---- rendering -------------------------------------------------------------------------
    def depth_along_rays(self, position: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """Distance to the first wall along each unit ray ``dirs[:, j]`` from ``position``;
        ``inf`` where none lies within ``far`` (or the ray leaves through an open port)."""
        o = np.asarray(position, dtype=float)
        far = self.config.far
        i0 = self.containing_element(o)
        # stage 1: the element holding the camera
        cr, tr = self._cone_rows[i0], self._torus_rows[i0]
        if len(cr):
            t_hit = _cones_first_hit(self._cones, cr, o, dirs)
        else:
            t_hit = _tori_first_hit(self._tori, tr, o, dirs)
        pn = self._port_n[i0]
        dn = pn @ dirs
        with np.errstate(divide="ignore", invalid="ignore"):
            tp = (self._port_off[i0] - pn @ o)[:, None] / dn
        tp = np.where(dn > 0.0, tp, np.inf)
        port = np.argmin(tp, axis=0)
        t_port = np.take_along_axis(tp, port[None], axis=0)[0]
        depth = np.where(t_hit <= t_port, t_hit, np.inf)
        go_on = (t_hit > t_port) & (t_port < far) & (self._partner[i0][port] >= 0)
        idx = np.flatnonzero(go_on)
        if idx.size:
            depth[idx] = self._beyond(i0, o, dirs[:, idx])
        return np.where(depth <= far, depth, np.inf)

    def _beyond(self, i0: int, o: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """Stage 2: rays that left element ``i0`` through a connected port."""
        far = self.config.far
        cand = self.neighbourhoods[i0]
        cand = cand[np.linalg.norm(self._centre[cand] - o, axis=1) - self._radius[cand] < far]
        best = np.full(dirs.shape[1], np.inf)
        if cand.size == 0:
            return best
        cone_rows = np.concatenate([self._cone_rows[j] for j in cand])
        torus_rows = np.concatenate([self._torus_rows[j] for j in cand])
        if cone_rows.size:
            best = np.minimum(best, _cones_first_hit(self._cones, cone_rows, o, dirs))
        if torus_rows.size:
            best = np.minimum(best, _tori_first_hit(self._tori, torus_rows, o, dirs))
        discs = np.flatnonzero(np.isin(self._disc_element, cand))
        if discs.size:
            c, n = self._disc_c[discs], self._disc_n[discs]
            dn = n @ dirs
            with np.errstate(divide="ignore", invalid="ignore"):
                t = ((np.einsum("ij,ij->i", n, c) - n @ o)[:, None]) / dn
                x = (o - c)[:, :, None] + t[:, None, :] * dirs[None]
                inside = np.einsum("kjm,kjm->km", x, x) <= self._disc_r2[discs][:, None]
            t_open = np.where((dn > 0.0) & (t > 0.0) & inside, t, np.inf).min(axis=0)
            best = np.where(best < t_open, best, np.inf)
        return best

    def render(self, position: np.ndarray, forward: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Depth image (H, W) float32 in metres along each ray, ``far`` where nothing is hit."""
        cfg = self.config
        depth = self.depth_along_rays(position, self.world_directions(forward, up))
        depth = np.minimum(depth, cfg.far)
        if cfg.noise_std > 0.0:
            depth = depth + self.rng.normal(0.0, cfg.noise_std, depth.shape)
        depth = np.clip(depth, cfg.near, cfg.far)
        return depth.astype(np.float32).reshape(cfg.height, cfg.width)

    def render_rgb(self, position: np.ndarray, forward: np.ndarray, up: np.ndarray) -> np.ndarray:
        """The colour-coded observation of §2.8, uint8 (H, W, 3)."""
        return colorize(self.render(position, forward, up), self.config.near, self.config.far)
