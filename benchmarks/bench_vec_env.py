"""Random-action steps per second of the training envs in lockstep, both layouts (prints JSON).

    .venv/bin/python benchmarks/bench_vec_env.py [--agent clamp-drive] [--envs 2] [--steps 1500]
        [--warmup 600] [--set env.KEY=VALUE ...]

``subprocesses``: SB3's ``SubprocVecEnv`` with every env in a worker process; ``in_process_last``:
:func:`piratenav.rl.envs.make_train_vec_env` (what training uses: the last env steps in this
process). Each steps ``--warmup`` vector steps (the first reset's world build and compiled
kernels) and then ``--steps`` timed ones with uniform random actions; ``steps_per_s`` counts env
steps (vector steps × envs), resets included. Never asserts on wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numpy as np


def lockstep_rate(venv: Any, steps: int, warmup: int, seed: int) -> float:
    """Env steps per second of ``venv`` over ``steps`` vector steps after ``warmup`` ones."""
    rng = np.random.default_rng(seed)
    shape = (venv.num_envs, *venv.action_space.shape)
    low, high = venv.action_space.low, venv.action_space.high
    venv.reset()
    try:
        for _ in range(warmup):
            venv.step(rng.uniform(low, high, shape).astype(np.float32))
        t0 = time.perf_counter()
        for _ in range(steps):
            venv.step(rng.uniform(low, high, shape).astype(np.float32))
        return steps * venv.num_envs / (time.perf_counter() - t0)
    finally:
        venv.close()


def main() -> None:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from piratenav.cli.args import assignments
    from piratenav.rl.config import AGENTS, make_config
    from piratenav.rl.envs import _EnvFactory, _TrainSeeds, make_train_vec_env

    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--agent", default="clamp-drive", choices=AGENTS)
    parser.add_argument("--envs", type=int, default=2)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--warmup", type=int, default=600)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="env.KEY=VALUE")
    args = parser.parse_args()
    over = assignments(args.set, prefix="env.", command="bench_vec_env")
    config = make_config(args.agent, {f"env.{k}": v for k, v in over.items()})
    plain = SubprocVecEnv([_EnvFactory(config.env_id, config.env, _TrainSeeds(args.seed, 0, i))
                           for i in range(args.envs)], start_method="fork")
    result = {"agent": args.agent, "envs": args.envs, "steps": args.steps,
              "subprocesses": round(lockstep_rate(plain, args.steps, args.warmup, args.seed), 1)}
    mixed = make_train_vec_env(config.env_id, config.env, args.envs, args.seed, 0)
    result["in_process_last"] = round(lockstep_rate(mixed, args.steps, args.warmup, args.seed), 1)
    result["load_average"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(result))


if __name__ == "__main__":
    main()
