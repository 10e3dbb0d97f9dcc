"""Ship a trained top level (agent ``traverse``, §4.4) as ``src/piratenav/policies/traverse/``:
its ``model.zip``, and ``card.json`` / ``card.md`` saying how it was trained (the commands, the
demonstrations, steps, wall time, machine) and how it scores (the learned top level, most likely
and sampled actions, beside the rules on the same networks, from ``results/traverse.json``).

    .venv/bin/python benchmarks/ship_traverse.py --run runs/traverse-bc \\
        --demos-command "piratenav demos traverse ..." --train-command "piratenav train ..."
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

from piratenav.io import atomic_write_text

ROOT = Path(__file__).resolve().parent.parent
SHIP = ROOT / "src" / "piratenav" / "policies" / "traverse"
ROWS = ("learned-top/scripted/mean", "learned-top/scripted/sampled",
        "learned-top/learned/fallback/mean")
BASE = "rules/scripted"


def agreement(model_path: Path, demos: Path) -> dict[str, Any]:
    """How often the policy's most likely action is the walker's, over the demonstrations
    (option alone, and option with subgoal where the option takes one)."""
    from stable_baselines3 import PPO

    from piratenav.hierarchy.traverse_env import OPTION_NAMES
    from piratenav.rl.demos import load_demos

    model = PPO.load(str(model_path), device="cpu")
    _, episodes = load_demos(demos, "traverse")
    n = option_ok = both_ok = 0
    for ep in episodes:
        obs = {"image": ep["obs_image"], "state": ep["obs_state"]}
        predicted, _ = model.predict(obs, deterministic=True)
        want = ep["actions"].astype(int)
        takes = np.isin(want[:, 0], [OPTION_NAMES.index("rotate"), OPTION_NAMES.index("enter_turn")])
        same_option = predicted[:, 0] == want[:, 0]
        n += len(want)
        option_ok += int(same_option.sum())
        both_ok += int((same_option & (~takes | (predicted[:, 1] == want[:, 1]))).sum())
    return {"decisions": n, "option": round(option_ok / n, 4), "option_and_subgoal":
            round(both_ok / n, 4)}


def table_rows(table: Path) -> dict[str, Any]:
    """The learned top level's rows and the rules' on the same networks."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from traverse_table import summarise

    data = json.loads(table.read_text())
    out: dict[str, Any] = {"command": data.get("command"), "machine": data.get("machine"),
                           "first_seed": data.get("first_seed"), "scenario": data.get("scenario")}
    for name in ROWS:
        ran = [n for n in data["networks"] if name in n and BASE in n]
        if ran:
            out[name] = {**summarise(ran, name), "seeds": [n["seed"] for n in ran],
                         "rules_same_networks": summarise(ran, BASE)}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, required=True, help="the training run directory")
    ap.add_argument("--table", type=Path, default=ROOT / "results" / "traverse.json")
    ap.add_argument("--demos-command", required=True)
    ap.add_argument("--train-command", required=True)
    ap.add_argument("--demos-note", default="", help="a sentence on how the demonstrations "
                                                      "were made, for the card")
    ap.add_argument("--dagger-log", type=Path, help="the dagger.json of "
                                                    "benchmarks/dagger_traverse.py when --run "
                                                    "cloned a DAgger aggregate")
    ap.add_argument("--dagger-note", default="", help="a sentence on the DAgger rounds (e.g. "
                                                      "their scores), for the card")
    args = ap.parse_args(argv)

    config = json.loads((args.run / "config.json").read_text())
    summary = json.loads((args.run / "summary.json").read_text())
    demos = Path(config["train"]["demos"])
    manifest = json.loads((demos / "manifest.json").read_text())
    walker_rows = [r for r in manifest["episodes"] if not r.get("round")]
    SHIP.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(args.run / "model.zip", SHIP / "model.zip")
    from piratenav.rl.config import RunConfig

    flat = RunConfig(**config).flat()
    card = {
        "agent": "traverse", "env_id": "piratenav/Traverse-v0", "config": config,
        "flat_config": flat, "timesteps": summary["timesteps"],
        "wall_time": summary["wall_time"], "machine": summary["machine"],
        "seed": config["train"]["seed"], "bc": summary.get("bc"),
        "training": summary.get("training"),
        "demos": {"command": args.demos_command, "episodes": len(walker_rows),
                  "attempts": manifest["attempts"],
                  "walker_success_rate": manifest["operator_success_rate"],
                  "decisions": int(sum(r["steps"] for r in walker_rows)),
                  "env": manifest["env"], "note": args.demos_note},
        "dagger": dagger_entry(manifest, args.dagger_log, args.dagger_note),
        "agreement_on_demos": agreement(SHIP / "model.zip", demos),
        "command": args.train_command, "eval": table_rows(args.table),
    }
    atomic_write_text(SHIP / "card.json", json.dumps(card, indent=1) + "\n")
    atomic_write_text(SHIP / "card.md", card_md(card))
    print(json.dumps({k: card[k] for k in ("timesteps", "wall_time", "bc",
                                           "agreement_on_demos")}))
    return 0


