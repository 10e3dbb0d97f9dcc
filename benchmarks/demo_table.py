"""``piratenav demo`` on seeds 0..N-1: success, and how much of the distance the learned
clamp-drive policy drove, beside the scripted baseline (``demo --scripted``) on the same
networks and start rolls.

    .venv/bin/python benchmarks/demo_table.py                       # seeds 0-9, demo defaults
    .venv/bin/python benchmarks/demo_table.py --name short \\
        --network-args="--first-length 4 --min-length 2 --max-length 5"   # the generator's lengths

Writes ``results/demo[_NAME].md`` and ``.json`` and prints one JSON line. Wall times are this
machine's (shared), for orientation only.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from piratenav.apps.demo import DemoOptions, run_demo
from piratenav.cli.args import network_options
from piratenav.cli.main import build_parser


def _clamp_deploy() -> str:
    """How the top level acts with the shipped clamp drive: its card's ``deploy``."""
    from piratenav.policies import card

    return "mean" if card("clamp-drive").get("deploy") == "mean" else "sampled"


def demo_options(extra: list[str]) -> dict[str, Any]:
    """The ``demo`` flags in ``extra`` (e.g. ``--first-length 4``) as :class:`DemoOptions`
    fields, parsed by the CLI's own parser."""
    args = build_parser().parse_args(["demo", *extra])
    return {"network": network_options(args), "preset": args.preset, "wide": args.wide,
            "rotation": args.rotation}


def run_one(seed: int, network: dict[str, Any], out: Path, scripted: bool) -> dict:
    t0 = time.perf_counter()
    result = run_demo(DemoOptions(out=out, seed=seed, video=False, scripted=scripted, **network))
    wall = time.perf_counter() - t0
    summary = json.loads(json.dumps(result.detail))  # as summary.json holds it
    summary["exit_code"] = 0 if result.success else 1
    summary["wall_s"] = round(wall, 1)
    return summary


def main_() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--network-args", default="", help="extra demo flags, one string")
    ap.add_argument("--name", default="", help="suffix of the result files")
    ap.add_argument("--no-baseline", action="store_true", help="skip demo --scripted")
    ap.add_argument("--results", type=Path, default=Path("results"))
    a = ap.parse_args()
    network = demo_options(shlex.split(a.network_args))
    rows = []
    t_all = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(a.seeds):
            h = run_one(seed, network, Path(tmp) / f"h{seed}", scripted=False)
            s = None if a.no_baseline else run_one(seed, network, Path(tmp) / f"s{seed}", True)
            rows.append({"seed": seed, "hierarchy": h, "scripted": s})
            print(f"seed {seed}: hierarchy {h['success']} ({h['reason']}, {h['wall_s']} s), "
                  f"learned {h['learned_distance']:.2f}/{h['distance']:.2f} m, "
                  f"fallbacks {h['fallbacks']}"
                  + ("" if s is None else f"; scripted {s['success']} ({s['wall_s']} s)"),
                  file=sys.stderr, flush=True)
    wall_all = time.perf_counter() - t_all
    hs = [r["hierarchy"] for r in rows]
    ss = [r["scripted"] for r in rows if r["scripted"] is not None]
    dist = sum(h["distance"] for h in hs)
    learned = sum(h["learned_distance"] for h in hs)
    figures = {
        "seeds": a.seeds, "network_args": a.network_args or "(demo defaults)",
        "hierarchy_success": sum(h["success"] for h in hs),
        "scripted_success": sum(s["success"] for s in ss) if ss else None,
        "distance_m": round(dist, 3), "learned_distance_m": round(learned, 3),
        "learned_share": round(learned / dist, 3) if dist > 0 else 0.0,
        "fallbacks": sum(h["fallbacks"] for h in hs),
        "hierarchy_sim_time_s": round(sum(h["sim_time"] for h in hs), 1),
        "scripted_sim_time_s": round(sum(s["sim_time"] for s in ss), 1) if ss else None,
        "hierarchy_wall_s_per_run": round(sum(h["wall_s"] for h in hs) / len(hs), 1),
        "wall_s_total": round(wall_all, 1),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
    }
    name = f"demo_{a.name}" if a.name else "demo"
    a.results.mkdir(parents=True, exist_ok=True)
    (a.results / f"{name}.json").write_text(json.dumps({"figures": figures, "runs": rows},
                                                       indent=1) + "\n")
    cmd = "benchmarks/demo_table.py" + (f" --seeds {a.seeds}" if a.seeds != 10 else "") + (
        f" --name {a.name}" if a.name else "") + (
        f' --network-args="{a.network_args}"' if a.network_args else "")
    lines = [
        f"# `piratenav demo` on seeds 0-{a.seeds - 1}: the top level vs the scripted moves",
        "",
        f"Command: `.venv/bin/python {cmd}`; network: {figures['network_args']}; "
        f"no video. Each seed is one network and one start roll, the same for both controllers. "
        f"`hierarchy` = `piratenav demo` (the shipped clamp-drive policy acting with its "
        f"{_clamp_deploy()} action "
        f"where its initiation condition holds, the scripted rotate and turn, the scripted drive "
        f"elsewhere and as the fallback); `scripted` = `piratenav demo --scripted`.",
        "",
        f"**Success: hierarchy {figures['hierarchy_success']}/{a.seeds}"
        + (f", scripted {figures['scripted_success']}/{a.seeds}" if ss else "")
        + f".** The learned policy drove {figures['learned_distance_m']:.2f} m of "
          f"{figures['distance_m']:.2f} m ({100 * figures['learned_share']:.0f}%); "
          f"fallbacks to the scripted drive: {figures['fallbacks']}. Wall time "
          f"{figures['hierarchy_wall_s_per_run']} s per hierarchy run (process start excluded), "
          f"{figures['wall_s_total']} s for the table ({figures['machine']}, shared).",
        "",
        "| seed | elements | bends | hierarchy | reason | sim s | distance m | learned m "
        "| fallbacks | options (count) | scripted | scripted sim s |",
        "|---:|---:|---:|---|---|---:|---:|---:|---:|---|---|---:|",
    ]
    for r in rows:
        h, s = r["hierarchy"], r["scripted"]
        opts = ", ".join(f"{k} {v['count']}" for k, v in h["options"].items())
        bends = h["corners"] + h["tees"]
        lines.append(
            f"| {r['seed']} | {h['elements']} | {bends} | {'yes' if h['success'] else 'no'} "
            f"| {h['reason']} | {h['sim_time']:.1f} | {h['distance']:.2f} "
            f"| {h['learned_distance']:.2f} | {h['fallbacks']} | {opts} "
            f"| {'-' if s is None else ('yes' if s['success'] else 'no')} "
            f"| {'-' if s is None else format(s['sim_time'], '.1f')} |")
    lines.append("")
    (a.results / f"{name}.md").write_text("\n".join(lines))
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main_())
