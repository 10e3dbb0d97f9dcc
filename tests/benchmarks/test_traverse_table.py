"""benchmarks/traverse_table.py's ``--network-set``: the generator's config of each set, and an
unknown set refused with one line (no simulation)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from piratenav.errors import InputError

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import traverse_table  # noqa: E402


def test_standard_set_is_todays_scenario() -> None:
    cfg = traverse_table.network_config("standard", 20_000)
    assert (cfg.segments, cfg.p_tee, cfg.p_transversal) == (5, 0.5, 1.0)
    assert cfg.start == "horizontal" and not cfg.closed and not cfg.sharp_corners
    assert traverse_table.network_options("standard", 20_001) == traverse_table.SCENARIO


def test_harder_set() -> None:
    even, odd = (traverse_table.network_config("harder", s) for s in (30_000, 30_001))
    for cfg in (even, odd):
        assert (cfg.segments, cfg.p_tee, cfg.start, cfg.p_wide_start) == (8, 0.7, "random", 1.0)
        assert cfg.p_reducer >= 0.2 and not cfg.closed
    assert (even.sharp_corners, odd.sharp_corners) == (False, True)


def test_closed_set_alternates_loops() -> None:
    even, odd = (traverse_table.network_config("closed", s) for s in (30_000, 30_001))
    assert even.closed and odd.closed and even.p_transversal == 0.75
    assert (even.loops, odd.loops) == (2, 1)


def test_features_of_a_harder_network() -> None:
    from piratenav.apps.network import make_network

    cfg = traverse_table.network_config("harder", 30_001)
    net = make_network(30_001, traverse_table.network_options("harder", 30_001))
    f = traverse_table.network_features(net, cfg)
    assert f["wide_start"] and f["sharp"] and f["start"] in ("horizontal", "up", "down")
    assert f["tees"] == sum(e.kind == "tee" for e in net.elements) >= f["route_tees"]


def test_unknown_set_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InputError, match="^--network-set: unknown set 'hard'"):
        traverse_table.network_options("hard", 1)
    with pytest.raises(SystemExit) as exit_:
        traverse_table.main(["--network-set", "hard", "--markdown-only"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "error: --network-set: unknown set 'hard'; allowed: standard, harder, closed" in err
