"""Analytic depth camera inside a pipe network (thesis §2.8: a 64×64 colour-coded depth image).

The camera casts one ray per pixel and intersects it with the exact inner wall of the network:
cylinders (straights, mitred legs, a tee's run and branch), cones (reducers) and quarter tori
(smooth corners). It is pure numpy, vectorised over all rays, and stands in for
``mujoco.mj_multiRay`` against the rings of boxes (2–20 ms a frame); ``benchmarks/bench_camera.py``
measures both.

Conventions
-----------
* **Depth is the distance along each ray** (the range, metres), not the z-depth: what
  ``mj_multiRay`` returns for unit direction vectors. A pixel whose ray meets no wall within
  ``far`` — or leaves the network through an open (unconnected) port first — reads ``far``; a
  hit closer than ``near`` reads ``near``. ``noise_std`` adds Gaussian noise (metres) to the
  depth before that clipping.
* Pinhole camera, square pixels, rays through the pixel centres, vertical field of view
  ``fovy_deg`` — 90° by default: in a pipe of 0.1 m bore the camera then sees the wall around
  it and the openings of tees and bends ahead, while the central rays still look down the pipe
  to ``far`` (the robot model's MuJoCo camera uses the same 90°). Row 0 is the top of the image
  (towards ``up``), column 0 its left; ``forward × up`` points right. ``up`` is made
  perpendicular to ``forward``; it must not be parallel to it.

How the first hit is found
--------------------------
Collinear chains of connected straights are merged into one cylinder ("segment"); every other
element is a segment of its own. Each segment lies inside the half-spaces of its port planes,
so a ray crosses each segment at most once, from the port it enters by to the port it leaves by.
A frame walks the segments like portals: all rays start in the segment holding the camera
(``PipeNetwork.locate``, corrected across port planes); in each segment a ray either hits the
segment's wall before it reaches the plane of the port it is heading for, or goes on into the
segment beyond that port — unless the port is open or lies beyond ``far``. Only segments that
some ray actually reaches within ``far`` are ever intersected (typically two or three a frame).

Walls, per segment (ray inside the segment from its entry t onwards):

* cylinder / cone: only the exit root of the quadratic can be hit from inside (one root, no
  clipping needed against the segment's own port planes);
* mitred corner: two cylinders, each valid on its side of the mitre plane;
* tee: the run's cylinder except where it lies in the branch's bore, the branch's cylinder
  (from the run's axis outwards) except inside the run's bore;
* quarter torus: G(τ) = |x|² + 1 − (r/R)² − 2ρ(τ) (units of R, ρ the distance to the torus
  axis) is negative inside the tube. ρ is convex along a ray, so its tangent line bounds it from
  below and turns G into a quadratic upper bound: the bound's root is a lower bound of the first
  root, and iterating converges to it quadratically from below, never past it (no root is
  skipped). Rays still off the wall after a few rounds (grazing ones) get the closed form of the
  torus quartic (Ferrari) in float64. A ray that comes within ``TORUS_TOLERANCE`` of the wall
  counts as hitting it there.

The bulk runs in float32: depths agree with a float64 closed form to ~40 µm at worst (a few µm
typically); the tests compare with a float64 brute-force marcher and with ``mj_multiRay``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piratenav.pipes.elements import Element
from piratenav.pipes.network import PipeNetwork

__all__ = ["CameraConfig", "DepthCamera", "camera_basis", "colorize", "NEAR_COLOUR", "FAR_COLOUR"]

#: Colour of depth ``near`` (yellow) and of ``far`` (blue), thesis §2.8.
NEAR_COLOUR = (255, 255, 0)
FAR_COLOUR = (0, 0, 255)

#: Majorant iterations on every ray of a corner; rays not yet on the wall get up to
#: TORUS_EXTRA_ROUNDS more rounds of as many iterations on their own, then the closed form.
TORUS_ITERATIONS = 5
TORUS_EXTRA_ROUNDS = 2
#: A ray whose iterate lies this close to a torus wall (metres) has hit it.
TORUS_TOLERANCE = 1e-5
#: Run the tori's rounds as a compiled per-ray loop (:mod:`piratenav.sim.camera_kernels`; the
#: same arithmetic); False: the numpy array code, kept as its reference.
USE_KERNELS = True

_F32 = np.float32
_NO_PLANE = 1e30       # offset of a plane that never clips (x·0 <= 1e30)
_PORT_EPS = 1e-9       # a camera this far beyond a port plane belongs to the next segment
_MAX_HOPS = 256        # segments visited per frame at most (a guard; a frame needs a handful)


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
    if n < 1e-12:
        raise ValueError("forward must not be zero")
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
    yellow = np.rint(255.0 * (1.0 - s)).astype(np.uint8)
    out = np.empty(s.shape + (3,), dtype=np.uint8)
    out[..., 0] = yellow
    out[..., 1] = yellow
    out[..., 2] = 255 - yellow
    return out


# ---- walls -----------------------------------------------------------------------------------

Plane = tuple[np.ndarray, float]   # (unit normal n, offset): the valid side is x·n <= offset


@dataclass
class _Cone:
    """A cylinder (k = 0) or cone: radius r0 + k·s at axial coordinate s = (x − c)·a.

    ``bounds``: the segment's port planes (the cone's ends; the portal walk makes them
    implicit). ``planes``: further clipping (a mitre, a branch's base). Not valid inside the bore
    of radius ``re`` about the axis (ce, ae) where (x − ce)·ae > se (a tee's other pipe)."""

    c: np.ndarray
    a: np.ndarray
    r0: float
    k: float
    bounds: list[Plane]
    planes: list[Plane] = field(default_factory=list)
    ce: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ae: np.ndarray = field(default_factory=lambda: np.zeros(3))
    re: float = 0.0
    se: float = 0.0

    def holds(self, x: np.ndarray) -> bool:
        """``x`` lies in this wall's bore, within its bounds and planes."""
        if any(float(np.dot(n, x)) > off for n, off in self.bounds + self.planes):
            return False
        w = x - self.c
        s = float(np.dot(w, self.a))
        return float(np.dot(w, w)) - s * s < (self.r0 + self.k * s) ** 2


@dataclass
class _Torus:
    """A quarter torus: centre c, axis ez, centreline radius R, tube radius r (the corner's port
    planes bound it to its quarter)."""

    c: np.ndarray
    ez: np.ndarray
    R: float
    r: float

    def holds(self, x: np.ndarray) -> bool:
        w = x - self.c
        z = float(np.dot(w, self.ez))
        rho = max(float(np.dot(w, w)) - z * z, 0.0) ** 0.5
        return (rho - self.R) ** 2 + z * z < self.r ** 2


def _plane(pos: np.ndarray, normal: np.ndarray) -> Plane:
    return np.asarray(normal, dtype=float), float(np.dot(normal, pos))


def _element_walls(e: Element) -> tuple[list[_Cone], list[_Torus]]:
    """The inner wall of a corner, reducer or tee (straights are merged into segments)."""
    p = [port.pos for port in e.ports]
    d = [port.dir for port in e.ports]
    ports = [_plane(p[k], d[k]) for k in range(len(p))]
    r = e.ports[0].diameter / 2.0
    if e.kind in ("straight", "reducer"):
        length = float(np.linalg.norm(p[1] - p[0]))
        r1 = e.ports[1].diameter / 2.0
        return [_Cone(p[0], d[1], r, (r1 - r) / length, ports[:2])], []
    if e.kind == "tee":
        centre = (p[0] + p[1]) / 2.0
        run, branch = d[1], d[2]
        run_wall = _Cone(p[0], run, r, 0.0, ports[:2], [], centre, branch, r, 0.0)
        branch_wall = _Cone(centre, branch, r, 0.0, [ports[2]], [_plane(centre, -branch)],
                            centre, run, r, -_NO_PLANE)
        return [run_wall, branch_wall], []
    radius = e.bend_radius
    t_in, t_out = -d[0], d[1]
    if e.sharp:
        vertex = p[0] + radius * t_in
        m = (t_in + t_out) / np.sqrt(2.0)               # mitre plane normal, towards leg 1
        return [_Cone(p[0], t_in, r, 0.0, [ports[0]], [_plane(vertex, m)]),
                _Cone(vertex, t_out, r, 0.0, [ports[1]], [_plane(vertex, -m)])], []
    centre = p[0] + radius * t_out
    return [], [_Torus(centre, np.cross(t_in, t_out), radius, r)]


class _ConeGroup:
    """A segment's cones as arrays: axes, radii, the planes to check, exclusion bores."""

    def __init__(self, cones: list[_Cone]) -> None:
        self.n = len(cones)
        self.c = np.array([c.c for c in cones], dtype=float)
        self.a = np.array([c.a for c in cones], dtype=float)
        self.k = np.array([c.k for c in cones], dtype=float)
        self.r0 = np.array([c.r0 for c in cones], dtype=float)
        self.kk = (1.0 + self.k * self.k).astype(_F32)[:, None]
        self.ca = np.einsum("ij,ij->i", self.c, self.a)
        self.cc = np.einsum("ij,ij->i", self.c, self.c)
        nplanes = max(len(c.planes) for c in cones)
        self.pn = np.zeros((nplanes, self.n, 3))
        self.po = np.full((nplanes, self.n), _NO_PLANE)
        for i, c in enumerate(cones):
            for j, (nrm, off) in enumerate(c.planes):
                self.pn[j, i], self.po[j, i] = nrm, off
        self.excl = any(c.re > 0.0 for c in cones)
        if self.excl:
            self.ce = np.array([c.ce for c in cones], dtype=float)
            self.ae = np.array([c.ae for c in cones], dtype=float)
            self.re2 = np.array([c.re ** 2 for c in cones], dtype=_F32)[:, None]
            self.se = np.array([c.se if c.re > 0.0 else _NO_PLANE for c in cones],
                               dtype=_F32)[:, None]
        # rows of the direction products after w = o − c: axes, planes, exclusion axes
        self.static = np.vstack([self.a] + list(self.pn) + ([self.ae] if self.excl else []))


class _TorusGroup:
    def __init__(self, tori: list[_Torus]) -> None:
        self.n = len(tori)
        self.c = np.array([t.c for t in tori], dtype=float)
        self.ez = np.array([t.ez for t in tori], dtype=float)
        self.R = np.array([t.R for t in tori], dtype=float)
        self.rr = np.array([(t.r / t.R) ** 2 for t in tori], dtype=float)


# ---- intersections (vectorised over rays: K walls × M rays) -------------------------------------


def _cone_hits(g: _ConeGroup, o: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Smallest valid exit root t > 0 over the group's cones for rays o + t·dirs[:, j] (runs
    inside :meth:`DepthCamera.depth_along_rays`'s errstate: rays that miss give NaN)."""
    nk = g.n
    w = o - g.c
    wa = o @ g.a.T - g.ca
    rs = g.r0 + g.k * wa                                       # radius at the camera's s
    cc = ((o @ o - 2.0 * (g.c @ o) + g.cc) - wa * wa - rs * rs).astype(_F32)[:, None]
    rows = [w, g.static]
    if g.excl:
        we = o - g.ce
        rows.append(2.0 * we)
    prod = np.vstack(rows).astype(_F32) @ dirs
    dw, da = prod[:nk], prod[nk:2 * nk]
    # |x⊥|² = (r0 + k s)² along x = o + t d: qa t² + 2 qb t + cc = 0, the exit root
    qa = 1.0 - g.kk * (da * da)
    qb = dw - da * (wa + g.k * rs).astype(_F32)[:, None]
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


def _majorant(t: np.ndarray, b: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
              gamma: np.ndarray, k0: np.ndarray, n: int) -> np.ndarray:
    """``n`` majorant steps towards the first root of G (see the module docstring).

    ρ(τ)² = α τ² + 2β τ + γ; G(τ) = τ² + 2bτ + k0 − 2ρ(τ). With ρ replaced by its tangent at
    τ_k, G's upper bound is τ² + 2(b − ρ'_k) τ + k0 − 2ρ_k + 2ρ'_k τ_k; its larger root is next."""
    for _ in range(n):
        v = alpha * t + beta
        rho = np.sqrt((v + beta) * t + gamma)
        rp = v / rho
        bk = b - rp
        t = np.sqrt(bk * bk - (k0 + 2.0 * (rp * t - rho))) - bk
    return t


def _gap_fn(t: np.ndarray, b: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
            gamma: np.ndarray, k0: np.ndarray) -> np.ndarray:
    """G(τ): about −2 (r/R) × (distance to the wall in units of R) near the wall."""
    return t * (t + 2.0 * b) + k0 - 2.0 * np.sqrt(((alpha * t + beta) + beta) * t + gamma)


def _quartic_first_root(b: np.ndarray, dz: np.ndarray, ww: np.ndarray, oz: np.ndarray,
                        rr: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """Smallest real root τ > lo of the torus quartic (float64, closed form + a Newton step).

    Units of R about the torus centre: the ray x = w + τ·d with b = w·d, dz = d·ez, ww = |w|²,
    oz = w·ez, rr = (r/R)². inf where there is none."""
    # y = τ + b: |x|² = y² + e, and (|x|² + 1 − rr)² = 4 (|x|² − x_z²) becomes
    # y⁴ + P y² + Q y + S = 0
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


def _torus_march() -> Any:
    """:func:`piratenav.sim.camera_kernels.torus_march`, imported (numba: ~1 s) and compiled or
    loaded from its cache on first use; :class:`DepthCamera` warms it up for networks with
    corners, so the first frame is not the slow one."""
    global _TORUS_MARCH
    if _TORUS_MARCH is None:
        from piratenav.sim.camera_kernels import torus_march

        one = np.zeros(1, dtype=_F32)
        torus_march(one, one, one + 1, one, _F32(0.1), _F32(1.0), one + 1, _F32(1e-5), 1, 1,
                    np.empty_like(one), np.empty_like(one))
        _TORUS_MARCH = torus_march
    return _TORUS_MARCH


_TORUS_MARCH: Any = None


def _torus_hits(g: _TorusGroup, o: np.ndarray, dirs: np.ndarray, lo: np.ndarray | None,
                hi: np.ndarray, limit: float) -> np.ndarray:
    """First hit of a quarter torus for rays o + t·dirs[:, j] that are inside its tube from
    ``lo`` (metres; None: 0, the camera) until ``hi`` (where they leave through a port);
    inf where none before ``min(hi, limit)``. A ray outside the tube at ``lo`` (on the rim of
    the port it entered by) hits there."""
    R = float(g.R[0])
    w = (o - g.c[0]) / R
    prod = np.vstack([w, g.ez[0]]).astype(_F32) @ dirs
    b, dz = prod[0], prod[1]
    ww = float(w @ w)
    oz = float(w @ g.ez[0])
    rr = float(g.rr[0])
    alpha = 1.0 - dz * dz
    beta = b - _F32(oz) * dz
    gamma, k0 = _F32(ww - oz * oz), _F32(ww + 1.0 - rr)
    tol = _F32(2.0 * TORUS_TOLERANCE * np.sqrt(rr) / R)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        hi_t = (np.minimum(hi, limit) / R).astype(_F32)
        t0 = np.zeros_like(b) if lo is None else (lo / R).astype(_F32)
        if USE_KERNELS:
            out, lower = np.empty_like(b), np.empty_like(b)
            if _torus_march()(t0, b, alpha, beta, gamma, k0, hi_t, tol, TORUS_ITERATIONS,
                           TORUS_EXTRA_ROUNDS, out, lower):
                jj = np.flatnonzero(~np.isnan(lower))
                tau = _quartic_first_root(b[jj].astype(float), dz[jj].astype(float), ww, oz, rr,
                                          lower[jj].astype(float) - 1e-5)
                out[jj] = np.where(tau < hi_t[jj], tau, np.inf)
            return out * _F32(R)
        t = _majorant(t0, b, alpha, beta, gamma, k0, TORUS_ITERATIONS)
        on_wall = np.abs(_gap_fn(t, b, alpha, beta, gamma, k0)) <= tol
        rim = np.isnan(t)
        if rim.any():
            t = np.where(rim, t0, t)
            on_wall |= rim
        open_ = t < hi_t
        out = np.where(open_ & on_wall, t, np.inf)
        undecided = open_ & ~on_wall
        if undecided.any():
            # grazing rays: more rounds on them alone, then the closed form for the rest
            jj = np.flatnonzero(undecided)
            sb, sa, sbt, shi, st = b[jj], alpha[jj], beta[jj], hi_t[jj], t[jj]
            for _ in range(TORUS_EXTRA_ROUNDS):
                st = _majorant(st, sb, sa, sbt, gamma, k0, TORUS_ITERATIONS)
                done = (np.abs(_gap_fn(st, sb, sa, sbt, gamma, k0)) <= tol) | np.isnan(st)
                out[jj] = np.where(done & (st < shi), st, np.inf)
                keep = ~done & (st < shi)
                if not keep.any():
                    break
                jj, sb, sa, sbt, shi, st = (x[keep] for x in (jj, sb, sa, sbt, shi, st))
            else:
                lower = st.astype(float) - 1e-5                # the iterate is a lower bound
                tau = _quartic_first_root(sb.astype(float), dz[jj].astype(float), ww, oz, rr, lower)
                out[jj] = np.where(tau < shi, tau, np.inf)
    return out * _F32(R)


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
    pn32: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.float32))
    po: np.ndarray = field(default_factory=lambda: np.zeros(0))
    partner: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    cone_group: _ConeGroup | None = None
    torus_group: _TorusGroup | None = None

    def inside(self, x: np.ndarray) -> bool:
        """Whether ``x`` lies in the segment's bore (within its port planes)."""
        if np.any(self.pn @ x > self.po):
            return False
        return any(w.holds(x) for w in self.cones) or any(w.holds(x) for w in self.tori)


def _chains(net: PipeNetwork) -> list[tuple[list[int], list[tuple[int, int]]]]:
    """Chains of connected straights (elements, their two outer port refs) and single others."""
    seen: set[int] = set()
    out = []
    for e in net.elements:
        if e.index in seen:
            continue
        seen.add(e.index)
        if e.kind != "straight":
            out.append(([e.index], [(e.index, k) for k in range(len(e.ports))]))
            continue
        ends, chain = [], [e.index]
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

    ``rng`` (a Generator or a seed) draws the depth noise when ``config.noise_std > 0``.
    """

    def __init__(self, network: PipeNetwork, config: CameraConfig | None = None,
                 rng: np.random.Generator | int | None = None) -> None:
        self.network = network
        self.config = config or CameraConfig()
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._dirs_cam = self.config.ray_directions().astype(_F32)
        self._segments: list[_Segment] = []
        self._segment_of = np.zeros(len(network.elements), dtype=np.int64)
        for chain, ends in _chains(network):
            s = len(self._segments)
            self._segment_of[chain] = s
            el = network.elements[chain[0]]
            if el.kind == "straight":
                a, b = network.port(ends[0]).pos, network.port(ends[1]).pos
                axis = (b - a) / np.linalg.norm(b - a)
                bounds = [_plane(a, -axis), _plane(b, axis)]
                cones, tori = [_Cone(a, axis, el.ports[0].diameter / 2.0, 0.0, bounds)], []
            else:
                cones, tori = _element_walls(el)
            seg = _Segment(s, chain, ends, cones, tori)
            ports = [network.port(ref) for ref in ends]
            seg.pn = np.array([p.dir for p in ports])
            seg.pn32 = seg.pn.astype(_F32)
            seg.po = np.array([float(np.dot(p.dir, p.pos)) for p in ports])
            seg.cone_group = _ConeGroup(cones) if cones else None
            seg.torus_group = _TorusGroup(tori) if tori else None
            if tori and USE_KERNELS:
                _torus_march()
            self._segments.append(seg)
        for seg in self._segments:
            seg.partner = np.array([
                self._segment_of[network.partner[ref][0]] if ref in network.partner else -1
                for ref in seg.port_refs], dtype=np.int64)
        self._last = 0

    @property
    def segments(self) -> list[list[int]]:
        """The element indices of each segment (collinear straights merged)."""
        return [list(s.elements) for s in self._segments]

    # ---- geometry queries ----------------------------------------------------------------
    def segment_elements(self, position: np.ndarray) -> list[int]:
        """Elements of the segment holding ``position``."""
        return list(self._segments[self._containing(np.asarray(position, dtype=float))].elements)

    def _containing(self, o: np.ndarray) -> int:
        """The segment holding ``o``: the last one or a neighbour of it when they do, else the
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
        """Distance (float32, metres) to the first wall along each unit ray ``dirs[:, j]`` from
        ``position``; ``inf`` where none lies within ``far`` or the ray leaves the network
        through an open port first."""
        o = np.asarray(position, dtype=float)
        dirs = np.ascontiguousarray(dirs, dtype=_F32)
        far = self.config.far
        depth = np.full(dirs.shape[1], np.inf, dtype=_F32)
        # (segment, its rays (indices into dirs; None: all), their directions, entry t)
        queue: deque = deque([(self._containing(o), None, dirs, None)])
        hops = 0
        # one errstate for the whole walk (entering one costs microseconds, per hop it added up)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            while queue:
                s, idx, d, t_in = queue.popleft()
                seg = self._segments[s]
                hops += 1
                # where each ray leaves the segment (rays face away from their entry port: d·n < 0)
                dn = seg.pn32 @ d
                tp = (seg.po - seg.pn @ o).astype(_F32)[:, None] / dn
                tp[dn <= 0.0] = np.inf
                port = (tp[1] < tp[0]).astype(np.int64)
                t_port = np.minimum(tp[0], tp[1])
                for k in range(2, len(tp)):
                    port[tp[k] < t_port] = k
                    t_port = np.minimum(t_port, tp[k])
                if seg.cone_group is not None:
                    t_hit = _cone_hits(seg.cone_group, o, d)
                else:
                    assert seg.torus_group is not None
                    t_hit = _torus_hits(seg.torus_group, o, d, t_in, t_port, far)
                hit = t_hit <= t_port
                if idx is None:
                    depth[hit] = t_hit[hit]
                else:
                    depth[idx[hit]] = t_hit[hit]
                go_on = ~hit & (t_port < far) & (seg.partner[port] >= 0)
                if hops > _MAX_HOPS or not go_on.any():
                    continue
                sel = np.flatnonzero(go_on)
                ports = port[sel]
                for k in np.flatnonzero(np.bincount(ports, minlength=len(tp))):
                    sub = sel if (ports == k).all() else sel[ports == k]
                    rays = sub if idx is None else idx[sub]
                    queue.append((int(seg.partner[k]), rays, np.take(d, sub, axis=1), t_port[sub]))
        return np.where(depth <= far, depth, np.inf)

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
