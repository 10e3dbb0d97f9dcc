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

``--configs`` runs only the named configurations (default: all but ``rules/scripted/roll-at-stop``,
the rules backing up to a bend's stop point before they roll, ``run_hierarchy(roll_at_stop=True)``);
a network already in the JSON
gets the configurations it lacks, so rows added later run on the same networks as the rest.
The learned top level is the shipped ``traverse`` policy (``--top-policy`` another model zip).
    MUJOCO_GL=egl .venv/bin/python benchmarks/traverse_table.py --clamp-sweep

``--clamp-sweep`` measures the lower end of the robot's clamping range
(:mod:`piratenav.robot.clamping`): the scripted moves through a vertical straight and a
transversal tee (presets, seed 0) at nominal diameters 0.06–0.125 m, run without the range
check (which would refuse the narrow ones).

Scripted options with the fallback on or off are one configuration (there is no learned option
to fall back from), run once.

``--network-set`` picks the networks (:data:`NETWORK_SETS`): ``standard`` (the default, the
above), ``harder`` (8 segments, 70 % of the bends tees, every tee transversal, start
horizontal, up or down at random, the generator's reducers, the wide start pipe in every
network — it stays wide until a reducer narrows it: the generator has no whole-network wide
option — and mitred corners in the odd seeds) or ``closed`` (§5.1.3: one loop for odd seeds,
two for even, tees 75 % transversal), each driven along its planned route. The two other sets
go to ``results/traverse_harder.json``/``.md`` (by set and by feature):

    MUJOCO_GL=egl .venv/bin/python benchmarks/traverse_table.py --network-set harder \
        --networks 20 --first-seed 30000 --configs rules/scripted
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from piratenav.errors import InputError
from piratenav.io import atomic_write_text
from piratenav.pipes.config import NetworkConfig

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
    "rules/scripted/roll-at-stop": ("rules", "scripted", True, True),
    # every shipped sub-policy, also those whose card keeps them out of the hierarchy
    "rules/every-learned/fallback": ("rules", "every", True, True),
    "rules/every-learned/no-fallback": ("rules", "every", False, True),
    "learned-top/every-learned/fallback": ("learned", "every", True, True),
    "learned-top/every-learned/no-fallback": ("learned", "every", False, True),
}
#: configuration -> further ``run_hierarchy`` keywords
VARIANTS: dict[str, dict[str, Any]] = {"rules/scripted/roll-at-stop": {"roll_at_stop": True}}
DEFAULT_CONFIGS = [c for c in CONFIGS if c not in VARIANTS and CONFIGS[c][1] != "every"]
SCENARIO = {"segments": 5, "p_tee": 0.5, "p_transversal": 1.0}
DEFAULT_OUT = ROOT / "results" / "traverse.json"
HARDER_OUT = ROOT / "results" / "traverse_harder.json"
#: Network set -> the generator's options (``NetworkConfig`` keywords) every network shares.
NETWORK_SETS: dict[str, dict[str, Any]] = {
    "standard": SCENARIO,
    "harder": {"segments": 8, "p_tee": 0.7, "p_transversal": 1.0, "start": "random",
               "p_reducer": 0.2, "p_wide_start": 1.0},
    "closed": {"closed": True, "p_transversal": 0.75},
}
#: Network set -> (option, values): the option alternates with the seed (value ``seed % n``).
ALTERNATING: dict[str, tuple[str, tuple[Any, ...]]] = {
    "harder": ("sharp_corners", (False, True)),
    "closed": ("loops", (2, 1)),
}


def network_options(network_set: str, seed: int) -> dict[str, Any]:
    """The generator's options of the network of ``seed`` in ``network_set`` (§5.1, §5.3.4)."""
    if network_set not in NETWORK_SETS:
        raise InputError("--network-set", f"unknown set {network_set!r}; allowed: "
                                          f"{', '.join(NETWORK_SETS)}")
    options = dict(NETWORK_SETS[network_set])
    if network_set in ALTERNATING:
        key, values = ALTERNATING[network_set]
        options[key] = values[seed % len(values)]
    return options


def network_config(network_set: str, seed: int) -> NetworkConfig:
    """:func:`network_options` as the validated ``NetworkConfig``."""
    return NetworkConfig.from_options(**network_options(network_set, seed))


