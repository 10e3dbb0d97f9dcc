"""Turning through a bend (thesis §3.5, §4.3): a corner or tee towards its outlet.

A smooth corner is driven through with the bending plane in the corner's plane; a tee branch
(or a mitred corner) is entered by *follow-the-leader*: the back V clamped pushes slowly while
the front joints are recomputed every control step so the front stations lie on a planned
planar path (:func:`turn_path`: the outer wall of the incoming pipe, an arc, the exit axis),
with the front V's apex on the inner wall of the turn; then the front V clamps in the exit pipe
and the back half follows the same path backwards while all wheels drive, and the back clamps
again. Turning from a tee's run into its side with a bend just behind, the clamped approach
goes on until the back half is out of that bend: the push needs the back V to hold.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from piratenav.control.moves import posture
from piratenav.control.rolling import RollingController
from piratenav.pipes.route import Bend, Polyline, bend_roll, wrap_angle
from piratenav.robot import names as N

__all__ = ["TurningController", "turn_path"]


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


class TurningController(RollingController):
    """:class:`~piratenav.control.rolling.RollingController` plus the turns through bends."""

    def required_roll(self, bend: Bend) -> float:
        """The roll ``bend`` asks for (:func:`~piratenav.pipes.route.bend_roll`). A steered turn
        takes it as it is (apex on the inner wall); a smooth corner and a tee passed straight
        on pass either way up, so they take whichever of θ, θ + π is nearer (unless
        ``corner_apex_inner``)."""
        roll = bend_roll(self.world.network, bend.element, bend.t_in, bend.exit)
        if bend.straight_on or (not self.needs_steering(bend) and not self.cfg.corner_apex_inner):
            return self._nearer(roll)
        return roll

    def _nearer(self, roll: float) -> float:
        """``roll`` or ``roll + π`` (the same plane upside down), whichever is nearer now."""
        now = self.roll("back")
        flipped = wrap_angle(roll + math.pi)
        return roll if abs(wrap_angle(roll - now)) <= abs(wrap_angle(flipped - now)) else flipped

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

    def turns_from_run(self, bend: Bend) -> bool:
        """``bend`` is a tee entered along its run and left by its side opening (ports 0, 1
        are a tee's run, 2 its branch)."""
        return bend.kind == "tee" and bend.entry != 2 and bend.exit == 2

    def back_in_line(self, bend: Bend, tolerance: float = math.radians(5.0)) -> bool:
        """The back V's wall-A wheels (0 and 2) lie along the incoming pipe: the back half is
        out of any bend behind the junction."""
        d = self.wheel_pos(2) - self.wheel_pos(0)
        return float(np.dot(d, bend.t_in)) >= math.cos(tolerance) * float(np.linalg.norm(d))

    def _approach_stop(self, bend: Bend, tip_a: Callable[[], float], a_stop: float
                       ) -> Callable[[], bool]:
        """When the approach to a follow-the-leader turn may stop: the tip's ``tip_a`` past
        ``a_stop``, before the path's arc; but a turn from a tee's run with a bend just behind
        (the back V still in it cannot hold the robot against the lead of the front, in a wide
        pipe) drives on, clamped, until the back half is out of the bend or the front V's apex
        wheel (on the inner wall, the opening's side) is ``wheel_radius`` + 5 mm before the
        opening."""
        if not self.turns_from_run(bend):
            return lambda: tip_a() >= a_stop
        a_apex = -bend.diameter / 2.0 - self.robot.wheel_radius - 0.005

        def stop() -> bool:
            if tip_a() < a_stop:
                return False
            return (self.back_in_line(bend)
                    or self.turn_coords(bend, self.wheel_pos(4))[0] >= a_apex)
        return stop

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
        stop = self._approach_stop(bend, tip_a, a_stop)
        self._move(f"approach {bend.kind} {bend.element}")
        self.watch(tip_a)
        while not stop():
            left = a_stop - tip_a()
            self.wheels = np.full(6, cfg.drive_speed if left > cfg.slow_distance
                                  else cfg.slow_speed)
            self.tick()
        self.wheels = np.zeros(6)
        self.watch(None)
        self._follow_the_leader(bend)

    def _follow_the_leader(self, bend: Bend) -> None:
        """Follow-the-leader through a 90° turn: push the front along the path, clamp it in the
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
        for joint, (station, length) in zip(N.FRONT_JOINT_INDICES, ((3, lengths[0]), (4, lengths[1]),
                                                            (5, lengths[2]))):
            p = tc(bend, self.wheel_pos(station))
            nxt = path.chord(p, length, forward=True)
            want = math.atan2(nxt[1] - p[1], nxt[0] - p[0])
            self.targets[joint] = float(np.clip(wrap_angle(prev - want), -self.robot.bend_range,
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
        self.targets[3] = float(np.clip(wrap_angle(psi_mid - self.heading(bend, 4)), -c.bend_range,
                                        c.bend_range))
        # bend_2: q2 = ψ(s1) − ψ(middle); bend_1: q1 = ψ(s0) − ψ(s1)
        for joint, station, front_section in ((1, 2, 2), (0, 1, 1)):
            p = tc(bend, self.wheel_pos(station))
            back = path.chord(p, c.link_length, forward=False)
            psi = math.atan2(p[1] - back[1], p[0] - back[0])
            self.targets[joint] = float(np.clip(wrap_angle(psi - self.heading(bend, front_section)),
                                                -c.bend_range, c.bend_range))
