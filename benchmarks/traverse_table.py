"""Route traversal table (§4.4, §5.3.4): the rules or the learned top level over fresh
5-segment networks, options scripted or learned, fallback on or off; the learned top level
acting with its most likely option and subgoal (``mean``) or sampling them (``sampled``).

Networks: ``generate`` with 5 segments, half the bends tees, every tee transversal (§5.3.4),
network seeds ``--first-seed`` + i (fresh: no training run used them); the run's seed (start
roll, option noise) is the network's. For each network every configuration runs on it before
the next network, so a table cut short still compares the configurations on the same
networks. Results go to ``results/traverse.json`` after every network (resumable: networks
already there are skipped) and ``results/traverse.md`` is rewritten from the JSON.

    MUJOCO_GL=egl .venv/bin/python benchmarks/traverse_table.py --networks 50
    MUJOCO_GL=egl .venv/bin/python benchmarks/traverse_table.py --networks 50 \
        --configs learned-top/scripted/mean,learned-top/scripted/sampled
    .venv/bin/python benchmarks/traverse_table.py --markdown-only

``--configs`` runs only the named configurations (default: all); a network already in the JSON
gets the configurations it lacks, so rows added later run on the same networks as the rest.
The learned top level is the shipped ``traverse`` policy (``--top-policy`` another model zip).
    MUJOCO_GL=egl .venv/bin/python benchmarks/traverse_table.py --clamp-sweep

``--clamp-sweep`` measures the lower end of the robot's clamping range
(:mod:`piratenav.robot.clamping`): the scripted moves through a vertical straight and a
transversal tee (presets, seed 0) at nominal diameters 0.06–0.125 m, run without the range
check (which would refuse the narrow ones).

Scripted options with the fallback on or off are one configuration (there is no learned option
to fall back from), run once.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from piratenav.io import atomic_write_text

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scripted_table import machine  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
#: configuration -> (top, options, fallback, learned top acts with its most likely action)
CONFIGS: dict[str, tuple[str, str, bool, bool]] = {
    "rules/scripted": ("rules", "scripted", True, True),
    "rules/learned/fallback": ("rules", "learned", True, True),
    "rules/learned/no-fallback": ("rules", "learned", False, True),
    "learned-top/scripted/mean": ("learned", "scripted", True, True),
    "learned-top/scripted/sampled": ("learned", "scripted", True, False),
    "learned-top/learned/fallback/mean": ("learned", "learned", True, True),
}
SCENARIO = {"segments": 5, "p_tee": 0.5, "p_transversal": 1.0}
DEFAULT_OUT = ROOT / "results" / "traverse.json"


def failure_site(result: Any, network: Any) -> str | None:
    """Where a failed run went wrong: the first option that failed (a back-up or hand-over
    only when nothing else did), the kind of element it was in, and how the run ended."""
    if result.success:
        return None
    failed = [r for r in result.log if not r.ok]
    first = [r for r in failed if not r.option.startswith(("back_up", "take_over"))]
    r = (first or failed or result.log[-1:] or [None])[0]
    if r is None:
        return f"start: {result.reason}"
    return f"{r.option} {r.reason} in a {network.elements[r.element].kind} → {result.reason}"


def run_config(name: str, net: Any, seed: int, registries: dict[str, Any],
               top_policy: Path | None) -> dict[str, Any]:
    """One configuration of :data:`CONFIGS` on ``net`` (run seed ``seed``): its row."""
    from piratenav.hierarchy import run_hierarchy
    from piratenav.hierarchy.traverse_env import require_top_policy, run_learned_top

    top, options, fallback, mean = CONFIGS[name]
    if top == "rules":
        r = run_hierarchy(net, seed=seed, registry=registries[options], fallback=fallback)
    else:
        r = run_learned_top(net, top_policy or require_top_policy(), seed=seed,
                            options=options, fallback=fallback,  # type: ignore[arg-type]
                            deterministic=mean)
    print(f"  network {seed} {name}: {r.reason} in {r.sim_time:.1f} s sim, "
          f"{r.distance:.2f} m ({r.wall_time:.1f} s wall)", flush=True)
    return {"success": r.success, "reason": r.reason, "sim_time": round(r.sim_time, 2),
            "distance": round(r.distance, 3), "recoveries": r.recoveries,
            "fallbacks": r.fallbacks, "substitutes": r.substitutes,
            "learned_share": round(r.learned_share, 3), "wall_time": round(r.wall_time, 1),
            "failed_at": failure_site(r, net), "options": r.options()}


def run_network(seed: int, registries: dict[str, Any], configs: list[str],
                out: dict[str, Any] | None = None, top_policy: Path | None = None
                ) -> dict[str, Any]:
    """The configurations ``configs`` that ``out`` (the network's entry so far) lacks, on the
    network of ``seed``."""
    from piratenav.apps.network import make_network

    net = make_network(seed, SCENARIO)
    out = out if out is not None else {"seed": seed, "elements": len(net.elements),
                                       "tees": sum(e.kind == "tee" for e in net.elements)}
    for name in configs:
        if name not in out:
            out[name] = run_config(name, net, seed, registries, top_policy)
    return out


def summarise(runs: list[dict[str, Any]], name: str) -> dict[str, Any]:
    rs = [n[name] for n in runs if name in n]
    ok = [r for r in rs if r["success"]]
    dist = sum(r["distance"] for r in ok)
    return {
        "runs": len(rs), "successes": len(ok), "rate": round(len(ok) / len(rs), 3) if rs else 0,
        "mean_sim_time_success": round(sum(r["sim_time"] for r in ok) / len(ok), 1) if ok
        else None,
        "sim_time_per_metre": round(sum(r["sim_time"] for r in ok) / dist, 1) if dist else None,
        "recoveries": sum(r["recoveries"] for r in rs),
        "fallbacks": sum(r["fallbacks"] for r in rs),
        "learned_share": round(sum(r["learned_share"] for r in rs) / len(rs), 3) if rs else 0,
        "reasons": dict(Counter(r["reason"] for r in rs)),
        "failed_at": dict(Counter(r["failed_at"] for r in rs if r["failed_at"])),
    }


SWEEP = (0.06, 0.07, 0.08, 0.09, 0.1, 0.11, 0.12, 0.125)


def clamp_sweep() -> list[dict[str, Any]]:
    """The scripted run through ``vertical-up`` and ``tee-horizontal`` at each diameter of
    :data:`SWEEP` (the controller on the world directly: no range check)."""
    from piratenav.control import ScriptedController
    from piratenav.pipes.config import NetworkConfig
    from piratenav.pipes.presets import preset
    from piratenav.pipes.route import plan_scripted_route, route_line
    from piratenav.robot.model import RobotConfig, fit_half_angle
    from piratenav.sim.world import build_world

    rows = []
    for name in ("vertical-up", "tee-horizontal"):
        for d in SWEEP:
            net = preset(name, config=NetworkConfig(nominal_diameter=d))
            order, _, _ = plan_scripted_route(net)
            ctl = ScriptedController(build_world(net, roll=0.0), route_line(net, order),
                                     max_sim_time=120.0)
            reason = ctl.follow()
            apex = 2.0 * fit_half_angle(RobotConfig(), d)
            rows.append({"preset": name, "diameter": d, "apex_bend": round(apex, 3),
                         "reason": reason, "sim_time": round(ctl.time, 1)})
            print(f"  {name} {d} m (apex {apex:.2f} rad): {reason}", flush=True)
    return rows


def write_markdown(data: dict[str, Any], path: Path) -> None:
    runs = data.get("networks", [])
    base = "rules/scripted"
    lines = [
        "# Route traversal: the rules or the learned top level, scripted or learned options, "
        "fallback on/off",
        "",
        "`piratenav.hierarchy.run_hierarchy` (rules) or `run_learned_top` (the shipped",
        "`traverse` policy choosing option and subgoal, `piratenav/Traverse-v0`) from the start",
        "port to the far end of the planned route's target (§5.2) on fresh 5-segment networks",
        "(§5.3.4: half the bends tees, every tee transversal). Learned options: the shipped",
        "clamp-drive policy (no learned rotate or turn ships yet: those run scripted, counted as",
        "substitutes). `no-fallback`: a failed learned drive is not taken over by the scripted",
        "drive; the rules back up and retry it (at most twice) and otherwise end the run.",
        "Learned top: `mean` takes the most likely option and subgoal, `sampled` draws them",
        "(seeded by the network's seed); it backs up when it picks `back_up` and is stopped",
        "after three options in a row that failed or could not start. Recoveries:",
        "back-up/retry primitives run. Sim time per metre: over the successful runs. The last",
        "column: the rules with scripted options on the same networks.",
        "",
        f"Reproduce: `{data.get('command', '')}`  ",
        f"Machine: {data.get('machine', '')}; wall time of the runs "
        f"{data.get('wall_time_total', 0)} s.  ",
        f"Networks: {len(runs)} (seeds {data.get('first_seed', '')}…).",
        "",
        "| top | options | fallback | success | mean sim time (s) | sim time per m (s/m) "
        "| recoveries | fallbacks | learned share | failures | rules/scripted, same networks |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, (top, options, fallback, mean) in CONFIGS.items():
        ran = [n for n in runs if name in n]
        if not ran:
            continue
        s = summarise(ran, name)
        where = ", ".join(f"{k} ×{v}" for k, v in sorted(s["failed_at"].items())) or "—"
        fb = "on/off (same)" if options == "scripted" else ("on" if fallback else "off")
        label = "rules" if top == "rules" else f"learned ({'mean' if mean else 'sampled'})"
        ref = summarise([n for n in ran if base in n], base)
        lines.append(
            f"| {label} | {options} | {fb} | {s['successes']}/{s['runs']} ({s['rate']:.0%}) | "
            f"{s['mean_sim_time_success']} | {s['sim_time_per_metre']} | {s['recoveries']} | "
            f"{s['fallbacks']} | {s['learned_share']:.0%} | {where} | "
            f"{ref['successes']}/{ref['runs']}, {ref['sim_time_per_metre']} s/m |")
    sweep = data.get("clamp_sweep")
    if sweep:
        from piratenav.robot.clamping import MIN_APEX_BEND, clamping_range

        lo, hi = clamping_range()
        lines += ["", "## Clamping range", "",
                  f"Default robot: [{lo:.4g}, {hi:.4g}] m. Widest: the clamp fit's apex bend "
                  "reaches the bending joints' range. Narrowest: the fit's apex bend at least "
                  f"{MIN_APEX_BEND} rad, from this sweep (scripted moves, start roll 0, "
                  "`--clamp-sweep`):", "",
                  "| preset | diameter (m) | apex bend of the fit (rad) | result | sim time (s) |",
                  "|---|---|---|---|---|"]
        lines += [f"| {r['preset']} | {r['diameter']} | {r['apex_bend']} | {r['reason']} | "
                  f"{r['sim_time']} |" for r in sweep]
    atomic_write_text(path, "\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--networks", type=int, default=50)
    ap.add_argument("--first-seed", type=int, default=20_000)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--markdown-only", action="store_true")
    ap.add_argument("--clamp-sweep", action="store_true",
                    help="only (re)measure the clamping range sweep into the JSON")
    ap.add_argument("--configs", default=",".join(CONFIGS),
                    help="comma-separated configurations to run (default: all)")
    ap.add_argument("--top-policy", type=Path, help="the learned top level's model zip "
                                                    "(default: the shipped traverse policy)")
    args = ap.parse_args(argv)
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    unknown = [c for c in configs if c not in CONFIGS]
    if unknown:
        ap.error(f"--configs: unknown {', '.join(unknown)}; allowed: {', '.join(CONFIGS)}")
    data: dict[str, Any] = {"networks": []}
    if args.out.exists():
        data = json.loads(args.out.read_text())
    if args.clamp_sweep:
        data["clamp_sweep"] = clamp_sweep()
        atomic_write_text(args.out, json.dumps(data, indent=1) + "\n")
    if args.markdown_only or args.clamp_sweep:
        write_markdown(data, args.out.with_suffix(".md"))
        return 0
    from piratenav.hierarchy import build_registry

    registries = {"scripted": build_registry(learned=False), "learned": build_registry()}
    by_seed = {n["seed"]: n for n in data["networks"]}
    commands = data.setdefault("commands", [data["command"]] if data.get("command") else [])
    command = ("MUJOCO_GL=egl .venv/bin/python benchmarks/traverse_table.py "
               f"--networks {args.networks} --first-seed {args.first_seed}"
               + ("" if configs == list(CONFIGS) else f" --configs {','.join(configs)}")
               + (f" --top-policy {args.top_policy}" if args.top_policy else "")
               + (f" --out {args.out}" if args.out != DEFAULT_OUT else ""))
    if command not in commands:
        commands.append(command)
    for i in range(args.networks):
        seed = args.first_seed + i
        entry = by_seed.get(seed)
        if entry is not None and all(c in entry for c in configs):
            continue
        t0 = time.perf_counter()
        entry = run_network(seed, registries, configs, entry, args.top_policy)
        if seed not in by_seed:
            by_seed[seed] = entry
            data["networks"].append(entry)
        print(f"network {seed}: {time.perf_counter() - t0:.0f} s", flush=True)
        data.update({
            "command": " && ".join(commands),
            "first_seed": args.first_seed, "machine": machine(), "scenario": SCENARIO,
            "wall_time_total": round(sum(r[c]["wall_time"] for r in data["networks"]
                                         for c in CONFIGS if c in r), 1),
            "summary": {c: summarise(data["networks"], c) for c in CONFIGS
                        if any(c in n for n in data["networks"])},
        })
        atomic_write_text(args.out, json.dumps(data, indent=1) + "\n")
        write_markdown(data, args.out.with_suffix(".md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
