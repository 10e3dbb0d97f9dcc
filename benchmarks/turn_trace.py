"""Where an enter-turn policy's episodes end: per episode its outcome, the operator's on the same
seed, and the front tip's coordinates in the turn (along the incoming axis and along the target
outlet's axis, from the junction, m) every ``--every`` steps of the last part of the episode.

    MUJOCO_GL=egl .venv/bin/python benchmarks/turn_trace.py --policy RUN_OR_MODEL.zip \
        [--episodes 8] [--seed 1] [--sampled]

Episode seeds are the evaluation's (``2*((seed<<32)|k)+1``); the env is the policy's own config
with the evaluations' options (domain randomisation on, success ``held``). A tip that stays at
the same coordinates until the time limit is a stall.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main() -> None:
    import gymnasium as gym

    import piratenav  # noqa: F401  (registers the ids)
    from piratenav.envs.baseline import scripted_episode
    from piratenav.rl.evaluate import load_model, resolve_policy

    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", required=True)
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--every", type=int, default=40, help="steps between trace points")
    ap.add_argument("--sampled", action="store_true", help="sample (default: the mean action)")
    args = ap.parse_args()
    path, config = resolve_policy("enter-turn", args.policy)
    model = load_model(path, config)
    options = {**(dict(config.env) if config else {}), "randomize": True, "success_rule": "held"}
    env = gym.make("piratenav/EnterTurn-v0", **options).unwrapped
    for k in range(args.episodes):
        seed = 2 * ((args.seed << 32) | k) + 1
        obs, info = env.reset(seed=seed)
        goal = env.task.goal
        trace, steps = [], 0
        while True:
            action, _ = model.predict(obs, deterministic=not args.sampled)
            obs, _, terminated, truncated, info = env.step(action)
            steps += 1
            if steps % args.every == 0 or terminated or truncated:
                r = env.task.front() - goal.junction
                trace.append([steps, round(float(r @ goal.axis_in), 3),
                              round(float(r @ goal.axes[0]), 3)])
            if terminated or truncated:
                break
        operator = scripted_episode(env, seed)
        print(json.dumps({"k": k, "configuration": info.get("configuration"),
                          "success": bool(info["success"]),
                          "wrong_target": bool(info["wrong_target"]),
                          "failure": info.get("failure") or ("time limit" if truncated else ""),
                          "steps": steps, "operator_success": bool(operator.success),
                          "tip_in_out_last": trace[-6:]}))
    env.close()


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
