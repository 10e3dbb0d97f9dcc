"""An independent checker for ``piratenav.network`` version 1 documents.

Written from the format description alone and deliberately free of any ``piratenav`` import
(only json, math and numpy; sys/os for the command line), so it can catch mistakes that the
package's own loader shares with its generator.

    python tests/pipes/independent_validator.py NET.json [DIR ...] [--any-direction]

prints every problem of every file (a folder means its ``*.json`` files) and exits 1 if any.
"""

from __future__ import annotations

import json
import math

import numpy as np

FORMAT = "piratenav.network"
VERSION = 1
PORTS = {"straight": 2, "corner": 2, "reducer": 2, "tee": 3}
POS_TOL = 1e-6
DIR_TOL = 1e-6
DIA_TOL = 1e-12
WALL = 0.005
SAMPLE = 0.01
SLACK = 0.01


# ---- small helpers -------------------------------------------------------------------------


def _is_int(x: object) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _is_num(x: object) -> bool:
    return (isinstance(x, (int, float)) and not isinstance(x, bool)) and math.isfinite(x)


def _vec3(x: object) -> np.ndarray | None:
    if isinstance(x, list) and len(x) == 3 and all(_is_num(v) for v in x):
        return np.array(x, dtype=float)
    return None


def _ref(x: object) -> tuple[int, int] | None:
    if isinstance(x, list) and len(x) == 2 and all(_is_int(v) for v in x):
        return (x[0], x[1])
    return None


class _Port:
    def __init__(self, p: np.ndarray, d: np.ndarray, dia: float) -> None:
        self.p, self.d, self.dia = p, d, dia


class _Elem:
    def __init__(self, index: int, kind: str, ports: list[_Port], sharp: bool) -> None:
        self.index, self.kind, self.ports, self.sharp = index, kind, ports, sharp
        self.shape_ok = True

    @property
    def radius(self) -> float:
        """Outer radius (largest port)."""
        return max(p.dia for p in self.ports) / 2.0 + WALL


