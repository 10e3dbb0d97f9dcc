"""The operator's manual moves (thesis §3.5, §4.2; Dertien 2014) on a running world.

§3.5: a human drives the PIRATE with simple moves — clamp the front, clamp the back, rotate,
drive a wheel. :class:`MoveController` holds the commands of those moves (servo targets, wheel
speeds, apex modes), turns them into ``ctrl`` every control step (0.01 s) and steps the world
through its :class:`~piratenav.control.monitor.EpisodeMonitor`:

* :meth:`~MoveController.clamp` / :meth:`~MoveController.unclamp` one half or both;
* :meth:`~MoveController.drive` forward or backward on all or some wheels, clamped by the forced
  clamping of §2.8/§4.2 (the apex joints in velocity mode, the other bends keeping each V
  symmetric), which adapts the clamp to the diameter (reducers).

Rolling (:mod:`piratenav.control.rolling`) and turning (:mod:`piratenav.control.turning`) build
on these; :class:`~piratenav.control.scripted.ScriptedController` composes them along a route.
"""

from __future__ import annotations

import math
from typing import Callable, Iterable, Literal

import numpy as np

from piratenav.control.config import ScriptedConfig
from piratenav.control.monitor import EpisodeMonitor, FrameCallback
from piratenav.pipes.route import RouteLine, roll_angle
from piratenav.robot import names as N
from piratenav.robot.model import RobotConfig
from piratenav.sim.world import World

__all__ = ["Half", "MoveController", "posture"]

Half = Literal["back", "front", "both"]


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


class MoveController:
    """The manual moves of §3.5 on a :class:`~piratenav.sim.world.World` along ``route`` (the
    route the monitor measures progress on); ``max_sim_time``, ``on_frame`` and
    ``frame_every`` go to the monitor."""

    def __init__(self, world: World, route: RouteLine, config: ScriptedConfig | None = None, *,
                 max_sim_time: float = 120.0, on_frame: FrameCallback | None = None,
                 frame_every: int = 4) -> None:
        self.world = world
        self.route = route
        self.cfg = config or ScriptedConfig()
        self.robot = world.robot
        c = self.cfg
        self.monitor = EpisodeMonitor(world, route, c, max_sim_time=max_sim_time,
                                      on_frame=on_frame, frame_every=frame_every)
        self.moves: list[tuple[str, float]] = []
        self._sec = [world.bodies[n] for n in N.SECTIONS]
        self._wheel = [world.bodies[n] for n in N.WHEELS]
        self.targets = world.data.ctrl[N.SERVO_CTRL].copy()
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
        self.apex_speed = {N.BEND_1: c.clamp_speed, N.BEND_4: c.clamp_speed}
        self.symmetric = {"back": False, "front": False}

    # ---- state (the route record is the monitor's) ------------------------------------------
    @property
    def time(self) -> float:
        return float(self.world.data.time)

    @property
    def tip_s(self) -> float:
        """Route arclength of the front tip."""
        return self.monitor.tip_s

    @property
    def rear_s(self) -> float:
        return self.monitor.rear_s

    @property
    def ticks(self) -> int:
        return self.monitor.ticks

    def tip(self) -> np.ndarray:
        return self.monitor.tip()

    def rear(self) -> np.ndarray:
        return self.monitor.rear()

    def middle(self) -> np.ndarray:
        return self.monitor.middle()

    def q(self) -> np.ndarray:
        return self.world.joint_angles()

    def wheel_pos(self, k: int) -> np.ndarray:
        return self.world.data.xpos[self._wheel[k]].copy()

    def section_axis(self, k: int, col: int = 0) -> np.ndarray:
        return self.world.data.xmat[self._sec[k]].reshape(3, 3)[:, col].copy()

    def pipe_axis(self) -> np.ndarray:
        """Travel direction of the pipe at the robot's middle."""
        return self.route.tangent(self.monitor.middle_s())

    def diameter_here(self) -> float:
        net = self.world.network
        return max(p.diameter for p in net.elements[net.locate(self.middle()).element].ports)

    def roll(self, half: Literal["back", "front"] = "back") -> float:
        """Roll of a half relative to the pipe (§4.2's θ), from its bending-plane normal."""
        k = 2 if half == "back" else 4
        axis = self.pipe_axis()
        return roll_angle(axis, np.cross(axis, self.section_axis(k, 1)))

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
        d.ctrl[N.SERVO_CTRL] = t
        stopped = not np.any(self.wheels)
        if stopped and self.cfg.brake_gain > 0.0:
            # hold the wheels where they stopped: a velocity servo fed back on the angle
            angle = d.qpos[self._wheel_qpos]
            if self._hold is None:
                self._hold = angle.copy()
            d.ctrl[N.WHEEL_CTRL] = -self.cfg.brake_gain * (angle - self._hold)
        else:
            self._hold = None
            d.ctrl[N.WHEEL_CTRL] = self.wheels
        if self.free.any():
            # free-rolling wheels: command their own speed, so the motor gives no torque
            d.ctrl[N.WHEEL_CTRL][self.free] = d.qvel[self._wheel_dof][self.free]
            if self._hold is not None:
                self._hold[self.free] = d.qpos[self._wheel_qpos][self.free]
        for j, k in N.APEX_VELOCITY_CTRL.items():
            d.ctrl[k] = self.apex_speed[j] if self.mode[j] == "velocity" else 0.0

    def _set_mode(self, joint: str, mode: str) -> None:
        if self.mode[joint] != mode:
            self.mode[joint] = mode
            self.world.set_clamp_mode(joint, mode)  # type: ignore[arg-type]

    def tick(self) -> None:
        """One control step: write the commands to ``ctrl`` and step through the monitor
        (which may end the run by :class:`~piratenav.control.monitor.RunStopped`)."""
        self._apply()
        self.monitor.step()

    def sync_from_world(self) -> None:
        """Take over from another controller that wrote ``ctrl`` (a learned option): the bend
        joints keep its servo targets, the roll joint holds where it is (its setpoint is not
        chased: that would turn one clamped half against the other), an apex joint it drove in
        velocity mode gets a target ``clamp_overbend`` past its angle (it keeps pressing when a
        move switches it to its servo); apex modes from the world, no symmetric V, no integral
        action, no free or held wheels, wheels stopped (braked)."""
        c = self.robot
        q = self.q()
        self.targets = self.world.data.ctrl[N.SERVO_CTRL].copy()
        self.targets[N.ROLL_INDEX] = q[N.ROLL_INDEX]
        for j in (N.BEND_1, N.BEND_4):
            self.mode[j] = self.world.clamp_mode(j)
            self.apex_speed[j] = self.cfg.clamp_speed
            if self.mode[j] == "velocity":
                k = N.JOINT_INDEX[j]
                self.targets[k] = min(q[k] + c.clamp_overbend, c.bend_range)
        self.symmetric = {"back": False, "front": False}
        self.integrate[:] = False
        self.bias[:] = 0.0
        self.free[:] = False
        self._hold = None
        self.wheels = np.zeros(6)

    def watch(self, progress: Callable[[], float] | None) -> None:
        """Declare the run jammed if ``progress()`` stalls for ``jam_time`` (None: stop)."""
        self.monitor.watch(progress)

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
        joints = N.BACK_JOINT_INDICES if half == "back" else N.FRONT_JOINT_INDICES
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