def network_features(net: Any, config: NetworkConfig) -> dict[str, Any]:
    """What makes a network hard: the start pipe's direction and width, mitred corners, and
    the reducers and tees in the network and on the planned route (§5.2), the loops."""
    from piratenav.pipes.route import plan_scripted_route

    order, target, _ = plan_scripted_route(net)
    first = net.elements[0]
    z = float(first.axis[2])
    kinds = [e.kind for e in net.elements]
    on_route = [net.elements[k].kind for k in order]
    return {
        "start": "up" if z > 0.5 else "down" if z < -0.5 else "horizontal",
        "wide_start": bool(first.ports[0].diameter > config.nominal_diameter + 1e-9),
        "sharp": config.sharp_corners, "loops": config.loops if config.closed else 0,
        "reducers": kinds.count("reducer"), "tees": kinds.count("tee"),
        "route_reducers": on_route.count("reducer"), "route_tees": on_route.count("tee"),
        "route_corners": on_route.count("corner"), "route_elements": len(order),
        "route_wide": round(sum(net.elements[k].ports[0].diameter > config.nominal_diameter
                                + 1e-9 for k in order) / len(order), 2),
        "target": target,
    }


def refresh_features(data: dict[str, Any]) -> None:
    """Recompute the ``features`` of each network of a set other than ``standard`` (they are
    a function of the set and the seed), so entries written by an older version gain new ones."""
    from piratenav.apps.network import make_network

    for n in data.get("networks", []):
        if "set" in n:
            options = network_options(n["set"], n["seed"])
            n["features"] = network_features(make_network(n["seed"], options),
                                             NetworkConfig.from_options(**options))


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


def failure_where(result: Any, network: Any) -> dict[str, Any] | None:
    """The element (index, kind) the run ended in and the route arclength (m) the front tip
    had reached, of a failed run; None for a success."""
    if result.success or not result.log:
        return None
    last = result.log[-1]
    return {"element": last.element, "kind": network.elements[last.element].kind,
            "s": round(last.s_start + last.distance, 3)}


def run_config(name: str, net: Any, seed: int, registries: dict[str, Any],
               top_policy: Path | None) -> dict[str, Any]:
    """One configuration of :data:`CONFIGS` on ``net`` (run seed ``seed``): its row."""
    from piratenav.hierarchy import run_hierarchy
    from piratenav.hierarchy.traverse_env import require_top_policy, run_learned_top

    top, options, fallback, mean = CONFIGS[name]
    if top == "rules":
        r = run_hierarchy(net, seed=seed, registry=registries[options], fallback=fallback,
                          **VARIANTS.get(name, {}))
    else:
        every = options == "every"
        r = run_learned_top(net, top_policy or require_top_policy(), seed=seed,
                            options="learned" if every else options,  # type: ignore[arg-type]
                            fallback=fallback, deterministic=mean,
                            registry=registries[options] if every else None)
    print(f"  network {seed} {name}: {r.reason} in {r.sim_time:.1f} s sim, "
          f"{r.distance:.2f} m ({r.wall_time:.1f} s wall)", flush=True)
    return {"success": r.success, "reason": r.reason, "sim_time": round(r.sim_time, 2),
            "distance": round(r.distance, 3), "recoveries": r.recoveries,
            "fallbacks": r.fallbacks, "substitutes": r.substitutes,
            "learned_share": round(r.learned_share, 3), "wall_time": round(r.wall_time, 1),
            "failed_at": failure_site(r, net), "where": failure_where(r, net),
            "options": r.options(), **({} if r.success else {"log": [o.to_dict() for o in r.log]})}


def run_network(seed: int, registries: dict[str, Any], configs: list[str],
                out: dict[str, Any] | None = None, top_policy: Path | None = None,
                network_set: str = "standard", tagged: bool | None = None) -> dict[str, Any]:
    """The configurations ``configs`` that ``out`` (the network's entry so far) lacks, on the
    network of ``seed`` in ``network_set``; a new entry names its set and features when
    ``tagged`` (default: for the sets other than ``standard``)."""
    from piratenav.apps.network import make_network

    options = network_options(network_set, seed)
    net = make_network(seed, options)
    if out is None:
        out = {"seed": seed, "elements": len(net.elements),
               "tees": sum(e.kind == "tee" for e in net.elements)}
        if network_set != "standard" if tagged is None else tagged:
            out = {"set": network_set, **out,
                   "features": network_features(net, NetworkConfig.from_options(**options))}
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


