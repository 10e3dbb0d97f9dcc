"""Reproduce the shipped clamp-drive policy (§6.4) and write its card.

    python benchmarks/train_clamp_drive.py train   [--out results/clamp_drive_run]
    python benchmarks/train_clamp_drive.py ship    [--out ...] [--checkpoint DIR] [--episodes 200]
    python benchmarks/train_clamp_drive.py card
    python benchmarks/train_clamp_drive.py profile [--steps 2048]

``train`` runs (or resumes) ``piratenav train clamp-drive`` with the config below; ``ship``
evaluates the run's final model (or a checkpoint) on fresh evaluation seeds and copies it, with
``card.json`` and ``card.md``, to ``src/piratenav/policies/clamp_drive/``; ``card`` rewrites card.md from card.json; ``profile`` splits one
iteration's wall time into environment stepping, rollout inference and the PPO update.
Prints JSON. Never asserts on wall time.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SHIP = ROOT / "src" / "piratenav" / "policies" / "clamp_drive"
THESIS_SUCCESS = 0.977
#: The physics timestep the shipped model was trained at (the card records both).
TRAINED_TIMESTEP = 0.002

#: The shipped run: Table 6.1's clamp-drive column (= previous work) except a 6x learning rate
#: (SB3's PPO default; 5e-5 with 2 048-step iterations moves the action means too slowly for a
#: 45-minute budget); env defaults: action space "12" (six wheels, forced forward).
OVERRIDES: dict[str, Any] = {
    "ppo.learning_rate": 3e-4,
    "train.timesteps": 600_000,
    "train.n_envs": 2,
    "train.seed": 0,
    "train.checkpoint_every": 20_480,
    "train.stop_success_rate": 0.99,
    "train.success_window": 200,
}


def time_to_rate(rows: list[dict[str, Any]], rate: float, window: int) -> dict[str, Any] | None:
    """First episode where the success rate of the last ``window`` episodes reaches ``rate``."""
    flags: list[bool] = []
    for r in rows:
        flags.append(bool(r["success"]))
        recent = flags[-window:]
        if len(recent) == window and sum(recent) / window >= rate:
            return {"episode": r["episode"], "timestep": r["timestep"],
                    "wall_time": r["wall_time"], "window": window}
    return None


def cmd_train(args: argparse.Namespace) -> dict[str, Any]:
    from piratenav.rl.config import make_config
    from piratenav.rl.train import train

    out = Path(args.out)
    if (out / "checkpoints" / "latest.json").exists():
        result = train(None, out, resume=True, progress=False)
    else:
        result = train(make_config("clamp-drive", OVERRIDES), out, progress=False)
    return result.summary


def cmd_ship(args: argparse.Namespace) -> dict[str, Any]:
    from piratenav.rl.config import load_config
    from piratenav.rl.evaluate import evaluate
    from piratenav.rl.metrics import read_episodes, summarise
    from piratenav.rl.train import latest_checkpoint
    from piratenav.sim.world import TIMESTEP

    out = Path(args.out)
    config = load_config(str(out / "config.json"))
    if args.checkpoint:
        model = Path(args.checkpoint) / "model.zip"
        state = json.loads((Path(args.checkpoint) / "state.json").read_text())
    elif (out / "model.zip").exists():
        model = out / "model.zip"
        state = json.loads((out / "summary.json").read_text())
    else:
        found = latest_checkpoint(out)
        assert found is not None, "no model in the run"
        model, state = found[0] / "model.zip", found[1]
    rows = read_episodes(out / "episodes.csv")
    timesteps = int(state["timesteps"])
    rows = [r for r in rows if r["timestep"] <= timesteps]
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    ev = evaluate("clamp-drive", policy=model, episodes=args.episodes, seed=args.seed,
                  log=lambda line: print(line, file=sys.stderr))
    ev_det = evaluate("clamp-drive", policy=model, episodes=args.det_episodes, seed=args.seed,
                      deterministic=True, log=lambda line: print(line, file=sys.stderr)
                      ) if args.det_episodes else None
    reach = {f"{w}": time_to_rate(rows, THESIS_SUCCESS, w) for w in (100, 200)}
    card = {
        "agent": "clamp-drive",
        "env_id": config.env_id,
        "config": config.model_dump(mode="json"),
        "flat_config": config.flat(),
        "timesteps": timesteps,
        "wall_time": float(state.get("wall_time", summary.get("wall_time", 0.0))),
        "machine": summary.get("machine", state.get("machine", "")),
        "seed": config.train.seed,
        "sessions": summary.get("sessions", 1),
        "training": summarise(rows),
        "reached_thesis_rate": reach,
        "physics_timestep": {"training": TRAINED_TIMESTEP, "evaluation": TIMESTEP},
        "eval": {k: v for k, v in ev.items() if k != "policy"},
        "eval_deterministic": ({k: v for k, v in ev_det.items() if k != "policy"}
                               if ev_det else None),
        "command": ("piratenav train clamp-drive --timesteps 600000 --envs 2 --seed 0 "
                    "--out results/clamp_drive_run --set ppo.learning_rate=3e-4 "
                    "--set train.stop_success_rate=0.99 --set train.success_window=200 "
                    "--set train.checkpoint_every=20480 --no-progress"),
        "eval_command": f"piratenav eval clamp-drive --episodes {args.episodes} --seed {args.seed} --json",
    }
    SHIP.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(model, SHIP / "model.zip")
    (SHIP / "card.json").write_text(json.dumps(card, indent=1) + "\n")
    (SHIP / "card.md").write_text(card_md(card))
    return {"shipped": str(SHIP), "eval": ev["success_rate"], "episodes": ev["episodes"],
            "reached": reach}


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def card_md(card: dict[str, Any]) -> str:
    ev, tr = card["eval"], card["training"]
    reach = card["reached_thesis_rate"]
    c = card["config"]
    lines = [
        "# clamp-drive policy (thesis §6.4)",
        "",
        "Drives the PIRATE robot, clamped, to the end of a straight segment "
        "(`piratenav/ClampDrive-v0`: reducers in 20% of episodes, the 1.2x wide start pipe in "
        "50%, start pipe horizontal / up / down).",
        "",
        "## Result",
        "",
        f"* Evaluation ({'deterministic' if ev['deterministic'] else 'stochastic'} actions), "
        f"{ev['episodes']} fresh-seed episodes (evaluation seed {ev['seed']}, episode seeds "
        f"`{ev['episode_seeds']}` — odd, never a training seed): **success {_pct(ev['success_rate'])}** "
        f"(thesis: 97.7% overall during training), mean reward {ev['mean_reward']:.0f}, "
        f"mean distance {ev['mean_distance']:.2f} m, mean length {ev['mean_length']:.0f} steps.",
        "* By condition: " + ", ".join(f"{k} {_pct(v['success_rate'])} of {v['episodes']}"
                                       for k, v in ev["breakdown"].items()) + ".",
        f"* Failures: {ev['failures'] or 'none'}.",
    ]
    if card.get("eval_deterministic"):
        ed = card["eval_deterministic"]
        lines.append(f"* The first {ed['episodes']} of those episodes acting with the Gaussian's mean "
                     f"(`--deterministic`): success {_pct(ed['success_rate'])} — the wheel means "
                     "stay small and the sampled |a| drives the wheels (forced forward: speed = "
                     "|a|·8 rad/s), so use the default sampled actions with this policy.")
    if card.get("physics_timestep"):
        ts = card["physics_timestep"]
        lines.append(f"* Physics timestep: trained at {ts['training']} s, evaluated at "
                     f"{ts['evaluation']} s.")
    lines += [
        f"* Training: {card['timesteps']:,} steps, {card['wall_time'] / 60:.1f} min wall time on "
        f"{card['machine']} (shared with other jobs); overall training success "
        f"{_pct(tr['success_rate'])} over {tr['episodes']} episodes"
        + (f"; stopped early once the last {c['train']['success_window']} training episodes "
           f"reached {_pct(c['train']['stop_success_rate'])} (`train.stop_success_rate`)."
           if c["train"]["stop_success_rate"] > 0 and card["timesteps"] < c["train"]["timesteps"]
           else "."),
    ]
    for w, hit in reach.items():
        if hit:
            lines.append(f"* Training success over the last {w} episodes first reached 97.7% at "
                         f"step {hit['timestep']:,}, {hit['wall_time'] / 60:.1f} min.")
        else:
            lines.append(f"* Training success over the last {w} episodes never reached 97.7%.")
    lines += [
        "",
        "## How it was trained",
        "",
        f"SB3 PPO, policy model `{c['policy']['model']}` (fig. 4.3a: conv 5@5x5 -> conv 10@5x5, "
        "stride 2, tanh; with the scaled state; 64-64 tanh actor and critic), action space "
        f"`{c['env'].get('action_space', '12')}` (clamp velocity, five joint setpoints, six wheels "
        "forced forward), reward normalised by VecNormalize.",
        "",
        "| parameter | value |",
        "|---|---|",
    ]
    for k, v in card["flat_config"].items():
        lines.append(f"| `{k}` | `{v}` |")
    lines += ["", "```", card["command"], card["eval_command"], "```", ""]
    return "\n".join(lines)


def cmd_card(args: argparse.Namespace) -> dict[str, Any]:
    """Rewrite ``card.md`` from the shipped ``card.json`` (no evaluation)."""
    card = json.loads((SHIP / "card.json").read_text())
    (SHIP / "card.md").write_text(card_md(card))
    return {"card": str(SHIP / "card.md")}


def cmd_profile(args: argparse.Namespace) -> dict[str, Any]:
    """Wall time of one iteration, split: env stepping, rollout inference, PPO update."""
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import piratenav  # noqa: F401
    from piratenav.rl.config import make_config
    from piratenav.rl.policies import policy_spec

    torch.set_num_threads(1)
    config = make_config("clamp-drive", OVERRIDES)
    env = gym.make(config.env_id)
    obs, _ = env.reset(seed=1)
    t = time.perf_counter()
    for _ in range(args.steps):
        obs, _r, te, tr, _i = env.step(env.action_space.sample())
        if te or tr:
            obs, _ = env.reset()
    t_env = time.perf_counter() - t
    venv = VecNormalize(DummyVecEnv([lambda: gym.make(config.env_id)]), norm_obs=False)
    policy, kw = policy_spec(config.policy)
    p = config.ppo
    model = PPO(policy, venv, policy_kwargs=kw, n_steps=args.steps, batch_size=p.batch_size,
                n_epochs=p.n_epochs, learning_rate=p.learning_rate, device="cpu")
    o = venv.reset()
    t = time.perf_counter()
    for _ in range(args.steps):
        with torch.no_grad():
            model.policy(model.policy.obs_to_tensor(o)[0])
    t_inf = time.perf_counter() - t
    model.learn(args.steps)  # one rollout + one update
    t = time.perf_counter()
    model.train()
    t_upd = time.perf_counter() - t
    n = args.steps
    return {"steps": n, "env_step_s": round(t_env, 2), "env_steps_per_s": round(n / t_env, 1),
            "inference_s": round(t_inf, 2), "update_s": round(t_upd, 2),
            "update_epochs": p.n_epochs, "update_batch": p.batch_size,
            "share": {k: round(v / (t_env + t_inf + t_upd), 3) for k, v in
                      (("env", t_env), ("inference", t_inf), ("update", t_upd))},
            "params": int(sum(np.prod(q.shape) for q in model.policy.parameters()))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("command", choices=("train", "ship", "card", "profile"))
    parser.add_argument("--out", default=str(ROOT / "results" / "clamp_drive_run"))
    parser.add_argument("--checkpoint", help="ship this checkpoint folder instead of model.zip")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--det-episodes", type=int, default=0,
                        help="ship: also evaluate this many episodes with the mean action")
    parser.add_argument("--steps", type=int, default=2048)
    args = parser.parse_args()
    result = {"train": cmd_train, "ship": cmd_ship, "card": cmd_card,
              "profile": cmd_profile}[args.command](args)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
