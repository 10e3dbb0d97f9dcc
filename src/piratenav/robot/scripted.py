"""The operator's manual moves as a baseline controller (thesis §3.5, §4.2; Dertien 2014).

§3.5: a human drives the PIRATE with simple moves — clamp the front, clamp the back, rotate,
drive a wheel — combined into driving, rolling and turning. This module scripts those moves on
the MuJoCo model of :mod:`piratenav.sim.world` and composes them into a controller that follows a
planned route (§5.2) through a known network. It is the baseline the learned policies of
chapter 4 are measured against, and a check that the simulated robot can do what they must learn.

Moves (each a method of :class:`ScriptedController`):

* :meth:`~ScriptedController.clamp` / :meth:`~ScriptedController.unclamp` one half or both;
* :meth:`~ScriptedController.drive` forward or backward on all or some wheels, clamped by the
  forced clamping of §2.8/§4.2 (the apex joints in velocity mode, the other bends keeping each V
  symmetric), which adapts the clamp to the diameter (reducers);
* :meth:`~ScriptedController.roll_to` a roll angle relative to the pipe (§4.2's swap): both V's
  move to a *centred* posture (the middle module on the pipe axis, so the roll joint's axis is
  the pipe's); one half holds while the other rests on a single wheel and the roll joint turns
  it; they swap and the roll joint turns back, so the first half follows; ≤ 25° per swap;
* :meth:`~ScriptedController.steer` through a bend: a smooth corner is driven through with the
  bending plane in the corner's plane; a tee branch (or a mitred corner) is entered by
  *follow-the-leader*
  (shared/notes/mujoco-feasibility.md): the back V clamped pushes slowly while the front joints
  are recomputed every control step so the front stations lie on a planned planar path (the outer
  wall of the incoming pipe, an arc, the exit axis), with the front V's apex on the inner wall of
  the turn; then the front V clamps in the exit pipe and the back half follows the same path
  backwards while all wheels drive, and the back clamps again.

:func:`run_scripted` is the entry point: it plans the route, places the robot at a random start
roll, runs the controller and reports a :class:`ScriptedResult`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from typing import Callable, Iterable, Literal, Sequence

import mujoco
import numpy as np

from piratenav.errors import InputError
from piratenav.pipes.elements import reference_perpendicular
from piratenav.pipes.goals import DIRECTIONS, Goal, parse_goal, resolve_goal
from piratenav.pipes.network import PipeNetwork, PortRef
from piratenav.pipes.planning import first_bend, plan_route
from piratenav.robot import names as N
from piratenav.robot.model import RobotConfig
from piratenav.sim.world import World, build_world, health_check

__all__ = [
    "Bend", "Polyline", "RouteLine", "ScriptedConfig", "ScriptedController", "ScriptedResult",
    "RunStopped", "plan_scripted_route", "posture", "roll_angle", "roll_of", "route_line",
    "run_scripted", "turn_path",
]

Half = Literal["back", "front", "both"]
FrameCallback = Callable[[World], None]

_BACK_JOINTS = (0, 1)  # indices into names.JOINTS: bend_1, bend_2
_FRONT_JOINTS = (3, 4, 5)  # bend_3, bend_4, bend_5
_ROLL = 2
_APEX_CTRL = {N.BEND_1: 12, N.BEND_4: 13}  # ctrl index of the apex velocity actuators


@dataclass(frozen=True)
class ScriptedConfig:
    """Every number of the scripted controller (seconds, metres, radians, rad/s of a wheel)."""

    #: Control period; the physics steps ``control_dt / timestep`` times per control step.
    control_dt: float = 0.01
    #: Stopped wheels are held at their angle: speed command = −brake_gain · (angle − held).
    brake_gain: float = 20.0
    #: Integral action on shape joints (1/s) and the largest correction it may add (rad).
    integral_gain: float = 4.0
    integral_limit: float = 0.3
    #: Wheel speed when driving clamped (rad/s; 6 × 0.025 m = 0.15 m/s).
    drive_speed: float = 6.0
    #: Wheel speed of the last ``slow_distance`` before a stop.
    slow_speed: float = 2.0
    slow_distance: float = 0.08
    #: Wheel speed of the follow-the-leader push (feasibility note: ~0.04 m/s).
    push_speed: float = 1.6
    #: Wheel speed while the front V pulls the back half through a tee.
    pull_speed: float = 3.0
    #: Apex velocity command of the forced clamp (§4.2), rad/s towards closing; stalled, the
    #: apex then presses with min(clamp_kv · speed, servo_torque).
    clamp_speed: float = 1.0
    #: Roll goal tolerance (§4.2: reached when within 5°).
    roll_tolerance: float = math.radians(5.0)
    #: Before rolling for a bend, drive until the front tip is this far before the bend.
    roll_clearance: float = 0.04
    #: Largest roll-joint turn of one swap, and its rate.
    roll_step: float = math.radians(25.0)
    roll_rate: float = 1.5
    #: Durations of a clamp ramp, of a move between standard and centred posture, of a release.
    clamp_time: float = 0.5
    posture_time: float = 1.0
    release_time: float = 0.3
    settle_time: float = 0.3
    #: Radius of the arc of the follow-the-leader path at a tee (feasibility note: ~0.06 m).
    turn_radius: float = 0.06
    #: Offset of the path's exit line from the exit axis towards the outer wall (0: the axis).
    exit_offset: float = 0.0
    #: The path's first line runs this far inside the wheel-centre line of the outer wall.
    wall_gap: float = 0.003
    #: The push stops this far before the back V's wheel 2 would leave the incoming pipe's wall.
    push_margin: float = 0.012
    #: The pull ends when wheel 0 is this far along the exit line past the arc.
    pull_margin: float = 0.03
    #: The front tip stops this far before the target's far end; success within ``tolerance``.
    end_margin: float = 0.01
    tolerance: float = 0.03
    #: Jammed: the watched progress grew less than ``jam_distance`` in ``jam_time``.
    jam_time: float = 15.0
    jam_distance: float = 0.005
    #: Checks for falls and wrong branches every this many control steps.
    check_every: int = 10
    #: Corners: put the apex wheels on the inner wall (True) or take whichever of the two
    #: in-plane rolls is nearer (False).
    corner_apex_inner: bool = False

    def __post_init__(self) -> None:
        may_be_zero = {"brake_gain", "integral_gain", "integral_limit", "exit_offset",
                       "wall_gap", "end_margin"}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "corner_apex_inner":
                continue
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and \
                math.isfinite(value) and (value >= 0.0 if f.name in may_be_zero else value > 0.0)
            if not ok:
                raise InputError(f"scripted.{f.name}", f"must be a "
                                 f"{'non-negative' if f.name in may_be_zero else 'positive'} "
                                 f"number, got {value!r}")


@dataclass
class ScriptedResult:
    """What a scripted run did (see :func:`run_scripted`)."""

    success: bool
    reason: str
    sim_time: float
    #: Metres the front tip advanced along the route's centreline.
    distance: float
    #: Elements the front tip entered, in order.
    elements_visited: list[int]
    route: list[int]
    target: int
    #: Tee -> outlet port taken.
    outlets: dict[int, int]
    start_roll: float
    seed: int
    #: (move, sim time at its start), in order.
    moves: list[tuple[str, float]] = field(default_factory=list)
    wall_time: float = 0.0
    #: health_check problems seen (first few), MuJoCo warnings.
    problems: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, object]:
        return {
            "success": self.success, "reason": self.reason,
            "sim_time": round(self.sim_time, 3), "distance": round(self.distance, 4),
            "elements_visited": self.elements_visited, "route": self.route,
            "target": self.target, "outlets": {str(k): v for k, v in self.outlets.items()},
            "start_roll": round(self.start_roll, 4), "seed": self.seed,
            "moves": [(m, round(t, 2)) for m, t in self.moves],
            "wall_time": round(self.wall_time, 2), "problems": self.problems[:5],
        }


class _Stop(Exception):
    """Ends a run from inside a move."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


