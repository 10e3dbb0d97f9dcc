"""Triangle meshes of the pipe elements of §5.1.1: watertight solids of the walls (inner and
outer surfaces, end annuli), for pictures and STL export — not for collision (MuJoCo's pieces are
in :mod:`piratenav.pipes.collision`)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh

from piratenav.errors import InputError
from piratenav.io import atomic_write_bytes
from piratenav.pipes.elements import Element, perpendicular_frame, unit
from piratenav.pipes.network import WALL_THICKNESS, PipeNetwork

__all__ = ["element_mesh", "export_stl", "network_mesh"]


def _tube_mesh(inner: np.ndarray, outer: np.ndarray) -> trimesh.Trimesh:
    """A watertight wall from rings of vertices (S, K, 3) inner and outer (same winding about
    the path: angle increasing counter-clockwise seen looking along the path), closed by end
    annuli."""
    s, k = inner.shape[:2]
    verts = np.concatenate([inner.reshape(-1, 3), outer.reshape(-1, 3)])
    off = s * k
    i = np.arange(s - 1)[:, None]
    j = np.arange(k)[None, :]
    a = i * k + j
    b = i * k + (j + 1) % k
    c = (i + 1) * k + (j + 1) % k
    d = (i + 1) * k + j
    a, b, c, d = (x.ravel() for x in (a, b, c, d))
    # outer wall faces outward, inner wall faces the bore
    faces = [np.stack([a + off, b + off, c + off], 1), np.stack([a + off, c + off, d + off], 1),
             np.stack([a, c, b], 1), np.stack([a, d, c], 1)]
    j = np.arange(k)
    jn = (j + 1) % k
    # start annulus faces backwards (−path), end annulus forwards
    faces += [np.stack([j, jn + off, j + off], 1), np.stack([j, jn, jn + off], 1)]
    e0 = (s - 1) * k
    faces += [np.stack([e0 + j, e0 + j + off, e0 + jn + off], 1),
              np.stack([e0 + j, e0 + jn + off, e0 + jn], 1)]
    return trimesh.Trimesh(verts, np.concatenate(faces), process=True)


def _rings(centres: np.ndarray, a: np.ndarray, b: np.ndarray, radius: np.ndarray,
           segments: int) -> np.ndarray:
    """(S, K, 3) circle vertices: centres (S,3), perpendiculars a, b (S,3), radii (S,)."""
    theta = 2.0 * np.pi * np.arange(segments) / segments
    c, s = np.cos(theta)[None, :, None], np.sin(theta)[None, :, None]
    return centres[:, None, :] + radius[:, None, None] * (c * a[:, None, :] + s * b[:, None, :])


def _straight_mesh(p0: np.ndarray, p1: np.ndarray, r0: float, r1: float, segments: int,
                   wall: float) -> trimesh.Trimesh:
    t = unit(p1 - p0)
    a, b = perpendicular_frame(t)
    cen = np.stack([p0, p1])
    aa, bb = np.stack([a, a]), np.stack([b, b])
    radius = np.array([r0, r1])
    return _tube_mesh(_rings(cen, aa, bb, radius, segments),
                      _rings(cen, aa, bb, radius + wall, segments))


def _corner_mesh(e: Element, segments: int, wall: float) -> trimesh.Trimesh:
    p0, p1 = e.ports[0].pos, e.ports[1].pos
    t_in, t_out = -e.ports[0].dir, e.ports[1].dir
    big_r = e.bend_radius
    r = e.ports[0].diameter / 2.0
    b = np.cross(t_in, t_out)  # the bend's axis; (t_out, b, t_in) is right-handed
    if e.sharp:
        vertex = p0 + big_r * t_in
        theta = 2.0 * np.pi * np.arange(segments) / segments
        c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
        out = []
        for rad in (r, r + wall):
            lat = rad * (c * t_out + s * b)  # offset around leg 1's axis
            ring0 = p0 + lat
            # the mitre plane x + y = 0 (x along t_in past the vertex, y along t_out)
            ring1 = vertex - rad * c * t_in + rad * s * b + rad * c * t_out
            ring2 = p1 - rad * c * t_in + rad * s * b
            out.append(np.stack([ring0, ring1, ring2]))
        return _tube_mesh(out[0], out[1])
    centre0 = p0 + big_r * t_out
    n = max(2, int(np.ceil(segments / 4.0))) + 1
    phi = np.linspace(0.0, np.pi / 2.0, n)[:, None]
    e_out = -np.cos(phi) * t_out + np.sin(phi) * t_in
    pts = centre0 + big_r * e_out
    tan = np.sin(phi) * t_out + np.cos(phi) * t_in
    aa = -e_out
    bb = np.cross(tan, aa)
    rings = [_rings(pts, aa, bb, np.full(n, rad), segments) for rad in (r, r + wall)]
    return _tube_mesh(rings[0], rings[1])


def _cylinder(p0: np.ndarray, p1: np.ndarray, radius: float, segments: int) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, segment=np.stack([p0, p1]), sections=segments)


def _tee_mesh(e: Element, segments: int, wall: float) -> trimesh.Trimesh:
    p0, p1, p2 = (port.pos for port in e.ports)
    r = e.ports[0].diameter / 2.0
    centre = 0.5 * (p0 + p1)
    t_run, t_br = unit(p1 - p0), unit(p2 - centre)
    eps = max(1e-3, 0.05 * r)  # bores poke out of the ends so the difference opens them
    outer = trimesh.boolean.union([_cylinder(p0, p1, r + wall, segments),
                                   _cylinder(centre, p2, r + wall, segments)], engine="manifold")
    bores = trimesh.boolean.union([_cylinder(p0 - eps * t_run, p1 + eps * t_run, r, segments),
                                   _cylinder(centre, p2 + eps * t_br, r, segments)],
                                  engine="manifold")
    return trimesh.boolean.difference([outer, bores], engine="manifold")


def element_mesh(element: Element, segments: int = 32,
                 wall_thickness: float = WALL_THICKNESS) -> trimesh.Trimesh:
    """A watertight solid of one element's wall (§5.1.1): inner and outer surfaces, end annuli."""
    if segments < 3:
        raise InputError("segments", f"must be at least 3, got {segments}")
    if not wall_thickness > 0.0:
        raise InputError("wall_thickness", f"must be positive, got {wall_thickness}")
    e = element
    if e.kind in ("straight", "reducer"):
        return _straight_mesh(e.ports[0].pos, e.ports[1].pos, e.ports[0].diameter / 2.0,
                              e.ports[1].diameter / 2.0, segments, wall_thickness)
    if e.kind == "corner":
        return _corner_mesh(e, segments, wall_thickness)
    if e.kind == "tee":
        return _tee_mesh(e, segments, wall_thickness)
    raise InputError(f"elements[{e.index}].kind", f"unknown element kind {e.kind!r}")


def network_mesh(network: PipeNetwork, segments: int = 32,
                 wall_thickness: float = WALL_THICKNESS) -> trimesh.Trimesh:
    """All elements' meshes concatenated (each a watertight solid; not unioned)."""
    meshes = [element_mesh(e, segments, wall_thickness) for e in network.elements]
    return trimesh.util.concatenate(meshes)


def export_stl(network: PipeNetwork, path: str | os.PathLike[str], segments: int = 32,
               wall_thickness: float = WALL_THICKNESS) -> Path:
    """Write the network's mesh as binary STL, atomically (temp file, then rename)."""
    data = network_mesh(network, segments, wall_thickness).export(file_type="stl")
    return atomic_write_bytes(path, data)
