"""Exploration of fresh closed networks (§5.3.4): explored %, sim time, recoveries, map errors;
writes OUT.md and OUT.json (default results/explore). ``--top`` picks the top level that chooses
the outlet at a junction (§4.5): the frontier explorer (default), the learned policy of
``piratenav/Explore-v0`` (the shipped one, or ``--policy PATH``) or a random choice (chance).

Usage: PYTHONPATH=src python benchmarks/explore_table.py --networks 8 --max-sim-time 400
       PYTHONPATH=src python benchmarks/explore_table.py --networks 30 --out results/explore_30
       PYTHONPATH=src python benchmarks/explore_table.py --top learned --out results/explore_learned
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from piratenav.missions.score import TOPS, run_explore
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.generate import generate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--networks", type=int, default=8)
    ap.add_argument("--max-sim-time", type=float, default=400.0)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--out", default="results/explore", help="OUT.md and OUT.json to write")
    ap.add_argument("--top", choices=TOPS, default="frontier",
                    help="the top level choosing the outlets (default frontier)")
    ap.add_argument("--policy", help="with --top learned: a policy zip (default the shipped one)")
    args = ap.parse_args()
    if args.policy is not None and args.top != "learned":
        ap.error("--policy needs --top learned")
    rows = []
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    for k in range(args.networks):
        seed = args.first_seed + k
        loops = 1 + k % 2
        net = generate(NetworkConfig.from_options(closed=True, loops=loops, p_transversal=0.75),
                       np.random.default_rng(seed))
        result, _ = run_explore(net, seed=seed, max_sim_time=args.max_sim_time, top=args.top,
                                policy=args.policy)
        row = {"seed": seed, "loops": loops, **result.to_dict(),
               "last_event": result.log[-1] if result.log else ""}
        row.pop("visited")
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "map"}), flush=True)
    wall = time.perf_counter() - t0
    cmd = (f"PYTHONPATH=src python benchmarks/explore_table.py --networks {args.networks} "
           f"--max-sim-time {args.max_sim_time:g} --first-seed {args.first_seed}"
           + ("" if args.top == "frontier" else f" --top {args.top}")
           + ("" if args.policy is None else f" --policy {args.policy}")
           + ("" if args.out == "results/explore" else f" --out {args.out}"))
    summary = {"command": cmd, "top": args.top, "networks": len(rows),
               "mean_explored_percent": round(float(np.mean([r["explored_percent"] for r in rows])), 2),
               "maps_correct": sum(r["map_correct"] for r in rows), "wall_time": round(wall, 1),
               "mean_sim_time": round(float(np.mean([r["sim_time"] for r in rows])), 1),
               "recoveries": sum(r["recoveries"] for r in rows),
               "load_average": [round(load_before, 1), round(os.getloadavg()[0], 1)],
               "machine": f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"}
    met = (summary["mean_explored_percent"] >= 90.0
           and summary["maps_correct"] >= 7 / 8 * summary["networks"])
    with open(f"{args.out}.json", "w") as f:
        json.dump({"summary": summary, "runs": rows}, f, indent=1)
    who = {"frontier": ("Frontier", "the frontier explorer"),
           "learned": ("Learned", "the frontier explorer's loop with the learned top level "
                                  "(`piratenav/Explore-v0`, §4.5) choosing the outlets"),
           "random": ("Random-choice", "the frontier explorer's loop with a uniformly random "
                                       "choice of outlet (chance)")}[args.top]
    lines = [f"# {who[0]} exploration of closed networks", "",
             "Fresh closed networks (`closed=True`, loops alternating 1/2, `p_transversal=0.75`, §5.3.4),",
             f"explored by {who[1]} through the robot's sensors only (`piratenav.missions`).",
             "", f"Reproduce: `{cmd}`  ", f"Machine: {summary['machine']}; wall time {summary['wall_time']} s "
             f"(1-minute load average {summary['load_average'][0]} at the start, "
             f"{summary['load_average'][1]} at the end).", "",
             f"Mean explored: {summary['mean_explored_percent']}%; correct maps: "
             f"{summary['maps_correct']}/{summary['networks']}; mean sim time "
             f"{summary['mean_sim_time']} s; recoveries {summary['recoveries']} in all.", "",
             f"Targets (≥ 90% visited on average, a correct map on ≥ 7 in 8 networks): "
             f"**{'met' if met else 'not met'}**.", "",
             "| seed | loops | explored % | sim time (s) | recoveries | end | last event | map errors |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        last = "" if r["reason"] == "explored" else r["last_event"]
        lines.append(f"| {r['seed']} | {r['loops']} | {r['explored_percent']} | {r['sim_time']} | "
                     f"{r['recoveries']} | {r['reason']} | {last} | "
                     f"{'; '.join(r['map_errors']) or 'none'} |")
    with open(f"{args.out}.md", "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
