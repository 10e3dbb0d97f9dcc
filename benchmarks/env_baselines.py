"""Success of the scripted baseline on each sub-policy environment, on fresh seeds (issue #4).

    MUJOCO_GL=egl .venv/bin/python benchmarks/env_baselines.py [--episodes N] [--out results/env_baselines.json]

Seeds start at 10**6 (training runs draw below that), so the figures are on scenarios a learned
policy never trained on. Writes JSON and a markdown table beside it.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import gymnasium as gym
import mujoco

import piratenav  # noqa: F401  (registers the environments)
from piratenav.tasks import TASKS
from piratenav.envs.baseline import success_rate
from piratenav.io import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
IDS = tuple(row.env_id for row in TASKS)
FIRST_SEED = 10**6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "env_baselines.json")
    args = ap.parse_args()
    rows = {}
    t_all = time.perf_counter()
    for env_id in IDS:
        env = gym.make(env_id).unwrapped
        t0 = time.perf_counter()
        rows[env_id] = success_rate(env, range(FIRST_SEED, FIRST_SEED + args.episodes))
        rows[env_id]["wall_s"] = round(time.perf_counter() - t0, 1)
        env.close()
        print(env_id, rows[env_id], flush=True)
    doc = {"command": f"MUJOCO_GL=egl .venv/bin/python benchmarks/env_baselines.py --episodes {args.episodes}",
           "machine": f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
                      f"MuJoCo {mujoco.__version__}",
           "seeds": [FIRST_SEED, FIRST_SEED + args.episodes - 1],
           "wall_s": round(time.perf_counter() - t_all, 1), "results": rows}
    atomic_write_text(args.out, json.dumps(doc, indent=1) + "\n")
    lines = ["# Scripted baseline per sub-policy environment", "",
             f"Reproduce: `{doc['command']}`  ", f"Machine: {doc['machine']}; seeds "
             f"{doc['seeds'][0]}–{doc['seeds'][1]} (never used in training); wall {doc['wall_s']} s.", "",
             "| env | episodes | success | wrong target | mean sim time (s) |", "|---|---|---|---|---|"]
    for env_id, r in rows.items():
        lines.append(f"| {env_id} | {r['episodes']} | {100 * r['success']:.0f}% | "
                     f"{100 * r['wrong_target']:.0f}% | {r['mean_sim_time']:.1f} |")
    atomic_write_text(args.out.with_suffix(".md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