#: The public name of the end-of-run signal a move raises (``.reason``: jammed, fell, timeout,
#: wrong branch, unstable); callers that run moves themselves (the top level of
#: :mod:`piratenav.hierarchy`) catch it.
RunStopped = _Stop


# ---- geometry --------------------------------------------------------------------------------


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@dataclass
class Polyline:
    """A densely sampled curve (n, d) with cumulative arclength; nearest-point and chord
    look-ups for follow-the-leader."""

    points: np.ndarray
    s: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def nearest(self, p: np.ndarray, lo: float = -np.inf, hi: float = np.inf) -> int:
        """Index of the sample nearest ``p`` with arclength in [lo, hi]."""
        i0 = int(np.searchsorted(self.s, lo)) if np.isfinite(lo) else 0
        i1 = int(np.searchsorted(self.s, hi, side="right")) if np.isfinite(hi) else len(self.s)
        i1 = max(i1, i0 + 1)
        d = np.linalg.norm(self.points[i0:i1] - p, axis=1)
        return i0 + int(np.argmin(d))

    def project(self, p: np.ndarray, lo: float = -np.inf, hi: float = np.inf) -> float:
        return float(self.s[self.nearest(p, lo, hi)])

    def chord(self, p: np.ndarray, length: float, forward: bool = True) -> np.ndarray:
        """The point of the curve ahead of (behind) ``p``'s projection at distance ``length``
        from ``p`` (the end of the curve when none is that far)."""
        i = self.nearest(p)
        pts = self.points[i:] if forward else self.points[i::-1]
        d = np.linalg.norm(pts - p, axis=1)
        k = int(np.argmax(d >= length))
        if d[k] < length:
            return pts[-1].copy()
        if k == 0:
            return pts[0].copy()
        # linear interpolation between samples k-1 and k
        t = (length - d[k - 1]) / max(d[k] - d[k - 1], 1e-12)
        return pts[k - 1] + t * (pts[k] - pts[k - 1])


def turn_path(e: float, radius: float, exit_offset: float, reach: float = 1.5,
              spacing: float = 0.001) -> Polyline:
    """The follow-the-leader path of a 90° turn in turn-plane coordinates (a along the incoming
    travel, b along the outgoing travel, origin where the two axes cross): the outer-wall line
    b = −e, an arc of ``radius``, the exit line a = ``exit_offset`` (0: the exit axis)."""
    a1 = exit_offset - radius
    n1 = max(2, int(reach / spacing))
    line1 = np.stack([np.linspace(a1 - reach, a1, n1), np.full(n1, -e)], axis=1)
    psi = np.linspace(0.0, math.pi / 2.0, max(8, int(radius * math.pi / 2 / spacing)))
    arc = np.stack([a1 + radius * np.sin(psi), -e + radius * (1.0 - np.cos(psi))], axis=1)
    b0 = -e + radius
    line2 = np.stack([np.full(n1, exit_offset), np.linspace(b0, b0 + reach, n1)], axis=1)
    return Polyline(np.vstack([line1, arc[1:], line2[1:]]))


def posture(config: RobotConfig, e: float, h: float, half: Half, overbend: float = 0.0
            ) -> dict[int, float]:
    """Joint angles (by index into :data:`~piratenav.robot.names.JOINTS`) of the two V's with
    the middle module parallel to the pipe axis at offset ``h`` along the robot's z (−e: the
    standard clamp of :func:`~piratenav.robot.model.clamp_pose`, wheels 2 and 3 on wall A;
    0: the centred posture, the roll joint on the pipe axis) and the other wheels at ±e."""
    ll = config.link_length
    inner = math.asin(min(1.0, max(-1.0, (e - h) / ll)))
    outer = math.asin(min(1.0, 2.0 * e / ll))
    out: dict[int, float] = {}
    if half in ("back", "both"):
        out[0] = min(outer + inner + overbend, config.bend_range)
        out[1] = -inner
    if half in ("front", "both"):
        out[3] = -inner
        out[4] = min(inner + outer + overbend, config.bend_range)
        out[5] = -outer
    return out


# ---- the route -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Bend:
    """A corner or tee on the route: where it is entered and left, and its turn frame."""

    element: int
    kind: str
    entry: int
    exit: int
    #: Incoming and outgoing travel directions (equal when a tee is passed straight on).
    t_in: np.ndarray
    t_out: np.ndarray
    #: Where the incoming and outgoing axes cross (a tee's junction centre, a corner's vertex).
    centre: np.ndarray
    diameter: float
    #: Arclength of the route's centreline at the bend's entry and exit ports.
    s_entry: float
    s_exit: float

    @property
    def straight_on(self) -> bool:
        return float(np.dot(self.t_in, self.t_out)) > 0.5


@dataclass
class RouteLine:
    """The route's centreline in driving order, its bends and the element of every sample."""

    line: Polyline
    elements: np.ndarray
    bends: list[Bend]
    order: list[int]

    def tangent(self, s: float) -> np.ndarray:
        i = int(np.clip(np.searchsorted(self.line.s, s), 1, len(self.line.s) - 1))
        return _unit(self.line.points[i] - self.line.points[i - 1])