def summaries(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """:func:`summarise` of each configuration run; by network set when other sets are there."""
    def of(rs: list[dict[str, Any]]) -> dict[str, Any]:
        return {c: summarise(rs, c) for c in CONFIGS if any(c in n for n in rs)}

    sets = {n.get("set", "standard") for n in runs}
    if not any("set" in n for n in runs):
        return of(runs)
    return {s: of([n for n in runs if n.get("set", "standard") == s])
            for s in NETWORK_SETS if s in sets}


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
        label += " (roll at stop)" if name in VARIANTS else ""
        ref = summarise([n for n in ran if base in n], base)
        shown = "every shipped sub-policy" if options == "every" else options
        lines.append(
            f"| {label} | {shown} | {fb} | {s['successes']}/{s['runs']} ({s['rate']:.0%}) | "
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


#: Feature -> how a network's ``features`` fall into its rows.
FEATURE_ROWS: dict[str, Any] = {
    "start": lambda f: f["start"],
    "corners": lambda f: "mitred" if f["sharp"] else "smooth",
    "reducers on the route": lambda f: str(min(f["route_reducers"], 2)).replace("2", "2+"),
    "tees on the route": lambda f: ("0–1" if f["route_tees"] <= 1 else
                                     "2–3" if f["route_tees"] <= 3 else "4+"),
    "route in the wide pipe": lambda f: ("all" if f["route_wide"] >= 1.0 else
                                          "half or more" if f["route_wide"] >= 0.5 else
                                          "under half"),
    "loops": lambda f: str(f["loops"]),
}


def write_sets_markdown(data: dict[str, Any], path: Path) -> None:
    """``results/traverse_harder.md``: success by network set and configuration, then by
    feature, then each failed run."""
    runs = data.get("networks", [])
    sets = [s for s in NETWORK_SETS if any(n.get("set") == s for n in runs)]
    configs = [c for c in CONFIGS if any(c in n for n in runs)]
    lines = [
        "# Route traversal by network set", "",
        "`piratenav.hierarchy.run_hierarchy` (the rules top level) from the start port to the",
        "far end of the planned route's target (§5.2), on fresh networks of each set",
        "(`benchmarks/traverse_table.py`, `NETWORK_SETS`):", "",
    ]
    for name in sets:
        opts = dict(NETWORK_SETS[name])
        if name in ALTERNATING:
            key, values = ALTERNATING[name]
            opts[key] = " / ".join(f"{v} (seed % {len(values)} = {k})"
                                   for k, v in enumerate(values))
        lines.append(f"- `{name}`: " + ", ".join(f"{k}={v}" for k, v in opts.items()))
    lines += [
        "", "`harder`: the start pipe is always the wide pipe (p_wide_start 1.0); it stays wide "
        "until a reducer narrows it (the generator has no whole-network wide option; "
        "`route in the wide pipe`: the share of the route's elements in it). `closed`: the "
        "planned route (§5.2) runs from the start through the first tee to the target, the "
        "last straight added, by the shorter way: it does not go round a loop. Start: "
        "the start pipe's direction as drawn. Options: `scripted` = the scripted moves; "
        "`learned` = the shipped clamp-drive policy with the scripted fallback.", "",
        f"Reproduce: `{data.get('command', '')}`  ",
        f"Machine: {data.get('machine', '')}; wall time of the runs "
        f"{data.get('wall_time_total', 0)} s.", "",
        "| set | configuration | networks (seeds) | route: elements, tees (mean) | success "
        "| mean sim time (s) | sim time per m (s/m) | recoveries | failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name in sets:
        ran_set = [n for n in runs if n.get("set") == name]
        for c in configs:
            ran = [n for n in ran_set if c in n]
            if not ran:
                continue
            seeds = sorted(n["seed"] for n in ran)
            s = summarise(ran, c)
            where = ", ".join(f"{k} ×{v}" for k, v in sorted(s["failed_at"].items())) or "—"
            route = [(n["features"]["route_elements"], n["features"]["route_tees"])
                     for n in ran]
            lines.append(f"| {name} | {c} | {len(ran)} ({seeds[0]}–{seeds[-1]}) | "
                         f"{sum(e for e, _ in route) / len(route):.1f}, "
                         f"{sum(t for _, t in route) / len(route):.1f} | "
                         f"{s['successes']}/{s['runs']} ({s['rate']:.1%}) | "
                         f"{s['mean_sim_time_success']} | {s['sim_time_per_metre']} | "
                         f"{s['recoveries']} | {where} |")
    if "standard" in sets:
        lines += ["", "The standard set's other configurations, on the same seeds: "
                  "`results/traverse.md`."]
    lines += ["", "## By feature (the harder and closed sets)", "",
              "| feature | value | " + " | ".join(configs) + " |",
              "|---|---|" + "---|" * len(configs)]
    for feature, key in FEATURE_ROWS.items():
        groups: dict[str, list[dict[str, Any]]] = {}
        for n in runs:
            if n.get("set", "standard") == "standard":
                continue  # the harder sets' features only
            if "features" in n and (feature != "loops" or n.get("set") == "closed") and (
                    feature != "corners" or n.get("set") == "harder"):
                groups.setdefault(key(n["features"]), []).append(n)
        for value in sorted(groups):
            cells = []
            for c in configs:
                s = summarise([n for n in groups[value] if c in n], c)
                cells.append(f"{s['successes']}/{s['runs']}" if s["runs"] else "—")
            lines.append(f"| {feature} | {value} | " + " | ".join(cells) + " |")
    failed = [(n, c) for n in runs for c in configs if c in n and not n[c]["success"]]
    lines += ["", "## Failed runs", ""]
    if failed:
        lines += ["| set | seed | configuration | features | reason | sim time (s) | where |",
                  "|---|---|---|---|---|---|---|"]
        for n, c in failed:
            f, r = n["features"], n[c]
            feats = (f"start {f['start']}, {'mitred' if f['sharp'] else 'smooth'}, reducers "
                     f"{f['route_reducers']}/{f['reducers']}, tees {f['route_tees']}/{f['tees']}"
                     f", loops {f['loops']}, wide {f.get('route_wide', '?')}")
            w = r.get("where") or {}
            at = f"{r['failed_at']} (element {w.get('element')}, s = {w.get('s')} m)"
            lines.append(f"| {n['set']} | {n['seed']} | {c} | {feats} | {r['reason']} | "
                         f"{r['sim_time']} | {at} |")
        lines += ["", "Reducers, tees: on the route / in the network; wide: the share of the "
                  "route in the wide pipe; s: the route arclength the front tip had reached."]
    else:
        lines.append("None.")
    atomic_write_text(path, "\n".join(lines) + "\n")


def write_any_markdown(data: dict[str, Any], path: Path) -> None:
    """The table of a JSON file: by set (:func:`write_sets_markdown`) when it holds networks
    of sets other than ``standard``, else the configurations' table (:func:`write_markdown`)."""
    if any("set" in n for n in data.get("networks", [])):
        write_sets_markdown(data, path)
    else:
        write_markdown(data, path)


def repo_path(path: Path) -> str:
    """``path`` relative to the repository when inside it (for the command recorded)."""
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--networks", type=int, default=50)
    ap.add_argument("--first-seed", type=int, default=20_000)
    ap.add_argument("--out", type=Path,
                    help="results JSON (default: results/traverse.json for the standard set, "
                         "results/traverse_harder.json for the others)")
    ap.add_argument("--network-set", default="standard",
                    help=f"networks to run on: {', '.join(NETWORK_SETS)} (default standard)")
    ap.add_argument("--markdown-only", action="store_true")
    ap.add_argument("--rerun", action="store_true",
                    help="measure the --configs again on networks that already have them (a "
                         "policy changed); the other configurations are kept")
    ap.add_argument("--clamp-sweep", action="store_true",
                    help="only (re)measure the clamping range sweep into the JSON")
    ap.add_argument("--configs", default=",".join(DEFAULT_CONFIGS),
                    help="comma-separated configurations to run (default: all but "
                         f"{', '.join(VARIANTS)})")
    ap.add_argument("--top-policy", type=Path, help="the learned top level's model zip "
                                                    "(default: the shipped traverse policy)")
    args = ap.parse_args(argv)
    if args.network_set not in NETWORK_SETS:
        ap.error(f"--network-set: unknown set {args.network_set!r}; allowed: "
                 f"{', '.join(NETWORK_SETS)}")
    default_out = DEFAULT_OUT if args.network_set == "standard" else HARDER_OUT
    args.out = args.out or default_out
    #: results by network set (the standard set too, when written there)
    sets_file = args.network_set != "standard" or args.out != DEFAULT_OUT
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    unknown = [c for c in configs if c not in CONFIGS]
    if unknown:
        ap.error(f"--configs: unknown {', '.join(unknown)}; allowed: {', '.join(CONFIGS)}")
    data: dict[str, Any] = {"networks": []}
    if args.out.exists():
        data = json.loads(args.out.read_text())
        refresh_features(data)
    if args.clamp_sweep:
        data["clamp_sweep"] = clamp_sweep()
        atomic_write_text(args.out, json.dumps(data, indent=1) + "\n")
    if args.markdown_only or args.clamp_sweep:
        if args.markdown_only and any("set" in n for n in data["networks"]):
            atomic_write_text(args.out, json.dumps(data, indent=1) + "\n")
        write_any_markdown(data, args.out.with_suffix(".md"))
        return 0
    from piratenav.hierarchy import build_registry

    from piratenav import policies as shipped

    def every() -> Any:
        subs = [a for a in shipped.available()
                if a in ("clamp-drive", "enter-turn", "back-turn", "rotate")]
        return build_registry(policies={a: shipped.shipped_policy(a) for a in subs})

    # only the option sets the configurations ask for: a learned registry loads its models
    makers = {"scripted": lambda: build_registry(learned=False), "learned": build_registry,
              "every": every}
    registries = {k: make() for k, make in makers.items()
                  if any(CONFIGS[c][1] == k for c in configs)}
    by_seed = {(n.get("set", "standard"), n["seed"]): n for n in data["networks"]}
    commands = data.setdefault("commands", [data["command"]] if data.get("command") else [])
    command = ("MUJOCO_GL=egl .venv/bin/python benchmarks/traverse_table.py "
               f"--networks {args.networks} --first-seed {args.first_seed}"
               + ("" if configs == DEFAULT_CONFIGS else f" --configs {','.join(configs)}")
               + (f" --top-policy {args.top_policy}" if args.top_policy else "")
               + (" --rerun" if args.rerun else "")
               + ("" if args.network_set == "standard"
                  else f" --network-set {args.network_set}")
               + (f" --out {repo_path(args.out)}"
                  if args.out.resolve() != default_out.resolve() else ""))
    if command not in commands:
        commands.append(command)
    for i in range(args.networks):
        seed = args.first_seed + i
        key = (args.network_set, seed)
        entry = by_seed.get(key)
        if entry is not None and args.rerun:
            for c in configs:
                entry.pop(c, None)
        if entry is not None and all(c in entry for c in configs):
            continue
        t0 = time.perf_counter()
        entry = run_network(seed, registries, configs, entry, args.top_policy, args.network_set,
                            tagged=sets_file)
        if key not in by_seed:
            by_seed[key] = entry
            data["networks"].append(entry)
        print(f"network {seed}: {time.perf_counter() - t0:.0f} s", flush=True)
        data.update({
            "command": " && ".join(commands),
            "machine": machine(),
            **({"network_sets": NETWORK_SETS} if sets_file else
               {"first_seed": args.first_seed, "scenario": SCENARIO}),
            "wall_time_total": round(sum(r[c]["wall_time"] for r in data["networks"]
                                         for c in CONFIGS if c in r), 1),
            "summary": summaries(data["networks"]),
        })
        atomic_write_text(args.out, json.dumps(data, indent=1) + "\n")
        write_any_markdown(data, args.out.with_suffix(".md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
