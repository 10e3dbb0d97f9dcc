"""Collision pieces of the pipe elements of §5.1.1 for MuJoCo.

MuJoCo collides a mesh by its convex hull, which would close the bore, so the inner wall is
built from rings of thin boxes (``BoxPiece``) whose inner faces lie on the inner wall and which
overlap their neighbours a little so nothing slips through a seam. Where a tee's branch opens
into its run, a box is left out when most of its inner face (5 of 9 points of a 3×3 grid) lies
in the other pipe's bore. This module is pure numpy (no MuJoCo import).

The triangle meshes of the walls (for pictures and STL export) are in
:mod:`piratenav.pipes.mesh`.

Box frame convention: local x runs along the pipe (the cone's generator for a reducer), local z
is the wall's outward normal (the thickness), local y completes a right-handed frame. A box's
inner face is its −z face.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from piratenav.errors import InputError
from piratenav.pipes.elements import Element, Port, perpendicular_frame, vec
from piratenav.pipes.network import WALL_THICKNESS, PipeNetwork

__all__ = [
    "BoxPiece",
    "GeometryConfig",
    "PieceArrays",
    "clear_piece_cache",
    "collision_pieces",
    "element_piece_arrays",
    "network_collision_pieces",
    "network_piece_arrays",
]

#: (positions (N,3), quats (N,4) as w,x,y,z, half_sizes (N,3), element ids (N,)).
PieceArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

#: Inner-face sample grid for the tee drop rule: 5 of these 9 points inside the other bore.
_GRID = np.array([(a, b) for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)])
_DROP_VOTES = 5
#: Largest gap (metres) between a smooth bend's outer wall and its straight boxes at their ends;
#: bends are sliced finer than ``slice_length`` where needed.
_MAX_SAGITTA = 5e-4
#: Narrow boxes closing each column of a mitre leg on the inside of the bend.
_MITRE_SPLIT = 4
#: Shortest box a mitre leg may end with (metres), for legs shorter than the pipe's radius.
_MIN_LEG = 1e-3


# ---- public types ------------------------------------------------------------------------


@dataclass(frozen=True)
class BoxPiece:
    """One collision box: centre, orientation (MuJoCo order w, x, y, z), half sizes, element."""

    position: np.ndarray
    quat: np.ndarray
    half_size: np.ndarray
    element: int


@dataclass(frozen=True)
class GeometryConfig:
    """How the inner wall is tiled with boxes (thesis §5.1.1 pipes, built for MuJoCo).

    ``slice_length``: box length along the centreline (corners: at most this arc length on the
    centreline); ``junction_slice``: the finer length within one diameter of a tee's junction;
    ``overlap``: fractional overlap of neighbouring boxes, along and around the pipe;
    ``straight_slice_length``: box length in straights and reducers, whose walls are exact
    prisms and cones, so one box can span a whole element (the default). Fewer boxes is the
    simulator's main speed lever: MuJoCo updates every static geom each step.
    ``merge_tee_slices``: join a tee's kept slices at each ring angle into one box (the same
    wall, ~600 boxes a tee become ~100; see :func:`_merge_along`).
    """

    boxes_per_ring: int = 24
    slice_length: float = 0.03
    straight_slice_length: float = 1.0
    junction_slice: float = 0.012
    wall_thickness: float = WALL_THICKNESS
    overlap: float = 0.15
    merge_tee_slices: bool = True

    def __post_init__(self) -> None:
        n = self.boxes_per_ring
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise InputError("boxes_per_ring", "must be an integer")
        if not 8 <= n <= 512:
            raise InputError("boxes_per_ring", f"must be between 8 and 512, got {n}")
        for name in ("slice_length", "straight_slice_length", "junction_slice", "wall_thickness",
                     "overlap"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise InputError(name, f"must be a number, got {value!r}")
            low_ok = value >= 0.0 if name == "overlap" else value > 0.0
            if not (np.isfinite(value) and low_ok and value <= 1.0):
                what = "a fraction in [0, 1]" if name == "overlap" else "a length in (0, 1] m"
                raise InputError(name, f"must be {what}, got {value}")
        if self.junction_slice > self.slice_length:
            raise InputError("junction_slice", "must not exceed slice_length")


_DEFAULT = GeometryConfig()


# ---- small vector helpers ----------------------------------------------------------------


def _mat_to_quat(m: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) (columns = local axes in world) -> quats (..., 4) w,x,y,z.

    Each row of the symmetric matrix K below is 4·q_i·q; the row with the largest diagonal
    (the best conditioned, Shepperd's choice) is normalised.
    """
    shape = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    m00, m01, m02 = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    m10, m11, m12 = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    m20, m21, m22 = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    k = np.stack([
        1.0 + m00 + m11 + m22, m21 - m12, m02 - m20, m10 - m01,
        m21 - m12, 1.0 + m00 - m11 - m22, m01 + m10, m02 + m20,
        m02 - m20, m01 + m10, 1.0 - m00 + m11 - m22, m12 + m21,
        m10 - m01, m02 + m20, m12 + m21, 1.0 - m00 - m11 + m22,
    ], axis=1).reshape(-1, 4, 4)
    pick = np.argmax(k[:, [0, 1, 2, 3], [0, 1, 2, 3]], axis=1)
    q = k[np.arange(len(k)), pick]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.where(q[:, :1] < 0.0, -1.0, 1.0)  # w >= 0, a canonical sign
    return q.reshape(*shape, 4)


