"""The task-baselines rows beside a learned figure: what uniform random actions, the best constant
action and the scripted operator score on the same task (``benchmarks/task_baselines.py``).

The rows come from ``results/task_baselines.json`` of the repository checkout, else from the
copy shipped as package data (``piratenav/policies/task_baselines.json``), whichever exists first
(:data:`SEARCH`). A task measured before the benchmark split its results by configuration has
overall rows only (``"groups": None``: not measured). Group names are the evaluation's
(:func:`piratenav.rl.metrics.groups`); a file written with the benchmark's earlier spellings
(``start up``, ``tee longitudinal``) is read in those names.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import piratenav

PACKAGE = Path(piratenav.__file__).resolve().parent
#: Where the baselines file is looked for, in order: the checkout's results, the package data.
SEARCH: tuple[Path, ...] = (PACKAGE.parents[1] / "results" / "task_baselines.json",
                            PACKAGE / "policies" / "task_baselines.json")
#: The baselines shown beside a policy, in order.
BASELINES = ("random", "constant", "scripted")
#: The benchmark's earlier group names → the evaluation's (None: not a group there).
_EARLIER = {"corner": "bend=corner", "tee transversal": "bend=tee-transversal",
            "tee longitudinal": "bend=tee-longitudinal", "no reducer": None}


def baselines_file() -> Path | None:
    """The first baselines file of :data:`SEARCH` that exists, or None."""
    return next((p for p in SEARCH if p.is_file()), None)


def group_name(name: str) -> str | None:
    """A baselines group in the evaluation's spelling (``start up`` → ``start=up``)."""
    if name in _EARLIER:
        return _EARLIER[name]
    if name.startswith("start "):
        return "start=" + name.removeprefix("start ")
    return name


def _row(row: dict[str, Any], rule: str) -> dict[str, Any]:
    out: dict[str, Any] = {"episodes": int(row["episodes"]), "success_rate": float(row[rule])}
    if "wrong_target" in row:
        out["wrong_target_rate"] = float(row["wrong_target"])
    if row.get("action"):
        out["action"] = row["action"]
    groups = row.get("groups")
    if not groups:
        out["groups"] = None
        return out
    out["groups"] = {}
    for name, g in groups.items():
        key = group_name(name)
        if key is not None:
            out["groups"][key] = {"episodes": int(g["episodes"]), "success_rate": float(g[rule])}
    return out


def task_baselines(agent: str, success_rule: str = "held", path: Path | None = None
                   ) -> dict[str, Any]:
    """The baselines of ``agent`` (:data:`BASELINES`) under ``success_rule`` (``held`` or
    ``thesis``) from ``path`` (default :func:`baselines_file`): ``{"source", "measured",
    "rows": {name: {"episodes", "success_rate", ["wrong_target_rate",] "groups"}}}`` with
    ``groups`` None where not measured; ``measured`` False (and a ``note``) when the file or
    the agent's entry is missing."""
    path = baselines_file() if path is None else path
    if path is None or not path.is_file():
        return {"source": None, "measured": False,
                "note": "not measured: no results/task_baselines.json"}
    doc = json.loads(path.read_text(encoding="utf-8"))
    task = doc.get("tasks", {}).get(agent)
    if task is None:
        return {"source": str(path), "measured": False, "note": f"not measured for {agent}"}
    found = task.get("baselines", {})
    rows = {name: _row(found[name], success_rule) for name in BASELINES if name in found}
    out: dict[str, Any] = {"source": str(path), "measured": True, "success_rule": success_rule,
                           "env": task.get("env", {}), "seeds": doc.get("seeds"),
                           "command": doc.get("command"), "rows": rows}
    if any(r["groups"] is None for r in rows.values()):
        out["note"] = "per configuration: not measured"
    return out


def _pct(rate: float) -> str:
    return f"{100 * rate:.0f}%"


def beside_table(result: dict[str, Any], baselines: dict[str, Any]) -> str:
    """The policy's success overall and per configuration (``result``: an evaluation's
    figures with its ``breakdown``) with the baselines' rows beside it, as text."""
    rows = baselines.get("rows", {}) if baselines.get("measured") else {}
    head = ["configuration", "policy", *rows]
    table = [head, ["overall", f"{_pct(result['success_rate'])} of {result['episodes']}",
                    *(f"{_pct(r['success_rate'])} of {r['episodes']}" for r in rows.values())]]
    for name, g in result.get("breakdown", {}).items():
        cells = [name, f"{_pct(g['success_rate'])} of {g['episodes']}"]
        for r in rows.values():
            if r["groups"] is None:
                cells.append("not measured")
            else:
                b = r["groups"].get(name)
                cells.append(f"{_pct(b['success_rate'])} of {b['episodes']}" if b else "-")
        table.append(cells)
    widths = [max(len(row[i]) for row in table) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in table]
    if not rows:
        lines.append(f"baselines: {baselines.get('note', 'not measured')}")
    else:
        env = ", ".join(f"{k}={v}" for k, v in baselines["env"].items())
        note = f"; {baselines['note']}" if baselines.get("note") else ""
        lines.append(f"baselines: {baselines['source']}, {baselines['success_rule']} success "
                     f"(measured with {env or 'the defaults'}{note})")
    return "\n".join(lines)
