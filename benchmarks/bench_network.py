"""Generation and collision-piece timings for 10- and 50-segment networks (prints JSON).

    .venv/bin/python benchmarks/bench_network.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate
from piratenav.pipes.collision import GeometryConfig, clear_piece_cache, network_piece_arrays


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    out: dict[str, object] = {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
                              "repeats": args.repeats}
    geometry = GeometryConfig()
    for segments in (10, 50):
        cfg = NetworkConfig(segments=segments)
        seeds = iter(range(10**6))
        out[f"generate_{segments}_ms"] = round(
            _median_ms(lambda: generate(cfg, np.random.default_rng(next(seeds))), args.repeats), 3)
        net = generate(cfg, np.random.default_rng(0))
        out[f"elements_{segments}"] = len(net.elements)
        out[f"pieces_{segments}"] = int(len(network_piece_arrays(net, geometry)[0]))
        out[f"pieces_{segments}_ms"] = round(
            _median_ms(lambda: network_piece_arrays(net, geometry), args.repeats), 3)
        clear_piece_cache()
        out[f"pieces_{segments}_uncached_ms"] = round(
            _median_ms(lambda: (clear_piece_cache(), network_piece_arrays(net, geometry)), args.repeats), 3)
    closed = NetworkConfig(closed=True, loops=2)
    out["generate_closed_2_loops_ms"] = round(
        _median_ms(lambda: generate(closed, np.random.default_rng(next(seeds))), args.repeats), 3)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
