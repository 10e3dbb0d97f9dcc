"""The line between the robot and the simulated world: what an explorer may know and do.

:class:`Simulation` holds the network, the MuJoCo world, the depth camera and the scripted
operator (:mod:`piratenav.control`); it also keeps the ground truth a run is scored on (the
elements the front tip entered, §5.1.4). :class:`RobotView` is all an explorer gets: the
camera's depth image with the camera's pose, the joint and wheel sensors, the pose as odometry
(exact by default; ``drift`` adds a random walk of that many metres per metre driven), where
the operator put the robot in, and commands: follow a :class:`Leg` — a pipe line through a
junction the explorer mapped, in its own (odometry) frame — and recover when stuck. The
explorer builds its geometry from its own map; the route line the controller steers along is
made here from that leg, never from the network's elements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from piratenav.control import RunStopped, ScriptedConfig, ScriptedController
from piratenav.missions.mapping import Catalogue, Leg, LegBend, Observation, axis_dir
from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.route import Bend, Polyline, RouteLine, roll_angle, wrap_angle
from piratenav.robot.model import RobotConfig
from piratenav.sim.camera import CameraConfig, DepthCamera
from piratenav.sim.world import build_world, health_check

__all__ = ["Leg", "LegBend", "MapController", "Observation", "RobotView", "Simulation", "leg_route"]

#: Depth camera of the explorer: the robot's 64×64, 90° camera, seeing up to 2 m.
EXPLORE_CAMERA = CameraConfig(far=2.0)


class _Everything:
    """Every element counts as on the route: an exploring robot has no wrong branch."""

    def __contains__(self, _: object) -> bool:
        return True


class MapController(ScriptedController):
    """The scripted operator along route lines made from the explorer's map."""

    def __init__(self, *args: object, sharp_corners: bool = False, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.sharp_corners = sharp_corners
        self.branch: dict[int, np.ndarray] = {}
        #: Bends (by element) that are tees come to along their run (:class:`LegBend`).
        self.along_run: set[int] = set()
        self.flip = False
        self.monitor._route_set = _Everything()  # type: ignore[assignment]

    def required_roll(self, bend: Bend) -> float:
        """:meth:`TurningController.required_roll` from the leg's own bend; after a recovery
        (``flip``) a bend that passes either way up takes the other one."""
        if bend.straight_on:
            roll = roll_angle(bend.t_in, np.cross(bend.t_in, self.branch[bend.element]))
        else:
            roll = roll_angle(bend.t_in, bend.t_out)
            if self.needs_steering(bend) or self.cfg.corner_apex_inner:
                return roll
        near = self._nearer(roll)
        return wrap_angle(near + math.pi) if self.flip else near

    def roll_point(self, bend: Bend) -> float:
        """A tee turned into from its run rolls ``roll_clearance`` before its side opening
        (the pipe is whole up to there): a junction just behind it may leave no room for the
        whole robot before the tee's entry, and a half still in a bend does not roll. (A tee
        passed straight on keeps the usual point: rolling nearer did not help there.)"""
        if self.turns_from_run(bend):
            return self.route.line.project(bend.centre) - bend.diameter / 2.0 \
                - self.cfg.roll_clearance
        return super().roll_point(bend)

    def turns_from_run(self, bend: Bend) -> bool:
        """The leg's tee is turned into from its run (:class:`LegBend`'s ``along_run``)."""
        return bend.element in self.along_run and not bend.straight_on

    def needs_steering(self, bend: Bend) -> bool:
        if bend.straight_on:
            return False
        return bend.kind == "tee" or self.sharp_corners

    def set_route(self, route: RouteLine) -> None:
        """Steer along ``route`` from now on (the monitor re-projects the robot onto it)."""
        m = self.monitor
        self.route = m.route = route
        m.tip_s = route.line.project(m.tip())
        m.rear_s = route.line.project(m.rear())
        m.best_mid_s = route.line.project(m.middle())

    def drive_looking(self, s_goal: float, look: Callable[[], object], every: int = 5) -> bool:
        """:meth:`drive_to` ``s_goal``, asking ``look()`` every ``every`` control steps; stops
        when it answers something other than None (returns whether it did)."""
        c = self.cfg
        self._move(f"explore to s={s_goal:.3f}")
        self.watch(lambda: self.tip_s)
        seen = False
        n = 0
        while self.tip_s < s_goal:
            if n % every == 0 and look() is not None:
                seen = True
                break
            n += 1
            left = s_goal - self.tip_s
            self.wheels = np.full(6, c.drive_speed if left > c.slow_distance else c.slow_speed)
            self.tick()
        self.wheels = np.zeros(6)
        self.watch(None)
        return seen


def leg_route(leg: Leg, back: float, catalogue: Catalogue, spacing: float = 0.002) -> RouteLine:
    """The centreline of ``leg`` (world frame), from ``back`` metres behind its junction (or its
    point) to ``length`` past it, with a :class:`Bend` where it turns or passes a tee."""
    t = np.array(leg.travel, float)
    c = np.asarray(leg.through, float)
    start = c - back * t

    def line(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.linspace(a, b, max(2, int(np.linalg.norm(b - a) / spacing)))

    bends: list[Bend] = []
    if leg.bend is None:
        pts = line(start, c + leg.length * t)
    else:
        out = np.array(leg.bend.t_out, float)
        smooth = leg.bend.kind == "corner" and not catalogue.sharp_corners
        half = catalogue.bend_radius if leg.bend.kind == "corner" else catalogue.tee_arm
        p_in, p_out = c - half * t, c + half * out
        if smooth:
            o = p_in + half * out
            phi = np.linspace(0.0, math.pi / 2.0, max(8, int(half * math.pi / 2 / spacing)))
            turn = o[None, :] - half * np.cos(phi)[:, None] * out + half * np.sin(phi)[:, None] * t
        else:
            turn = np.vstack([line(p_in, c), line(c, p_out)[1:]])
        pts = np.vstack([line(start, p_in), turn[1:], line(p_out, p_out + leg.length * out)[1:]])
        s_entry = back - half
        s_exit = s_entry + (half * math.pi / 2.0 if smooth else 2.0 * half)
        bends.append(Bend(0, leg.bend.kind, 0, 1, t, out, c, leg.bend.diameter, s_entry,
                          s_exit))
    poly = Polyline(pts)
    return RouteLine(poly, np.full(len(pts), -1), bends, [])


class Simulation:
    """The simulated robot in ``network`` (see module doc); only :class:`RobotView` is handed
    to an explorer."""

    def __init__(self, network: PipeNetwork, *, seed: int = 0, max_sim_time: float = 600.0,
                 catalogue: Catalogue | None = None, robot: RobotConfig | None = None,
                 config: ScriptedConfig | None = None, drift: float = 0.0,
                 on_frame: Callable[..., None] | None = None, frame_every: int = 4) -> None:
        self.network = network
        self.catalogue = catalogue or Catalogue()
        rng = np.random.default_rng(seed)
        roll = float(rng.uniform(-math.pi, math.pi))
        self.world = build_world(network, robot, roll=roll)
        self.camera = DepthCamera(network, EXPLORE_CAMERA)
        port = network.start_port
        self.start_position, self.start_travel = port.pos, axis_dir(-port.dir)
        first = leg_route(Leg(self.start_position, self.start_travel, None, 0.3), 0.0,
                          self.catalogue)
        self.ctl = MapController(self.world, first, config, max_sim_time=max_sim_time,
                                 sharp_corners=self.catalogue.sharp_corners, on_frame=on_frame,
                                 frame_every=frame_every)
        # §5.1.4 counts where the robot stands at the start as visited
        rear, tip = self.ctl.rear(), self.ctl.tip()
        for f in np.linspace(0.0, 1.0, 12):
            loc = network.locate(rear + f * (tip - rear))
            if loc.element not in self.ctl.monitor.visited:
                self.ctl.monitor.visited.insert(0, loc.element)
        self.drift = drift
        self.offset = np.zeros(3)
        self._drift_rng = np.random.default_rng(int(rng.integers(2**63)))
        self.distance = 0.0
        self._last_tip = self.ctl.tip()

    def odometry(self, p: np.ndarray) -> np.ndarray:
        return p + self.offset

    def _advance(self) -> None:
        tip = self.ctl.tip()
        step = float(np.linalg.norm(tip - self._last_tip))
        self.distance += step
        self._last_tip = tip
        if self.drift > 0.0 and step > 0.0:
            self.offset = self.offset + self._drift_rng.normal(0.0, self.drift * step, 3)

    @property
    def visited(self) -> list[int]:
        """Ground truth: the elements the front tip entered (§5.1.4); for scoring only."""
        return list(self.ctl.monitor.visited)

    def view(self) -> RobotView:
        return RobotView(self)


class RobotView:
    """What an explorer senses of :class:`Simulation` and how it commands it (module doc)."""

    def __init__(self, sim: Simulation) -> None:
        self.__sim = sim
        self.catalogue = sim.catalogue
        self.robot_length = sim.world.robot.length
        #: Why the last recovery failed.
        self.failure = ""

    @property
    def time(self) -> float:
        return self.__sim.ctl.time

    @property
    def distance(self) -> float:
        return self.__sim.distance

    def start(self) -> tuple[np.ndarray, Dir]:
        """Where the operator put the robot in: the start port's centre and the way in."""
        s = self.__sim
        return s.odometry(s.start_position), s.start_travel

    def begin(self) -> None:
        """Settle and clamp both halves."""
        self.__sim.ctl.begin()

    def observe(self) -> Observation:
        s = self.__sim
        ctl, w = s.ctl, s.world
        s._advance()
        pos, forward, up = w.camera_pose()
        rays = s.camera.world_directions(forward, up)
        depth = s.camera.render(pos, forward, up)
        return Observation(ctl.time, s.odometry(ctl.tip()), s.odometry(ctl.rear()),
                           s.odometry(pos), rays, depth, s.camera.config.far,
                           ctl.q(), w.data.qvel[w.wheel_dof].copy())

    def follow(self, leg: Leg, look: Callable[[Observation], np.ndarray | None]) -> str:
        """Drive ``leg`` (odometry frame): to its junction, roll, through it, then on,
        calling ``look`` every few control steps. Returns ``seen`` when ``look`` returned a junction
        centre (odometry frame) — at once in a straight, out of a corner driven through —,
        ``end`` at the end of the line, else the reason the run stopped (``jammed``, ``fell``,
        ``timeout`` …)."""
        s = self.__sim
        ctl = s.ctl
        world_leg = Leg(np.asarray(leg.through, float) - s.offset, leg.travel, leg.bend, leg.length)
        t = np.array(leg.travel, float)
        back = float(np.dot(world_leg.through - ctl.rear(), t)) + 0.3
        route = leg_route(world_leg, back, s.catalogue)
        ctl.set_route(route)
        if leg.bend is not None and leg.bend.branch is not None:
            ctl.branch[0] = np.array(leg.bend.branch, float)
        ctl.along_run = {0} if leg.bend is not None and leg.bend.along_run else set()
        seen_turning: list[float] = []
        cat = s.catalogue
        ahead_room = max(cat.tee_arm, cat.bend_radius) + ctl.cfg.roll_clearance

        def watch_turn(_: object) -> str | None:
            if not seen_turning:
                centre = look(self.observe())
                if centre is not None:
                    s_next = route.line.project(np.asarray(centre, float) - s.offset)
                    seen_turning.append(min(bend.s_exit + self.robot_length + 0.03,
                                            s_next - ahead_room))
            # driven through (not steered): stop with the robot out of it if the next
            # junction leaves room, else at that junction's stop point
            if seen_turning and not ctl.needs_steering(bend) and ctl.tip_s > seen_turning[0]:
                return "seen"
            return None
        try:
            if route.bends:
                bend = route.bends[0]
                ctl.roll_for(bend)
                # the next junction may be near the outlet: look while turning
                ctl.monitor.add_hook(watch_turn, 5)
                try:
                    ctl.steer(bend)
                finally:
                    ctl.monitor.hooks.pop()
                if seen_turning:
                    s._advance()
                    return "seen"
            seen = ctl.drive_looking(route.line.length - ctl.cfg.end_margin,
                                     lambda: look(self.observe()))
            s._advance()
            return "seen" if seen else "end"
        except RunStopped as stop:
            ctl.wheels = np.zeros(6)
            ctl.watch(None)  # the stalled move's progress watch ends with it
            s._advance()
            return stop.reason

    def recover(self, back: float = 0.08) -> bool:
        """Stuck (a jam, slipping, sliding back): take the robot over as it is, clamp both
        halves, back up ``back`` metres (never towards the start port past the robot's own
        length) and clamp again. Returns False when the robot cannot be recovered."""
        s = self.__sim
        ctl = s.ctl
        try:
            ctl.sync_from_world()
            ctl.clamp("both")
            behind = float(np.dot(ctl.rear() - s.start_position, np.array(s.start_travel, float)))
            if behind > back + 0.05:
                s0 = ctl.tip_s
                try:
                    ctl.drive(-ctl.cfg.slow_speed, until=lambda: ctl.tip_s < s0 - back,
                              timeout=5.0, progress=lambda: -ctl.tip_s)
                except RunStopped as stop:
                    # stalled, or the middle went back (as asked): try again from here
                    if stop.reason not in ("jammed", "fell") or health_check(s.world):
                        raise
                    ctl.wheels = np.zeros(6)
                    ctl.watch(None)
                ctl.monitor.best_mid_s = ctl.monitor.middle_s()
            ctl.clamp("both")
            # the other way up: a smooth corner or a tee passed straight on takes either roll
            ctl.flip = not ctl.flip
            ctl.monitor.best_mid_s = ctl.monitor.middle_s()
        except RunStopped as stop:
            ctl.wheels = np.zeros(6)
            ctl.watch(None)
            self.failure = stop.reason
            return False
        return True