def dagger_entry(manifest: dict[str, Any], log: Path | None, note: str) -> dict[str, Any] | None:
    """The DAgger rounds behind the aggregate ``manifest`` (None: the walker's demonstrations
    alone): per round the learner, its roll-outs, their decisions, the learner's own success on
    them, the commands and wall times (from ``log``, dagger_traverse.py's ``dagger.json``)."""
    if "dagger" not in manifest:
        return None
    rounds = [dict(r) for r in manifest["dagger"]["rounds"]]
    if log is not None:
        for r, entry in zip(rounds, json.loads(log.read_text())["rounds"]):
            r |= {k: entry[k] for k in ("commands", "learner_reasons", "clone_wall_time")}
    return {"rounds": rounds, "episodes": len(manifest["episodes"]),
            "decisions": int(sum(r["steps"] for r in manifest["episodes"])), "note": note}


def _dagger_lines(dg: dict[str, Any] | None) -> list[str]:
    if dg is None:
        return []
    n = len(dg["rounds"])
    rounds = f"{n} round{'s' if n != 1 else ''}"
    lines = [f"* DAgger (Ross, Gordon & Bagnell 2011), {rounds}: each rolls the current clone "
             "out (its most likely action) on fresh training-side 5-segment networks, labels "
             "every state it visits with the walker's decision in that state, adds them to "
             "everything before and clones the aggregate again (same settings as below). "
             f"Aggregate: {dg['episodes']} episodes, {dg['decisions']} decisions. "
             f"{dg.get('note', '')}".rstrip()]
    for r in dg["rounds"]:
        wall = f"{r['wall_time']:.0f} s roll-outs" + (
            f", {r['clone_wall_time']:.0f} s clone" if "clone_wall_time" in r else "")
        cmds = " && ".join(f"`{c}`" for c in r.get("commands", []))
        lines.append(f"  * round {r['round']} (β = {r['beta']:g}, `--seed {r['seed']}`): "
                     f"{r['episodes']} roll-outs, {r['decisions']} decisions; the learner "
                     f"reached the target in {r['learner_success_rate']:.0%} of them; {wall}"
                     + (f": {cmds}" if cmds else ""))
    return lines


def _row(name: str, r: dict[str, Any]) -> str:
    base = r["rules_same_networks"]
    where = ", ".join(f"{k} ×{v}" for k, v in sorted(r["failed_at"].items())) or "—"
    return (f"| {name} | {r['successes']}/{r['runs']} ({r['rate']:.0%}) | "
            f"{r['mean_sim_time_success']} | {r['sim_time_per_metre']} | {r['recoveries']} | "
            f"{base['successes']}/{base['runs']} ({base['rate']:.0%}) | "
            f"{base['sim_time_per_metre']} | {where} |")


