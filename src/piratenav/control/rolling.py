"""Rolling (thesis §4.2's swap): turn the robot about the pipe axis by clamped swaps.

Both V's move to a *centred* posture (the middle module on the pipe axis, so the roll joint's
axis is the pipe's); one half holds while the other rests on a single wheel and the roll joint
turns it; they swap and the roll joint turns back, so the first half follows; at most
``roll_step`` (25°) per swap.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from piratenav.control.moves import MoveController, posture
from piratenav.pipes.route import wrap_angle
from piratenav.robot import names as N

__all__ = ["RollingController"]


class RollingController(MoveController):
    """:class:`~piratenav.control.moves.MoveController` plus the roll moves of §4.2."""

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
        q0 = float(self.targets[N.ROLL_INDEX])
        self._turn_front(q0 + delta, turn, z, hover_front)
        self.free[:] = [True, True, True, False, False, False]
        self.targets[0] = z[0]
        self._set_mode(N.BEND_1, "position")
        self.ramp(hover_back, cfg.release_time)
        self.ramp({N.ROLL_INDEX: 0.0}, turn)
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
        self.ramp({N.ROLL_INDEX: roll_joint}, turn)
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
        if abs(float(self.q()[N.ROLL_INDEX])) <= cfg.roll_tolerance:
            return
        self._move("align halves")
        self.to_centred()
        self.integrate[:] = [False, True, False, True, False, True]
        for _ in range(attempts):
            q_roll = float(self.q()[N.ROLL_INDEX])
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
        return abs(wrap_angle(goal - self.roll("back"))) <= tol and \
            abs(wrap_angle(goal - self.roll("front"))) <= tol

    def roll_to(self, goal: float, attempts: int = 3) -> None:
        """Roll the robot to ``goal`` relative to the pipe (§4.2; within ``roll_tolerance``)."""
        cfg = self.cfg
        if self._roll_ok(goal):
            return
        self._move(f"roll to {math.degrees(goal):.0f}°")
        self.to_centred()
        self.integrate[:] = [False, True, False, True, False, True]
        for _ in range(attempts):
            err = wrap_angle(goal - 0.5 * (self.roll("back") + self.roll("front")))
            if self._roll_ok(goal):
                break
            steps = max(1, math.ceil(abs(err) / cfg.roll_step))
            for _ in range(steps):
                self._swap_roll(err / steps)
        self.integrate[:] = False
        self.bias[:] = 0.0
        self.to_standard()
