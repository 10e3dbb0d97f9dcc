"""Scenario distributions of §5.3: small networks around one task, and where the robot starts.

A scenario is drawn in two stages from the env's ``np.random.Generator``:

1. a :class:`NetworkSpec` (hashable, so the compiled world of a repeated spec is reused): start
   direction (§5.3: horizontal, up or down), the 1.2× wide start pipe (§5.3: 50%), the lead-in,
   an optional reducer (§5.1.1: in the middle of the segment), the bend (corner or tee, its
   quarter-turn rotation, a tee's orientation) and the lead-out straights of each outlet;
2. on the built network, the task's goal and a start: a straight placement
   (:class:`StraightStart`, the clamp fit of :func:`piratenav.sim.world.place_robot`) or a bent one
   along a turn (:class:`PathStart`: the wheel stations on a planar path — entry axis, an arc,
   exit axis — with the joints set to follow it), for starts "inside the bend" (BackTurn,
   §6.3; EnterTurn's first curriculum step, §4.3.4).

Everything here is a pure function of its arguments and the generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from piratenav.errors import InputError
from piratenav.pipes.config import NetworkConfig
from piratenav.pipes.elements import TeeOrientation, reference_perpendicular, rotate_quarter
from piratenav.pipes.generate import START_DIRECTIONS, NetworkBuilder
from piratenav.pipes.goals import (
    BINARY_GOALS,
    DIRECTIONS,
    BinaryGoal,
    goal_of_outlet,
    outlets,
    side_directions,
)
from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.planning import first_bend
from piratenav.pipes.presets import PRESETS, preset
from piratenav.pipes.route import bend_roll
from piratenav.robot import names as N
from piratenav.robot.model import RobotConfig
from piratenav.sim.world import World

BendKind = Literal["none", "corner", "tee"]
#: Radius of the arc of a bent placement through a tee (the ~0.06 m arc of the scripted turn's path).
TEE_TURN_RADIUS = 0.06
#: Presets with a bend, usable as ``static`` scenarios of the turn tasks (§5.1.2, fig. 5.4).
BEND_PRESETS: tuple[str, ...] = tuple(k for k, v in PRESETS.items() if v[1] in ("corner", "tee",
                                                                             "tee-longitudinal"))


@dataclass(frozen=True)
class NetworkSpec:
    """Everything that decides a scenario's network (see :func:`build_network`)."""

    direction: Literal["horizontal", "up", "down"] = "horizontal"
    wide: bool = False
    lead_in: int = 4
    bend: BendKind = "tee"
    rotation: int = 0
    tee: TeeOrientation = "transversal"
    #: Straights after each outlet, in the builder's outlet order (a corner has one outlet; a
    #: transversal tee ports 0, 1; a longitudinal tee ports 1, 2).
    lead_out: tuple[int, ...] = (1, 1)
    reducer: bool = False
    nominal_diameter: float = 0.1
    element_length: float = 0.15
    #: A preset of :mod:`piratenav.pipes.presets` instead (§5.1.2 static configurations); then
    #: only ``wide``, ``rotation``, ``lead_in``, ``lead_out`` and the geometry apply.
    static: str | None = None


def network_config(spec: NetworkSpec) -> NetworkConfig:
    return NetworkConfig(nominal_diameter=spec.nominal_diameter,
                         element_length=spec.element_length, p_wide_start=0.0)