def card_md(card: dict[str, Any]) -> str:
    d, a, ev = card["demos"], card["agreement_on_demos"], card["eval"]
    c = card["config"]
    model = {"state-mlp": "`state-mlp` (the scaled state alone, the image unread; 64-64 tanh "
                          "actor and critic)",
             "old-cnn": "`old-cnn` (conv 5@5×5 → conv 10@5×5, stride 2, tanh; with the "
                        "scaled state; 64-64 tanh actor and critic)"}.get(
        c["policy"]["model"], f"`{c['policy']['model']}`")
    trained = (f"Behaviour cloning only (`--timesteps 0`, no PPO steps): `{card['command']}`"
               if card["timesteps"] == 0 else
               f"Behaviour cloning, then PPO for {card['timesteps']:,} steps: "
               f"`{card['command']}`")
    lines = [
        "# traverse: the learned top level (thesis §4.4, §5.3.4)",
        "",
        "Picks the next option (clamp drive, rotate, enter turn, back turn, back up) and its",
        "subgoal (one of eight rolls; the outlet as left/right or a Table 4.1 direction) from",
        "its observation in `piratenav/Traverse-v0`: the depth image, its joint angles and",
        "roll, the route's next waypoints in its own frame, the next bend's directions in the",
        "map, the kind of the next element, whether a bend is being passed, which option ran",
        "last and whether it succeeded, the distance to the next stop point, and what the map",
        "says of the next bend (the roll of its bending plane, the slot of the subgoal naming",
        "the route's outlet). It decides when to drive, roll, enter, finish a turn or back up",
        "and which roll to take; it does not see the rules walker's roll tolerance check.",
        "Used by `piratenav traverse NETWORK.json --top learned [--sample]`; the options it",
        "calls are the registry's (the shipped clamp drive under `--options learned`, scripted",
        "moves elsewhere), so a newly shipped option policy is used without retraining it.",
        "",
        "## How it was trained",
        "",
        f"* Demonstrations: the rules walker's decisions on {d['episodes']} successful",
        f"  5-segment episodes ({d['decisions']} decisions; the walker reached the target in",
        f"  {d['walker_success_rate']:.0%} of {d['attempts']} episodes tried, only the",
        f"  successful ones kept): `{d['command']}`. {d.get('note', '')}",
        *_dagger_lines(card.get("dagger")),
        f"* {trained} ({c['bc']['epochs']} epochs, batch {c['bc']['batch_size']}, Adam "
        f"{c['bc']['learning_rate']:g}; last epoch: negative log-likelihood "
        f"{(card['bc'] or {}).get('nll', float('nan')):.3f} per decision).",
        f"* Wall time {card['wall_time']:.0f} s on {card['machine']} (shared with other jobs).",
        f"* Policy model {model}, SB3 PPO `MultiInputPolicy` on the MultiDiscrete([5, 8])",
        "  action (one categorical per component).",
        f"* On its own {'aggregate' if card.get('dagger') else 'demonstrations'} the most "
        f"likely action is the walker's option in "
        f"{a['option']:.1%} of {a['decisions']} decisions, option and subgoal in "
        f"{a['option_and_subgoal']:.1%}.",
        "",
        "## How it scores",
        "",
        f"Fresh 5-segment networks (half the bends tees, all transversal; network seeds from "
        f"{ev.get('first_seed')}, never seen in training), scripted options, beside the rules",
        "walker with scripted options on the same networks. `mean`: the most likely option",
        "and subgoal; `sampled`: drawn from the policy (seeded by the network's seed).",
        "",
        "| learned top | success | mean sim time (s) | sim time per m (s/m) | recoveries "
        "| rules, same networks | rules s/m | where the learned top failed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in ROWS:
        if name in ev:
            lines.append(_row(name.removeprefix("learned-top/"), ev[name]))
    lines += ["", "Where the learned top failed: the first option that failed, or the last one "
              "before it got stuck (three options in a row that failed or could not start).",
              "", f"Reproduce: `{ev.get('command')}`", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
