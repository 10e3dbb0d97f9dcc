"""Train, and ship with a card, the learned exploration top level (§4.5, ``piratenav/Explore-v0``).

``train``: SB3 PPO (``MlpPolicy``, 32-32 tanh) on one ``Explore-v0`` env (training networks
from seed 100000, never the evaluation networks 1000-1029), a checkpoint (``OUT/model.zip``,
``OUT/state.json``) after every episode, stopped after ``--max-wall`` seconds of training in
all (a second call resumes from the checkpoint until the budget is spent).
``card``: copies ``OUT/model.zip`` to ``src/piratenav/policies/explore/`` and writes
``card.json`` and ``card.md`` there from the training state and the ``explore_table.py``
results of the frontier, learned and random top levels on the same networks.

Usage:
  PYTHONPATH=src python benchmarks/ship_explore.py train --out runs/explore --max-wall 2400
  PYTHONPATH=src python benchmarks/explore_table.py --networks 30 --top learned \\
      --policy runs/explore/model.zip --out results/explore_learned_30
  PYTHONPATH=src python benchmarks/explore_table.py --networks 30 --top random \\
      --out results/explore_random_30
  PYTHONPATH=src python benchmarks/ship_explore.py card --out runs/explore \\
      --results results/explore_30 results/explore_learned_30 results/explore_random_30
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHIP = ROOT / "src" / "piratenav" / "policies" / "explore"

#: PPO settings: few decisions per episode (one per two-outlet junction) and a slow simulator
#: leave a few hundred decisions in the budget, so small rollouts and a short horizon.
PPO_KWARGS: dict[str, Any] = {"n_steps": 16, "batch_size": 8, "n_epochs": 10,
                              "learning_rate": 1e-3, "gamma": 0.95, "gae_lambda": 0.95,
                              "clip_range": 0.2, "ent_coef": 0.0}
NET_ARCH = [32, 32]
#: Training episodes end at this many simulated seconds (evaluation: explore_table's 400).
TRAIN_MAX_SIM_TIME = 300.0


def train(args: argparse.Namespace) -> None:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    state_path = out / "state.json"
    state: dict[str, Any] = (json.loads(state_path.read_text()) if state_path.is_file() else
                             {"timesteps": 0, "wall_time": 0.0, "episodes": [], "calls": []})
    if state["wall_time"] >= args.max_wall:
        print(f"budget spent: {state['wall_time']:.0f} s >= {args.max_wall} s", flush=True)
        return
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from piratenav.missions.explore_env import ExploreEnv
    from piratenav.rl.train import machine

    env = ExploreEnv(max_sim_time=args.max_sim_time)
    # a resumed call draws other networks: the env's seed moves on with the episodes
    env.reset(seed=args.seed + len(state["episodes"]))
    if (out / "model.zip").is_file():
        model = PPO.load(str(out / "model.zip"), env=env, device="cpu")
    else:
        model = PPO("MlpPolicy", env, seed=args.seed, device="cpu", verbose=0,
                    policy_kwargs={"net_arch": NET_ARCH}, **PPO_KWARGS)
    t0 = time.perf_counter()
    wall0 = float(state["wall_time"])
    start_steps = int(model.num_timesteps)
    ep = {"reward": 0.0, "decisions": 0}

    def save() -> None:
        model.save(str(out / "model.zip"))
        state["timesteps"] = int(model.num_timesteps)
        state["wall_time"] = round(wall0 + time.perf_counter() - t0, 1)
        state_path.write_text(json.dumps(state, indent=1))

    class Checkpoint(BaseCallback):
        def _on_step(self) -> bool:
            info = self.locals["infos"][0]
            ep["reward"] += float(self.locals["rewards"][0])
            ep["decisions"] += 1
            if self.locals["dones"][0]:
                state["episodes"].append({
                    "network_seed": info["network_seed"], "reason": info.get("reason"),
                    "explored_percent": round(info["explored_percent"], 2),
                    "sim_time": round(info["sim_time"], 2), "decisions": ep["decisions"],
                    "return": round(ep["reward"], 4), "timesteps": int(self.num_timesteps)})
                print(json.dumps(state["episodes"][-1]), flush=True)
                ep.update(reward=0.0, decisions=0)
                save()
            return wall0 + time.perf_counter() - t0 < args.max_wall

    # the first reset of learn() is not the one above: keep the env's seeded stream
    model.learn(total_timesteps=args.timesteps, callback=Checkpoint(),
                reset_num_timesteps=False, progress_bar=False)
    save()
    state["calls"].append({"command": " ".join(["python", *sys.argv]),
                           "timesteps": int(model.num_timesteps) - start_steps,
                           "wall_time": round(time.perf_counter() - t0, 1)})
    state.update(ppo=PPO_KWARGS, net_arch=NET_ARCH, train_max_sim_time=args.max_sim_time,
                 seed=args.seed, machine=machine())
    state_path.write_text(json.dumps(state, indent=1))
    print(f"{state['timesteps']} decisions, {len(state['episodes'])} episodes, "
          f"{state['wall_time']} s of training in all", flush=True)


def _summaries(path: str, first: int) -> list[dict[str, Any]]:
    """The explore_table result ``path``.json summed over its first ``first`` networks and
    over all of them (the runs are deterministic: the first rows of a 30-network run are the
    8-network run's)."""
    data = json.loads(Path(f"{path}.json").read_text())
    runs, summary = data["runs"], data["summary"]
    out = []
    for rows in ([runs[:first]] if len(runs) > first else []) + [runs]:
        seeds = f"{rows[0]['seed']}-{rows[-1]['seed']}"
        out.append({"top": summary.get("top", "frontier"), "file": f"{path}.md",
                    "command": summary["command"], "networks": len(rows), "seeds": seeds,
                    "explored_percent": round(float(np.mean([r["explored_percent"]
                                                             for r in rows])), 2),
                    "maps_correct": sum(r["map_correct"] for r in rows),
                    "fully_explored": sum(r["reason"] == "explored" for r in rows),
                    "sim_time": round(float(np.mean([r["sim_time"] for r in rows])), 1),
                    "recoveries": sum(r["recoveries"] for r in rows),
                    "ends": {k: sum(r["reason"] == k for r in rows)
                             for k in sorted({r["reason"] for r in rows})},
                    "wall_time": summary["wall_time"] if rows is runs else None,
                    "machine": summary.get("machine")})
    return out


#: Synthetic decisions the card shows the policy's slot probabilities on: per slot, the
#: features that are not 0 (both slots valid; map: 0.3 of its unexplored-port scale, 0.2 of its
#: node scale, 0.3 of the time limit).
PROBES: tuple[tuple[str, dict[str, float], dict[str, float]], ...] = (
    ("both unexplored", {"unexplored": 1}, {"unexplored": 1}),
    ("slot 0 unexplored, slot 1 explored (frontier 1 m that way)", {"unexplored": 1},
     {"frontier_dist": 0.1, "edge_length": 0.05, "to_explored_node": 1}),
    ("slot 0 explored (frontier 1 m that way), slot 1 unexplored",
     {"frontier_dist": 0.1, "edge_length": 0.05, "to_explored_node": 1}, {"unexplored": 1}),
    ("both explored, frontier 0.5 m via slot 0, 3 m via slot 1",
     {"frontier_dist": 0.05, "edge_length": 0.05}, {"frontier_dist": 0.3, "edge_length": 0.05}),
    ("both explored, frontier 3 m via slot 0, 0.5 m via slot 1",
     {"frontier_dist": 0.3, "edge_length": 0.05}, {"frontier_dist": 0.05, "edge_length": 0.05}),
)


def probe(model_path: Path) -> list[dict[str, Any]]:
    """The policy's slot probabilities on :data:`PROBES`."""
    import torch
    from stable_baselines3 import PPO

    from piratenav.missions.choice import N_SLOTS, SLOT_FEATURES, observation_size

    model = PPO.load(str(model_path), device="cpu")
    col = {n: k for k, n in enumerate(SLOT_FEATURES)}
    out = []
    for name, *per in PROBES:
        obs = np.zeros(observation_size(), np.float32)
        for k, feats in enumerate(per):
            obs[k * len(SLOT_FEATURES) + col["valid"]] = 1.0
            for f, v in feats.items():
                obs[k * len(SLOT_FEATURES) + col[f]] = v
        obs[N_SLOTS * len(SLOT_FEATURES):] = (0.3, 0.2, 0.3, 0.0, 0.0)
        with torch.no_grad():
            dist = model.policy.get_distribution(torch.as_tensor(obs)[None])
        probs = dist.distribution.probs[0].numpy()
        out.append({"decision": name, "p_slot": [round(float(p), 3) for p in probs]})
    return out


def card(args: argparse.Namespace) -> None:
    out = Path(args.out)
    state = json.loads((out / "state.json").read_text())
    ship = Path(args.ship_dir)
    ship.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(out / "model.zip", ship / "model.zip")
    digest = hashlib.sha256((ship / "model.zip").read_bytes()).hexdigest()
    results = sorted((row for p in args.results for row in _summaries(p, args.first)),
                     key=lambda r: (r["networks"], ("frontier", "learned", "random").index(
                         r["top"])))
    eps = state["episodes"]
    k = min(10, len(eps) // 2) or 1

    def mean(rows: list[dict[str, Any]], key: str) -> float:
        return round(float(np.mean([r[key] for r in rows])), 2) if rows else float("nan")

    def part(rows: list[dict[str, Any]]) -> dict[str, Any]:
        return {"episodes": len(rows), "explored_percent": mean(rows, "explored_percent"),
                "sim_time": mean(rows, "sim_time"), "return": mean(rows, "return")}

    training = {"first": part(eps[:k]), "last": part(eps[-k:])}
    data = {"agent": "explore", "env_id": "piratenav/Explore-v0", "algorithm": "PPO",
            "policy": "MlpPolicy", "net_arch": state.get("net_arch"), "ppo": state.get("ppo"),
            "timesteps": state["timesteps"], "episodes": len(eps),
            "wall_time": state["wall_time"], "machine": state.get("machine"),
            "seed": state.get("seed"), "model_sha256": digest,
            "train_max_sim_time": state.get("train_max_sim_time"),
            "training_networks": "fresh closed networks, seeds drawn from [100000, 1100000)",
            "train_commands": [c["command"] for c in state["calls"]],
            "training": training, "probes": probe(ship / "model.zip"), "evaluation": results,
            "card_command": " ".join(["python", *sys.argv])}
    (ship / "card.json").write_text(json.dumps(data, indent=1) + "\n")
    lines = [
        "# explore: the learned exploration top level (thesis §4.5)", "",
        "Picks the outlet at each mapped junction with two outlets, in `piratenav/Explore-v0`, "
        "from map-only features of its two slots (unexplored, the map distance through it to "
        "the nearest unexplored outlet, whether it leads to a fully explored node, the mapped "
        "pipe's length, straight on, up/down, how often it was taken) and of the map "
        "(unexplored ports, nodes, sim time, arrival direction, visits of the node). The "
        "frontier explorer's loop does everything else (driving legs, detecting and mapping "
        "junctions, recoveries). Used by `piratenav explore NETWORK.json --top learned`.", "",
        "## How it was trained", "",
        f"* SB3 PPO `MlpPolicy` ({'-'.join(map(str, state.get('net_arch', [])))} tanh), one env "
        f"(n_envs=1), {state['timesteps']} decisions in {len(eps)} episodes, "
        f"{state['wall_time']} s of training wall time on {state.get('machine')} "
        "(shared with other jobs).",
        f"* PPO settings: {json.dumps(state.get('ppo'))}; training episodes end at "
        f"{state.get('train_max_sim_time')} simulated seconds.",
        "* Reward (§4.5): the rise in explored percentage / 100, minus 0.001 per simulated "
        "second. Training networks: fresh closed networks (one loop for an even seed, two for an "
        "odd one, `p_transversal` 0.75), seeds drawn from [100000, 1100000): never the "
        "evaluation networks below.",
        *[f"* Command: `{c}`" for c in data["train_commands"]],
        f"* Training episodes: the first {k} explored {training['first']['explored_percent']}% in "
        f"{training['first']['sim_time']} s (return {training['first']['return']}), the last {k} "
        f"{training['last']['explored_percent']}% in {training['last']['sim_time']} s (return "
        f"{training['last']['return']}).", "",
        "Slot probabilities of the policy on synthetic decisions (the most likely slot is what "
        "`--top learned` takes):", "", "| decision | p(slot 0) | p(slot 1) |", "|---|---|---|",
        *[f"| {p['decision']} | {p['p_slot'][0]} | {p['p_slot'][1]} |" for p in data["probes"]],
        "",
        "## How it scores", "",
        "The same fresh closed networks (seeds from 1000, loops alternating 1/2, "
        "`p_transversal` 0.75, 400 simulated seconds), through the robot's sensors only, beside "
        "the frontier explorer and a uniformly random choice of outlet (chance):", "",
        "| top level | networks (seeds) | explored % (mean) | explored fully | exact maps | "
        "mean sim time (s) | recoveries | how runs ended | results |",
        "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        ends = ", ".join(f"{k} {v}" for k, v in r["ends"].items())
        lines.append(f"| {r['top']} | {r['networks']} ({r['seeds']}) | {r['explored_percent']} | "
                     f"{r['fully_explored']}/{r['networks']} | {r['maps_correct']}/{r['networks']} "
                     f"| {r['sim_time']} | {r['recoveries']} | {ends} | `{r['file']}` |")
    verdict = []
    for n in sorted({r["networks"] for r in results}):
        by = {r["top"]: r for r in results if r["networks"] == n}
        if {"learned", "frontier", "random"} <= set(by):
            lr, fr, ra = (by[k]["explored_percent"] for k in ("learned", "frontier", "random"))
            verdict.append(f"on {n} networks the learned explorer explores {lr}%, "
                           f"{'more' if lr > fr else 'less'} than the frontier explorer ({fr}%) "
                           f"and {'more' if lr > ra else 'less'} than chance ({ra}%)")
    if verdict:
        lines += ["", "Verdict: " + "; ".join(verdict) + (
            ". It does not beat the random chooser." if any("than chance" in v and "less than "
                                                           "chance" in v for v in verdict)
            else ".")]
    data["verdict"] = verdict
    (ship / "card.json").write_text(json.dumps(data, indent=1) + "\n")
    lines += ["", "Commands (each writes its results file; the first rows of a 30-network run "
              "are the 8-network run):", ""]
    for cmd in dict.fromkeys(r["command"] for r in results):
        lines.append(f"* `{cmd}`")
    lines += ["", "Machine: " + "; ".join(dict.fromkeys(
        f"{r['top']}: {r['machine']}, {r['wall_time']} s wall" for r in results
        if r["wall_time"] is not None)) + "."]
    lines += ["", f"The learned rows ran the model shipped here (sha256 `{digest[:16]}…`). "
              f"Card written by `{data['card_command']}`."]
    (ship / "card.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train")
    t.add_argument("--out", default="runs/explore")
    t.add_argument("--max-wall", type=float, default=2100.0, help="training seconds in all")
    t.add_argument("--timesteps", type=int, default=100_000, help="most decisions")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--max-sim-time", type=float, default=TRAIN_MAX_SIM_TIME,
                   help="simulated seconds per training episode")
    c = sub.add_parser("card")
    c.add_argument("--out", default="runs/explore")
    c.add_argument("--results", nargs="+", required=True,
                   help="explore_table.py OUT prefixes (OUT.json) to put on the card")
    c.add_argument("--ship-dir", default=str(SHIP), help="where the model and card go")
    c.add_argument("--first", type=int, default=8,
                   help="also sum each result over its first this many networks")
    args = ap.parse_args()
    train(args) if args.cmd == "train" else card(args)


if __name__ == "__main__":
    main()
