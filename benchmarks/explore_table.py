"""Frontier exploration of fresh closed networks (§5.3.4): explored %, sim time, recoveries,
map errors; writes results/explore.md and results/explore.json.

Usage: PYTHONPATH=src python benchmarks/explore_table.py --networks 8 --max-sim-time 400
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from piratenav.missions.score import run_explore
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--networks", type=int, default=8)
    ap.add_argument("--max-sim-time", type=float, default=400.0)
    ap.add_argument("--first-seed", type=int, default=1000)
    args = ap.parse_args()
    rows = []
    t0 = time.perf_counter()
    for k in range(args.networks):
        seed = args.first_seed + k
        loops = 1 + k % 2
        net = generate(NetworkConfig.from_options(closed=True, loops=loops, p_transversal=0.75),
                       np.random.default_rng(seed))
        result, _ = run_explore(net, seed=seed, max_sim_time=args.max_sim_time)
        row = {"seed": seed, "loops": loops, **result.to_dict()}
        row.pop("visited")
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "map"}), flush=True)
    wall = time.perf_counter() - t0
    cmd = (f"PYTHONPATH=src python benchmarks/explore_table.py --networks {args.networks} "
           f"--max-sim-time {args.max_sim_time:g} --first-seed {args.first_seed}")
    summary = {"command": cmd, "networks": len(rows),
               "mean_explored_percent": round(float(np.mean([r["explored_percent"] for r in rows])), 2),
               "maps_correct": sum(r["map_correct"] for r in rows), "wall_time": round(wall, 1),
               "machine": f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"}
    with open("results/explore.json", "w") as f:
        json.dump({"summary": summary, "runs": rows}, f, indent=1)
    lines = ["# Frontier exploration of closed networks", "",
             "Fresh closed networks (`closed=True`, loops alternating 1/2, `p_transversal=0.75`, §5.3.4),",
             "explored by the frontier explorer through the robot's sensors only (`piratenav.missions`).",
             "", f"Reproduce: `{cmd}`  ", f"Machine: {summary['machine']}; wall time {summary['wall_time']} s.", "",
             f"Mean explored: {summary['mean_explored_percent']}%; correct maps: "
             f"{summary['maps_correct']}/{summary['networks']}.", "",
             "| seed | loops | explored % | sim time (s) | recoveries | end | map errors |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['seed']} | {r['loops']} | {r['explored_percent']} | {r['sim_time']} | "
                     f"{r['recoveries']} | {r['reason']} | {'; '.join(r['map_errors']) or 'none'} |")
    with open("results/explore.md", "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
