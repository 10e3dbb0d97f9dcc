"""The scripted controller's numbers and what a run reports (thesis §3.5, §4.2).

:class:`ScriptedConfig` holds every number of the scripted moves and of the episode monitor they
run under; :class:`RunResult` is what any route run reports (a scripted run's
:class:`ScriptedResult`, the top level's result in :mod:`piratenav.hierarchy`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from piratenav.errors import InputError

__all__ = ["RunResult", "ScriptedConfig", "ScriptedResult", "check_run_options"]


def _positive(default: float) -> Any:
    return field(default=default, metadata={"bound": "positive"})


def _non_negative(default: float) -> Any:
    return field(default=default, metadata={"bound": "non-negative"})


@dataclass(frozen=True)
class ScriptedConfig:
    """Every number of the scripted controller (seconds, metres, radians, rad/s of a wheel)."""

    #: Control period; the physics steps ``control_dt / timestep`` times per control step.
    control_dt: float = _positive(0.01)
    #: Stopped wheels are held at their angle: speed command = −brake_gain · (angle − held).
    brake_gain: float = _non_negative(20.0)
    #: Integral action on shape joints (1/s) and the largest correction it may add (rad).
    integral_gain: float = _non_negative(4.0)
    integral_limit: float = _non_negative(0.3)
    #: Wheel speed when driving clamped (rad/s; 6 × 0.025 m = 0.15 m/s).
    drive_speed: float = _positive(6.0)
    #: Wheel speed of the last ``slow_distance`` before a stop.
    slow_speed: float = _positive(2.0)
    slow_distance: float = _positive(0.08)
    #: Wheel speed of the follow-the-leader push (about 0.04 m/s).
    push_speed: float = _positive(1.6)
    #: Wheel speed while the front V pulls the back half through a tee.
    pull_speed: float = _positive(3.0)
    #: Apex velocity command of the forced clamp (§4.2), rad/s towards closing; stalled, the
    #: apex then presses with min(clamp_kv · speed, servo_torque).
    clamp_speed: float = _positive(1.0)
    #: Roll goal tolerance (§4.2: reached when within 5°).
    roll_tolerance: float = _positive(math.radians(5.0))
    #: Before rolling for a bend, drive until the front tip is this far before the bend.
    roll_clearance: float = _positive(0.04)
    #: Largest roll-joint turn of one swap, and its rate.
    roll_step: float = _positive(math.radians(25.0))
    roll_rate: float = _positive(1.5)
    #: Durations of a clamp ramp, of a move between standard and centred posture, of a release.
    clamp_time: float = _positive(0.5)
    posture_time: float = _positive(1.0)
    release_time: float = _positive(0.3)
    settle_time: float = _positive(0.3)
    #: Radius of the arc of the follow-the-leader path at a tee (about 0.06 m).
    turn_radius: float = _positive(0.06)
    #: Offset of the path's exit line from the exit axis towards the outer wall (0: the axis).
    exit_offset: float = _non_negative(0.0)
    #: The path's first line runs this far inside the wheel-centre line of the outer wall.
    wall_gap: float = _non_negative(0.003)
    #: The push stops this far before the back V's wheel 2 would leave the incoming pipe's wall.
    push_margin: float = _positive(0.012)
    #: The pull ends when wheel 0 is this far along the exit line past the arc.
    pull_margin: float = _positive(0.03)
    #: The front tip stops this far before the target's far end; success within ``tolerance``.
    end_margin: float = _non_negative(0.01)
    tolerance: float = _positive(0.03)
    #: Jammed: the watched progress grew less than ``jam_distance`` in ``jam_time``.
    jam_time: float = _positive(15.0)
    jam_distance: float = _positive(0.005)
    #: Checks for falls and wrong branches every this many control steps.
    check_every: int = _positive(10)
    #: Corners: put the apex wheels on the inner wall (True) or take whichever of the two
    #: in-plane rolls is nearer (False).
    corner_apex_inner: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):
            bound = f.metadata.get("bound")
            value = getattr(self, f.name)
            if bound is None:
                continue
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and \
                math.isfinite(value) and (value >= 0.0 if bound == "non-negative" else value > 0.0)
            if not ok:
                raise InputError(f"scripted.{f.name}", f"must be a {bound} number, got {value!r}")


@dataclass(kw_only=True)
class RunResult:
    """What a run along a planned route did, whoever drove it."""

    success: bool
    reason: str
    sim_time: float
    #: Metres the front tip advanced along the route's centreline.
    distance: float
    #: Elements the front tip entered, in order.
    elements_visited: list[int]
    route: list[int]
    target: int
    start_roll: float
    seed: int
    wall_time: float = 0.0
    #: health_check problems seen (first few), MuJoCo warnings.
    problems: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "success": self.success, "reason": self.reason,
            "sim_time": round(self.sim_time, 3), "distance": round(self.distance, 4),
            "elements_visited": self.elements_visited, "route": self.route,
            "target": self.target, "start_roll": round(self.start_roll, 4), "seed": self.seed,
            "wall_time": round(self.wall_time, 2), "problems": self.problems[:5],
        }


@dataclass(kw_only=True)
class ScriptedResult(RunResult):
    """What a scripted run did (see :func:`piratenav.control.run_scripted`)."""

    #: Tee -> outlet port taken.
    outlets: dict[int, int]
    #: (move, sim time at its start), in order.
    moves: list[tuple[str, float]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "outlets": {str(k): v for k, v in self.outlets.items()},
                "moves": [(m, round(t, 2)) for m, t in self.moves]}


def check_run_options(frame_every: object, max_sim_time: object) -> None:
    """One-line errors for a run's ``frame_every`` and ``max_sim_time``."""
    if isinstance(frame_every, bool) or not isinstance(frame_every, (int, np.integer)) \
            or frame_every < 1:
        raise InputError("frame_every", f"must be a positive integer, got {frame_every!r}")
    if max_sim_time is not None and not (isinstance(max_sim_time, (int, float))
                                         and math.isfinite(max_sim_time) and max_sim_time > 0):
        raise InputError("max_sim_time", f"must be a positive number of seconds, got "
                         f"{max_sim_time!r}")
