"""Success per configuration (piratenav.rl.metrics.groups / breakdown), the episode log's
``configuration`` column (old logs still load), and the task-baselines rows beside a policy in
``piratenav eval`` (piratenav.rl.baselines)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest

from piratenav.cli import main
from piratenav.rl import baselines
from piratenav.rl.baselines import beside_table, group_name, task_baselines
from piratenav.rl.metrics import (COLUMNS, breakdown, episode_row, format_row, groups,
                                  read_episodes, summarise)


def info(success: bool, configuration: str, start: str = "up", wide: bool = False,
         reducer: bool = False, wrong: bool = False) -> dict[str, Any]:
    return {"success": success, "wrong_target": wrong, "start": start, "wide": wide,
            "reducer": reducer, "configuration": configuration, "episode": {"r": 1.0, "l": 3}}


ROWS = [episode_row(info(True, "bend=tee-transversal outlet=up goal=left")),
        episode_row(info(False, "bend=tee-longitudinal outlet=sideways goal=right", wrong=True)),
        episode_row(info(True, "bend=corner outlet=sideways goal=left", "down", wide=True)),
        episode_row(info(False, "bend=tee-longitudinal outlet=down goal=left", reducer=True))]


def test_every_unsuccessful_episode_has_a_reason() -> None:
    rows = [dict(r) for r in ROWS] + [dict(ROWS[3], failure="left network")]
    assert summarise(rows)["failures"] == {"wrong target": 1, "time limit": 1,
                                           "left network": 1}
    assert sum(summarise(rows)["failures"].values()) == sum(not r["success"] for r in rows)


def test_groups_of_a_row() -> None:
    assert groups(ROWS[0]) == ["start=up", "nominal", "bend=tee-transversal", "outlet=up",
                               "goal=left"]
    assert groups(ROWS[3])[:3] == ["start=up", "nominal", "reducer"]
    assert groups({"success": True}) == ["nominal"]


def test_breakdown_by_configuration() -> None:
    b = breakdown(ROWS)
    assert b["bend=tee-longitudinal"] == {"episodes": 2, "success_rate": 0.0,
                                          "wrong_target_rate": 0.5}
    assert b["goal=left"]["episodes"] == 3 and b["goal=left"]["success_rate"] == pytest.approx(2 / 3)
    assert b["outlet=sideways"]["success_rate"] == 0.5
    assert b["start=down"]["episodes"] == 1 and b["wide"]["success_rate"] == 1.0
    assert b["reducer"] == {"episodes": 1, "success_rate": 0.0, "wrong_target_rate": 0.0}


def _write(path: Path, header: list[str], rows: list[list[str]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def test_episode_log_round_trip_and_old_logs(tmp_path: Path) -> None:
    full = [{**r, "episode": k + 1, "timestep": 10 * k, "iteration": 0, "wall_time": 0.5,
             "distance": 0.1, "exploration": 5.0, "episode_seed": 2 * k} for k, r in enumerate(ROWS)]
    new = tmp_path / "new.csv"
    # a torn last line (a killed run) is skipped
    _write(new, list(COLUMNS), [format_row(r) for r in full] + [format_row(full[0])[:5]])
    back = read_episodes(new)
    assert [r["configuration"] for r in back] == [r["configuration"] for r in ROWS]
    assert breakdown(back) == breakdown(ROWS)
    # a log written before the configuration column: every row loads, with no configuration
    old_cols = [c for c in COLUMNS if c != "configuration"]
    old = tmp_path / "old.csv"
    _write(old, old_cols, [[v for c, v in zip(COLUMNS, format_row(r)) if c != "configuration"]
                           for r in full])
    rows = read_episodes(old)
    assert len(rows) == len(full) and {r["configuration"] for r in rows} == {""}
    assert set(breakdown(rows)) == {"start=up", "start=down", "nominal", "wide", "reducer"}


# ---- the baselines beside a policy -------------------------------------------------------------
def _baselines_file(path: Path) -> Path:
    rates = {"held": 0.5, "thesis": 0.75, "wrong_target": 0.1}
    doc = {"command": "benchmarks/task_baselines.py --episodes 4", "seeds": "eval_seed(0, k)",
           "tasks": {
               "enter-turn": {"env": {"randomize": True}, "overall_only": True, "baselines": {
                   "random": {"episodes": 4, "held": 0.25, "thesis": 0.5},
                   "constant": {"episodes": 4, "held": 0.0, "thesis": 0.25, "action": "zeros"},
                   "scripted": {"episodes": 4, "held": 0.75, "thesis": 1.0}}},
               "back-turn": {"env": {"randomize": True}, "baselines": {
                   name: {"episodes": 4, **rates, "groups": {
                       "start up": {"episodes": 2, **rates},  # the earlier spellings
                       "tee longitudinal": {"episodes": 1, "held": 1.0, "thesis": 1.0,
                                            "wrong_target": 0.0},
                       "no reducer": {"episodes": 4, **rates},
                       "outlet=down": {"episodes": 3, **rates}}}
                   for name in ("random", "constant", "scripted", "learned (mean)")}}}}
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def test_group_names_of_the_earlier_benchmark() -> None:
    assert group_name("start down") == "start=down"
    assert group_name("tee transversal") == "bend=tee-transversal"
    assert group_name("corner") == "bend=corner" and group_name("wide") == "wide"
    assert group_name("no reducer") is None and group_name("goal=left") == "goal=left"


def test_task_baselines_rows(tmp_path: Path) -> None:
    path = _baselines_file(tmp_path / "tb.json")
    back = task_baselines("back-turn", "thesis", path)
    assert back["measured"] and "note" not in back and list(back["rows"]) == list(
        baselines.BASELINES)  # the learned rows are the policy's own, not a baseline
    g = back["rows"]["scripted"]["groups"]
    assert g == {"start=up": {"episodes": 2, "success_rate": 0.75},
                 "bend=tee-longitudinal": {"episodes": 1, "success_rate": 1.0},
                 "outlet=down": {"episodes": 3, "success_rate": 0.75}}
    enter = task_baselines("enter-turn", "held", path)
    assert [r["success_rate"] for r in enter["rows"].values()] == [0.25, 0.0, 0.75]
    assert all(r["groups"] is None for r in enter["rows"].values())
    assert enter["note"] == "per configuration: not measured"
    assert not task_baselines("rotate", "held", path)["measured"]
    assert not task_baselines("rotate", "held", tmp_path / "none.json")["measured"]


def _result(agent: str) -> dict[str, Any]:
    return {"agent": agent, "episodes": 4, "success_rate": 0.5, "wrong_target_rate": 0.25,
            "mean_reward": 1.0, "mean_distance": 0.2, "success_rule": "held",
            "breakdown": {"bend=tee-longitudinal": {"episodes": 2, "success_rate": 0.5},
                          "goal=left": {"episodes": 3, "success_rate": 1 / 3}}}


def test_beside_table(tmp_path: Path) -> None:
    path = _baselines_file(tmp_path / "tb.json")
    text = beside_table(_result("back-turn"), task_baselines("back-turn", "held", path))
    lines = text.splitlines()
    assert lines[0].split() == ["configuration", "policy", "random", "constant", "scripted"]
    assert lines[1].split() == ["overall", "50%", "of", "4"] + ["50%", "of", "4"] * 3
    assert lines[2].split() == ["bend=tee-longitudinal", "50%", "of", "2"] + ["100%", "of", "1"] * 3
    assert lines[3].split() == ["goal=left", "33%", "of", "3", "-", "-", "-"]
    assert str(path) in lines[-1]
    text = beside_table(_result("enter-turn"), task_baselines("enter-turn", "held", path))
    assert text.splitlines()[1].split()[4::3] == ["25%", "0%", "75%"]
    assert "not measured" in text.splitlines()[2] and "not measured" in text.splitlines()[-1]


@pytest.mark.parametrize("as_json", [False, True])
def test_cli_eval_shows_the_baselines(as_json: bool, tmp_path: Path,
                                      monkeypatch: pytest.MonkeyPatch,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    import piratenav.rl.evaluate

    monkeypatch.setattr(piratenav.rl.evaluate, "evaluate", lambda agent, **_: _result(agent))
    monkeypatch.setattr(baselines, "SEARCH", (tmp_path / "none.json",
                                              _baselines_file(tmp_path / "tb.json")))
    assert main(["eval", "enter-turn", "--episodes", "4"] + (["--json"] if as_json else [])) == 0
    out = capsys.readouterr().out
    if as_json:
        doc = json.loads(out.strip().splitlines()[-1])
        assert doc["baselines"]["rows"]["scripted"] == {"episodes": 4, "success_rate": 0.75,
                                                        "groups": None}
        assert doc["baselines"]["source"] == str(tmp_path / "tb.json")
    else:
        assert out.strip().splitlines()[-1].startswith("enter-turn: success 50.0% of 4 episodes")
        assert out.startswith("configuration") and "not measured" in out
