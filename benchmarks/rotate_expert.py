"""The per-step scripted roll (:class:`piratenav.envs.rotate_expert.RotateExpert`, a DAgger
labeller for Rotate-v0) acting alone through ``env.step`` on the evaluation seeds.

    MUJOCO_GL=egl .venv/bin/python benchmarks/rotate_expert.py [--episodes 50] [--seed 2]
        [--start 0] [--trace] [--json]

The env: ``action_space="6+2+2"``, domain randomisation on, success ``held`` for both halves;
episode ``k`` has seed ``eval_seed(seed, k)`` (seed 0 is the test set, 1 the selection set).
Prints success per configuration (``env.episode.configuration``), the mean simulated time of
the episodes and of the successful ones, and the failures; ``--trace`` prints each episode's
moves (phase, sim time, roll errors).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter

ENV = {"randomize": True, "success_rule": "held", "success_halves": "both",
       "action_space": "6+2+2"}


def main(argv: list[str] | None = None) -> int:
    import gymnasium as gym
    import numpy as np

    import piratenav  # noqa: F401  (registers the ids)
    from piratenav.envs.rotate_expert import RotateExpert
    from piratenav.rl.envs import eval_seed

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--start", type=int, default=0, help="first episode index k")
    ap.add_argument("--trace", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    env = gym.make("piratenav/Rotate-v0", **ENV).unwrapped
    expert = RotateExpert(env)
    t0 = time.perf_counter()
    rows = []
    for k in range(args.start, args.start + args.episodes):
        env.reset(seed=eval_seed(args.seed, k))
        expert.reset()
        start_err = max(abs(e) for e in expert.errors())
        info: dict = {}
        trace: list[str] = []
        last = None
        for _ in range(env.config.max_steps):
            phase = expert.phase()
            if phase != last:
                f, b = expert.errors()
                trace.append(f"{phase}@{env.world.data.time:.2f}"
                             f"({math.degrees(f):+.0f},{math.degrees(b):+.0f})")
                last = phase
            _, _, terminated, truncated, info = env.step(expert.action())
            if terminated or truncated:
                break
        config = " ".join([f"{a}={b}" for a, b in env.episode.configuration.items()]
                          + [f"start={info.get('start')}", f"wide={bool(info.get('wide'))}"])
        row = {"k": k, "configuration": config, "success": bool(info.get("success")),
               "failure": info.get("failure") or ("" if info.get("success") else "timeout"),
               "sim_time": float(env.world.data.time),
               "start_error_deg": round(math.degrees(start_err), 1),
               "roll_error_deg": round(math.degrees(info.get("roll_error", 0.0)), 1),
               "roll_error_back_deg": round(math.degrees(info.get("roll_error_back", 0.0)), 1)}
        rows.append(row)
        if args.trace:
            print(json.dumps(row), " ".join(trace), flush=True)
    env.close()
    n = len(rows)
    by: dict[str, Counter] = {}
    for r in rows:
        for part in r["configuration"].split():
            by.setdefault(part, Counter())[r["success"]] += 1
    ok = [r for r in rows if r["success"]]
    out = {"episodes": n, "seed": args.seed, "env": ENV,
           "success_rate": len(ok) / n,
           "by_configuration": {c: f"{v[True]}/{v[True] + v[False]}"
                                for c, v in sorted(by.items())},
           "mean_sim_time": round(float(np.mean([r["sim_time"] for r in rows])), 2),
           "mean_sim_time_success": round(float(np.mean([r["sim_time"] for r in ok])), 2)
           if ok else None,
           "failures": [r for r in rows if not r["success"]],
           "wall_s": round(time.perf_counter() - t0, 1)}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"per-step scripted roll: {out['success_rate']:.1%} of {n} (seed {args.seed}), "
              f"mean sim time {out['mean_sim_time']} s (successes "
              f"{out['mean_sim_time_success']} s), {out['wall_s']} s wall")
        for c, v in out["by_configuration"].items():
            print(f"  {c}: {v}")
        for r in out["failures"]:
            print(f"  failed: {r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
