"""Success table of the scripted controller (thesis §3.5's manual moves) over the presets.

Each case runs ``--seeds`` seeds (random start roll); even seeds use the nominal pipe, odd seeds
the 1.2× wide one (``wide=True``; for ``reducer`` that is wide→narrow). Results go to
``results/scripted.json`` after every case (resumable: cases already there are skipped unless
``--force``) and ``results/scripted.md`` is rewritten from the JSON.

    .venv/bin/python benchmarks/scripted_table.py                  # every case, 10 seeds
    .venv/bin/python benchmarks/scripted_table.py --cases corner-1 tee-upwards:left --seeds 4
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections import Counter
from pathlib import Path

from piratenav.io import atomic_write_text
from piratenav.pipes.presets import preset
from piratenav.control import run_scripted

ROOT = Path(__file__).resolve().parent.parent
#: case name -> (preset, rotation, goal)
CASES: dict[str, tuple[str, int, str | None]] = {
    "straight": ("straight", 0, None),
    "vertical-up": ("vertical-up", 0, None),
    "vertical-down": ("vertical-down", 0, None),
    "reducer": ("reducer", 0, None),
    **{f"corner-{r}": ("corner", r, None) for r in range(4)},
    **{f"{t}:{g}": (t, 0, g) for t in ("tee-horizontal", "tee-horizontal-vertical",
                                       "tee-upwards", "tee-downwards")
       for g in ("left", "right")},
    "tee-longitudinal": ("tee-longitudinal", 0, None),
}


def run_case(name: str, seeds: int) -> dict[str, object]:
    kind, rotation, goal = CASES[name]
    runs = []
    for seed in range(seeds):
        wide = seed % 2 == 1
        net = preset(kind, wide=wide, rotation=rotation)
        r = run_scripted(net, goal=goal, seed=seed)
        runs.append({"seed": seed, "wide": wide, "success": r.success, "reason": r.reason,
                     "sim_time": round(r.sim_time, 2), "wall_time": round(r.wall_time, 2),
                     "distance": round(r.distance, 3),
                     "start_roll_deg": round(r.start_roll * 57.29578, 1)})
        print(f"  {name} seed {seed} wide={wide}: {r.reason} in {r.sim_time:.1f} s sim "
              f"({r.wall_time:.1f} s wall)", flush=True)
    ok = [r for r in runs if r["success"]]
    return {
        "preset": kind, "rotation": rotation, "goal": goal,
        "runs": len(runs), "successes": len(ok), "rate": round(len(ok) / len(runs), 3),
        "narrow": [sum(r["success"] for r in runs if not r["wide"]),
                   sum(not r["wide"] for r in runs)],
        "wide": [sum(r["success"] for r in runs if r["wide"]), sum(r["wide"] for r in runs)],
        "mean_sim_time": round(sum(r["sim_time"] for r in runs) / len(runs), 2),
        "mean_sim_time_success": round(sum(r["sim_time"] for r in ok) / len(ok), 2) if ok
        else None,
        "wall_time": round(sum(r["wall_time"] for r in runs), 1),
        "reasons": dict(Counter(r["reason"] for r in runs)),
        "per_seed": runs,
    }


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, " \
           f"Python {platform.python_version()}"


def write_markdown(data: dict[str, object], path: Path) -> None:
    cases = data["cases"]
    assert isinstance(cases, dict)
    lines = [
        "# Scripted controller: success per preset",
        "",
        "The operator's manual moves (thesis §3.5, §4.2) scripted in `piratenav.control`,",
        "from the start port to the far end of the target straight. Random start roll per seed;",
        "even seeds nominal 0.1 m pipe, odd seeds the 1.2× wide pipe",
        "(`reducer`: odd = wide→narrow).",
        "`corner-r`: `preset('corner', rotation=r)`; `tee-…:left/right`: the binary goal of",
        "`pipes.goals` at the tee; `tee-longitudinal`: its natural route, into the branch.",
        "",
        f"Reproduce: `{data['command']}`  ",
        f"Machine: {data['machine']}  ",
        f"MuJoCo {data['mujoco']}; total wall time of the runs {data['wall_time_total']} s.",
        "",
        "| case | runs | successes | rate | narrow | wide | mean sim time (s) | wall (s) "
        "| reasons |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, c in cases.items():
        reasons = ", ".join(f"{k} {v}" for k, v in sorted(c["reasons"].items()))
        lines.append(
            f"| {name} | {c['runs']} | {c['successes']} | {c['rate']:.0%} | "
            f"{c['narrow'][0]}/{c['narrow'][1]} | {c['wide'][0]}/{c['wide'][1]} | "
            f"{c['mean_sim_time']} | {c['wall_time']} | {reasons} |")
    atomic_write_text(path, "\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=None, help=f"any of: {', '.join(CASES)}")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "scripted.json")
    ap.add_argument("--force", action="store_true", help="rerun cases already in the JSON")
    ap.add_argument("--markdown-only", action="store_true",
                    help="only rewrite the markdown from the JSON")
    args = ap.parse_args(argv)
    names = args.cases or list(CASES)
    bad = [n for n in names if n not in CASES]
    if bad:
        ap.error(f"unknown case(s) {', '.join(bad)}; choose from {', '.join(CASES)}")
    import mujoco

    data: dict[str, object] = {"cases": {}}
    if args.out.exists():
        data = json.loads(args.out.read_text())
    cases = data.setdefault("cases", {})
    assert isinstance(cases, dict)
    if args.markdown_only:
        write_markdown(data, args.out.with_suffix(".md"))
        return 0
    for name in names:
        if name in cases and cases[name]["runs"] >= args.seeds and not args.force:
            print(f"{name}: already done ({cases[name]['successes']}/{cases[name]['runs']})")
            continue
        t0 = time.perf_counter()
        cases[name] = run_case(name, args.seeds)
        print(f"{name}: {cases[name]['successes']}/{cases[name]['runs']} "
              f"in {time.perf_counter() - t0:.0f} s", flush=True)
        ordered = {n: cases[n] for n in CASES if n in cases}
        data.update({
            "cases": ordered,
            "command": "MUJOCO_GL=egl .venv/bin/python benchmarks/scripted_table.py "
                       f"--seeds {args.seeds}",
            "machine": machine(), "mujoco": mujoco.__version__,
            "wall_time_total": round(sum(c["wall_time"] for c in ordered.values()), 1),
        })
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, json.dumps(data, indent=1) + "\n")
        write_markdown(data, args.out.with_suffix(".md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
