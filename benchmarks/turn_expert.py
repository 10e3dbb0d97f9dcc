"""The per-step scripted turn (:func:`piratenav.envs.expert.expert_for`, DAgger's labeller)
acting alone through ``env.step`` on the evaluation seeds: how good the labels are.

    MUJOCO_GL=egl .venv/bin/python benchmarks/turn_expert.py [--agent enter-turn|back-turn|rotate]
        [--episodes 50] [--seed 0] [--set env.KEY=VALUE ...] [--memory own|observed|none] [--json]

The env is the agent's recipe's (``benchmarks/ship_policy.py``) with domain
randomisation on and success ``held``, and ``--set`` on top; episode ``k`` has seed
``eval_seed(seed, k)``, the seeds ``piratenav eval`` and the task baselines use. ``--memory``
(rotate): what the expert remembers between steps (``RotateExpert``'s ``memory``; default: the
previous action where the env shows it, else its own move).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


ENV_IDS = {"enter-turn": "piratenav/EnterTurn-v0", "back-turn": "piratenav/BackTurn-v0",
           "rotate": "piratenav/Rotate-v0"}


def main(argv: list[str] | None = None) -> int:
    import gymnasium as gym

    import piratenav  # noqa: F401  (registers the ids)
    from piratenav.envs.expert import expert_for
    from piratenav.rl.envs import eval_seed
    from ship_policy import RECIPES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agent", choices=tuple(ENV_IDS), default="enter-turn")
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], metavar="env.KEY=VALUE",
                    help="an env option on top of the recipe's (repeatable)")
    ap.add_argument("--memory", choices=("own", "observed", "none"), default=None,
                    help="rotate: what the expert remembers between steps")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from piratenav.cli.args import assignments
    from piratenav.errors import InputError

    try:
        if args.memory and args.agent != "rotate":
            raise InputError("--memory", "only the rotate expert has a memory option")
        overrides = assignments(args.set, prefix="env.", command="turn_expert")
        env_options = {**RECIPES[args.agent]["env"], "randomize": True, "success_rule": "held",
                       **overrides}
        env = gym.make(ENV_IDS[args.agent], **env_options).unwrapped
    except (InputError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.memory:
        from piratenav.envs.rotate_expert import RotateExpert

        expert = RotateExpert(env, memory=args.memory)
    else:
        expert = expert_for(env)
    t0 = time.perf_counter()
    rows = []
    for k in range(args.episodes):
        env.reset(seed=eval_seed(args.seed, k))
        expert.reset()
        info: dict = {}
        for _ in range(env.config.max_steps):
            _, _, terminated, truncated, info = env.step(expert.action())
            if terminated or truncated:
                break
        config = " ".join(f"{a}={b}" for a, b in env.episode.configuration.items())
        rows.append({"k": k, "configuration": config, "success": bool(info.get("success")),
                     "wrong_target": bool(info.get("wrong_target"))})
    env.close()
    n = len(rows)
    by: dict[str, Counter] = {}
    for r in rows:
        for part in r["configuration"].split():
            by.setdefault(part, Counter())[r["success"]] += 1
    out = {"agent": args.agent, "episodes": n, "seed": args.seed, "env": env_options,
           "memory": getattr(expert, "memory", None),
           "success_rate": sum(r["success"] for r in rows) / n,
           "wrong_target_rate": sum(r["wrong_target"] for r in rows) / n,
           "by_configuration": {c: round(v[True] / (v[True] + v[False]), 4)
                                for c, v in sorted(by.items())},
           "wall_s": round(time.perf_counter() - t0, 1)}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"per-step expert ({args.agent}): {out['success_rate']:.1%} of {n} "
              f"(wrong target {out['wrong_target_rate']:.1%}), {out['wall_s']} s")
        for c, v in out["by_configuration"].items():
            print(f"  {c}: {v:.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