def _ports_between(network: PipeNetwork, order: Sequence[int]) -> list[tuple[int, int]]:
    """(entry port, exit port) of every element of a walk, the first entered by the start."""
    out = []
    for k, idx in enumerate(order):
        e = network.elements[idx]
        if k == 0:
            entry = network.start[1]
        else:
            entry = next(p for p in range(len(e.ports))
                         if network.partner.get((idx, p), (None,))[0] == order[k - 1])
        if k + 1 < len(order):
            exit_ = next(p for p in range(len(e.ports)) if p != entry
                         and network.partner.get((idx, p), (None,))[0] == order[k + 1])
        else:
            exit_ = next(p for p in range(len(e.ports)) if p != entry
                         and (e.kind != "tee" or p != 2 or entry == 2))
        out.append((entry, exit_))
    return out


def route_line(network: PipeNetwork, order: Sequence[int], spacing: float = 0.002) -> RouteLine:
    """Sample the centreline of the walk ``order`` from its start port to the far end."""
    pts: list[np.ndarray] = []
    elem: list[np.ndarray] = []
    bends: list[Bend] = []
    s_done = 0.0
    for idx, (entry, exit_) in zip(order, _ports_between(network, order)):
        e = network.elements[idx]
        p_in, p_out = e.ports[entry].pos, e.ports[exit_].pos
        if e.kind == "corner":
            path = e.centreline(spacing)[0].points
            piece = path if entry == 0 else path[::-1]
        elif e.kind == "tee":
            c = (e.ports[0].pos + e.ports[1].pos) / 2.0
            a = np.linspace(p_in, c, max(2, int(np.linalg.norm(c - p_in) / spacing)))
            b = np.linspace(c, p_out, max(2, int(np.linalg.norm(p_out - c) / spacing)))
            piece = np.vstack([a, b[1:]])
        else:
            piece = np.linspace(p_in, p_out, max(2, int(np.linalg.norm(p_out - p_in) / spacing)))
        if pts:
            piece = piece[1:]
        seg_len = float(np.sum(np.linalg.norm(np.diff(
            np.vstack([pts[-1][-1:], piece]) if pts else piece, axis=0), axis=1)))
        if e.kind in ("corner", "tee"):
            t_in, t_out = -e.ports[entry].dir, e.ports[exit_].dir
            if e.kind == "tee":
                centre = (e.ports[0].pos + e.ports[1].pos) / 2.0
            else:
                centre = p_in + e.bend_radius * t_in
            bends.append(Bend(idx, e.kind, entry, exit_, t_in, t_out, centre,
                              e.ports[entry].diameter, s_done, s_done + seg_len))
        s_done += seg_len
        pts.append(piece)
        elem.append(np.full(len(piece), idx))
    return RouteLine(Polyline(np.vstack(pts)), np.concatenate(elem), bends, list(order))


def roll_angle(axis: np.ndarray, normal: np.ndarray) -> float:
    """Roll of a V whose bending plane has unit ``normal`` (its sections' y) in a pipe of travel
    ``axis``: the angle of its wall-B direction (axis × normal) from the reference perpendicular,
    about the axis (the convention of :func:`piratenav.sim.world.place_robot`)."""
    ref = reference_perpendicular(axis)
    z = np.cross(axis, normal)
    return math.atan2(float(np.dot(z, np.cross(axis, ref))), float(np.dot(z, ref)))


def roll_of(axis: np.ndarray, wall_b: np.ndarray) -> float:
    """The roll that puts a V's wall-B wheels (its apex) towards ``wall_b``."""
    ref = reference_perpendicular(axis)
    return math.atan2(float(np.dot(wall_b, np.cross(axis, ref))), float(np.dot(wall_b, ref)))


# ---- the controller --------------------------------------------------------------------------


