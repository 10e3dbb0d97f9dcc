"""Analytic depth camera inside a pipe network (thesis §2.8: a 64×64 colour-coded depth image).

The camera casts one ray per pixel and intersects it with the exact inner wall of the network:
cylinders (straights, mitred legs, a tee's run and branch), cones (reducers) and torus quarters
(smooth corners). It is pure numpy, vectorised over all rays, and stands in for
``mujoco.mj_multiRay`` against the rings of boxes (2–13 ms a frame); see
``benchmarks/bench_camera.py`` for the figures.

Conventions
-----------
* **Depth is the distance along each ray** (the range, metres), not the z-depth: what
  ``mj_multiRay`` returns for unit direction vectors. A pixel whose ray meets no wall within
  ``far`` — or leaves the network through an open (unconnected) port first — reads ``far``; a
  hit closer than ``near`` reads ``near``. ``noise_std`` adds Gaussian noise (metres) before that
  clipping.
* Pinhole, square pixels, vertical field of view ``fovy_deg``, 90° by default: in a pipe of
  0.1 m bore the camera then sees the wall around it and the openings of tees and bends ahead,
  while the central rays still look down the pipe to ``far``. (The robot model's MuJoCo camera
  uses the same 90°.) Row 0 is the top of the image (towards ``up``), column 0 its left;
  ``forward × up`` points right. ``up`` need only not be parallel to ``forward``.

How the first hit is found
--------------------------
Each wall is clipped to its element: by the element's port planes, a mitred corner's mitre
plane, and for a tee "run minus the branch's bore" and "branch minus the run's bore". A ray
starts in free space, so the first crossing of any clipped wall is its hit, and of a cylinder or
cone only the exit root can be that crossing (free space never touches a wall's outside). For a
torus all real roots of its quartic are found in closed form (Ferrari, largest resolvent root)
and polished by a Newton step; the smallest in the corner's wedge counts.

Collinear chains of straights are merged into one cylinder ("segment"). A frame is two stages:
(1) all rays against the segment holding the camera (``PipeNetwork.locate``, corrected across
port planes), and the crossing of its port planes; (2) the rays that leave it through a
connected port before hitting its wall, against the walls of the segments reachable beyond that
port (precomputed per segment and port: reachable without passing back, within ``far`` of the
segment; at render time only those within ``far`` of the camera), batched. Open ports of those
segments are discs that end a ray at ``far``. A ray cannot re-enter the segment it left: every
element lies inside the half-spaces of its own port planes.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from piratenav.pipes.elements import Element
from piratenav.pipes.network import PipeNetwork

__all__ = ["CameraConfig", "DepthCamera", "camera_basis", "colorize", "NEAR_COLOUR", "FAR_COLOUR"]

#: Colour of depth ``near`` (yellow) and of ``far`` (blue), thesis §2.8.
NEAR_COLOUR = (255, 255, 0)
FAR_COLOUR = (0, 0, 255)

_NO_PLANE = 1e30       # offset of a plane that never clips (x·0 <= 1e30)
_PORT_EPS = 1e-9       # a camera this far beyond a port plane belongs to the next segment


@dataclass(frozen=True)
class CameraConfig:
    """Image size, vertical field of view (degrees), clipping range (m), depth noise (m)."""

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
        row-major over the image (row 0 = top), through the pixel centres."""
        ty = np.tan(np.radians(self.fovy_deg) / 2.0)
        tx = ty * self.width / self.height
        x = (2.0 * (np.arange(self.width) + 0.5) / self.width - 1.0) * tx
        y = (1.0 - 2.0 * (np.arange(self.height) + 0.5) / self.height) * ty
        xx, yy = np.meshgrid(x, y)
        d = np.stack([xx.ravel(), yy.ravel(), np.ones(xx.size)])
        return d / np.linalg.norm(d, axis=0)


