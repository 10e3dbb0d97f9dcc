"""Bends closer together than the robot is long: a turn leaves the front tip past the next
bend's roll point; with ``roll_at_stop`` the top level backs up to it before it rolls, by
default it rolls where it is (no simulation: stand-in controller and options)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from piratenav.hierarchy import traverse
from piratenav.hierarchy.options import Option, OptionContext, Outcome, Registry, Situation


class FakeCtl:
    """What :meth:`TopLevel.turn` reads of the controller: the tip's arclength and the roll."""

    def __init__(self, tip_s: float, rolled: bool) -> None:
        self.tip_s, self.rolled = tip_s, rolled
        self.time, self.ticks = 0.0, 0
        self.wheels = np.zeros(6)
        self.route = type("R", (), {"line": type("L", (), {"s": np.array([0.0, 10.0])})(),
                                    "elements": [0, 0]})()
        self.world = type("W", (), {"network": None})()

    def required_roll(self, bend: Any) -> float:
        return 1.0

    def roll_ok(self, goal: float) -> bool:
        return self.rolled

    def watch(self, _: Any) -> None:
        pass


class Recorder(Option):
    """A scripted option that logs where the tip was and does what its name says."""

    source = "scripted"  # type: ignore[assignment]

    def __init__(self, name: str, calls: list[tuple[str, float]]) -> None:
        self.name, self.calls = name, calls

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        ctl: Any = ctx.ctl
        self.calls.append((self.name, round(ctl.tip_s, 3)))
        if self.name == "back_up":
            ctl.tip_s = situation.s_goal
        elif self.name == "rotate":
            ctl.rolled = True
        elif self.name == "turn":
            ctl.tip_s = situation.s_goal
        return Outcome(True, self.name, 1)


def _top(ctl: FakeCtl, calls: list[tuple[str, float]], roll_at_stop: bool
         ) -> traverse.TopLevel:
    opts = {n: Recorder(n, calls) for n in ("clamp_drive", "rotate", "turn")}
    reg = Registry(opts, dict(opts), {}, learned=False)
    top = traverse.TopLevel(OptionContext(ctl, np.random.default_rng(0)),  # type: ignore[arg-type]
                            reg, roll_at_stop=roll_at_stop)
    top.back_up = Recorder("back_up", calls)  # type: ignore[assignment]
    return top


@pytest.mark.parametrize(("tip", "rolled", "roll_at_stop", "expected"), [
    # the last turn ended 0.047 m into this bend (seed 30007 of the harder set): back up first
    (1.997, False, True, [("back_up", 1.997), ("rotate", 1.91), ("turn", 1.91)]),
    # by default: roll where the turn left the robot
    (1.997, False, False, [("rotate", 1.997), ("turn", 1.997)]),
    # at the roll point already: roll there
    (1.91, False, True, [("rotate", 1.91), ("turn", 1.91)]),
    # past it but rolled right: no back-up, the turn starts where the robot is
    (1.997, True, True, [("turn", 1.997)]),
])
def test_where_the_roll_for_a_close_bend_happens(
        monkeypatch: pytest.MonkeyPatch, tip: float, rolled: bool, roll_at_stop: bool,
        expected: list[tuple[str, float]]) -> None:
    monkeypatch.setattr(traverse, "subgoal_of", lambda network, bend: "right")
    calls: list[tuple[str, float]] = []
    top = _top(FakeCtl(tip, rolled), calls, roll_at_stop)
    top.turn(bend=None, stop=1.91, s_next=2.51, s_from=1.65)  # type: ignore[arg-type]
    assert calls == expected
    assert top.recoveries == 0