def build_network(spec: NetworkSpec) -> PipeNetwork:
    """The network of ``spec``: ``lead_in`` straights (a reducer after the first half when
    ``reducer``), the bend, and ``lead_out`` straights on each outlet."""
    cfg = network_config(spec)
    if spec.static is not None:
        return preset(spec.static, wide=spec.wide, rotation=spec.rotation, lead_in=spec.lead_in,
                      lead_out=max(spec.lead_out), config=cfg)
    step = cfg.element_length
    d = cfg.wide_diameter if spec.wide else cfg.nominal_diameter
    b = NetworkBuilder(cfg.nominal_diameter)
    ref = b.first_straight(START_DIRECTIONS[spec.direction], step, d)
    if spec.reducer:
        other = cfg.nominal_diameter if spec.wide else cfg.wide_diameter
        ref = b.straights(ref, spec.lead_in - 1, step,
                          reducer_after=math.ceil(spec.lead_in / 2) - 1, reducer_diameter=other)
    else:
        ref = b.straights(ref, spec.lead_in - 1, step)
    if spec.bend == "corner":
        _, travel, _ = b.port_frame(ref)
        out = rotate_quarter(reference_perpendicular(travel), travel, spec.rotation)
        ends = [b.corner(ref, out, cfg.bend_radius, cfg.sharp_corners, spec.rotation)]
    elif spec.bend == "tee":
        ends = b.tee(ref, spec.tee, spec.rotation, cfg.tee_arm)
    else:
        ends = []
    for end, count in zip(ends, spec.lead_out):
        if count > 0:
            b.straights(end, count, step)
    return b.network({"generator": "piratenav.envs.scenarios", "spec": repr(spec)})


def outlet_count(spec: NetworkSpec) -> int:
    if spec.static is not None:
        return 1 if spec.static == "corner" else 2
    return {"none": 0, "corner": 1, "tee": 2}[spec.bend]


# ---- §5.3 draws ---------------------------------------------------------------------------


Direction = Literal["horizontal", "up", "down"]


def draw_direction(orientation: str, rng: np.random.Generator) -> Direction:
    """§5.3: the start pipe's direction; ``random`` is uniform over horizontal, up and down."""
    if orientation == "random":
        return ("horizontal", "up", "down")[int(rng.integers(3))]  # type: ignore[return-value]
    return orientation  # type: ignore[return-value]


def draw_bend(rng: np.random.Generator, p_tee: float, p_transversal: float
              ) -> tuple[BendKind, int, TeeOrientation]:
    """A corner or a tee (probability ``p_tee``), its rotation (0–3) and orientation."""
    tee = bool(rng.random() < p_tee)
    rotation = int(rng.integers(4))
    orientation: TeeOrientation = "transversal" if rng.random() < p_transversal else "longitudinal"
    return ("tee" if tee else "corner"), rotation, orientation


def lead_out_for(distance: float, spec_step: float, arm: float = 0.15, margin: float = 0.1) -> int:
    """Straights an outlet needs so a point ``distance`` from the junction plus ``margin`` lies
    inside the network."""
    return max(1, math.ceil((distance + margin - arm) / spec_step - 1e-9))


# ---- geometry of the network's bend ---------------------------------------------------------


def entry_port(network: PipeNetwork, bend: int) -> int:
    e = network.elements[bend]
    return network.tee_entry_port(bend) if e.kind == "tee" else 0


def junction(network: PipeNetwork, bend: int) -> np.ndarray:
    """Where the entry axis meets the outlet axes: a tee's centre, a corner's vertex."""
    e = network.elements[bend]
    if e.kind == "tee":
        return (e.ports[0].pos + e.ports[1].pos) / 2.0
    return e.ports[0].pos - e.bend_radius * e.ports[0].dir


def travel_in(network: PipeNetwork, bend: int) -> np.ndarray:
    return -network.elements[bend].ports[entry_port(network, bend)].dir


def binary_label(network: PipeNetwork, bend: int, port: int) -> BinaryGoal:
    """The binary goal (§4.3.3) of outlet ``port``: the one that selects it at a tee, the side
    it lies on at a corner (both goals select a corner's only outlet)."""
    found = goal_of_outlet(network, bend, port)["binary"]
    if found is not None:
        return found  # type: ignore[return-value]
    e = network.elements[bend]
    ports = outlets(network, bend)
    sides = side_directions(travel_in(network, bend), [e.ports[p].dir for p in ports])
    d = e.ports[port].dir
    for g in BINARY_GOALS:
        if float(np.dot(sides[g], d)) > 0.5:
            return g
    return "left"


def heading(vector: np.ndarray) -> Literal["up", "down", "sideways"]:
    """Whether a direction points up, down or sideways (within 60° of the vertical: up/down)."""
    z = float(vector[2])
    return "up" if z > 0.5 else "down" if z < -0.5 else "sideways"


