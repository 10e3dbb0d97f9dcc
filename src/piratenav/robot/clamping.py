"""The robot's clamping range: the pipe diameters a PIRATE of a given :class:`RobotConfig` can
clamp in and turn through (the V-shaped clamp of §2.7, §4.2), and the check every route run makes
of a network against it before it starts.

A V clamps with its apex wheel on one wall and its two end wheels on the other, so the wheel
centres lie ``diameter − 2·wheel_radius`` apart across the pipe and each link leans
``asin((diameter − 2·wheel_radius) / link_length)`` to the axis; the apex bends twice that.

* widest: the apex bend of the fit within the bending joints' range ``bend_range``
  (:meth:`RobotConfig.max_diameter`); wider pipes leave the wheels off the wall;
* narrowest: the apex bend of the fit at least :data:`MIN_APEX_BEND`. Below it the V lies so
  flat that the robot clamps and drives in a straight but cannot fold its halves through a
  tee: a sweep of the scripted run over preset pipes of 0.06–0.125 m (default robot, roll 0;
  ``benchmarks/traverse_table.py --clamp-sweep``) drove every vertical pipe, and jammed in
  the transversal tee at 0.06 and 0.07 m (apex bends 0.22 and 0.45 rad) while it passed at
  0.08 m (0.68 rad) and above.
"""

from __future__ import annotations

import math

from piratenav.errors import InputError
from piratenav.pipes.network import PipeNetwork
from piratenav.robot.model import RobotConfig

__all__ = ["MIN_APEX_BEND", "check_clamping_range", "clamping_range"]

#: The smallest apex bend (rad) of the clamp fit the robot still turns through a tee with
#: (between the 0.45 rad that jammed and the 0.68 rad that passed in the sweep above).
MIN_APEX_BEND = 0.6


def _diameter_for_apex(config: RobotConfig, apex: float) -> float:
    return 2.0 * config.wheel_radius + config.link_length * math.sin(apex / 2.0)


def clamping_range(config: RobotConfig | None = None) -> tuple[float, float]:
    """(narrowest, widest) inner pipe diameter (m) the robot clamps in and turns through
    (see the module doc)."""
    c = config or RobotConfig()
    return (_diameter_for_apex(c, MIN_APEX_BEND), c.max_diameter())


def check_clamping_range(network: PipeNetwork, config: RobotConfig | None = None) -> None:
    """An :class:`InputError` on ``diameter`` naming the first pipe of ``network`` outside
    :func:`clamping_range` (the whole network, not only the route: a tee's far arm is as
    wide as its run)."""
    lo, hi = clamping_range(config)
    for e in network.elements:
        for d in sorted({float(p.diameter) for p in e.ports}):
            if not lo - 1e-9 <= d <= hi + 1e-9:
                raise InputError("diameter", f"{d:.4g} m (element {e.index}, {e.kind}) outside "
                                             f"the robot's clamping range [{lo:.4g}, {hi:.4g}] m")