class ScriptedController:
    """The manual moves of §3.5 on a :class:`~piratenav.sim.world.World`, composed by
    :meth:`follow` into a traversal of a route."""

    def __init__(self, world: World, route: RouteLine, config: ScriptedConfig | None = None, *,
                 max_sim_time: float = 120.0, on_frame: FrameCallback | None = None,
                 frame_every: int = 4) -> None:
        self.world = world
        self.route = route
        self.cfg = config or ScriptedConfig()
        self.robot = world.robot
        self.max_sim_time = max_sim_time
        self.on_frame = on_frame
        self.frame_every = max(1, int(frame_every))
        m = world.model
        self.substeps = max(1, int(round(self.cfg.control_dt / m.opt.timestep)))
        self.ticks = 0
        self.moves: list[tuple[str, float]] = []
        self.problems: list[str] = []
        self.visited: list[int] = []
        self._route_set = set(route.order)
        self._sec = [world.bodies[n] for n in N.SECTIONS]
        self._wheel = [world.bodies[n] for n in N.WHEELS]
        self._tip = world.sites[N.FRONT_TIP]
        self._rear = world.sites[N.REAR_TIP]
        self._mid = world.sites[N.MIDDLE_SITE]
        self.tip_s = route.line.project(self.tip())
        self.start_tip_s = self.tip_s
        self.rear_s = route.line.project(self.rear())
        self.best_mid_s = route.line.project(self.middle())
        self._watch: Callable[[], float] | None = None
        self._watch_best = -np.inf
        self._watch_since = 0.0
        self.targets = world.data.ctrl[0:6].copy()
        self._wheel_qpos = world.model.jnt_qposadr[[world.joints[n] for n in N.WHEELS]]
        self._wheel_dof = world.model.jnt_dofadr[[world.joints[n] for n in N.WHEELS]]
        self._hold: np.ndarray | None = None
        #: Joints whose servo target carries an integral correction (see _apply).
        self.integrate = np.zeros(6, dtype=bool)
        self.bias = np.zeros(6)
        #: Wheels that roll freely (no motor torque) instead of braking when stopped.
        self.free = np.zeros(6, dtype=bool)
        self.wheels = np.zeros(6)
        self.mode = {N.BEND_1: "position", N.BEND_4: "position"}
        self.apex_speed = {N.BEND_1: self.cfg.clamp_speed, N.BEND_4: self.cfg.clamp_speed}
        self.symmetric = {"back": False, "front": False}

    # ---- state -----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.world.data.time)

    def tip(self) -> np.ndarray:
        return self.world.data.site_xpos[self._tip].copy()

    def rear(self) -> np.ndarray:
        return self.world.data.site_xpos[self._rear].copy()

    def middle(self) -> np.ndarray:
        return self.world.data.site_xpos[self._mid].copy()

    def q(self) -> np.ndarray:
        return self.world.joint_angles()

    def wheel_pos(self, k: int) -> np.ndarray:
        return self.world.data.xpos[self._wheel[k]].copy()

    def section_axis(self, k: int, col: int = 0) -> np.ndarray:
        return self.world.data.xmat[self._sec[k]].reshape(3, 3)[:, col].copy()

    def pipe_axis(self) -> np.ndarray:
        """Travel direction of the pipe at the robot's middle."""
        return self.route.tangent(self.route.line.project(self.middle(), self.rear_s - 0.05,
                                                          self.tip_s + 0.05))

    def diameter_here(self) -> float:
        net = self.world.network
        return max(p.diameter for p in net.elements[net.locate(self.middle()).element].ports)

    def roll(self, half: Literal["back", "front"] = "back") -> float:
        """Roll of a half relative to the pipe (§4.2's θ), from its bending-plane normal."""
        k = 2 if half == "back" else 4
        return roll_angle(self.pipe_axis(), self.section_axis(k, 1))

    # ---- the control loop ------------------------------------------------------------------
    def _apply(self) -> None:
        d = self.world.data
        q = None
        t = self.targets.copy()
        if self.symmetric["back"] or self.symmetric["front"]:
            q = self.q()
        if self.symmetric["back"]:
            t[1] = -0.5 * q[0]
        if self.symmetric["front"]:
            t[3] = t[5] = -0.5 * q[4]
        if self.integrate.any():
            # integral action on the shape joints: the soft servos (kp 8 N·m/rad) would yield
            # ~0.2 rad under the loads of a one-half hold; the bias removes the steady error
            q = self.q() if q is None else q
            err = np.where(self.integrate, t - q, 0.0)
            lim = self.cfg.integral_limit
            self.bias = np.clip(self.bias + self.cfg.integral_gain * self.cfg.control_dt * err,
                                -lim, lim)
            t = t + np.where(self.integrate, self.bias, 0.0)
        d.ctrl[0:6] = t
        stopped = not np.any(self.wheels)
        if stopped and self.cfg.brake_gain > 0.0:
            # hold the wheels where they stopped: a velocity servo fed back on the angle
            angle = d.qpos[self._wheel_qpos]
            if self._hold is None:
                self._hold = angle.copy()
            d.ctrl[6:12] = -self.cfg.brake_gain * (angle - self._hold)
        else:
            self._hold = None
            d.ctrl[6:12] = self.wheels
        if self.free.any():
            # free-rolling wheels: command their own speed, so the motor gives no torque
            d.ctrl[6:12][self.free] = d.qvel[self._wheel_dof][self.free]
            if self._hold is not None:
                self._hold[self.free] = d.qpos[self._wheel_qpos][self.free]
        for j, k in _APEX_CTRL.items():
            d.ctrl[k] = self.apex_speed[j] if self.mode[j] == "velocity" else 0.0

    def _set_mode(self, joint: str, mode: str) -> None:
        if self.mode[joint] != mode:
            self.mode[joint] = mode
            self.world.set_clamp_mode(joint, mode)  # type: ignore[arg-type]

    def tick(self, apply: bool = True) -> None:
        """One control step: apply the commands, step the physics, watch for the end.
        ``apply=False`` leaves ``ctrl`` as another controller wrote it (a learned option); the
        bookkeeping (route progress, checks, frames, time limit) runs all the same."""
        if apply:
            self._apply()
        mujoco.mj_step(self.world.model, self.world.data, nstep=self.substeps)
        self.ticks += 1
        if self.on_frame is not None and self.ticks % self.frame_every == 0:
            self.on_frame(self.world)
        line = self.route.line
        self.tip_s = line.project(self.tip(), self.tip_s - 0.1, self.tip_s + 0.2)
        self.rear_s = line.project(self.rear(), self.rear_s - 0.1, self.rear_s + 0.2)
        if self.ticks % self.cfg.check_every == 0:
            self._check()
        if self._watch is not None:
            v = self._watch()
            if v > self._watch_best + self.cfg.jam_distance:
                self._watch_best, self._watch_since = v, self.time
            elif self.time - self._watch_since > self.cfg.jam_time:
                raise _Stop("jammed")
        if self.time > self.max_sim_time:
            raise _Stop("timeout")

    def _check(self) -> None:
        w = self.world
        d = w.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise _Stop("unstable")
        net = w.network
        loc = net.locate(self.tip())
        radius = max(p.diameter for p in net.elements[loc.element].ports) / 2.0
        if loc.distance < radius and (not self.visited or self.visited[-1] != loc.element):
            if loc.element not in self.visited:
                self.visited.append(loc.element)
            if loc.element not in self._route_set and net.elements[loc.element].kind == "straight":
                raise _Stop("wrong branch")
        mid_s = self.route.line.project(self.middle(), self.rear_s - 0.05, self.tip_s + 0.05)
        self.best_mid_s = max(self.best_mid_s, mid_s)
        problems = health_check(w)
        if problems:
            self.problems.extend(p for p in problems if p not in self.problems)
            if any("out of open port" in p for p in problems):
                raise _Stop("fell")
        if self.best_mid_s - mid_s > 0.1:
            raise _Stop("fell")

    def sync_from_world(self) -> None:
        """Take over from another controller that wrote ``ctrl`` (a learned option): the bend
        joints keep its servo targets, the roll joint holds where it is (its setpoint is not
        chased: that would turn one clamped half against the other), an apex joint it drove in
        velocity mode gets a target ``clamp_overbend`` past its angle (it keeps pressing when a
        move switches it to its servo); apex modes from the world, no symmetric V, no integral
        action, no free or held wheels, wheels stopped (braked)."""
        c = self.robot
        q = self.q()
        self.targets = self.world.data.ctrl[0:6].copy()
        self.targets[_ROLL] = q[_ROLL]
        for j in (N.BEND_1, N.BEND_4):
            self.mode[j] = self.world.clamp_mode(j)
            self.apex_speed[j] = self.cfg.clamp_speed
            if self.mode[j] == "velocity":
                k = N.JOINTS.index(j)
                self.targets[k] = min(q[k] + c.clamp_overbend, c.bend_range)
        self.symmetric = {"back": False, "front": False}
        self.integrate[:] = False
        self.bias[:] = 0.0
        self.free[:] = False
        self._hold = None
        self.wheels = np.zeros(6)

    def watch(self, progress: Callable[[], float] | None) -> None:
        """Declare the run jammed if ``progress()`` stalls for ``jam_time`` (None: stop)."""
        self._watch = progress
        self._watch_best = progress() if progress is not None else -np.inf
        self._watch_since = self.time

    def wait(self, duration: float) -> None:
        for _ in range(max(1, int(round(duration / self.cfg.control_dt)))):
            self.tick()

    def ramp(self, goal: dict[int, float] | Callable[[float], dict[int, float]],
             duration: float) -> None:
        """Move servo targets linearly to ``goal`` (or along ``goal(fraction)``) over
        ``duration``, stepping."""
        begin = self.targets.copy()
        n = max(1, int(round(duration / self.cfg.control_dt)))
        for i in range(1, n + 1):
            f = i / n
            g = goal(f) if callable(goal) else goal
            for k, v in g.items():
                self.targets[k] = v if callable(goal) else begin[k] + (v - begin[k]) * f
            self.tick()

    def at_end(self) -> bool:
        """The front tip is at the far end of the route (stop, or it leaves the pipe)."""
        return self.tip_s >= self.route.line.length - self.cfg.end_margin

    def _e(self, diameter: float | None = None) -> float:
        return (diameter or self.diameter_here()) / 2.0 - self.robot.wheel_radius

    def _move(self, name: str) -> None:
        self.moves.append((name, self.time))

    # ---- primitives ------------------------------------------------------------------------
    def clamp(self, half: Half = "both", forced: bool = True) -> None:
        """Clamp ``half`` in the standard pose (§4.2: wheels 0, 2 / 3, 5 on one wall, the apex
        wheel on the other). ``forced``: then hand the apex to its velocity actuator (§2.8's
        constant clamping velocity) and keep the V symmetric, so the clamp follows the diameter."""
        self._move(f"clamp {half}")
        goal = posture(self.robot, self._e(), -self._e(), half, self.robot.clamp_overbend)
        halves = ("back", "front") if half == "both" else (half,)
        for h in halves:
            self.symmetric[h] = False
            self._set_mode(N.BEND_1 if h == "back" else N.BEND_4, "position")
        self.ramp(goal, self.cfg.clamp_time)
        if forced:
            for h in halves:
                self._set_mode(N.BEND_1 if h == "back" else N.BEND_4, "velocity")
                self.symmetric[h] = True

    def unclamp(self, half: Literal["back", "front"]) -> None:
        """Straighten ``half`` (its wheels then rest on wall A)."""
        self._move(f"unclamp {half}")
        self.symmetric[half] = False
        self._set_mode(N.BEND_1 if half == "back" else N.BEND_4, "position")
        joints = _BACK_JOINTS if half == "back" else _FRONT_JOINTS
        self.ramp({k: 0.0 for k in joints}, self.cfg.release_time)

    def drive(self, speed: float, until: Callable[[], bool] | None = None,
              wheels: Iterable[int] | None = None, timeout: float | None = None,
              progress: Callable[[], float] | None = None) -> None:
        """Drive at ``speed`` (rad/s, negative backwards) on ``wheels`` (default all six) until
        ``until()``; clamped by the forced clamp (call :meth:`clamp` first)."""
        self._move(f"drive {speed:+.1f}")
        mask = np.zeros(6)
        mask[list(range(6) if wheels is None else wheels)] = 1.0
        self.watch(progress or (lambda: self.tip_s * math.copysign(1.0, speed)))
        t0 = self.time
        while until is None or not until():
            self.wheels = speed * mask
            self.tick()
            if timeout is not None and self.time - t0 > timeout:
                break
        self.wheels = np.zeros(6)
        self.watch(None)

    def drive_to(self, s_goal: float) -> None:
        """Drive forward, clamped, until the front tip's route arclength reaches ``s_goal``,
        slowing down over the last ``slow_distance``."""
        c = self.cfg
        self._move(f"drive to s={s_goal:.3f}")
        self.watch(lambda: self.tip_s)
        while self.tip_s < s_goal:
            left = s_goal - self.tip_s
            v = c.drive_speed if left > c.slow_distance else c.slow_speed
            self.wheels = np.full(6, v)
            self.tick()
        self.wheels = np.zeros(6)
        self.watch(None)

    def _centred(self, f_from: float, f_to: float, e: float) -> Callable[[float], dict[int, float]]:
        """Targets along the posture family from h = f_from·(−e) to h = f_to·(−e)."""
        ob = self.robot.clamp_overbend

        def goal(f: float) -> dict[int, float]:
            h = -e * (f_from + (f_to - f_from) * f)
            return posture(self.robot, e, h, "both", ob)
        return goal

    def to_centred(self) -> None:
        """Both V's from the standard clamp to the centred posture (the roll joint on the pipe
        axis), clamped all the way."""
        self._move("centre")
        for h in ("back", "front"):
            self.symmetric[h] = False
        self.targets[:] = self.q()
        self._set_mode(N.BEND_1, "position")
        self._set_mode(N.BEND_4, "position")
        e = self._e()
        self.ramp(posture(self.robot, e, -e, "both", self.robot.clamp_overbend), 0.2)
        self.ramp(self._centred(1.0, 0.0, e), self.cfg.posture_time)

    def to_standard(self, forced: bool = True) -> None:
        """Both V's from the centred posture back to the standard clamp."""
        self._move("uncentre")
        e = self._e()
        self.ramp(self._centred(0.0, 1.0, e), self.cfg.posture_time)
        if forced:
            for h, j in (("back", N.BEND_1), ("front", N.BEND_4)):
                self._set_mode(j, "velocity")
                self.symmetric[h] = True

    def _swap_roll(self, delta: float) -> None:
        """One swap of §4.2 in the centred posture: the back holds (its apex torque driven)
        while the front hovers on one light wheel and the roll joint turns by +delta (the front
        rolls by +delta); the front clamps and holds while the back hovers and the roll joint
        turns back to 0 (the back follows); the back clamps.

        Why one wheel: a centred half presses wheels 0/1 (4/5) with its apex torque τ only
        against a reaction τ/L from the other half, at its far wheel on wall A (L ≈ 0.33 m, so
        ~6 N); that wheel slides round the wall while the holding half keeps ~10× its friction.
        """
        c, cfg = self.robot, self.cfg
        e = self._e()
        z = posture(c, e, 0.0, "both", c.clamp_overbend)
        tilt = math.asin(min(1.0, e / c.link_length))
        hover_front = {3: 0.0, 4: tilt, 5: -tilt}
        hover_back = {0: tilt, 1: 0.0}
        turn = max(0.3, abs(delta) / cfg.roll_rate)
        q0 = float(self.targets[_ROLL])
        self._turn_front(q0 + delta, turn, z, hover_front)
        self.free[:] = [True, True, True, False, False, False]
        self.targets[0] = z[0]
        self._set_mode(N.BEND_1, "position")
        self.ramp(hover_back, cfg.release_time)
        self.ramp({_ROLL: 0.0}, turn)
        self.wait(0.1)
        self.ramp({k: z[k] for k in (0, 1)}, cfg.clamp_time)
        self.free[:] = False
        q = self.q()
        self.targets[4] = min(q[4] + c.clamp_overbend, c.bend_range)
        self._set_mode(N.BEND_4, "position")

    def _turn_front(self, roll_joint: float, turn: float, z: dict[int, float],
                    hover: dict[int, float]) -> None:
        """The front half of a swap: the back holds by its apex torque while the front hovers
        on its light wheels and the roll joint turns to ``roll_joint`` in ``turn`` seconds; the
        front clamps again (centred posture ``z``) and holds by torque."""
        cfg = self.cfg
        self._set_mode(N.BEND_1, "velocity")  # the back holds by torque
        self.free[:] = [False, False, False, True, True, True]
        self.ramp(hover, cfg.release_time)
        self.ramp({_ROLL: roll_joint}, turn)
        self.wait(0.1)
        self.ramp({k: z[k] for k in (3, 4, 5)}, cfg.clamp_time)
        self._set_mode(N.BEND_4, "velocity")  # the front holds by torque
        self.free[:] = False
        self.wait(0.1)

    def align_halves(self, attempts: int = 16) -> None:
        """Turn the roll joint back to 0 (both halves at one roll) by turning the front half
        alone, at most ``roll_step`` per turn, in the centred posture; then the standard clamp.
        For a robot handed over with its roll joint turned (a learned option may leave it
        anywhere in ±π): :meth:`roll_to` assumes the joint near 0, since its swaps turn the
        back half by the joint's whole angle at once."""
        c, cfg = self.robot, self.cfg
        if abs(float(self.q()[_ROLL])) <= cfg.roll_tolerance:
            return
        self._move("align halves")
        self.to_centred()
        self.integrate[:] = [False, True, False, True, False, True]
        for _ in range(attempts):
            q_roll = float(self.q()[_ROLL])
            if abs(q_roll) <= cfg.roll_tolerance:
                break
            e = self._e()
            z = posture(c, e, 0.0, "both", c.clamp_overbend)
            tilt = math.asin(min(1.0, e / c.link_length))
            step = float(np.clip(-q_roll, -cfg.roll_step, cfg.roll_step))
            self._turn_front(q_roll + step, max(0.3, abs(step) / cfg.roll_rate), z,
                             {3: 0.0, 4: tilt, 5: -tilt})
            q = self.q()
            self.targets[4] = min(q[4] + c.clamp_overbend, c.bend_range)
            self._set_mode(N.BEND_4, "position")
        self.integrate[:] = False
        self.bias[:] = 0.0
        self.to_standard()

    def _roll_ok(self, goal: float) -> bool:
        tol = self.cfg.roll_tolerance
        return abs(_wrap(goal - self.roll("back"))) <= tol and \
            abs(_wrap(goal - self.roll("front"))) <= tol

    def roll_to(self, goal: float, attempts: int = 3) -> None:
        """Roll the robot to ``goal`` relative to the pipe (§4.2; within ``roll_tolerance``)."""
        cfg = self.cfg
        if self._roll_ok(goal):
            return
        self._move(f"roll to {math.degrees(goal):.0f}°")
        self.to_centred()
        self.integrate[:] = [False, True, False, True, False, True]
        for _ in range(attempts):
            err = _wrap(goal - 0.5 * (self.roll("back") + self.roll("front")))
            if self._roll_ok(goal):
                break
            steps = max(1, math.ceil(abs(err) / cfg.roll_step))
            for _ in range(steps):
                self._swap_roll(err / steps)
        self.integrate[:] = False
        self.bias[:] = 0.0
        self.to_standard()

    # ---- bends -----------------------------------------------------------------------------
    def required_roll(self, bend: Bend) -> float:
        """The roll a bend asks for. A turn that is steered: the bending plane in the turn's
        plane with the apex wheels (wall B) on the inner wall (feasibility note: the other way
        round jams). A smooth corner: its plane, either way up (both pass), the nearer one. A
        tee passed straight on: the plane across its branch, so no wheel runs over the opening."""
        axis = bend.t_in
        if bend.straight_on:
            branch = self.world.network.elements[bend.element].ports[2].dir
            return self._nearer(roll_of(axis, np.cross(axis, branch)))
        inner = roll_of(axis, bend.t_out)
        if not self.needs_steering(bend) and not self.cfg.corner_apex_inner:
            return self._nearer(inner)
        return inner

    def _nearer(self, roll: float) -> float:
        """``roll`` or ``roll + π`` (the same plane upside down), whichever is nearer now."""
        now = self.roll("back")
        flipped = _wrap(roll + math.pi)
        return roll if abs(_wrap(roll - now)) <= abs(_wrap(flipped - now)) else flipped

    def turn_coords(self, bend: Bend, p: np.ndarray) -> np.ndarray:
        r = p - bend.centre
        return np.array([float(np.dot(r, bend.t_in)), float(np.dot(r, bend.t_out))])

    def heading(self, bend: Bend, k: int) -> float:
        """Heading of section ``k`` in the turn plane (from t_in towards t_out)."""
        x = self.section_axis(k)
        return math.atan2(float(np.dot(x, bend.t_out)), float(np.dot(x, bend.t_in)))

    def needs_steering(self, bend: Bend) -> bool:
        """A tee's turn or a mitred corner needs follow-the-leader; a smooth corner (radius
        1.5 D) and a tee passed straight on are driven through clamped."""
        if bend.straight_on:
            return False
        return bend.kind == "tee" or self.world.network.elements[bend.element].sharp

    def steer(self, bend: Bend) -> None:
        """Take ``bend`` towards its outlet ``bend.exit``, from anywhere in the straight before
        it (rolled by :meth:`required_roll`) to the robot clamped past it."""
        cfg = self.cfg
        if not self.needs_steering(bend):
            self._move(f"through {bend.kind} {bend.element}")
            goal = min(bend.s_exit + self.robot.length + 0.03,
                       self.route.line.length - cfg.end_margin)
            later = [b.s_entry for b in self.route.bends if b.s_entry > bend.s_entry]
            if later:  # not into the next bend yet: it may need a roll first
                goal = min(goal, max(bend.s_exit, later[0] - cfg.roll_clearance))
            self.drive_to(goal)
            return
        a_stop = cfg.exit_offset - cfg.turn_radius - 0.01
        tip_a = lambda: self.turn_coords(bend, self.tip())[0]  # noqa: E731
        self._move(f"approach {bend.kind} {bend.element}")
        self.watch(tip_a)
        while tip_a() < a_stop:
            left = a_stop - tip_a()
            self.wheels = np.full(6, cfg.drive_speed if left > cfg.slow_distance
                                  else cfg.slow_speed)
            self.tick()
        self.wheels = np.zeros(6)
        self.watch(None)
        self._follow_the_leader(bend)

    def _follow_the_leader(self, bend: Bend) -> None:
        """The turn of the feasibility note: push the front along the path, clamp it in the
        exit pipe, pull the back half along the same path, clamp it."""
        c, cfg = self.robot, self.cfg
        e = self._e(bend.diameter)
        radius_pipe = bend.diameter / 2.0
        path = turn_path(e - cfg.wall_gap, cfg.turn_radius, cfg.exit_offset)
        tc = lambda p: self.turn_coords(bend, p)  # noqa: E731
        lengths_front = (c.link_length, c.link_length, c.head_length + c.body_radius)
        a_end = min(-radius_pipe - cfg.push_margin, cfg.exit_offset - cfg.turn_radius)
        # the back V's wheels in its clamp; the front's on the outer wall (its wall A)
        push = cfg.push_speed * np.array([1.0, 1.0, 1.0, 1.0, -1.0, 1.0])

        # Phase A: back V clamped pushes; the front joints put the front stations on the path.
        self._move(f"follow-the-leader into {bend.kind} {bend.element}")
        self.symmetric["front"] = False
        self._set_mode(N.BEND_4, "position")
        self.watch(lambda: tc(self.wheel_pos(2))[0])
        while tc(self.wheel_pos(2))[0] < a_end and not self.at_end():
            self._lead_front(bend, path, lengths_front)
            self.wheels = push
            self.tick()
        self.wheels = np.zeros(6)

        # The front V clamps in the exit pipe (a centred Z: wheel 3 where it is, 4 and 5 on the
        # walls), its sections along the exit axis.
        self._move("clamp front in the exit")
        exit_heading = math.pi / 2.0
        ob = c.clamp_overbend
        h3 = float(np.clip(-(tc(self.wheel_pos(3))[0]), -e, e))
        front = posture(c, e, h3, "front", ob)
        tilt = -front[3]  # s4 leans towards +z (−t_in in the exit) by this much

        def front_goal(f: float) -> dict[int, float]:
            g = {k: self.targets[k] + (v - self.targets[k]) * min(1.0, 3 * f)
                 for k, v in front.items() if k != 3}
            g[3] = self.heading(bend, 2) - (exit_heading + tilt)
            return g
        self.ramp(front_goal, cfg.clamp_time)
        self.wait(0.2)

        # Phase B: the back half releases and follows the path backwards; all wheels drive.
        self._move("pull back half through")
        self.symmetric["back"] = False
        self._set_mode(N.BEND_1, "position")
        b_end = -e + cfg.turn_radius + cfg.pull_margin
        self.watch(lambda: tc(self.wheel_pos(0))[1] + tc(self.wheel_pos(0))[0])
        speeds = cfg.pull_speed * np.array([1.0, -1.0, 1.0, 1.0, 1.0, 1.0])
        while tc(self.wheel_pos(0))[1] < b_end and not self.at_end():
            self._trail_back(bend, path)
            self.wheels = speeds
            self.tick()
        self.wheels = np.zeros(6)
        if self.at_end():  # an exit shorter than the robot: the front clamp holds it there
            return

        # Clamp the back in the exit pipe (centred), then both to the standard clamp.
        self._move("clamp back in the exit")
        self.ramp(posture(c, e, 0.0, "back", ob), cfg.clamp_time)
        self.ramp({3: posture(c, e, 0.0, "front")[3]}, cfg.clamp_time)
        self.to_standard()

    def _lead_front(self, bend: Bend, path: Polyline, lengths: Sequence[float]) -> None:
        """Follow-the-leader: each front joint turns its section towards the point of the path
        one section length ahead of the joint's true position."""
        tc = self.turn_coords
        prev = self.heading(bend, 3)  # the middle's front half (section 3)
        for joint, (station, length) in zip(_FRONT_JOINTS, ((3, lengths[0]), (4, lengths[1]),
                                                            (5, lengths[2]))):
            p = tc(bend, self.wheel_pos(station))
            nxt = path.chord(p, length, forward=True)
            want = math.atan2(nxt[1] - p[1], nxt[0] - p[0])
            self.targets[joint] = float(np.clip(_wrap(prev - want), -self.robot.bend_range,
                                                self.robot.bend_range))
            prev = self.heading(bend, joint + 1)  # section after this joint, true heading

    def _trail_back(self, bend: Bend, path: Polyline) -> None:
        """Follow-the-leader backwards: the middle, section 1 and section 0 each aim from the
        path point one length behind their front joint's true position."""
        c = self.robot
        tc = self.turn_coords
        # bend_3: q3 = ψ(middle) − ψ(s4); the middle from the path point m behind wheel 3
        p3 = tc(bend, self.wheel_pos(3))
        p2 = path.chord(p3, c.middle_length, forward=False)
        psi_mid = math.atan2(p3[1] - p2[1], p3[0] - p2[0])
        self.targets[3] = float(np.clip(_wrap(psi_mid - self.heading(bend, 4)), -c.bend_range,
                                        c.bend_range))
        # bend_2: q2 = ψ(s1) − ψ(middle); bend_1: q1 = ψ(s0) − ψ(s1)
        for joint, station, front_section in ((1, 2, 2), (0, 1, 1)):
            p = tc(bend, self.wheel_pos(station))
            back = path.chord(p, c.link_length, forward=False)
            psi = math.atan2(p[1] - back[1], p[0] - back[0])
            self.targets[joint] = float(np.clip(_wrap(psi - self.heading(bend, front_section)),
                                                -c.bend_range, c.bend_range))

    # ---- the whole route -------------------------------------------------------------------
    # The steps of :meth:`follow`, public so a top level can interleave other controllers
    # (:mod:`piratenav.hierarchy`); each may raise :data:`RunStopped`.
    def begin(self) -> None:
        """Settle, then clamp both halves (the first step of a traversal)."""
        self._move("settle")
        self.wait(self.cfg.settle_time)
        self.clamp("both")

    def roll_ok(self, goal: float) -> bool:
        """Both halves within ``roll_tolerance`` of roll ``goal``."""
        return self._roll_ok(goal)

    def roll_for(self, bend: Bend, goal: float | None = None) -> None:
        """Roll to ``goal`` (default: the roll ``bend`` asks for, :meth:`required_roll`) unless
        already there."""
        goal = self.required_roll(bend) if goal is None else goal
        if not self._roll_ok(goal):
            # roll close to the bend: away from the open start port, where a few
            # millimetres of slip per swap (vertical pipes) would otherwise add up
            near = bend.s_entry - self.cfg.roll_clearance
            if self.tip_s < near:
                self.drive_to(near)
            self.roll_to(goal)

    def finish(self) -> str:
        """Drive to the far end of the target, stop, and say whether it was reached."""
        c = self.cfg
        self.drive_to(self.route.line.length - c.end_margin)
        self._move("stop")
        self.wait(0.5)
        self._check()
        if self.tip_s >= self.route.line.length - c.tolerance:
            return "reached target"
        return "stopped short"

    def follow(self) -> str:
        """Traverse the route: roll for each bend, approach it, steer through it, drive to the
        far end of the target. Returns the reason it ended (raises nothing)."""
        try:
            self.begin()
            for bend in self.route.bends:
                self.roll_for(bend)
                self.steer(bend)
            return self.finish()
        except _Stop as stop:
            self.wheels = np.zeros(6)
            return stop.reason


