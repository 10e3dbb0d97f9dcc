"""Pure PPO against demonstrations + PPO on the same step budget and seeds (issue #13, item 5).

    MUJOCO_GL=egl .venv/bin/python benchmarks/ppo_vs_demos.py [--agents back-turn enter-turn]
        [--budgets 0 10240 20480] [--demos 10] [--episodes 50] [--out results/ppo_vs_demos]

Per agent: record ``--demos`` operator episodes (``piratenav demos``), then train two runs of
the largest budget with the same seed — pure PPO, and behaviour cloning on the demonstrations
first (``--demos``) — keeping a checkpoint at every budget, and evaluate each checkpoint on the
same fresh evaluation seeds with the mean and with sampled actions. Budget 0 is the starting
policy (random weights; the cloned policy). Writes ``OUT.json`` and ``OUT.md`` after every
evaluation, so an interrupted run still leaves its rows.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from piratenav.io import atomic_write_text
from piratenav.rl.config import make_config
from piratenav.rl.demos import record_demos
from piratenav.rl.evaluate import evaluate
from piratenav.rl.train import latest_checkpoint, train

ROOT = Path(__file__).resolve().parents[1]
#: The env each agent is compared on: enter-turn with its clamp joint a servo and all six wheels,
#: where the operator's controls are expressible (with the default ``9`` + forced clamp, no
#: recorded enter-turn episode replays).
ENV: dict[str, dict[str, Any]] = {"back-turn": {}, "enter-turn": {"forced_clamp": False,
                                                                  "action_space": "12"}}


def _table(rows: list[dict[str, Any]]) -> str:
    lines = ["| agent | method | steps | success (mean action) | success (sampled) | "
             "wrong target (mean / sampled) |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['agent']} | {r['method']} | {r['steps']} | "
                     f"{100 * r['mean']:.0f}% | {100 * r['sampled']:.0f}% | "
                     f"{100 * r['wrong_mean']:.0f}% / {100 * r['wrong_sampled']:.0f}% |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", nargs="+", default=["back-turn", "enter-turn"])
    ap.add_argument("--budgets", nargs="+", type=int, default=[0, 10240, 20480])
    ap.add_argument("--demos", type=int, default=10, help="operator episodes to record")
    ap.add_argument("--episodes", type=int, default=50, help="evaluation episodes per row")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--work", type=Path, default=ROOT / "runs" / "ppo_vs_demos")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "ppo_vs_demos")
    args = ap.parse_args()
    budgets = sorted(set(args.budgets))
    step = min((b for b in budgets if b > 0), default=1)
    rows: list[dict[str, Any]] = []
    notes: dict[str, Any] = {}
    commands: list[str] = []
    if args.out.with_suffix(".json").exists():  # keep the other agents' rows of earlier calls
        old = json.loads(args.out.with_suffix(".json").read_text())
        rows = [r for r in old["rows"] if r["agent"] not in args.agents]
        notes = {a: n for a, n in old["demos"].items() if a not in args.agents}
        commands = [c for c in old.get("commands", []) if not any(a in c for a in args.agents)]
    command = "benchmarks/ppo_vs_demos.py " + " ".join(
        ["--agents", *args.agents, "--budgets", *map(str, budgets), "--demos", str(args.demos),
         "--episodes", str(args.episodes), "--seed", str(args.seed)])
    commands.append(command)
    t0 = time.monotonic()

    def write() -> None:
        data = {"commands": commands, "demos": notes, "rows": rows,
                "wall_time": round(time.monotonic() - t0, 1)}
        atomic_write_text(args.out.with_suffix(".json"), json.dumps(data, indent=1) + "\n")
        demo_lines = [f"- {a}: {n['recorded']} operator episodes ({n['samples']} steps) of "
                      f"{n['attempts']} tried; {100 * n['replay_success_rate']:.0f}% of them also "
                      f"succeed replayed through env.step; env {n['env'] or 'default'}"
                      for a, n in notes.items()]
        atomic_write_text(args.out.with_suffix(".md"), "\n".join([
            "# Pure PPO vs demonstrations + PPO", "",
            *[f"    MUJOCO_GL=egl python {c}" for c in commands], "",
            "Same training seed and step budget per pair; the rows of an agent on the same fresh "
            "evaluation seeds (the count is the command's --episodes). Steps 0: the starting "
            "policy (random weights / cloned).", "",
            *demo_lines, "", _table(rows), ""]))

    for agent in args.agents:
        env = ENV.get(agent, {})
        demo_dir = args.work / f"{agent}-demos"
        if not (demo_dir / "manifest.json").exists():
            record_demos(agent, args.demos, demo_dir, seed=args.seed, env_overrides=env)
        manifest = json.loads((demo_dir / "manifest.json").read_text())
        notes[agent] = {"recorded": len(manifest["episodes"]), "attempts": manifest["attempts"],
                        "samples": sum(r["steps"] for r in manifest["episodes"]),
                        "replay_success_rate": manifest["replay_success_rate"], "env": env}
        for method in ("ppo", "demos+ppo"):
            over = {f"env.{k}": v for k, v in env.items()}
            over.update({"train.timesteps": max(budgets), "train.seed": args.seed,
                         "train.checkpoint_every": step, "train.keep_checkpoints": 100})
            if method != "ppo":
                over["train.demos"] = str(demo_dir)
            run_dir = args.work / f"{agent}-{method}"
            if not (run_dir / "start" / "model.zip").exists():
                train(make_config(agent, {**over, "train.timesteps": 0}), run_dir / "start",
                      progress=False)
            last = run_dir / "checkpoints" / f"ckpt-{max(budgets):012d}"
            if max(budgets) > 0 and not last.exists():
                if latest_checkpoint(run_dir) is not None:  # an interrupted call: go on
                    train(None, run_dir, resume=True, timesteps=max(budgets), progress=False)
                else:
                    train(make_config(agent, over), run_dir, progress=False)
            for budget in budgets:
                model = (run_dir / "start" / "model.zip" if budget == 0 else
                         run_dir / "checkpoints" / f"ckpt-{budget:012d}" / "model.zip")
                if not model.exists():
                    continue
                res = {d: evaluate(agent, policy=model, episodes=args.episodes, seed=args.seed,
                                   deterministic=d, env_overrides=env) for d in (True, False)}
                rows.append({"agent": agent, "method": method, "steps": budget,
                             "mean": res[True]["success_rate"], "sampled": res[False]["success_rate"],
                             "wrong_mean": res[True]["wrong_target_rate"],
                             "wrong_sampled": res[False]["wrong_target_rate"]})
                write()
                print(_table(rows[-1:]).splitlines()[-1], flush=True)
    write()


if __name__ == "__main__":
    main()
