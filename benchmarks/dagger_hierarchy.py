"""DAgger for a turn half inside the hierarchy (:mod:`piratenav.rl.hierarchy_dagger`): rounds
of traverses over generated training networks, every learned back (or enter) half labelled by
the task's per-step expert, aggregated and re-cloned.

    MUJOCO_GL=egl .venv/bin/python benchmarks/dagger_hierarchy.py \\
        --demos runs/bt-clampobs-dagger/round-9/demos \\
        --policy src/piratenav/policies/back_turn/model.zip \\
        --rounds 2 --networks 20 --first-seed 40000 --out runs/bt-hier-dagger \\
        --set hparams=previous --set policy.model=state-mlp ...

``--agent`` (default ``back-turn``; or ``enter-turn``) is the half. Round r (1…``--rounds``)
runs the rules top level (every shipped sub-policy, the previous round's clone as that half, no
fallback) over networks ``first_seed + (r−1)·networks`` …
into ``OUT/round-r/demos`` after the episodes of the previous round's folder (``--demos`` in
round 1), then ``piratenav train AGENT --demos OUT/round-r/demos --timesteps 0 --set …``
into ``OUT/round-r/bc``. The network seeds are training seeds: keep them apart from the
networks the tables are measured on (``benchmarks/traverse_table.py``: 20000 …). A finished
step is skipped on a rerun; ``OUT/dagger.json`` records each round.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from dagger_traverse import _run  # noqa: E402  (the same in-process piratenav call)

from piratenav.io import atomic_write_text  # noqa: E402


def run_round(r: int, learner: Path, previous: Path, out: Path, networks: int, seed: int,
              sets: list[str], agent: str = "back-turn") -> dict[str, Any]:
    """Record and clone round ``r``; its entry of ``dagger.json``."""
    from piratenav.rl.hierarchy_dagger import record_hierarchy_demos

    demos, run = out / f"round-{r}" / "demos", out / f"round-{r}" / "bc"
    clone = ["train", agent, "--demos", str(demos), "--timesteps", "0",
             *[a for s in sets for a in ("--set", s)], "--out", str(run), "--no-progress"]
    if not (demos / "manifest.json").is_file():
        shutil.rmtree(demos, ignore_errors=True)
        record_hierarchy_demos(learner, previous, demos, networks, seed,
                               log=lambda m: print(m, flush=True), agent=agent)
    if not (run / "model.zip").is_file():
        shutil.rmtree(run, ignore_errors=True)
        t0 = time.perf_counter()
        _run(clone)
        print(f"round {r}: cloned in {time.perf_counter() - t0:.0f} s", flush=True)
    manifest = json.loads((demos / "manifest.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    this = manifest["dagger"]["rounds"][-1]
    return {"round": r, "learner": str(learner), "demos": str(demos),
            "model": str(run / "model.zip"), "networks": [seed, seed + networks - 1],
            "clone_command": "piratenav " + " ".join(clone),
            "in_hierarchy": True, "episodes": this["episodes"], "decisions": this["decisions"],
            "learner_success_rate": this["learner_success_rate"],
            "routes_reached": this["routes_reached"],
            "aggregate_episodes": len(manifest["episodes"]),
            "aggregate_decisions": int(sum(e["steps"] for e in manifest["episodes"])),
            "rollout_wall_time": this["wall_time"], "clone_wall_time": summary["wall_time"],
            "machine": summary.get("machine")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agent", choices=("back-turn", "enter-turn"), default="back-turn",
                    help="the half to label (default back-turn)")
    ap.add_argument("--demos", type=Path, required=True,
                    help="the agent's demonstrations or DAgger aggregate to add to")
    ap.add_argument("--policy", type=Path, required=True, help="round 1's half (model zip)")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--networks", type=int, default=20, help="training networks per round")
    ap.add_argument("--first-seed", type=int, default=40000)
    ap.add_argument("--out", type=Path, default=Path("runs") / "bt-hier-dagger")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="the clone's config overrides (the recipe's model and BC options)")
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.networks < 1:
        print("dagger_hierarchy: --rounds and --networks must be at least 1", file=sys.stderr)
        return 2
    learner, previous = args.policy, args.demos
    log: dict[str, Any] = {"agent": args.agent, "demos": str(args.demos),
                           "policy": str(args.policy),
                           "command": "python benchmarks/dagger_hierarchy.py " + " ".join(
                               sys.argv[1:] if argv is None else argv), "rounds": []}
    for r in range(1, args.rounds + 1):
        entry = run_round(r, learner, previous, args.out, args.networks,
                          args.first_seed + (r - 1) * args.networks, args.set, args.agent)
        log["rounds"].append(entry)
        atomic_write_text(args.out / "dagger.json", json.dumps(log, indent=1) + "\n")
        print(f"round {r}: the learned half succeeded in {entry['learner_success_rate']:.0%} "
              f"of {entry['episodes']}; routes reached {entry['routes_reached']}/"
              f"{args.networks}", flush=True)
        learner, previous = Path(entry["model"]), Path(entry["demos"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
