"""Where a rotate clone parts from its expert: step by step, the per-step expert's move and
label beside what the policy does, on the states the policy drives to.

    MUJOCO_GL=egl .venv/bin/python benchmarks/rotate_trace.py --policy RUN_OR_MODEL.zip \
        [--episodes 2] [--seed 3] [--first 0] [--every 10] [--sampled]

The env is the policy's own config (``moves``, or a setpoint space: ``6+2+2``,
``6+2+2-relative``, ``6+2+2-mixed``) with domain randomisation on and success ``held``; episode
``k`` has seed ``2*((seed<<32)|k)+1`` (the evaluation's). Each printed line: the step, the
expert's move (:class:`~piratenav.envs.rotate_expert.RotateExpert`), then in ``moves`` the
policy's move, in a setpoint space the signs of the label's four switches and of the policy's
(apex bend_1, apex bend_4, back wheels free, front wheels free) and the largest setpoint
difference (normalised action units); the front's and back's roll errors (°), the centredness
(and, in a setpoint space, the two V's openings). A line is printed when the move changes,
when the policy disagrees, and every ``--every`` steps; the episode's outcome ends it.
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def signs(a: np.ndarray) -> str:
    return "".join("+" if x >= 0.0 else "-" for x in a[6:])


def main(argv: list[str] | None = None) -> int:
    import gymnasium as gym

    import piratenav  # noqa: F401  (registers the ids)
    from piratenav.envs.rotate_expert import MOVES, RotateExpert
    from piratenav.rl.evaluate import load_model, resolve_policy

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", required=True)
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--first", type=int, default=0, help="index k of the first episode")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--sampled", action="store_true", help="sample (default: the mean action)")
    args = ap.parse_args(argv)
    path, config = resolve_policy("rotate", args.policy)
    model = load_model(path, config)
    options = {**(dict(config.env) if config else {}), "randomize": True, "success_rule": "held"}
    env = gym.make("piratenav/Rotate-v0", **options).unwrapped
    expert = RotateExpert(env)
    moves = env.config.action_space == "moves"
    for k in range(args.first, args.first + args.episodes):
        obs, _ = env.reset(seed=2 * ((args.seed << 32) | k) + 1)
        expert.reset()
        print(f"episode {k}: {env.episode.configuration}")
        last, info, t = None, {}, 0
        for t in range(env.config.max_steps):
            label = expert.action()
            move = expert.phase()
            action = np.asarray(model.predict(obs, deterministic=not args.sampled)[0],
                                dtype=np.float32)
            front, back = expert.errors()
            if moves:  # the policy's move beside the expert's, no setpoints to compare
                chosen = MOVES[int(np.argmax(action))]
                if move != last or chosen != move or t % args.every == 0:
                    print(f"{t:4d} {move:13s} policy {chosen:13s} "
                          f"error front {math.degrees(front):7.1f}° "
                          f"back {math.degrees(back):7.1f}° centred "
                          f"{expert._centredness():.2f}")
            elif move != last or signs(action) != signs(label) or t % args.every == 0:
                print(f"{t:4d} {move:13s} label {signs(label)} policy {signs(action)} "
                      f"setpoints Δ {np.abs(action[:6] - label[:6]).max():.2f} "
                      f"error front {math.degrees(front):7.1f}° back {math.degrees(back):7.1f}° "
                      f"centred {expert._centredness():.2f} open back "
                      f"{expert._opening('back'):.2f} front {expert._opening('front'):.2f}")
            last = move
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        print(f"end: success {bool(info.get('success'))}, "
              f"{info.get('failure') or 'time limit'} after {t + 1} steps")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
