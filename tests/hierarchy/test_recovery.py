"""The top level's recoveries (back up and retry), the no-fallback mode, and the robot's
clamping range that every route run checks first."""

from __future__ import annotations

import pytest

from piratenav.control import run_scripted
from piratenav.errors import InputError
from piratenav.hierarchy import (
    LearnedClampDrive,
    Option,
    OptionContext,
    Outcome,
    Registry,
    ScriptedDrive,
    Situation,
    build_registry,
    run_hierarchy,
)
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.presets import preset
from piratenav.robot.clamping import MIN_APEX_BEND, check_clamping_range, clamping_range
from piratenav.robot.model import RobotConfig, fit_half_angle


class FailsOnce(Option):
    """A 'learned' drive that stalls on its first invocation and then drives (scripted)."""

    name = "clamp_drive"
    source = "learned"  # type: ignore[assignment]

    def __init__(self) -> None:
        self.calls = 0

    def run(self, ctx: OptionContext, situation: Situation) -> Outcome:
        self.calls += 1
        if self.calls == 1:
            ctx.ctl.wait(0.2)
            return Outcome(False, "stalled", 20)
        return ScriptedDrive().run(ctx, situation)


def _with_drive(drive: Option) -> Registry:
    reg = build_registry(learned=False)
    return Registry({**reg.options, "clamp_drive": drive}, reg.scripted, dict(reg.why))


def test_without_fallback_a_stalled_drive_backs_up_and_retries() -> None:
    result = run_hierarchy(preset("straight"), seed=0, registry=_with_drive(FailsOnce()),
                           fallback=False)
    assert result.success and result.recoveries == 1 and result.fallbacks == 0
    labels = [r.option for r in result.log]
    assert labels[:3] == ["clamp_drive(learned)", "take_over(scripted)", "back_up(scripted)"]
    assert labels[3] == "clamp_drive(learned)" and result.log[3].ok
    assert result.to_dict()["recoveries"] == 1


def test_with_fallback_the_scripted_drive_takes_over_instead() -> None:
    result = run_hierarchy(preset("straight"), seed=0, registry=_with_drive(FailsOnce()))
    assert result.success and result.recoveries == 0 and result.fallbacks == 1


def test_a_learned_drive_that_keeps_stalling_ends_the_run_with_its_reason() -> None:
    impatient = build_registry()
    learned = impatient["clamp_drive"]
    assert isinstance(learned, LearnedClampDrive)
    learned.stall_time, learned.stall_distance = 0.2, 1.0  # nothing counts as progress
    result = run_hierarchy(preset("straight"), seed=0, registry=impatient, fallback=False,
                           retries=1)
    assert not result.success and result.reason == "clamp_drive(learned) stalled"
    assert result.recoveries == 1 and result.fallbacks == 0
    assert result.sequence().count("clamp_drive(learned)") == 2


def test_the_clamping_range_follows_the_v_geometry() -> None:
    cfg = RobotConfig()
    lo, hi = clamping_range(cfg)
    assert lo == pytest.approx(0.0766, abs=1e-4) and hi == pytest.approx(cfg.max_diameter())
    assert 2.0 * fit_half_angle(cfg, lo) == pytest.approx(MIN_APEX_BEND)
    # the default networks (0.1 m, wide 0.12 m) and the envs' narrowest (0.08 m) lie inside
    assert lo < 0.08 < 0.1 < 0.12 < hi
    wheels = clamping_range(RobotConfig(wheel_radius=0.03))
    assert wheels[0] == pytest.approx(lo + 0.01) and wheels[1] == pytest.approx(hi + 0.01)


def test_a_network_outside_the_range_is_refused_before_the_run() -> None:
    check_clamping_range(preset("tee-horizontal", wide=True))
    wide = preset("tee-horizontal", wide=True, config=NetworkConfig(nominal_diameter=0.12))
    with pytest.raises(InputError, match=r"0\.144 m .*outside the robot's clamping range "
                                         r"\[0\.0766, 0\.1257\] m") as err:
        run_scripted(wide)
    assert err.value.field == "diameter"
    narrow = preset("straight", config=NetworkConfig(nominal_diameter=0.07))
    with pytest.raises(InputError, match="0.07 m"):
        run_hierarchy(narrow, registry=build_registry(learned=False))


def test_scripted_options_where_learned_ones_were_asked_for_are_counted() -> None:
    scripted = run_hierarchy(preset("corner", lead_out=2), seed=0,
                             registry=build_registry(learned=False))
    assert scripted.success and scripted.substitutes == 0  # asked for none
    wanted = _with_drive(FailsOnce())
    wanted.learned = True
    result = run_hierarchy(preset("corner", lead_out=2), seed=0, registry=wanted)
    assert result.success
    # the turn (and any roll) have no learned version; the drives the short lead-out leaves
    # too little room for run scripted as well
    runs = [r for r in result.log if r.option in ("turn(scripted)", "rotate(scripted)",
                                                   "clamp_drive(scripted)") and not r.fallback]
    assert result.substitutes == len(runs) >= 1