def camera_basis(forward: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Columns right, up, forward (orthonormal; ``up`` is made perpendicular to ``forward``)."""
    fx, fy, fz = (float(v) for v in forward)
    n = (fx * fx + fy * fy + fz * fz) ** 0.5
    fx, fy, fz = fx / n, fy / n, fz / n
    ux, uy, uz = (float(v) for v in up)
    k = ux * fx + uy * fy + uz * fz
    ux, uy, uz = ux - k * fx, uy - k * fy, uz - k * fz
    n = (ux * ux + uy * uy + uz * uz) ** 0.5
    if n < 1e-9:
        raise ValueError("up must not be parallel to forward")
    ux, uy, uz = ux / n, uy / n, uz / n
    return np.array([[fy * uz - fz * uy, ux, fx],
                     [fz * ux - fx * uz, uy, fy],
                     [fx * uy - fy * ux, uz, fz]])


def colorize(depth: np.ndarray, near: float, far: float) -> np.ndarray:
    """Colour-code a depth image (thesis §2.8): ``near`` yellow (255, 255, 0) to ``far`` blue
    (0, 0, 255), linear in depth (clipped to the range). Returns uint8 of shape (H, W, 3)."""
    s = np.clip((np.asarray(depth, dtype=np.float32) - near) / (far - near), 0.0, 1.0)
    out = np.empty(s.shape + (3,), dtype=np.uint8)
    yellow = np.rint(255.0 * (1.0 - s)).astype(np.uint8)
    out[..., 0] = yellow
    out[..., 1] = yellow
    out[..., 2] = 255 - yellow
    return out


# ---- walls -----------------------------------------------------------------------------------


@dataclass
class _Cone:
    """A cylinder (k = 0) or cone: radius r0 + k·s at axial coordinate s = (x − c)·a. Valid where
    x·n <= off for each plane, and not (inside the bore of radius re about the axis (ce, ae) with
    (x − ce)·ae > se). ``port_planes`` marks planes that are port planes of its segment."""

    c: np.ndarray
    a: np.ndarray
    r0: float
    k: float
    planes: list[tuple[np.ndarray, float, bool]]
    ce: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ae: np.ndarray = field(default_factory=lambda: np.zeros(3))
    re: float = 0.0
    se: float = 0.0


@dataclass
class _Torus:
    """A quarter torus: centre c, axis ez, centreline radius R, tube radius r, clipped to the
    corner's port half-spaces (its wedge)."""

    c: np.ndarray
    ez: np.ndarray
    R: float
    r: float
    planes: list[tuple[np.ndarray, float, bool]]


def _plane(pos: np.ndarray, normal: np.ndarray, port: bool) -> tuple[np.ndarray, float, bool]:
    return np.asarray(normal, dtype=float), float(np.dot(normal, pos)), port


def _element_walls(e: Element) -> tuple[list[_Cone], list[_Torus]]:
    p = [port.pos for port in e.ports]
    d = [port.dir for port in e.ports]
    ports = [_plane(p[k], d[k], True) for k in range(len(p))]
    if e.kind in ("straight", "reducer"):
        length = float(np.linalg.norm(p[1] - p[0]))
        r0, r1 = e.ports[0].diameter / 2.0, e.ports[1].diameter / 2.0
        return [_Cone(p[0], d[1], r0, (r1 - r0) / length, ports[:2])], []
    r = e.ports[0].diameter / 2.0
    if e.kind == "tee":
        centre = (p[0] + p[1]) / 2.0
        run, branch = d[1], d[2]
        run_wall = _Cone(p[0], run, r, 0.0, ports[:2], centre, branch, r, 0.0)
        base = _plane(centre, -branch, False)
        branch_wall = _Cone(centre, branch, r, 0.0, [base, ports[2]], centre, run, r, -_NO_PLANE)
        return [run_wall, branch_wall], []
    radius = e.bend_radius
    t_in, t_out = -d[0], d[1]
    if e.sharp:
        vertex = p[0] + radius * t_in
        m = (t_in + t_out) / np.sqrt(2.0)               # mitre plane normal, towards leg 1
        return [_Cone(p[0], t_in, r, 0.0, [ports[0], _plane(vertex, m, False)]),
                _Cone(vertex, t_out, r, 0.0, [ports[1], _plane(vertex, -m, False)])], []
    centre = p[0] + radius * t_out
    return [], [_Torus(centre, np.cross(t_in, t_out), radius, r, ports[:2])]


class _ConeGroup:
    """Cones batched for one stage: static arrays, planes to check, exclusion bores."""

    def __init__(self, cones: list[_Cone], skip_port_planes: bool) -> None:
        self.n = len(cones)
        self.c = np.array([c.c for c in cones], dtype=float).reshape(-1, 3)
        self.a = np.array([c.a for c in cones], dtype=float).reshape(-1, 3)
        self.k = np.array([c.k for c in cones], dtype=float)
        self.r0 = np.array([c.r0 for c in cones], dtype=float)
        self.kk = (1.0 + self.k * self.k).astype(np.float32)[:, None]
        self.ca = np.einsum("ij,ij->i", self.c, self.a)
        self.cc = np.einsum("ij,ij->i", self.c, self.c)
        kept = [[pl for pl in c.planes if not (skip_port_planes and pl[2])] for c in cones]
        nplanes = max((len(k) for k in kept), default=0)
        self.pn = np.zeros((nplanes, self.n, 3))
        self.po = np.full((nplanes, self.n), _NO_PLANE)
        for i, planes in enumerate(kept):
            for j, (nrm, off, _) in enumerate(planes):
                self.pn[j, i] = nrm
                self.po[j, i] = off
        self.excl = any(c.re > 0.0 for c in cones)
        if self.excl:
            self.ce = np.array([c.ce for c in cones], dtype=float)
            self.ae = np.array([c.ae for c in cones], dtype=float)
            self.re2 = np.array([c.re ** 2 for c in cones], dtype=np.float32)[:, None]
            self.se = np.array([c.se if c.re > 0.0 else _NO_PLANE for c in cones],
                               dtype=np.float32)[:, None]
        # rows of the direction products: w (per frame), a, planes, [ae, 2·we (per frame)]
        self.static = np.vstack([self.a] + [self.pn[j] for j in range(nplanes)]
                                + ([self.ae] if self.excl else []))


class _TorusGroup:
    def __init__(self, tori: list[_Torus], skip_port_planes: bool) -> None:
        self.n = len(tori)
        self.c = np.array([t.c for t in tori], dtype=float).reshape(-1, 3)
        self.ez = np.array([t.ez for t in tori], dtype=float).reshape(-1, 3)
        self.R = np.array([t.R for t in tori], dtype=float)
        self.rr = np.array([(t.r / t.R) ** 2 for t in tori], dtype=float)
        self.wedge = not skip_port_planes
        if self.wedge:
            self.pn = np.array([[pl[0] for pl in t.planes] for t in tori]).reshape(-1, 2, 3)
            self.po = np.array([[pl[1] for pl in t.planes] for t in tori]).reshape(-1, 2)
        rows = [self.ez] + ([self.pn[:, 0], self.pn[:, 1]] if self.wedge else [])
        self.static = np.vstack(rows)


_F32 = np.float32


def _cone_hits(g: _ConeGroup, o: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Smallest valid exit root over the group's cones for rays o + t·dirs[:, j] (float32)."""
    nk = g.n
    w = o - g.c
    wa = o @ g.a.T - g.ca
    rs = g.r0 + g.k * wa
    cc = ((o @ o - 2.0 * (g.c @ o) + g.cc) - wa * wa - rs * rs).astype(_F32)[:, None]
    rows = [w, g.static]
    if g.excl:
        we = o - g.ce
        rows.append(2.0 * we)
    prod = np.vstack(rows).astype(_F32) @ dirs
    dw, da = prod[:nk], prod[nk:2 * nk]
    qa = 1.0 - g.kk * (da * da)
    qb = dw - da * (wa + g.k * rs).astype(_F32)[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (np.sqrt(qb * qb - qa * cc) - qb) / qa
        ok = t > 0.0
        npl = g.pn.shape[0]
        for j in range(npl):
            dn = prod[(2 + j) * nk:(3 + j) * nk]
            ok &= t * dn <= (g.po[j] - g.pn[j] @ o).astype(_F32)[:, None]
        if g.excl:
            base = (2 + npl) * nk
            dae, dwe2 = prod[base:base + nk], prod[base + nk:base + 2 * nk]
            e = np.einsum("ij,ij->i", we, g.ae).astype(_F32)[:, None] + t * dae
            q = t * (t + dwe2) + np.einsum("ij,ij->i", we, we).astype(_F32)[:, None] - e * e
            ok &= ~((q < g.re2) & (e > g.se))
    t[~ok] = np.inf
    return t[0] if nk == 1 else t.min(axis=0)


#: Majorant iterations on every ray; rays not yet on the wall get up to TORUS_EXTRA_ROUNDS
#: more rounds of as many iterations on their own, and the closed form if still undecided.
TORUS_ITERATIONS = 4
TORUS_EXTRA_ROUNDS = 2
#: A ray whose iterate lies this close to a torus wall (metres) has hit it.
TORUS_TOLERANCE = 1e-5


def _majorant(t: np.ndarray, b: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
              gamma: np.ndarray, k0: np.ndarray, n: int) -> np.ndarray:
    """``n`` majorant steps towards the first root of G (see :func:`_torus_hits`)."""
    for _ in range(n):
        v = alpha * t + beta
        rho = np.sqrt((v + beta) * t + gamma)
        rp = v / rho
        bk = b - rp
        t = np.sqrt(bk * bk - (k0 + 2.0 * (rp * t - rho))) - bk
    return t


def _gap_fn(t: np.ndarray, b: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
            gamma: np.ndarray, k0: np.ndarray) -> np.ndarray:
    """G(τ) ≈ −2 (r/R) × (distance to the wall, units of R) near the wall."""
    return t * (t + 2.0 * b) + k0 - 2.0 * np.sqrt(((alpha * t + beta) + beta) * t + gamma)


def _quartic_first_root(b: np.ndarray, dz: np.ndarray, ww: np.ndarray, oz: np.ndarray,
                        rr: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """Smallest real root τ > lo of the torus quartic (float64, closed form + Newton step).

    Units of R about the torus centre, the ray x = w + τ·d with b = w·d, dz = d·ez, ww = |w|²,
    oz = w·ez, rr = (r/R)²; inf where there is none."""
    # y = τ + b: |x|² = y² + e, and the quartic is y⁴ + P y² + Q y + S = 0
    b2 = b * b
    e = ww - b2
    gz = oz - b * dz
    h = e + (1.0 - rr)
    P = 2.0 * (2.0 * (dz * dz) - b2) + (2.0 * ww - 2.0 - 2.0 * rr)
    Q = 8.0 * (gz * dz)
    S = h * h - 4.0 * (e - gz * gz)
    # Ferrari: (y² + λ)² = (2λ − P) y² − Q y + λ² − S is a perfect square for λ the largest root
    # of λ³ − (P/2) λ² − S λ + (PS/2 − Q²/8) = 0; depressed with λ = z + P/6: z³ + p z + q = 0.
    P2 = P * P
    mp3 = S / 3.0 + P2 / 36.0                                   # −p/3
    Q2 = Q * Q
    hq = P * (P2 / 216.0 - S / 6.0) + Q2 / 16.0                 # −q/2
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        delta = hq * hq - mp3 * mp3 * mp3
        sd = np.sqrt(np.maximum(delta, 0.0))
        z1 = np.cbrt(hq + sd) + np.cbrt(hq - sd)
        sm = np.sqrt(np.maximum(mp3, 0.0))
        z2 = (2.0 * sm) * np.cos(np.arccos(np.clip(hq / (sm * mp3), -1.0, 1.0)) / 3.0)
        lam = np.where(delta > 0.0, z1, z2) + P / 6.0
        f = ((lam - 0.5 * P) * lam - S) * lam + (0.5 * P * S - 0.125 * Q2)
        fp = (3.0 * lam - P) * lam - S
        step = f / fp
        lam = np.where(np.abs(step) < 1e-2 * (1.0 + np.abs(lam)), lam - step, lam)
        m2 = np.maximum(2.0 * lam - P, 0.0)
        m = np.sqrt(m2)
        n = np.copysign(np.sqrt(np.maximum(lam * lam - S, 0.0)), -Q)
        # y² − m y + (λ − n) = 0 and y² + m y + (λ + n) = 0
        s1 = np.sqrt(m2 - 4.0 * (lam - n))
        s2 = np.sqrt(m2 - 4.0 * (lam + n))
        lo_y = lo + b
        best = np.full_like(b, np.inf)
        for y in (0.5 * (m - s1), 0.5 * (m + s1), 0.5 * (-m - s2), 0.5 * (-m + s2)):
            best = np.minimum(best, np.where(y > lo_y, y, np.inf))
        y = best
        yy = y * y
        step = ((yy + P) * yy + Q * y + S) / ((4.0 * yy + 2.0 * P) * y + Q)
        y = np.where(np.abs(step) < 1e-3, y - step, y)
    return y - b


def _torus_hits(g: _TorusGroup, o: np.ndarray, dirs: np.ndarray,
                hi: np.ndarray | None = None, limit: float = np.inf) -> np.ndarray:
    """First hit of the group's quarter tori with t > 0 for rays o + t·dirs[:, j].

    With ``g.wedge`` the ray counts between its entry into and exit from the corner's wedge
    (port half-spaces), and only if it is inside the tube where it enters; without, the ray
    starts inside the tube at t = 0 and counts up to ``hi`` (metres; the caller's port exit).
    Hits beyond ``limit`` (metres) may be reported as misses.

    Let G(τ) = |x|² + 1 − (r/R)² − 2ρ (ρ = distance to the torus axis; units of R): negative
    inside the tube. ρ(τ) is convex, so replacing it by its tangent at τ_k gives a quadratic
    that bounds G from above; its root beyond τ_k is a lower bound of the first root, and the
    iteration converges to it quadratically, never past it. Rays still off the wall after
    ``TORUS_ITERATIONS`` (grazing ones) get the closed form of the quartic."""
    nk = g.n
    R = g.R[:, None]
    w = (o - g.c) / R
    rows = [w, g.static]
    prod = np.vstack(rows).astype(_F32) @ dirs
    b, dz = prod[:nk], prod[nk:2 * nk]
    ww = np.einsum("ij,ij->i", w, w)
    oz = np.einsum("ij,ij->i", w, g.ez)
    alpha = 1.0 - dz * dz
    beta = b - oz.astype(_F32)[:, None] * dz
    gamma = (ww - oz * oz).astype(_F32)[:, None]
    k0 = (ww + 1.0 - g.rr).astype(_F32)[:, None]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if g.wedge:
            d1, d2 = prod[2 * nk:3 * nk], prod[3 * nk:4 * nk]
            t1 = ((g.po[:, 0] - g.pn[:, 0] @ o) / g.R).astype(_F32)[:, None] / d1
            t2 = ((g.po[:, 1] - g.pn[:, 1] @ o) / g.R).astype(_F32)[:, None] / d2
            hi_t = np.minimum(np.minimum(np.where(d1 > 0.0, t1, np.inf), np.where(d2 > 0.0, t2, np.inf)),
                              _F32(limit / g.R.min()))
            lo = np.maximum(np.maximum(np.where(d1 < 0.0, t1, 0.0), np.where(d2 < 0.0, t2, 0.0)), 0.0)
            lo = np.where(lo < hi_t, lo, np.nan)               # the ray misses the wedge
            t = lo
        else:
            hi_t = (np.minimum(hi, limit) / g.R[0]).astype(_F32)[None, :] if hi is not None else (
                _F32(limit / g.R[0]))
            t = np.zeros_like(b)
        t = _majorant(t, b, alpha, beta, gamma, k0, TORUS_ITERATIONS)
        tol = (2.0 * TORUS_TOLERANCE * np.sqrt(g.rr) / g.R).astype(_F32)[:, None]
        hi_t = np.broadcast_to(hi_t, t.shape)
        on_wall = np.abs(_gap_fn(t, b, alpha, beta, gamma, k0)) <= tol
        open_ = t < hi_t                                       # nan (no entry) compares False
        out = np.where(open_ & on_wall, t, np.inf)
        undecided = open_ & ~on_wall
        if undecided.any():
            # grazing rays: more iterations on them alone, then the closed form for the rest
            kk, jj = np.nonzero(undecided)
            sb, sa, sbt = b[kk, jj], alpha[kk, jj], beta[kk, jj]
            sg, sk, stol, shi = gamma[kk, 0], k0[kk, 0], tol[kk, 0], hi_t[kk, jj]
            st = t[kk, jj]
            for _ in range(TORUS_EXTRA_ROUNDS):
                st = _majorant(st, sb, sa, sbt, sg, sk, TORUS_ITERATIONS)
                done = np.abs(_gap_fn(st, sb, sa, sbt, sg, sk)) <= stol
                out[kk, jj] = np.where(done & (st < shi), st, out[kk, jj])
                keep = ~done & (st < shi)
                if not keep.any():
                    break
                kk, jj, sb, sa, sbt, sg, sk, stol, shi, st = (
                    x[keep] for x in (kk, jj, sb, sa, sbt, sg, sk, stol, shi, st))
            else:
                lower = st.astype(float) - 1e-5                # the iterate is a lower bound
                tau = _quartic_first_root(b[kk, jj].astype(float), dz[kk, jj].astype(float),
                                          ww[kk], oz[kk], g.rr[kk], lower)
                out[kk, jj] = np.where(tau < shi, tau, np.inf)
    t = out * R.astype(_F32)
    return t[0] if nk == 1 else t.min(axis=0)


# ---- segments --------------------------------------------------------------------------------


@dataclass
class _Segment:
    """A chain of collinear straights merged into one cylinder, or one other element."""

    index: int
    elements: list[int]
    port_refs: list[tuple[int, int]]          # (element, port) of its outer ports
    cones: list[_Cone]
    tori: list[_Torus]
    pn: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    po: np.ndarray = field(default_factory=lambda: np.zeros(0))
    partner: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    capsule: tuple[np.ndarray, np.ndarray, float] | None = None   # straights: axis ends, radius
    sphere: tuple[np.ndarray, float] | None = None                # others: centre, radius
    stage1_cones: _ConeGroup | None = None
    stage1_tori: _TorusGroup | None = None
    reach: list[np.ndarray] = field(default_factory=list)         # per port: segments beyond

    def ball(self) -> tuple[np.ndarray, float]:
        """A bounding sphere (centre, radius)."""
        if self.capsule is not None:
            a, b, r = self.capsule
            return (a + b) / 2.0, float(np.linalg.norm(b - a)) / 2.0 + r
        return self.sphere  # type: ignore[return-value]

    def inside(self, x: np.ndarray) -> bool:
        """Whether ``x`` lies in the segment's bore (within its port planes)."""
        if np.any(self.pn @ x > self.po):
            return False
        for c in self.cones:
            if any(float(np.dot(n, x)) > off for n, off, _ in c.planes):
                continue
            w = x - c.c
            s = float(np.dot(w, c.a))
            if float(np.dot(w, w)) - s * s < (c.r0 + c.k * s) ** 2:
                return True
        for t in self.tori:
            w = x - t.c
            z = float(np.dot(w, t.ez))
            rho = (max(float(np.dot(w, w)) - z * z, 0.0)) ** 0.5
            if (rho - t.R) ** 2 + z * z < t.r ** 2:
                return True
        return False


def _chains(net: PipeNetwork) -> list[tuple[list[int], list[tuple[int, int]]]]:
    """Chains of connected straights (elements, the two outer port refs) and single elements."""
    seen: set[int] = set()
    out = []
    for e in net.elements:
        if e.index in seen:
            continue
        if e.kind != "straight":
            seen.add(e.index)
            out.append(([e.index], [(e.index, k) for k in range(len(e.ports))]))
            continue
        ends, chain = [], [e.index]
        seen.add(e.index)
        for first_port in (0, 1):
            cur, port = e.index, first_port
            while True:
                nxt = net.partner.get((cur, port))
                if nxt is None or net.elements[nxt[0]].kind != "straight" or nxt[0] in seen:
                    ends.append((cur, port))
                    break
                cur, port = nxt[0], 1 - nxt[1]
                seen.add(cur)
                chain.append(cur)
        out.append((chain, ends))
    return out


# ---- the camera ------------------------------------------------------------------------------


class DepthCamera:
    """Depth images of the inner wall of ``network`` (see the module docstring).

    ``rng`` (a Generator or a seed) drives the depth noise when ``config.noise_std > 0``.
    """

    def __init__(self, network: PipeNetwork, config: CameraConfig | None = None,
                 rng: np.random.Generator | int | None = None) -> None:
        self.network = network
        self.config = config or CameraConfig()
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._dirs_cam = self.config.ray_directions().astype(np.float32)
        self._segments: list[_Segment] = []
        self._segment_of = np.zeros(len(network.elements), dtype=np.int64)
        for chain, ends in _chains(network):
            s = len(self._segments)
            self._segment_of[chain] = s
            if len(chain) > 1 or network.elements[chain[0]].kind == "straight":
                a = network.port(ends[0]).pos
                b = network.port(ends[1]).pos
                ax = (b - a) / np.linalg.norm(b - a)
                r = network.port(ends[0]).diameter / 2.0
                planes = [_plane(a, -ax, True), _plane(b, ax, True)]
                seg = _Segment(s, chain, ends, [_Cone(a, ax, r, 0.0, planes)], [],
                               capsule=(a, b, r))
            else:
                el = network.elements[chain[0]]
                cones, tori = _element_walls(el)
                pts = np.vstack([c.points for c in el.centreline(0.01)])
                mid = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
                rad = float(np.max(np.linalg.norm(pts - mid, axis=1))) + el.max_diameter / 2.0
                seg = _Segment(s, chain, ends, cones, tori, sphere=(mid, rad))
            self._segments.append(seg)
        for seg in self._segments:
            ports = [network.port(ref) for ref in seg.port_refs]
            seg.pn = np.array([p.dir for p in ports])
            seg.po = np.array([float(np.dot(p.dir, p.pos)) for p in ports])
            seg.partner = np.array([
                self._segment_of[network.partner[ref][0]] if ref in network.partner else -1
                for ref in seg.port_refs], dtype=np.int64)
            seg.stage1_cones = _ConeGroup(seg.cones, True) if seg.cones else None
            seg.stage1_tori = _TorusGroup(seg.tori, True) if seg.tori else None
        self._open = [(seg.index, k) for seg in self._segments
                      for k in range(len(seg.port_refs)) if seg.partner[k] < 0]
        self._build_reach()
        self._cache: dict[tuple, tuple] = {}
        self._last = 0

    def _build_reach(self) -> None:
        """Per segment and port: the segments a ray leaving through it can meet within ``far``."""
        far = self.config.far
        segs = self._segments
        for seg in segs:
            for k in range(len(seg.port_refs)):
                start = int(seg.partner[k])
                if start < 0:
                    seg.reach.append(np.zeros(0, dtype=np.int64))
                    continue
                found, queue = {start}, deque([start])
                while queue:
                    j = queue.popleft()
                    for nb in segs[j].partner:
                        nb = int(nb)
                        if nb < 0 or nb == seg.index or nb in found:
                            continue
                        if _gap(segs[nb], seg) < far:
                            found.add(nb)
                            queue.append(nb)
                seg.reach.append(np.array(sorted(found), dtype=np.int64))
        self._ball_c = np.array([seg.ball()[0] for seg in segs])
        self._ball_r = np.array([seg.ball()[1] for seg in segs])

    # ---- geometry queries ----------------------------------------------------------------
    def segment_elements(self, position: np.ndarray) -> list[int]:
        """Elements of the segment (merged straights, or one element) holding ``position``."""
        return list(self._segments[self._containing(np.asarray(position, dtype=float))].elements)

    def _containing(self, o: np.ndarray) -> int:
        """The segment holding ``o``: the last one or its neighbours if they do, else the
        nearest centreline's, corrected across port planes."""
        last = self._segments[self._last]
        if last.inside(o):
            return self._last
        for j in last.partner:
            if j >= 0 and self._segments[j].inside(o):
                self._last = int(j)
                return self._last
        s = int(self._segment_of[self.network.locate(o).element])
        for _ in range(len(self._segments)):
            seg = self._segments[s]
            excess = seg.pn @ o - seg.po
            k = int(np.argmax(excess))
            if excess[k] <= _PORT_EPS or seg.partner[k] < 0:
                break
            s = int(seg.partner[k])
        self._last = s
        return s

    def world_directions(self, forward: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Unit ray directions in the world frame, shape (3, H·W), float32."""
        return camera_basis(forward, up).astype(_F32) @ self._dirs_cam

    # ---- rendering -------------------------------------------------------------------------
    def depth_along_rays(self, position: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """Distance to the first wall along each unit ray ``dirs[:, j]`` from ``position``;
        ``inf`` where none lies within ``far`` or the ray leaves through an open port first."""
        o = np.asarray(position, dtype=float)
        far = self.config.far
        seg = self._segments[self._containing(o)]
        # stage 1: the segment holding the camera, and where each ray leaves it
        dn = seg.pn.astype(_F32) @ dirs
        with np.errstate(divide="ignore", invalid="ignore"):
            tp = (seg.po - seg.pn @ o).astype(_F32)[:, None] / dn
        tp[dn <= 0.0] = np.inf
        port = (tp[1] < tp[0]).astype(np.int64)
        t_port = np.minimum(tp[0], tp[1])
        for k in range(2, len(tp)):
            closer = tp[k] < t_port
            port[closer] = k
            t_port = np.minimum(t_port, tp[k])
        if seg.stage1_cones is not None:
            t_hit = _cone_hits(seg.stage1_cones, o, dirs)
        else:
            t_hit = _torus_hits(seg.stage1_tori, o, dirs, t_port, far)  # type: ignore[arg-type]
        go_on = (t_hit > t_port) & (t_port < far) & (seg.partner[port] >= 0)
        depth = np.where(t_hit <= t_port, t_hit, np.inf)
        idx = np.flatnonzero(go_on)
        if idx.size:
            used = tuple(int(k) for k in np.flatnonzero(np.bincount(port[idx], minlength=len(tp))))
            depth[idx] = self._stage2(seg, used, o, dirs[:, idx])
        return np.where(depth <= far, depth, np.inf)

    def _stage2_groups(self, seg: _Segment, used: tuple[int, ...], o: np.ndarray) -> tuple:
        far = self.config.far
        cand = seg.reach[used[0]] if len(used) == 1 else np.unique(
            np.concatenate([seg.reach[k] for k in used]))
        d = self._ball_c[cand] - o
        near = np.einsum("ij,ij->i", d, d) < (self._ball_r[cand] + far) ** 2
        key = (seg.index, used, near.tobytes())
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        cand = cand[near]
        cones = [c for j in cand for c in self._segments[j].cones]
        tori = [t for j in cand for t in self._segments[j].tori]
        discs = [(j, k) for j, k in self._open if j in set(cand.tolist())]
        disc = None
        if discs:
            ports = [self.network.port(self._segments[j].port_refs[k]) for j, k in discs]
            n = np.array([p.dir for p in ports])
            c = np.array([p.pos for p in ports])
            disc = (n, np.einsum("ij,ij->i", n, c), c,
                    np.array([(p.diameter / 2.0) ** 2 for p in ports], dtype=np.float32)[:, None])
        out = (_ConeGroup(cones, False) if cones else None,
               _TorusGroup(tori, False) if tori else None, disc)
        if len(self._cache) > 4096:
            self._cache.clear()
        self._cache[key] = out
        return out

    def _stage2(self, seg: _Segment, used: tuple[int, ...], o: np.ndarray,
                dirs: np.ndarray) -> np.ndarray:
        cones, tori, disc = self._stage2_groups(seg, used, o)
        best = np.full(dirs.shape[1], np.inf, dtype=_F32)
        if cones is not None:
            best = _cone_hits(cones, o, dirs)
        if tori is not None:
            best = np.minimum(best, _torus_hits(tori, o, dirs, limit=self.config.far))
        if disc is not None:
            n, off, c, r2 = disc
            oc = o - c
            nd = len(n)
            prod = np.vstack([n, 2.0 * oc]).astype(_F32) @ dirs
            dn, doc2 = prod[:nd], prod[nd:]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (off - n @ o).astype(_F32)[:, None] / dn
                # |o + t·d − c|² = |o − c|² + 2t (o − c)·d + t²
                x2 = np.einsum("ij,ij->i", oc, oc).astype(_F32)[:, None] + t * (doc2 + t)
            t_open = np.where((dn > 0.0) & (t > 0.0) & (x2 <= r2), t, np.inf).min(axis=0)
            best = np.where(best < t_open, best, np.inf)
        return best

    def render(self, position: np.ndarray, forward: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Depth image (H, W) float32: metres along each ray, ``far`` where nothing is hit."""
        cfg = self.config
        depth = self.depth_along_rays(position, self.world_directions(forward, up))
        if cfg.noise_std > 0.0:
            depth = np.minimum(depth, cfg.far) + self.rng.normal(0.0, cfg.noise_std, depth.shape)
        depth = np.clip(depth, cfg.near, cfg.far)
        return depth.astype(np.float32).reshape(cfg.height, cfg.width)

    def render_rgb(self, position: np.ndarray, forward: np.ndarray, up: np.ndarray) -> np.ndarray:
        """The colour-coded observation of §2.8, uint8 (H, W, 3)."""
        return colorize(self.render(position, forward, up), self.config.near, self.config.far)


def _gap(a: _Segment, b: _Segment) -> float:
    """A lower bound on the distance between two segments (their bounding spheres)."""
    ca, ra = a.ball()
    cb, rb = b.ball()
    return float(np.linalg.norm(ca - cb)) - ra - rb