# ---- entry point -----------------------------------------------------------------------------


def _walk_out(network: PipeNetwork, ref: PortRef) -> tuple[list[int], int]:
    """Elements from outlet ``ref`` on through straights, reducers and corners to the next tee or
    an open end; and the last straight among them."""
    out: list[int] = []
    last = -1
    nxt = network.partner.get(ref)
    while nxt is not None:
        idx, port = nxt
        e = network.elements[idx]
        if e.kind == "tee" or idx in out:
            break
        out.append(idx)
        if e.kind == "straight":
            last = idx
        nxt = network.partner.get((idx, 1 - port))
    return out, last


def _normalise_goal(goal: Goal | str) -> Goal:
    if isinstance(goal, (bool, np.bool_)):
        raise InputError("goal", f"must be left, right or a direction 0-5, got {goal!r}")
    if isinstance(goal, (int, np.integer)):
        if int(goal) not in DIRECTIONS:
            raise InputError("goal", f"direction must be 0-5 (Table 4.1), got {goal}")
        return int(goal)
    if isinstance(goal, str):
        return parse_goal(goal)
    raise InputError("goal", f"must be left, right or a direction 0-5, got {goal!r}")


def plan_scripted_route(network: PipeNetwork, goal: Goal | str | None = None,
                        target: int | None = None) -> tuple[list[int], int, dict[int, int]]:
    """(elements in driving order, target straight, tee -> outlet port) for :func:`run_scripted`.

    Without ``goal``: :func:`~piratenav.pipes.planning.plan_route` to ``target`` (default the
    last straight added). With ``goal``: it is resolved at the first bend met from the start
    (:func:`~piratenav.pipes.goals.resolve_goal`) and the target is the last straight down the
    chosen outlet. Raises :class:`InputError` for a goal that selects nothing.
    """
    if goal is not None:
        g = _normalise_goal(goal)
        bend = first_bend(network)
        if bend is None:
            raise InputError("goal", "the network has no corner or tee to apply a goal at")
        outlet = resolve_goal(network, bend, g)
        _, last = _walk_out(network, outlet)
        if last < 0:
            raise InputError("goal", f"outlet {list(outlet)} of element {bend} leads to no "
                                     "straight")
        if target is not None and target != last:
            raise InputError("target", f"conflicts with goal {goal!r} (which leads to {last})")
        target = last
    if target is not None and not isinstance(target, (int, np.integer)):
        raise InputError("target", f"must be a straight element's index, got {target!r}")
    route = plan_route(network, target, "shortest" if goal is not None else "thesis")
    order = list(route.elements)
    outlets: dict[int, int] = {}
    for k, (entry, exit_) in zip(order, _ports_between(network, order)):
        if network.elements[k].kind == "tee":
            outlets[k] = exit_
    if goal is not None:
        bend = first_bend(network)
        assert bend is not None
        want = resolve_goal(network, bend, _normalise_goal(goal))
        if outlets.get(bend, want[1]) != want[1]:
            raise InputError("goal", f"the route to {target} does not take outlet {list(want)}")
    return order, route.target, outlets


