"""Subgoals at a bend (§4.3.3): binary left/right and the six directions of Table 4.1.

Conventions (stated once, used by the scripted controller, the environments and the top level):

* **Directions** (Table 4.1). The thesis's elements lie along their local Z axis, so its Euler
  orientation vectors map to world axes as: 0 ``[0, π/2, 0]`` → +X, 1 ``[0, −π/2, 0]`` → −X,
  2 ``[π/2, 0, 0]`` → −Y, 3 ``[−π/2, 0, 0]`` → +Y, 4 ``[0, 0, 0]`` → +Z, 5 ``[π, 0, 0]`` → −Z.
* **Binary** (§4.1, §4.3.3). Left and right are relative to the straight before the bend, whose
  travel direction is t. With n the reference perpendicular of t (up for a horizontal pipe, +X
  for a vertical one) and r = t × n (the right-hand side): when an outlet lies along ±r, right is
  +r and left is −r; when the outlets lie along ±n, left is +n and right is −n. At a longitudinal
  tee (outlets straight on and a branch) the side the branch is on selects the branch and the
  other side selects straight on. At a corner both goals select its only outlet.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from piratenav.errors import InputError
from piratenav.pipes.elements import reference_perpendicular
from piratenav.pipes.network import PipeNetwork, PortRef

BinaryGoal = Literal["left", "right"]
BINARY_GOALS: tuple[BinaryGoal, ...] = ("left", "right")
#: Table 4.1: directional subgoal value -> world direction.
DIRECTIONS: dict[int, tuple[float, float, float]] = {
    0: (1.0, 0.0, 0.0), 1: (-1.0, 0.0, 0.0), 2: (0.0, -1.0, 0.0),
    3: (0.0, 1.0, 0.0), 4: (0.0, 0.0, 1.0), 5: (0.0, 0.0, -1.0),
}
#: Table 4.1: directional subgoal value -> Euler orientation vector observed by the agent.
DIRECTION_EULER: dict[int, tuple[float, float, float]] = {
    0: (0.0, np.pi / 2, 0.0), 1: (0.0, -np.pi / 2, 0.0), 2: (np.pi / 2, 0.0, 0.0),
    3: (-np.pi / 2, 0.0, 0.0), 4: (0.0, 0.0, 0.0), 5: (np.pi, 0.0, 0.0),
}
DIRECTION_NAMES: dict[str, int] = {"+x": 0, "-x": 1, "-y": 2, "+y": 3, "+z": 4, "-z": 5}
#: Table 4.1 value -> its direction's name.
DIRECTION_LABELS: dict[int, str] = {v: k for k, v in DIRECTION_NAMES.items()}
#: §4.3.3: observation of the binary goal: −π/2 left, +π/2 right (alternatively 1 and 2).
BINARY_OBSERVATION = {"left": -np.pi / 2, "right": np.pi / 2}
BINARY_OBSERVATION_INDEX = {"left": 1.0, "right": 2.0}

Goal = BinaryGoal | int


def parse_goal(text: str) -> Goal:
    """``left``/``right``, a Table 4.1 value ``0``–``5``, or a direction name such as ``+y``."""
    t = text.strip().lower()
    if t in BINARY_GOALS:
        return t  # type: ignore[return-value]
    if t in DIRECTION_NAMES:
        return DIRECTION_NAMES[t]
    if t.isdigit() and int(t) in DIRECTIONS:
        return int(t)
    raise InputError("goal", f"must be left, right, 0-5 or one of {', '.join(DIRECTION_NAMES)}; got {text!r}")


def outlets(network: PipeNetwork, bend: int) -> list[int]:
    """Ports of a corner or tee other than the one facing the start."""
    e = network.elements[bend]
    entry = network.tee_entry_port(bend) if e.kind == "tee" else 0
    return [p for p in range(len(e.ports)) if p != entry]


def side_directions(travel: np.ndarray, outlet_dirs: list[np.ndarray]) -> dict[BinaryGoal, np.ndarray]:
    """World directions meant by ``left`` and ``right`` for a bend entered along ``travel``."""
    n = reference_perpendicular(travel)
    r = np.cross(travel, n)
    if any(abs(float(np.dot(o, r))) > 0.5 for o in outlet_dirs):
        return {"right": r, "left": -r}
    return {"left": n, "right": -n}


def resolve_goal(network: PipeNetwork, bend: int, goal: Goal) -> PortRef:
    """The outlet port of corner/tee ``bend`` that ``goal`` asks for.

    Raises :class:`InputError` when a direction goal matches no outlet.
    """
    e = network.elements[bend]
    if e.kind not in ("corner", "tee"):
        raise InputError("goal", f"element {bend} is a {e.kind}, not a bend")
    ports = outlets(network, bend)
    if e.kind == "corner":
        return (bend, ports[0])
    entry = network.tee_entry_port(bend)
    travel = -e.ports[entry].dir
    dirs = [e.ports[p].dir for p in ports]
    if isinstance(goal, str):
        wanted = side_directions(travel, dirs)[goal]
        for p, d in zip(ports, dirs):
            if float(np.dot(d, wanted)) > 0.5:
                return (bend, p)
        # a longitudinal tee whose branch is on the other side: straight on
        for p, d in zip(ports, dirs):
            if float(np.dot(d, travel)) > 0.5:
                return (bend, p)
        raise InputError("goal", f"{goal} matches no outlet of element {bend}")
    wanted = np.asarray(DIRECTIONS[goal])
    for p, d in zip(ports, dirs):
        if float(np.dot(d, wanted)) > 0.5:
            return (bend, p)
    raise InputError("goal", f"direction {goal} matches no outlet of element {bend}")


def goal_of_outlet(network: PipeNetwork, bend: int, port: int) -> dict[str, object]:
    """Every encoding of the goal that selects ``port``: binary (where one does), direction."""
    e = network.elements[bend]
    d = e.ports[port].dir
    direction = next(k for k, v in DIRECTIONS.items() if float(np.dot(v, d)) > 0.5)
    binary = [g for g in BINARY_GOALS if resolve_goal(network, bend, g) == (bend, port)]
    return {"direction": direction, "binary": binary[0] if len(binary) == 1 else None}
