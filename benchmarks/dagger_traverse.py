"""DAgger for the learned top level (Ross, Gordon & Bagnell 2011; §4.4): rounds of roll-outs of
the current top level in ``piratenav/Traverse-v0`` (scripted options), every visited state
labelled with the rules walker's decision, aggregated with everything before and re-cloned.
``--agent enter-turn`` runs the same rounds for EnterTurn-v0, labelled by the per-step scripted
turn (:class:`piratenav.envs.expert.EnterTurnExpert`); give its env and model as ``--set``.

Round r (1…``--rounds``): ``piratenav demos traverse --dagger-policy LEARNER --aggregate PREV
--seed FIRST+r−1 --episodes N`` into ``OUT/round-r/demos`` (the learner: ``--policy`` in round
1 — the model cloned from ``--demos`` — then the previous round's clone; PREV: ``--demos`` in
round 1, then the previous round's folder), then ``piratenav train traverse --demos
OUT/round-r/demos --timesteps 0`` into ``OUT/round-r/bc``. Episode seeds are the demonstrations'
training-side stream of ``--seed`` FIRST+r−1 (the walker's recording used 0), never the
evaluation networks. ``OUT/dagger.json`` gets each round's commands, decisions, the learner's
success on its own roll-outs and wall times; a finished step is skipped on a rerun (resumable;
an unfinished round's folder is recorded again from its start: same seeds, same episodes).

    MUJOCO_GL=egl .venv/bin/python benchmarks/dagger_traverse.py --demos runs/traverse-demos60 \\
        --policy src/piratenav/policies/traverse/model.zip --rounds 3 --episodes 25 \\
        --out runs/dagger

Measure a round's clone with ``benchmarks/traverse_table.py --top-policy
OUT/round-r/bc/model.zip``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from piratenav.io import atomic_write_text

#: Default overrides per agent (the top level's card: scripted options).
SETS = {"traverse": ["env.options=scripted"], "enter-turn": [], "back-turn": [], "rotate": []}


def _done_demos(folder: Path, episodes: int) -> bool:
    path = folder / "manifest.json"
    if not path.exists():
        return False
    rounds = json.loads(path.read_text()).get("dagger", {}).get("rounds", [])
    return bool(rounds) and rounds[-1]["episodes"] >= episodes


def _run(args: list[str]) -> None:
    from piratenav.cli import main

    code = main(args)
    if code != 0:
        raise SystemExit(f"piratenav {' '.join(args)} exited with {code}")


def _sets(items: list[str]) -> list[str]:
    return [a for item in items for a in ("--set", item)]


def run_round(r: int, learner: Path, previous: Path, out: Path, episodes: int, beta: float,
              seed: int, sets: list[str], agent: str = "traverse") -> dict[str, Any]:
    """Record and clone DAgger round ``r`` (``sets``: ``--set`` items, the ``env.`` ones for
    both commands); its entry of ``dagger.json``."""
    demos, run = out / f"round-{r}" / "demos", out / f"round-{r}" / "bc"
    record = ["demos", agent, "--dagger-policy", str(learner), "--aggregate", str(previous),
              "--beta", f"{beta:g}", "--seed", str(seed), "--episodes", str(episodes),
              "--out", str(demos), *_sets([s for s in sets if s.startswith("env.")])]
    clone = ["train", agent, "--demos", str(demos), "--timesteps", "0", *_sets(sets),
             "--out", str(run), "--no-progress"]
    if not _done_demos(demos, episodes):
        shutil.rmtree(demos, ignore_errors=True)
        _run(record)
    if not (run / "model.zip").is_file():
        shutil.rmtree(run, ignore_errors=True)
        t0 = time.perf_counter()
        _run(clone)
        print(f"round {r}: cloned in {time.perf_counter() - t0:.0f} s", flush=True)
    manifest = json.loads((demos / "manifest.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    this = manifest["dagger"]["rounds"][-1]
    return {"round": r, "learner": str(learner), "demos": str(demos), "model": str(run /
            "model.zip"), "commands": ["piratenav " + " ".join(record),
                                       "piratenav " + " ".join(clone)],
            "episodes": this["episodes"], "decisions": this["decisions"],
            "learner_success_rate": this["learner_success_rate"],
            "learner_reasons": _reasons(manifest),
            "aggregate_episodes": len(manifest["episodes"]),
            "aggregate_decisions": int(sum(e["steps"] for e in manifest["episodes"])),
            "rollout_wall_time": this["wall_time"], "clone_wall_time": summary["wall_time"],
            "bc": summary.get("bc"), "machine": summary.get("machine")}


def _reasons(manifest: dict[str, Any]) -> dict[str, int]:
    """How the roll-outs of the manifest's last round ended. Its rows carry the aggregate's
    round number, which in a continued run (``--demos`` a previous run's aggregate) is not this
    run's ``r``."""
    last = manifest["dagger"]["rounds"][-1]["round"]
    out: dict[str, int] = {}
    for row in manifest["episodes"]:
        if row.get("round") == last:
            out[row["ended_by"]] = out.get(row["ended_by"], 0) + 1
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agent", choices=sorted(SETS), default="traverse",
                    help="traverse (labels: the rules walker), enter-turn, back-turn or rotate "
                         "(labels: the per-step scripted move, piratenav.envs.expert)")
    ap.add_argument("--demos", type=Path, required=True,
                    help="the walker's demonstrations the first learner was cloned from")
    ap.add_argument("--policy", type=Path, required=True, help="round 1's learner (model zip)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=25, help="roll-outs per round")
    ap.add_argument("--beta", type=float, default=0.0,
                    help="share of steps executing the walker's decision (default 0)")
    ap.add_argument("--first-seed", type=int, default=1,
                    help="demonstration --seed of round 1 (round r: this + r - 1)")
    ap.add_argument("--out", type=Path, default=Path("runs") / "dagger")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="more config overrides (env.* ones for the roll-outs too; default "
                         "env.options=scripted alone)")
    args = ap.parse_args(argv)
    learner, previous = args.policy, args.demos
    log: dict[str, Any] = {"demos": str(args.demos), "policy": str(args.policy),
                           "beta": args.beta, "agent": args.agent,
                           "command": "python benchmarks/dagger_traverse.py " + " ".join(
                               sys.argv[1:] if argv is None else argv),
                           "rounds": []}
    for r in range(1, args.rounds + 1):
        entry = run_round(r, learner, previous, args.out, args.episodes, args.beta,
                          args.first_seed + r - 1, SETS[args.agent] + args.set, args.agent)
        log["rounds"].append(entry)
        atomic_write_text(args.out / "dagger.json", json.dumps(log, indent=1) + "\n")
        print(f"round {r}: learner reached {entry['learner_success_rate']:.0%} of "
              f"{entry['episodes']} roll-outs; aggregate {entry['aggregate_decisions']} "
              f"decisions", flush=True)
        learner, previous = Path(entry["model"]), Path(entry["demos"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