def check_run_options(frame_every: object, max_sim_time: object) -> None:
    """One-line errors for a run's ``frame_every`` and ``max_sim_time``."""
    if isinstance(frame_every, bool) or not isinstance(frame_every, (int, np.integer)) \
            or frame_every < 1:
        raise InputError("frame_every", f"must be a positive integer, got {frame_every!r}")
    if max_sim_time is not None and not (isinstance(max_sim_time, (int, float))
                                         and math.isfinite(max_sim_time) and max_sim_time > 0):
        raise InputError("max_sim_time", f"must be a positive number of seconds, got "
                         f"{max_sim_time!r}")


def start_run(network: PipeNetwork, order: Sequence[int], seed: int, start_roll: float | None,
              robot: RobotConfig | None, config: ScriptedConfig | None,
              max_sim_time: float | None, on_frame: FrameCallback | None, frame_every: int
              ) -> tuple[ScriptedController, float, np.random.Generator]:
    """The world and controller of a route run: the start roll drawn from ``seed`` (uniform in
    [−π, π), unless ``start_roll``), the time limit 60 s plus 60 s per bend unless
    ``max_sim_time``. Returns (controller, roll, the seed's generator after the roll)."""
    rng = np.random.default_rng(seed)
    roll = float(rng.uniform(-math.pi, math.pi)) if start_roll is None else float(start_roll)
    world = build_world(network, robot, roll=roll)
    route = route_line(network, order)
    limit = max_sim_time if max_sim_time is not None else 60.0 + 60.0 * len(route.bends)
    ctl = ScriptedController(world, route, config, max_sim_time=limit, on_frame=on_frame,
                             frame_every=frame_every)
    return ctl, roll, rng