def _line(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = max(2, math.ceil(float(np.linalg.norm(b - a)) / SAMPLE) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return a[None, :] * (1.0 - t) + b[None, :] * t


def centreline_samples(e: _Elem) -> np.ndarray:
    """Points along the element's centreline, at most ``SAMPLE`` apart."""
    p = [q.p for q in e.ports]
    if e.kind in ("straight", "reducer"):
        return _line(p[0], p[1])
    if e.kind == "tee":
        return np.vstack([_line(p[0], p[1]), _line((p[0] + p[1]) / 2.0, p[2])])
    d0, d1 = e.ports[0].d, e.ports[1].d
    r = float(np.dot(p[1] - p[0], d1 - d0)) / 2.0
    if e.sharp:
        corner = p[0] - r * d0
        return np.vstack([_line(p[0], corner), _line(corner, p[1])])
    centre = p[0] + r * d1
    n = max(3, math.ceil(r * math.pi / 2.0 / SAMPLE) + 1)
    phi = np.linspace(0.0, math.pi / 2.0, n)[:, None]
    return centre[None, :] - r * np.cos(phi) * d1[None, :] - r * np.sin(phi) * d0[None, :]


# ---- per-element checks --------------------------------------------------------------------


def _parse_element(k: int, raw: object, problems: list[str]) -> _Elem | None:
    where = f"elements[{k}]"
    if not isinstance(raw, dict):
        problems.append(f"{where}: not an object")
        return None
    ok = True
    if raw.get("index") != k or not _is_int(raw.get("index")):
        problems.append(f"{where}.index: is {raw.get('index')!r}, expected {k} "
                        "(indices 0..n-1 in order)")
    kind = raw.get("kind")
    if not isinstance(kind, str) or kind not in PORTS:
        problems.append(f"{where}.kind: {kind!r} is not one of {sorted(PORTS)}")
        return None
    sharp = raw.get("sharp", False)
    if not isinstance(sharp, bool):
        problems.append(f"{where}.sharp: must be true or false")
        sharp = False
    if "rotation" in raw and raw["rotation"] is not None and (
            not _is_int(raw["rotation"]) or not 0 <= raw["rotation"] <= 3):
        problems.append(f"{where}.rotation: must be an integer 0..3")
    if "orientation" in raw and raw["orientation"] not in (None, "longitudinal", "transversal"):
        problems.append(f"{where}.orientation: must be 'longitudinal' or 'transversal'")
    if "entry_port" in raw and (not _is_int(raw["entry_port"])
                                or not 0 <= raw["entry_port"] < PORTS[kind]):
        problems.append(f"{where}.entry_port: must be a port of the element")
    ports_raw = raw.get("ports")
    if not isinstance(ports_raw, list):
        problems.append(f"{where}.ports: missing or not a list")
        return None
    if len(ports_raw) != PORTS[kind]:
        problems.append(f"{where}.ports: a {kind} has {PORTS[kind]} ports, found {len(ports_raw)}")
        return None
    ports = []
    for j, pr in enumerate(ports_raw):
        pw = f"{where}.ports[{j}]"
        if not isinstance(pr, dict):
            problems.append(f"{pw}: not an object")
            ok = False
            continue
        pos, dirn, dia = _vec3(pr.get("position")), _vec3(pr.get("direction")), pr.get("diameter")
        if pos is None:
            problems.append(f"{pw}.position: must be 3 finite numbers")
            ok = False
        if dirn is None:
            problems.append(f"{pw}.direction: must be 3 finite numbers")
            ok = False
        elif abs(float(np.linalg.norm(dirn)) - 1.0) > DIR_TOL:
            problems.append(f"{pw}.direction: not a unit vector "
                            f"(length {np.linalg.norm(dirn):.9g})")
            ok = False
        if not _is_num(dia) or dia <= 0:
            problems.append(f"{pw}.diameter: must be a positive number")
            ok = False
        if ok:
            ports.append(_Port(pos, dirn, float(dia)))
    if not ok:
        return None
    e = _Elem(k, kind, ports, sharp)
    before = len(problems)
    _check_shape(e, where, problems)
    e.shape_ok = len(problems) == before
    return e


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= DIA_TOL * max(1.0, abs(a), abs(b))


def _check_run(e: _Elem, where: str, problems: list[str]) -> None:
    """Ports 0 and 1 face opposite ways and port 1 lies ahead of port 0 along its direction."""
    a, b = e.ports[0], e.ports[1]
    if float(np.dot(a.d, b.d)) > -1.0 + DIR_TOL:
        problems.append(f"{where}.ports[1].direction: not opposite to port 0's")
        return
    gap = b.p - a.p
    length = float(np.dot(gap, b.d))
    off_axis = float(np.linalg.norm(gap - length * b.d))
    if length <= POS_TOL:
        problems.append(f"{where}.ports[1].position: not ahead of port 0 (length {length:.6g} m)")
    elif off_axis > POS_TOL:
        problems.append(f"{where}.ports[1].position: {off_axis:.3g} m off the axis through port 0")


def _check_shape(e: _Elem, where: str, problems: list[str]) -> None:
    p = [q.p for q in e.ports]
    d = [q.d for q in e.ports]
    dia = [q.dia for q in e.ports]
    if e.kind in ("straight", "reducer"):
        _check_run(e, where, problems)
        if e.kind == "straight" and not _same(dia[0], dia[1]):
            problems.append(f"{where}.ports[1].diameter: a straight keeps its diameter "
                            f"({dia[0]} vs {dia[1]})")
        if e.kind == "reducer" and _same(dia[0], dia[1]):
            problems.append(f"{where}.ports[1].diameter: a reducer must change the diameter")
    elif e.kind == "corner":
        if abs(float(np.dot(d[0], d[1]))) > DIR_TOL:
            problems.append(f"{where}.ports[1].direction: not perpendicular to port 0's")
            return
        # p1 = p0 + r (-d0 + d1): least squares r, then the residual
        u = d[1] - d[0]
        r = float(np.dot(p[1] - p[0], u)) / float(np.dot(u, u))
        miss = float(np.linalg.norm(p[1] - p[0] - r * u))
        if r <= POS_TOL or miss > POS_TOL:
            problems.append(f"{where}.ports[1].position: not port 0 + r(-dir0 + dir1) with r > 0 "
                            f"(r = {r:.6g}, off by {miss:.3g} m)")
        elif not e.sharp and r <= dia[0] / 2.0:
            problems.append(f"{where}: bend radius {r:.6g} m not larger than the pipe radius")
        if not _same(dia[0], dia[1]):
            problems.append(f"{where}.ports[1].diameter: a corner keeps its diameter")
    else:  # tee
        _check_run(e, where, problems)
        mid = (p[0] + p[1]) / 2.0
        half = float(np.linalg.norm(p[1] - p[0])) / 2.0
        arm = p[2] - mid
        along = float(np.dot(arm, d[2]))
        if abs(float(np.dot(d[2], d[1]))) > DIR_TOL:
            problems.append(f"{where}.ports[2].direction: "
                            "the branch is not perpendicular to the run")
        elif along <= POS_TOL or float(np.linalg.norm(arm - along * d[2])) > POS_TOL:
            problems.append(f"{where}.ports[2].position: the branch does not leave the run's "
                            "midpoint along its direction")
        elif along <= dia[2] / 2.0 or half <= dia[2] / 2.0:
            problems.append(f"{where}: the branch ({along:.6g} m) and half run ({half:.6g} m) "
                            "must exceed the pipe radius")
        if not (_same(dia[0], dia[1]) and _same(dia[0], dia[2])):
            problems.append(f"{where}.ports: a tee's three diameters must be equal {dia}")


# ---- the whole document --------------------------------------------------------------------


def validate(doc: dict, *, axis_aligned: bool = True) -> list[str]:
    """Every problem found in a ``piratenav.network`` v1 document (empty when valid).

    ``axis_aligned`` (generated networks) also requires every direction to be ±X, ±Y or ±Z.
    """
    problems: list[str] = []
    if not isinstance(doc, dict):
        return ["document: not a JSON object"]
    if doc.get("format") != FORMAT:
        problems.append(f"format: {doc.get('format')!r}, expected {FORMAT!r}")
    if doc.get("version") != VERSION or not _is_int(doc.get("version")):
        problems.append(f"version: {doc.get('version')!r}, expected {VERSION}")
    if not _is_num(doc.get("nominal_diameter")) or doc["nominal_diameter"] <= 0:
        problems.append("nominal_diameter: must be a positive number")
    if "meta" in doc and not isinstance(doc["meta"], dict):
        problems.append("meta: must be an object")
    raw_elements = doc.get("elements")
    if not isinstance(raw_elements, list) or not raw_elements:
        problems.append("elements: must be a non-empty list")
        return problems
    n = len(raw_elements)
    elems = [_parse_element(k, raw, problems) for k, raw in enumerate(raw_elements)]
    n_ports = [PORTS.get(r.get("kind"), 0) if isinstance(r, dict) and isinstance(r.get("kind"), str)
               else 0 for r in raw_elements]

    if axis_aligned:
        for e in elems:
            for j, q in enumerate(e.ports if e else []):
                if not np.allclose(np.sort(np.abs(q.d)), [0.0, 0.0, 1.0], atol=DIR_TOL):
                    problems.append(f"elements[{e.index}].ports[{j}].direction: {q.d.tolist()} "
                                    "is not along ±X, ±Y or ±Z")

    # connections
    used: dict[tuple[int, int], int] = {}
    links: list[tuple[int, int]] = []
    raw_conn = doc.get("connections")
    if not isinstance(raw_conn, list):
        problems.append("connections: must be a list")
        raw_conn = []
    for c, raw in enumerate(raw_conn):
        where = f"connections[{c}]"
        refs = [_ref(x) for x in raw] if isinstance(raw, list) and len(raw) == 2 else None
        if refs is None or None in refs:
            problems.append(f"{where}: must be [[element, port], [element, port]]")
            continue
        good = True
        for side, (i, q) in enumerate(refs):
            if not (0 <= i < n and 0 <= q < n_ports[i]):
                problems.append(f"{where}[{side}]: element {i} has no port {q}")
                good = False
            elif (i, q) in used:
                problems.append(f"{where}[{side}]: port [{i}, {q}] already used by "
                                f"connections[{used[(i, q)]}]")
            else:
                used[(i, q)] = c
        if not good:
            continue
        (i, q), (j, s) = refs
        if i == j:
            problems.append(f"{where}: joins element {i} to itself")
            continue
        links.append((i, j))
        a = elems[i].ports[q] if elems[i] else None
        b = elems[j].ports[s] if elems[j] else None
        if a is None or b is None:
            continue  # the element's ports could not be read; already reported
        gap = float(np.linalg.norm(a.p - b.p))
        if gap > POS_TOL:
            problems.append(f"{where}: ports [{i}, {q}] and [{j}, {s}] are {gap:.6g} m apart")
        if float(np.dot(a.d, b.d)) > -1.0 + DIR_TOL:
            problems.append(f"{where}: ports [{i}, {q}] and [{j}, {s}] do not face each other")
        if not _same(a.dia, b.dia):
            problems.append(f"{where}: ports [{i}, {q}] and [{j}, {s}] differ in diameter "
                            f"({a.dia} vs {b.dia})")

    # start and reachability
    start = _ref(doc.get("start"))
    if start is None:
        problems.append("start: must be [element, port]")
    elif not (0 <= start[0] < n and 0 <= start[1] < n_ports[start[0]]):
        problems.append(f"start: element {start[0]} has no port {start[1]}")
        start = None
    elif start in used:
        problems.append(f"start: port {list(start)} is connected (connections[{used[start]}]); "
                        "the start must be open")
    if start is not None:
        adj: dict[int, set[int]] = {k: set() for k in range(n)}
        for i, j in links:
            adj[i].add(j)
            adj[j].add(i)
        seen, todo = {start[0]}, [start[0]]
        while todo:
            for j in adj[todo.pop()]:
                if j not in seen:
                    seen.add(j)
                    todo.append(j)
        lost = sorted(set(range(n)) - seen)
        if lost:
            problems.append(f"elements {lost}: not reachable from the start element {start[0]}")

    problems.extend(overlaps(elems, links))
    return problems


def overlaps(elems: list[_Elem | None], links: list[tuple[int, int]]) -> list[str]:
    """Pairs of non-adjacent elements whose pipes (inner diameter plus wall) overlap.

    Centreline samples closer than the sum of the outer radii, less the sampling slack, are a
    clash. For two elements joined through a common neighbour C (a short reducer, a corner, a
    tee), sample pairs that both lie within that distance of the joints with C are the
    legitimate joint and are not counted. Elements with problems of their own are skipped.
    """
    good = {e.index: e for e in elems if e is not None and e.shape_ok}
    if not good:
        return []
    adj: dict[int, set[int]] = {k: set() for k in good}
    for i, j in links:
        if i in good and j in good:
            adj[i].add(j)
            adj[j].add(i)
    # where adjacent elements meet: their coinciding port positions
    meet: dict[frozenset[int], list[np.ndarray]] = {}
    for a in good:
        for b in adj[a]:
            for qa in good[a].ports:
                if any(float(np.linalg.norm(qa.p - qb.p)) <= POS_TOL for qb in good[b].ports):
                    meet.setdefault(frozenset((a, b)), []).append(qa.p)
    keys = sorted(good)
    samples = [centreline_samples(good[k]) for k in keys]
    radius = np.array([good[k].radius for k in keys])
    lo = np.array([s.min(axis=0) for s in samples])
    hi = np.array([s.max(axis=0) for s in samples])
    reach = radius[:, None] + radius[None, :] - SLACK
    gap = np.maximum(lo[:, None, :] - hi[None, :, :], lo[None, :, :] - hi[:, None, :]).max(axis=2)
    out = []
    for x, y in zip(*np.nonzero(np.triu(gap < reach, k=1))):
        a, b = keys[x], keys[y]
        if b in adj[a]:
            continue
        sa, sb = samples[x], samples[y]
        dist = np.linalg.norm(sa[:, None, :] - sb[None, :, :], axis=2)
        close = dist < reach[x, y]
        for c in adj[a] & adj[b]:
            pj = np.array(meet.get(frozenset((a, c)), []) + meet.get(frozenset((b, c)), []))
            if not len(pj) or not close.any():
                continue
            zone = radius[x] + radius[y]
            near_a = (np.linalg.norm(sa[:, None, :] - pj[None], axis=2) < zone).any(axis=1)
            near_b = (np.linalg.norm(sb[:, None, :] - pj[None], axis=2) < zone).any(axis=1)
            close &= ~(near_a[:, None] & near_b[None, :])
        if close.any():
            k = np.unravel_index(np.argmin(np.where(close, dist, np.inf)), dist.shape)
            out.append(f"elements {a} and {b}: intersect (centrelines {dist[k]:.4g} m apart near "
                       f"{np.round(sa[k[0]], 4).tolist()}, pipes need {reach[x, y] + SLACK:.4g} m)")
    return out


def _main(argv: list[str]) -> int:
    import os
    import sys

    axis_aligned = "--any-direction" not in argv
    paths = [a for a in argv if a != "--any-direction"]
    if not paths:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    files = []
    for p in paths:
        if os.path.isdir(p):
            files.extend(sorted(os.path.join(p, f) for f in os.listdir(p) if f.endswith(".json")))
        else:
            files.append(p)
    bad = 0
    for f in files:
        try:
            with open(f) as fh:
                problems = validate(json.load(fh), axis_aligned=axis_aligned)
        except (OSError, ValueError) as err:
            problems = [f"cannot read: {err}"]
        if problems:
            bad += 1
            print(f"{f}: {len(problems)} problem(s)")
            for line in problems:
                print(f"  {line}")
    print(f"{len(files) - bad}/{len(files)} valid")
    return 1 if bad else 0


if __name__ == "__main__":
    import sys

    sys.exit(_main(sys.argv[1:]))