def _slices(length: float, step: float) -> np.ndarray:
    """Boundaries of ``ceil(length / step)`` equal slices of [0, length]."""
    n = max(1, int(np.ceil(length / step - 1e-9)))
    return np.linspace(0.0, length, n + 1)


def _graded_slices(length: float, centre: float, halfwidth: float, coarse: float,
                   fine: float) -> np.ndarray:
    """Slice boundaries of [0, length], ``fine`` within ``halfwidth`` of ``centre``."""
    a = min(max(centre - halfwidth, 0.0), length)
    b = min(max(centre + halfwidth, 0.0), length)
    parts = [np.zeros(1)]
    for lo, hi, step in ((0.0, a, coarse), (a, b, fine), (b, length, coarse)):
        if hi - lo > 1e-9:
            parts.append(lo + _slices(hi - lo, step)[1:])
    return np.concatenate(parts)


# ---- the ring builder --------------------------------------------------------------------


@dataclass
class _Rings:
    """Boxes of one tube as (S, N) arrays: positions, frames (local axes as columns), halves."""

    pos: np.ndarray  # (S, N, 3)
    frame: np.ndarray  # (S, N, 3, 3)
    half: np.ndarray  # (S, N, 3)

    def flat(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.pos.reshape(-1, 3), self.frame.reshape(-1, 3, 3), self.half.reshape(-1, 3)


def _ring_angles(n: int) -> tuple[np.ndarray, np.ndarray]:
    theta = 2.0 * np.pi * np.arange(n) / n
    return np.cos(theta)[None, :, None], np.sin(theta)[None, :, None]


def _ring_boxes(centre: np.ndarray, t: np.ndarray, a: np.ndarray, b: np.ndarray,
                radius: np.ndarray, half_len: np.ndarray, half_width: np.ndarray,
                slope: np.ndarray | float, cfg: GeometryConfig) -> _Rings:
    """Rings of boxes around a centreline, vectorised over stations S and ring angles N.

    ``centre``: (S,1,3) or (S,N,3) centreline point at each box's mid-slice; ``t``, ``a``, ``b``:
    (S,1,3) unit tangent and the two perpendiculars (a × b = t); ``radius``: (S,1) inner radius
    at mid-slice; ``half_len``: (S,1) or (S,N) half length along the wall; ``half_width``: (S,1)
    half width around the ring; ``slope``: dr/ds of a cone (0 for a cylinder).
    """
    c, s = _ring_angles(cfg.boxes_per_ring)
    n = c * a + s * b  # outward radial direction (S,N,3)
    slope = np.asarray(slope, dtype=float)
    cos_a = 1.0 / np.sqrt(1.0 + slope * slope)
    sin_a = slope * cos_a
    cos_a = np.reshape(cos_a, np.shape(cos_a) + (1,)) if np.ndim(cos_a) else cos_a
    sin_a = np.reshape(sin_a, np.shape(sin_a) + (1,)) if np.ndim(sin_a) else sin_a
    ex = cos_a * t + sin_a * n  # along the wall
    ez = -sin_a * t + cos_a * n  # outward wall normal
    ex, ez = np.broadcast_arrays(ex, ez)
    ey = np.cross(ez, ex)
    w = cfg.wall_thickness
    pos = centre + radius[..., None] * n + 0.5 * w * ez
    frame = np.broadcast_to(np.stack([ex, ey, ez], axis=-1), pos.shape + (3,))
    shape = pos.shape[:2]
    half = np.stack([np.broadcast_to(half_len, shape), np.broadcast_to(half_width, shape),
                     np.full(shape, 0.5 * w)], axis=-1)
    return _Rings(pos, frame, half)


def _half_width(radius: np.ndarray, cfg: GeometryConfig) -> np.ndarray:
    """Half width of a box whose ring of N circumscribes a circle of ``radius`` (+ overlap)."""
    return radius * np.tan(np.pi / cfg.boxes_per_ring) * (1.0 + cfg.overlap)


def _line_rings(p0: np.ndarray, t: np.ndarray, bounds: np.ndarray, r0: float, r1: float,
                length: float, cfg: GeometryConfig) -> _Rings:
    """A cylinder or cone from ``p0`` along ``t``: radius r0 at s = 0 to r1 at s = ``length``."""
    a, b = perpendicular_frame(t)
    s_mid = 0.5 * (bounds[:-1] + bounds[1:])
    ds = np.diff(bounds)
    slope = (r1 - r0) / length
    r_at = lambda s: r0 + slope * s  # noqa: E731
    r_mid = r_at(s_mid)
    r_big = np.maximum(r_at(bounds[:-1]), r_at(bounds[1:]))
    # overlap neighbours by a fraction of the slice, but never reach more than half a wall
    # thickness past the ends: an open port must not grow a lip
    extra = np.minimum(0.5 * ds * cfg.overlap, 0.5 * cfg.wall_thickness)
    half_len = (0.5 * ds + extra) * np.sqrt(1.0 + slope * slope)
    centre = p0[None, None, :] + s_mid[:, None, None] * t[None, None, :]
    col = lambda v: v[:, None]  # noqa: E731
    return _ring_boxes(centre, t[None, None, :], a[None, None, :], b[None, None, :], col(r_mid),
                       col(half_len), col(_half_width(r_big, cfg)), slope, cfg)


def _torus_rings(e: Element, cfg: GeometryConfig) -> _Rings:
    """A smooth 90° bend: slices along the arc, each box tangent at its mid-slice and long enough
    (at its farthest corner from the bend axis) to overlap its neighbours."""
    p0 = e.ports[0].pos
    t_in, t_out = -e.ports[0].dir, e.ports[1].dir
    big_r = e.bend_radius
    r = e.ports[0].diameter / 2.0
    centre0 = p0 + big_r * t_out  # the bend's axis passes through here
    n_slices = max(1, int(np.ceil(big_r * np.pi / 2.0 / cfg.slice_length - 1e-9)))
    # straight boxes on a curved wall: keep the outer wall's sagitta over a slice small
    half_max = np.arccos(max(1.0 - _MAX_SAGITTA / (big_r + r), -1.0))
    n_slices = max(n_slices, int(np.ceil(np.pi / 4.0 / half_max - 1e-9)))
    dphi = np.pi / 2.0 / n_slices
    phi = (np.arange(n_slices) + 0.5) * dphi
    cp, sp = np.cos(phi)[:, None], np.sin(phi)[:, None]
    e_out = -cp * t_out + sp * t_in  # from the bend axis to the centreline
    pts = centre0 + big_r * e_out
    tan = sp * t_out + cp * t_in
    a = -e_out  # towards the bend axis
    b = np.cross(tan, a)
    hw = _half_width(np.array([r]), cfg)[0]
    c, s = _ring_angles(cfg.boxes_per_ring)
    # farthest distance from the bend axis over the box's face corners (a = -e_out): the outer
    # face on the outside of the bend, the inner face on its inside
    c2 = c[..., 0]
    rho = big_r + np.maximum(-r * c2, -(r + cfg.wall_thickness) * c2) + hw * np.abs(s[..., 0])
    half_len = np.maximum(rho, 1e-6) * np.tan(dphi / 2.0) * (1.0 + cfg.overlap)  # (1, N)
    half_len = np.broadcast_to(half_len, (n_slices, cfg.boxes_per_ring))
    return _ring_boxes(pts[:, None, :], tan[:, None, :], a[:, None, :], b[:, None, :],
                       np.full((n_slices, 1), r), half_len, np.full((n_slices, 1), hw), 0.0, cfg)


def _mitre_leg(port: np.ndarray, heading: np.ndarray, turn: np.ndarray, leg: float, r: float,
               cfg: GeometryConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One leg of a mitred corner, from ``port`` towards the vertex along ``heading``; the pipe
    turns to ``turn`` there.

    A box cannot be cut along the mitre plane, so each column of boxes is extended until its
    face has crossed the plane at every corner (no hole where the legs meet). On the outside of
    the bend the extra bit lies outside the other leg's bore; on the inside it would jut into
    it, so there the column ends at its face's first crossing and :data:`_MITRE_SPLIT` narrow
    boxes, each extended to its own last crossing, close the rest with a small overlap.
    """
    a = turn
    b = np.cross(heading, a)
    hw = float(_half_width(np.array([r]), cfg)[0])
    theta = 2.0 * np.pi * np.arange(cfg.boxes_per_ring) / cfg.boxes_per_ring
    c, s = np.cos(theta), np.sin(theta)  # along `turn` and along b
    w, o = cfg.wall_thickness, cfg.overlap
    # the mitre plane through the vertex has normal (heading + turn): a wall point at lateral
    # offset y along `turn` reaches it at leg - y from the port. A face point at offset v across
    # the box has lateral offset r·c + v·s.
    reach = leg + np.maximum(-r * c, -(r + w) * c)  # inner face inside the bend, outer outside
    inside = c > 1e-9
    spread = hw * np.abs(s)
    x_main = np.maximum(np.where(inside, reach - spread, reach + spread), _MIN_LEG)  # (N,)
    n_slices = max(1, int(np.ceil(leg / cfg.slice_length - 1e-9)))
    ds = x_main / n_slices
    mid = (np.arange(n_slices) + 0.5)[:, None] * ds[None, :]  # (S, N)
    half_len = np.broadcast_to(0.5 * ds * (1.0 + o), mid.shape).copy()
    mid[-1] -= 0.5 * ds * o  # the last box ends flush at x_main
    centre = port + mid[..., None] * heading
    one = lambda v: v[None, None, :]  # noqa: E731
    main = _ring_boxes(centre, one(heading), one(a), one(b), np.full((n_slices, 1), r), half_len,
                       np.full((n_slices, 1), hw), 0.0, cfg).flat()
    # narrow end boxes on the inside of the bend
    k = np.nonzero(inside)[0]
    m = _MITRE_SPLIT
    hws = hw / m * (1.0 + o)
    v_mid = -hw + (np.arange(m) + 0.5) * (2.0 * hw / m)  # (m,)
    ck, sk = c[k, None], s[k, None]
    lo_lat = r * ck + np.minimum((v_mid - hws) * sk, (v_mid + hws) * sk)  # (K, m)
    x_hi = leg - lo_lat
    x_lo = np.maximum(x_main[k, None] - o * ds[k, None], 0.0)
    x_hi = np.maximum(x_hi, x_lo + _MIN_LEG)
    n = ck[..., None] * a + sk[..., None] * b  # (K, 1, 3)
    ey = np.cross(n, heading)
    pos = (port + (0.5 * (x_lo + x_hi))[..., None] * heading + (r + 0.5 * w) * n
           + v_mid[None, :, None] * ey)
    frame = np.broadcast_to(np.stack([np.broadcast_to(heading, n.shape), ey, n], axis=-1),
                            pos.shape + (3,))
    half = np.stack([0.5 * (x_hi - x_lo), np.full(pos.shape[:2], hws),
                     np.full(pos.shape[:2], 0.5 * w)], axis=-1)
    return (np.concatenate([main[0], pos.reshape(-1, 3)]),
            np.concatenate([main[1], frame.reshape(-1, 3, 3)]),
            np.concatenate([main[2], half.reshape(-1, 3)]))


def _face_votes(pos: np.ndarray, frame: np.ndarray, half: np.ndarray, overlap: float,
                origin: np.ndarray, axis: np.ndarray, radius: float,
                one_side: bool) -> np.ndarray:
    """How many of the 9 points of a 3×3 grid over each box's nominal inner face (its face
    without the overlap) lie within ``radius`` of the line (``origin``, ``axis``) — and, with
    ``one_side``, ahead of ``origin`` along ``axis``. Scalar algebra per box, no point arrays."""
    ex, ey = frame[:, :, 0], frame[:, :, 1]
    f = pos - half[:, 2:3] * frame[:, :, 2] - origin  # inner face centre, relative
    u = _GRID[None, :, 0] * (half[:, 0:1] / (1.0 + overlap))  # (M, 9)
    v = _GRID[None, :, 1] * (half[:, 1:2] / (1.0 + overlap))
    along = (f @ axis)[:, None] + u * (ex @ axis)[:, None] + v * (ey @ axis)[:, None]
    sq = (np.einsum("ij,ij->i", f, f)[:, None] + u * u + v * v
          + 2.0 * u * np.einsum("ij,ij->i", f, ex)[:, None]
          + 2.0 * v * np.einsum("ij,ij->i", f, ey)[:, None])
    inside = sq - along * along < radius * radius
    if one_side:
        inside &= along > 0.0
    return inside.sum(axis=1)


def _tee_boxes(e: Element, cfg: GeometryConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A tee: the run tube and the branch tube from the run's wall to port 2, each leaving out
    the boxes whose inner face lies mostly (5 of 9 points) in the other pipe's bore."""
    p0, p1, p2 = (port.pos for port in e.ports)
    r = e.ports[0].diameter / 2.0
    d = 2.0 * r
    run_len = float(np.linalg.norm(p1 - p0))
    t_run = (p1 - p0) / run_len
    centre = 0.5 * (p0 + p1)
    arm = float(np.linalg.norm(p2 - centre))
    t_br = (p2 - centre) / arm
    run_b = _graded_slices(run_len, run_len / 2.0, d, cfg.slice_length, cfg.junction_slice)
    br_b = _graded_slices(arm, 0.0, d, cfg.slice_length, cfg.junction_slice)
    run_rings = _line_rings(p0, t_run, run_b, r, r, run_len, cfg)
    br_rings = _line_rings(centre, t_br, br_b, r, r, arm, cfg)
    run, br = run_rings.flat(), br_rings.flat()
    # run boxes in the branch's bore (near its axis, on the branch's side of the run), branch
    # boxes in the run's bore
    keep_run = _face_votes(*run, cfg.overlap, centre, t_br, r, True) < _DROP_VOTES
    keep_br = _face_votes(*br, cfg.overlap, centre, t_run, r, False) < _DROP_VOTES
    if cfg.merge_tee_slices:
        run = _merge_along(run_rings, keep_run.reshape(run_rings.pos.shape[:2]), t_run)
        br = _merge_along(br_rings, keep_br.reshape(br_rings.pos.shape[:2]), t_br)
        return tuple(np.concatenate([x, y]) for x, y in zip(run, br))  # type: ignore[return-value]
    return tuple(np.concatenate([x[keep_run], y[keep_br]])  # type: ignore[return-value]
                 for x, y in zip(run, br))


def _merge_along(rings: _Rings, keep: np.ndarray, t: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kept boxes of a cylinder's rings (``keep``: (S, N)), each unbroken run of kept slices
    at one ring angle joined into one box from the first one's start to the last one's end.

    The slices of a cylinder at one angle share their frame and cross-section, so the joined box
    has exactly the same inner face as the slices it replaces; only the seams between them go
    (the fine slices exist to place the rim of a tee's opening, which stays where it was)."""
    pos, frame, half = [], [], []
    n_slices, n_angles = keep.shape
    for k in range(n_angles):
        col = np.concatenate([[False], keep[:, k], [False]])
        edges = np.flatnonzero(col[1:] != col[:-1])
        for first, end in zip(edges[::2], edges[1::2]):
            last = end - 1
            lo = rings.pos[first, k] - rings.half[first, k, 0] * t
            hi = rings.pos[last, k] + rings.half[last, k, 0] * t
            pos.append(0.5 * (lo + hi))
            frame.append(rings.frame[first, k])
            half.append([0.5 * float(np.dot(hi - lo, t)), rings.half[first, k, 1],
                         rings.half[first, k, 2]])
    return np.array(pos).reshape(-1, 3), np.array(frame).reshape(-1, 3, 3), np.array(half).reshape(-1, 3)


def _element_boxes(e: Element, cfg: GeometryConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions (M,3), frames (M,3,3), half sizes (M,3)) of one element's boxes."""
    if e.kind in ("straight", "reducer"):
        p0, p1 = e.ports[0].pos, e.ports[1].pos
        length = float(np.linalg.norm(p1 - p0))
        t = (p1 - p0) / length
        bounds = _slices(length, cfg.straight_slice_length)
        return _line_rings(p0, t, bounds, e.ports[0].diameter / 2.0, e.ports[1].diameter / 2.0,
                           length, cfg).flat()
    if e.kind == "corner":
        if not e.sharp:
            return _torus_rings(e, cfg).flat()
        r = e.ports[0].diameter / 2.0
        t_in, t_out = -e.ports[0].dir, e.ports[1].dir
        leg = e.bend_radius
        legs = (_mitre_leg(e.ports[0].pos, t_in, t_out, leg, r, cfg),
                _mitre_leg(e.ports[1].pos, -t_out, -t_in, leg, r, cfg))
        return tuple(np.concatenate(parts) for parts in zip(*legs))  # type: ignore[return-value]
    if e.kind == "tee":
        return _tee_boxes(e, cfg)
    raise InputError(f"elements[{e.index}].kind", f"unknown element kind {e.kind!r}")


# ---- public collision API ----------------------------------------------------------------


@lru_cache(maxsize=256)
def _local_pieces(kind: str, sharp: bool, ports: tuple[Port, ...],
                  cfg: GeometryConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes (positions relative to port 0, quats, half sizes) of an element shape, cached:
    generated networks repeat a few shapes at many places, and boxes only translate."""
    element = Element(0, kind, ports, sharp=sharp)  # type: ignore[arg-type]
    pos, frame, half = _element_boxes(element, cfg)
    quat = _mat_to_quat(frame)
    for arr in (pos, quat, half):
        arr.setflags(write=False)
    return pos, quat, half


def _pieces(e: Element, cfg: GeometryConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p0 = e.ports[0].pos
    shape = tuple(Port(vec(p.pos - p0), p.direction, p.diameter) for p in e.ports)
    pos, quat, half = _local_pieces(e.kind, e.sharp, shape, cfg)
    return pos + p0, quat, half


def clear_piece_cache() -> None:
    """Forget the cached element shapes (for benchmarks; results do not depend on the cache)."""
    _local_pieces.cache_clear()


def element_piece_arrays(element: Element, config: GeometryConfig = _DEFAULT) -> PieceArrays:
    """One element's boxes as arrays (positions, quats w-x-y-z, half sizes, element ids)."""
    pos, quat, half = _pieces(element, config)
    return pos, quat.copy(), half.copy(), np.full(len(pos), element.index, dtype=np.int64)


def collision_pieces(element: Element, config: GeometryConfig = _DEFAULT) -> list[BoxPiece]:
    """The inner wall of one element (§5.1.1) as rings of thin overlapping boxes."""
    pos, quat, half, ids = element_piece_arrays(element, config)
    return [BoxPiece(pos[i], quat[i], half[i], int(ids[i])) for i in range(len(pos))]


def network_piece_arrays(network: PipeNetwork, config: GeometryConfig = _DEFAULT) -> PieceArrays:
    """All elements' boxes as arrays (positions (N,3), quats (N,4) w-x-y-z, half sizes (N,3),
    element ids (N,)): the fast path for building a MuJoCo model every episode."""
    parts = [_pieces(e, config) for e in network.elements]
    pos = np.concatenate([p[0] for p in parts])
    quat = np.concatenate([p[1] for p in parts])
    half = np.concatenate([p[2] for p in parts])
    ids = np.concatenate([np.full(len(p[0]), e.index, dtype=np.int64)
                          for p, e in zip(parts, network.elements)])
    return pos, quat, half, ids


def network_collision_pieces(network: PipeNetwork,
                             config: GeometryConfig = _DEFAULT) -> list[BoxPiece]:
    """All elements' boxes as :class:`BoxPiece` objects (see :func:`network_piece_arrays`)."""
    pos, quat, half, ids = network_piece_arrays(network, config)
    return [BoxPiece(pos[i], quat[i], half[i], int(ids[i])) for i in range(len(pos))]