def run_scripted(network: PipeNetwork, *, goal: Goal | str | None = None, target: int | None = None,
                 seed: int = 0, max_sim_time: float | None = None,
                 on_frame: FrameCallback | None = None, frame_every: int = 4,
                 config: ScriptedConfig | None = None, robot: RobotConfig | None = None,
                 start_roll: float | None = None) -> ScriptedResult:
    """Drive the PIRATE with the scripted moves from the start port to the far end of the target.

    ``goal``: ``left``/``right`` or a Table 4.1 direction (0–5) at the first bend (§4.3.3); it
    picks the target (the last straight down that outlet). ``target``: a straight element
    (default: the last straight added, §5.2). ``seed`` draws the start roll uniformly in
    [−π, π) (``start_roll`` overrides it). ``on_frame(world)`` runs every ``frame_every``
    control steps (0.01 s each). ``max_sim_time`` defaults to 60 s plus 60 s per bend.
    """
    t_wall = time.perf_counter()
    check_run_options(frame_every, max_sim_time)
    order, tgt, outlets = plan_scripted_route(network, goal, target)
    ctl, roll, _ = start_run(network, order, seed, start_roll, robot, config, max_sim_time,
                             on_frame, frame_every)
    world = ctl.world
    reason = ctl.follow()
    success = reason == "reached target"
    return ScriptedResult(
        success=success, reason=reason, sim_time=ctl.time,
        distance=max(0.0, ctl.tip_s - ctl.start_tip_s), elements_visited=list(ctl.visited),
        route=order, target=tgt, outlets=outlets, start_roll=roll, seed=int(seed),
        moves=ctl.moves, wall_time=time.perf_counter() - t_wall,
        problems=ctl.problems[:5] + [f"warning {k} x{v}" for k, v in world.warnings().items()],
    )