def start_direction(network: PipeNetwork) -> Direction:
    """§5.3's start pipe direction of ``network``: ``horizontal``, ``up`` or ``down`` (the
    direction of travel out of its start port)."""
    h = heading(-np.asarray(network.start_port.dir, float))
    return "horizontal" if h == "sideways" else h


def bend_configuration(network: PipeNetwork, bend: int, port: int | None = None
                       ) -> dict[str, str]:
    """The configuration of ``bend`` that the thesis splits its turn results by (§6.3, Table
    6.4): ``bend`` — ``corner``, ``tee-transversal`` (entered from the side arm) or
    ``tee-longitudinal``; with an outlet ``port``, ``outlet`` — where it leads: ``up``,
    ``down`` or ``sideways``."""
    e = network.elements[bend]
    out = {"bend": "corner" if e.kind == "corner" else f"tee-{e.orientation}"}
    if port is not None:
        out["outlet"] = heading(e.ports[port].dir)
    return out


def direction_of(vector: np.ndarray) -> int:
    """Table 4.1 value of the axis direction nearest ``vector``."""
    return max(DIRECTIONS, key=lambda k: float(np.dot(DIRECTIONS[k], vector)))


def end_of_straights(network: PipeNetwork, ref: tuple[int, int]) -> tuple[int, int]:
    """Walking from port ``ref`` through the connected straights/reducers, the last open or
    bend-facing port: the end of the segment."""
    idx, port = ref
    while True:
        far = (idx, 1 - port)
        nxt = network.partner.get(far)
        if nxt is None or network.elements[nxt[0]].kind not in ("straight", "reducer"):
            return far
        idx, port = nxt


# ---- placements -----------------------------------------------------------------------------


@dataclass(frozen=True)
class StraightStart:
    """The clamp fit in a straight (:meth:`World.reset_robot`): at the start port, or the roll
    joint at arclength ``s`` of straight ``element``; ``roll`` as in :func:`place_robot`."""

    element: int | None
    s: float
    roll: float


@dataclass(frozen=True)
class PathStart:
    """Bent along the turn from ``bend``'s entry into outlet ``port``: the front tip at arclength
    ``tip`` of the path (0 where its arc begins, ``radius`` before the junction), each wheel
    station on the path, joints following it, bending plane in the turn's plane with the apex
    wheels on the inner side."""

    bend: int
    port: int
    tip: float
    radius: float


@dataclass(frozen=True)
class TurnPath:
    """A planar path: the entry axis, a quarter arc of ``radius``, the exit axis. ``u`` is the
    entry travel direction, ``v`` the exit direction (the plane's second axis; for a straight-on
    outlet a perpendicular), ``origin`` the junction."""

    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    radius: float
    turns: bool

    def point2(self, sigma: float) -> np.ndarray:
        """Plane coordinates (along u, along v) at arclength ``sigma``."""
        r = self.radius
        if not self.turns:
            return np.array([sigma - r, 0.0])
        arc = 0.5 * math.pi * r
        if sigma <= 0.0:
            return np.array([-r + sigma, 0.0])
        if sigma >= arc:
            return np.array([0.0, r + (sigma - arc)])
        phi = sigma / r
        return np.array([-r + r * math.sin(phi), r - r * math.cos(phi)])

    def point(self, sigma: float) -> np.ndarray:
        a, b = self.point2(sigma)
        return self.origin + a * self.u + b * self.v

    def back(self, sigma: float, chord: float) -> float:
        """The arclength behind ``sigma`` whose point lies ``chord`` away (bisection)."""
        p = self.point2(sigma)
        lo, hi = chord, chord * math.pi / 2.0 + 1e-9
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if np.linalg.norm(self.point2(sigma - mid) - p) < chord:
                lo = mid
            else:
                hi = mid
        return sigma - 0.5 * (lo + hi)


