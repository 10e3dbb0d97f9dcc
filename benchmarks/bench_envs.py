"""Env steps per second of every sub-policy env with random actions, on one core (prints JSON).

    .venv/bin/python benchmarks/bench_envs.py [--steps N] [--seed S] [--id ID ...]

Per id: ``steps_per_s`` over ``--steps`` random-action steps including the resets of the episodes
that end on the way (a reset builds a world unless the drawn network is cached),
``step_ms``/``reset_ms`` medians, ``episodes`` begun, and the share of resets that rebuilt the
world. One ``control_dt`` step is 25 physics steps plus the sensors and the 64×64 depth image.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import gymnasium as gym
import numpy as np

import piratenav  # noqa: F401  (registers the envs)
from piratenav.tasks import TASKS


def _timed_reset(env, seed: int | None) -> tuple[float, bool]:
    """Seconds a reset took and whether it built a world (the cache's keys changed)."""
    keys = set(env._cache)
    t0 = time.perf_counter()
    env.reset(seed=seed)
    return time.perf_counter() - t0, set(env._cache) != keys


def bench(env_id: str, steps: int, seed: int) -> dict[str, float]:
    env = gym.make(env_id).unwrapped
    env.action_space.seed(seed)
    step_times: list[float] = []
    resets = []
    t_start = time.perf_counter()
    resets.append(_timed_reset(env, seed))
    for _ in range(steps):
        action = env.action_space.sample()
        t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        step_times.append(time.perf_counter() - t0)
        if terminated or truncated:
            resets.append(_timed_reset(env, None))
    total = time.perf_counter() - t_start
    env.close()
    return {
        "steps_per_s": round(steps / total, 1),
        "step_ms": round(1e3 * float(np.median(step_times)), 3),
        "reset_ms": round(1e3 * float(np.median([r[0] for r in resets])), 3),
        "episodes": len(resets),
        "reset_build_share": round(sum(r[1] for r in resets) / len(resets), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--id", action="append", dest="ids", choices=[t.env_id for t in TASKS])
    args = parser.parse_args()
    machine = f"{platform.machine()} {platform.processor() or ''}".strip()
    out: dict[str, object] = {"machine": machine, "steps": args.steps, "seed": args.seed}
    for env_id in args.ids or [t.env_id for t in TASKS]:
        out[env_id] = bench(env_id, args.steps, args.seed)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
