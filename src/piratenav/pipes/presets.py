"""Named single-element networks: the static configurations of fig. 5.4 and the cases the
simulator, the scripted controller and the sub-policy scenarios need (§5.1.2, §5.3).

Each preset is a lead-in of straights from the start port, the element, and a lead-out of
straights on every outlet. The last element added (the default planning target, §5.2) is on the
preset's natural route: the far end, the corner's exit, a tee's second run outlet, or the branch
of ``tee-longitudinal``.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from piratenav.errors import InputError
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.elements import reference_perpendicular, rotate_quarter
from piratenav.pipes.generate import NetworkBuilder
from piratenav.pipes.network import PipeNetwork, PortRef

X, Y, Z = np.eye(3)


def _tee_rotation(travel: np.ndarray, other: np.ndarray) -> int:
    """Quarter turns about ``travel`` that bring the reference perpendicular onto ``other``."""
    ref = reference_perpendicular(travel)
    for k in range(4):
        if np.allclose(rotate_quarter(ref, travel, k), other):
            return k
    raise ValueError("other must be perpendicular to travel")


def _lead_out(b: NetworkBuilder, outlets: list[PortRef], count: int, step: float) -> None:
    for o in outlets:
        b.straights(o, count, step)


def _build(config: NetworkConfig, start: np.ndarray, lead_in: int, wide: bool,
           body: Callable[[NetworkBuilder, PortRef, float], None], name: str,
           options: dict[str, object]) -> PipeNetwork:
    d = config.wide_diameter if wide else config.nominal_diameter
    b = NetworkBuilder(config.nominal_diameter)
    ref = b.first_straight(start, config.element_length, d)
    ref = b.straights(ref, lead_in - 1, config.element_length)
    body(b, ref, d)
    return b.network({"generator": "piratenav.pipes.presets", "preset": name, **options})


def preset(name: str, *, wide: bool = False, rotation: int = 0, lead_in: int = 4,
           lead_out: int = 4, config: NetworkConfig | None = None) -> PipeNetwork:
    """The preset ``name`` (see :data:`PRESETS`). ``wide`` starts in the 1.2× pipe (for
    ``reducer``: wide→narrow); ``rotation`` turns a ``corner`` (0 up after a horizontal start,
    then quarter turns) or the branch of ``tee-longitudinal`` (0 right, 1 down, 2 left, 3 up)."""
    if name not in PRESETS:
        raise InputError("preset", f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    if rotation not in (0, 1, 2, 3):
        raise InputError("rotation", "must be 0, 1, 2 or 3 (quarter turns)")
    if lead_in < 1 or lead_out < 1:
        raise InputError("lead_in" if lead_in < 1 else "lead_out", "must be at least 1")
    cfg = config or NetworkConfig()
    step = cfg.element_length
    start, kind, other = PRESETS[name]
    if kind in ("straight-only",):
        def body(b: NetworkBuilder, ref: PortRef, d: float) -> None:
            b.straights(ref, lead_out, step)
    elif kind == "reducer":
        def body(b: NetworkBuilder, ref: PortRef, d: float) -> None:
            target = cfg.nominal_diameter if wide else cfg.wide_diameter
            b.straights(ref, lead_out, step, reducer_after=0, reducer_diameter=target)
    elif kind == "corner":
        def body(b: NetworkBuilder, ref: PortRef, d: float) -> None:
            out = rotate_quarter(reference_perpendicular(start), start, rotation)
            tip = b.corner(ref, out, cfg.bend_radius, cfg.sharp_corners, rotation)
            b.straights(tip, lead_out, step)
    else:
        def body(b: NetworkBuilder, ref: PortRef, d: float) -> None:
            if kind == "tee-longitudinal":
                branch = rotate_quarter(reference_perpendicular(start), start, rotation + 1)
                k = _tee_rotation(start, branch)
                outlets = b.tee(ref, "longitudinal", k, cfg.tee_arm)
            else:
                outlets = b.tee(ref, "transversal", _tee_rotation(start, other), cfg.tee_arm)
            _lead_out(b, outlets, lead_out, step)
    options = {"wide": wide, "rotation": rotation, "lead_in": lead_in, "lead_out": lead_out}
    return _build(cfg, start, lead_in, wide, body, name, options)


#: name -> (start direction, what follows the lead-in, run axis of a transversal tee)
PRESETS: dict[str, tuple[np.ndarray, str, np.ndarray | None]] = {
    "straight": (X, "straight-only", None),
    "vertical-up": (Z, "straight-only", None),
    "vertical-down": (-Z, "straight-only", None),
    "reducer": (X, "reducer", None),
    "corner": (X, "corner", None),
    "tee-horizontal": (X, "tee", Y),
    "tee-horizontal-vertical": (X, "tee", Z),
    "tee-upwards": (Z, "tee", Y),
    "tee-downwards": (-Z, "tee", Y),
    "tee-longitudinal": (X, "tee-longitudinal", None),
}