def turn_path(network: PipeNetwork, bend: int, port: int, radius: float | None = None,
              normal: np.ndarray | None = None) -> TurnPath:
    """The path from ``bend``'s entry into outlet ``port`` (arc radius: a smooth corner's bend
    radius, otherwise ``radius`` or :data:`TEE_TURN_RADIUS`)."""
    e = network.elements[bend]
    u = travel_in(network, bend)
    out = e.ports[port].dir
    turns = abs(float(np.dot(u, out))) < 0.5
    if e.kind == "corner" and not e.sharp:
        r = e.bend_radius
    else:
        r = TEE_TURN_RADIUS if radius is None else radius
    if turns:
        v = out
    else:
        v = reference_perpendicular(u) if normal is None else normal
        r = 0.0
    return TurnPath(junction(network, bend), u, v, r, turns)


def path_joints(robot: RobotConfig, path: TurnPath, tip: float
                ) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """Stations (w0…w5, tip) of a robot bent along ``path`` with its front tip at arclength
    ``tip``, the root's world frame (columns x, y, z) and the six joint angles."""
    c = robot
    chords = [c.head_length + c.body_radius, c.link_length, c.link_length, c.middle_length,
              c.link_length, c.link_length]  # tip→w5, w5→w4, w4→w3, w3→w2, w2→w1, w1→w0
    sig = [tip]
    for ch in chords:
        sig.append(path.back(sig[-1], ch))
    sig.reverse()  # w0, w1, w2, w3, w4, w5, tip
    p2 = np.array([path.point2(s) for s in sig])
    d = np.diff(p2, axis=0)
    psi = np.arctan2(d[:, 1], d[:, 0])  # headings: s0, s1, middle, s4, s5, head
    q = {N.BEND_1: psi[0] - psi[1], N.BEND_2: psi[1] - psi[2], N.ROLL: 0.0,
         N.BEND_3: psi[2] - psi[3], N.BEND_4: psi[3] - psi[4], N.BEND_5: psi[4] - psi[5]}
    x = math.cos(psi[0]) * path.u + math.sin(psi[0]) * path.v
    z = -math.sin(psi[0]) * path.u + math.cos(psi[0]) * path.v
    frame = np.column_stack([x, np.cross(z, x), z])
    pts = path.origin + p2[:, :1] * path.u + p2[:, 1:] * path.v
    return pts, frame, q


def apply_start(world: World, start: StraightStart | PathStart) -> None:
    """Reset ``world`` and place the robot (raises :class:`InputError` if it does not fit)."""
    if isinstance(start, StraightStart):
        where = "start" if start.element is None else (start.element, start.s, start.roll)
        world.reset_robot(where, roll=start.roll)  # type: ignore[arg-type]
        return
    world.reset_robot("start", roll=0.0)
    net = world.network
    path = turn_path(net, start.bend, start.port, start.radius)
    pts, frame, q = path_joints(world.robot, path, start.tip)
    reach = world.robot.wheel_radius
    for k, p in enumerate(pts[:6]):
        loc = net.locate(p)
        radius = max(pp.diameter for pp in net.elements[loc.element].ports) / 2.0
        if loc.distance > radius - reach + 1e-3:
            raise InputError("start", f"a bent start does not fit: wheel {k} is "
                                      f"{loc.distance:.3f} m off the centreline of element "
                                      f"{loc.element}")
    m, d = world.model, world.data
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(frame).ravel())
    adr = m.jnt_qposadr[world.joints[N.FREE_JOINT]]
    d.qpos[adr:adr + 3] = pts[0]
    d.qpos[adr + 3:adr + 7] = quat
    for k, j in enumerate(N.JOINTS):
        d.qpos[world.joint_qpos[k]] = q[j]
        d.ctrl[k] = q[j]
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)


def turn_roll(network: PipeNetwork, bend: int, port: int) -> float:
    """The roll (θ of §4.2) that ``bend``, entered from the start's side, asks for to leave by
    outlet ``port`` (:func:`~piratenav.pipes.route.bend_roll`)."""
    return bend_roll(network, bend, travel_in(network, bend), port)


def straight_before(network: PipeNetwork, bend: int) -> int:
    """The straight or reducer leading into ``bend``."""
    other = network.partner[(bend, entry_port(network, bend))]
    return other[0]
