"""Benchmark of the analytic depth camera (piratenav.sim.camera) against mujoco.mj_multiRay.

A ~10-element network (straights, a smooth corner, a reducer, a mitred corner, a tee and its
outlets), 200 camera poses along its centreline (random offsets from the axis, forward roughly
along or against the pipe, random roll). Prints one JSON object:

  camera_ms            mean time of DepthCamera.render over the poses (64×64)
  camera_ms_median / camera_ms_p95, and per pose kind (element holding the camera)
  multiray_ms          mean time of mj_multiRay for the same rays against the MuJoCo boxes of
                       piratenav.pipes.collision.network_piece_arrays (same network)
  median_abs_diff_mm   median |camera − multiRay| over rays both hit within far
  hit_agreement        fraction of rays on which both agree whether something is hit

Run: .venv/bin/python benchmarks/bench_camera.py [--frames 200] [--repeat 3]
(timings are per frame, best mean of ``repeat`` passes, one core; shared machines are noisy).
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from piratenav.pipes.elements import reference_perpendicular
from piratenav.pipes.generate import NetworkBuilder
from piratenav.pipes.network import PipeNetwork, validate_network
from piratenav.sim.camera import CameraConfig, DepthCamera

X, Y, Z = np.eye(3)


def bench_network() -> PipeNetwork:
    """Twelve elements: 2 straights, smooth corner, 2 straights, reducer + straight, mitred
    corner, straight, longitudinal tee, a straight on each outlet."""
    b = NetworkBuilder(0.1)
    ref = b.first_straight(X, 0.15, 0.1)
    ref = b.straights(ref, 1, 0.15)
    ref = b.corner(ref, Y, 0.15, False)
    ref = b.straights(ref, 2, 0.15)
    ref = b.straights(ref, 1, 0.15, reducer_after=0, reducer_diameter=0.12)
    ref = b.corner(ref, Z, 0.15, True)
    ref = b.straights(ref, 1, 0.15)
    outlets = b.tee(ref, "longitudinal", 0, 0.15)
    for o in outlets:
        b.straights(o, 1, 0.15)
    net = b.network({"generator": "bench_camera"})
    validate_network(net)
    return net


def poses(net: PipeNetwork, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, ...]]:
    paths = [(e, c) for e in net.elements for c in e.centreline(0.005)]
    lengths = np.array([c.length for _, c in paths])
    out = []
    for _ in range(n):
        e, c = paths[rng.choice(len(paths), p=lengths / lengths.sum())]
        i = rng.integers(1, len(c.points) - 1)
        tangent = c.tangents[i]
        u = reference_perpendicular(tangent)
        v = np.cross(tangent, u)
        ang = rng.uniform(0.0, 2.0 * np.pi)
        rad = 0.6 * c.diameters[i] / 2.0 * np.sqrt(rng.uniform())
        pos = c.points[i] + rad * (np.cos(ang) * u + np.sin(ang) * v)
        fwd = tangent * rng.choice([-1.0, 1.0]) + 0.3 * rng.normal(size=3)
        up = np.cross(fwd, rng.normal(size=3))
        out.append((pos, fwd, up, e.kind + ("_sharp" if e.sharp else "")))
    return out


def mujoco_model(net: PipeNetwork):  # noqa: ANN201 - mujoco types
    import mujoco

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
    return model, data, len(pos)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    import mujoco

    net = bench_network()
    cfg = CameraConfig()
    cam = DepthCamera(net, cfg)
    frames = poses(net, args.frames, np.random.default_rng(args.seed))
    for p, f, u, _ in frames[:10]:
        cam.render(p, f, u)                                    # warm the caches

    per_frame = np.full(len(frames), np.inf)
    for _ in range(args.repeat):
        for k, (p, f, u, _) in enumerate(frames):
            t0 = time.perf_counter()
            cam.render(p, f, u)
            per_frame[k] = min(per_frame[k], time.perf_counter() - t0)
    best_mean = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        for p, f, u, _ in frames:
            cam.render(p, f, u)
        best_mean = min(best_mean, (time.perf_counter() - t0) / len(frames))

    model, data, pieces = mujoco_model(net)
    n = cfg.width * cfg.height
    geomid = np.zeros(n, dtype=np.int32)
    dist = np.zeros(n)
    mr_best = np.inf
    diffs, agree = [], []
    for rep in range(args.repeat):
        total = 0.0
        for p, f, u, _ in frames:
            dirs = cam.world_directions(f, u).astype(np.float64)
            vec = np.ascontiguousarray(dirs.T).ravel()
            t0 = time.perf_counter()
            mujoco.mj_multiRay(model, data, np.asarray(p, dtype=float), vec, None, 1, -1,
                               geomid, dist, None, n, cfg.far)
            total += time.perf_counter() - t0
            if rep == 0:
                ours = cam.depth_along_rays(p, dirs.astype(np.float32))
                theirs = np.where(dist < 0.0, np.inf, dist)
                both = np.isfinite(ours) & np.isfinite(theirs)
                diffs.append(np.abs(ours[both] - theirs[both]))
                agree.append(np.mean(np.isfinite(ours) == np.isfinite(theirs)))
        mr_best = min(mr_best, total / len(frames))

    kinds = sorted({k for *_, k in frames})
    kind_of = np.array([k for *_, k in frames])
    out = {
        "device": platform.processor() or platform.machine(),
        "elements": len(net.elements),
        "frames": len(frames),
        "image": [cfg.height, cfg.width],
        "camera_ms": round(best_mean * 1e3, 4),
        "camera_ms_median": round(float(np.median(per_frame)) * 1e3, 4),
        "camera_ms_p95": round(float(np.percentile(per_frame, 95)) * 1e3, 4),
        "camera_ms_by_kind": {k: round(float(np.mean(per_frame[kind_of == k])) * 1e3, 4)
                              for k in kinds},
        "multiray_ms": round(mr_best * 1e3, 4),
        "multiray_pieces": pieces,
        "speedup": round(mr_best / best_mean, 2),
        "median_abs_diff_mm": round(float(np.median(np.concatenate(diffs))) * 1e3, 4),
        "hit_agreement": round(float(np.mean(agree)), 5),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
