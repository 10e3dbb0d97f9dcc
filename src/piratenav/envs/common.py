"""What several tasks share: drawing §5.3's scenario networks, the bend an episode is about, the
static-preset check, when a V is clamped and when a success is held (``success_rule``), and the
driving task that ends at a distance to go (ClampDrive, BackTurn)."""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import Any, Callable, ClassVar, Literal

import numpy as np

from piratenav.envs import rewards
from piratenav.envs.base import DriveCfgT, DriveTask, Evaluation, GoalT, StateField
from piratenav.envs.config import EnvConfig
from piratenav.envs.scenarios import (
    BEND_PRESETS,
    BendKind,
    Direction,
    NetworkSpec,
    draw_bend,
    draw_direction,
    first_bend,
)
from piratenav.errors import InputError
from piratenav.pipes.network import LOOKUP_SPACING, PipeNetwork
from piratenav.pipes.elements import TeeOrientation
from piratenav.robot.model import RobotConfig
from piratenav.sim.sensors import SensorReading
from piratenav.sim.world import World

#: Which V's a task's ``held`` success needs clamped.
ClampNeed = Literal["any", "both", "front", "back"]

#: Straights after each outlet of a drawn bend, from the bend's kind and a tee's orientation.
LeadOut = tuple[int, ...] | Callable[[BendKind, TeeOrientation], tuple[int, ...]]


def draw_start_pipe(config: EnvConfig, rng: np.random.Generator) -> tuple[Direction, bool]:
    """§5.3's start pipe: its direction (:func:`draw_direction`) and whether it is the wide one
    (probability ``p_wide_start``), drawn in that order."""
    direction = draw_direction(config.start_orientation, rng)
    return direction, bool(rng.random() < config.p_wide_start)


def bend_spec(config: EnvConfig, rng: np.random.Generator, lead_in: int, p_tee: float,
              p_transversal: float, lead_out: LeadOut = (1, 1)) -> NetworkSpec:
    """A random scenario of §5.3: the start pipe, ``lead_in`` straights, then a corner or a tee
    (:func:`draw_bend`) with ``lead_out`` straights after its outlets."""
    direction, wide = draw_start_pipe(config, rng)
    bend, rotation, tee = draw_bend(rng, p_tee, p_transversal)
    outs = lead_out(bend, tee) if callable(lead_out) else lead_out
    return NetworkSpec(direction, wide, lead_in, bend, rotation, tee, outs, False,
                       config.nominal_diameter, config.element_length)


def static_spec(config: EnvConfig, static: str, lead_in: int,
                lead_out: tuple[int, ...]) -> NetworkSpec:
    """The scenario of static preset ``static`` (§5.1.2's fixed configurations)."""
    return NetworkSpec(lead_in=lead_in, lead_out=lead_out, static=static,
                       nominal_diameter=config.nominal_diameter,
                       element_length=config.element_length)


def check_static(static: str | None) -> None:
    """``static`` is None or a preset name; an :class:`InputError` on ``static`` otherwise."""
    if static is not None and static not in BEND_PRESETS:
        raise InputError("static", f"must be None or one of {', '.join(BEND_PRESETS)}; "
                                   f"got {static!r}")


def scenario_bend(network: PipeNetwork) -> int:
    """The bend of a scenario network: its first corner or tee from the start."""
    bend = first_bend(network)
    if bend is None:
        raise ValueError("the scenario network has no corner or tee")
    return bend


def pipe_diameter_at(network: PipeNetwork, point: np.ndarray) -> float:
    """The pipe's inner diameter (m) at the centreline point nearest ``point`` (a reducer's
    varies along it)."""
    loc = network.locate(point)
    path = network.elements[loc.element].centreline(LOOKUP_SPACING)[loc.path]
    return float(np.interp(loc.s, path.arclength, path.diameters))


def clamp_limit(robot: RobotConfig, diameter: float, tolerance: float) -> float:
    """The longest clamping distance ‖p0 − p2‖ (m, §4.2) of a V that clamps a straight pipe of
    ``diameter``: with links of length L, the apex wheel lies √(L² − (c/2)²) off the line of
    the outer wheels at clamping distance c, and it reaches the far wall (the wheel centres
    ``diameter − 2·wheel_radius`` apart across the pipe, less ``tolerance``) for
    c ≤ 2·√(L² − span²). 0 when the V cannot span the pipe."""
    span = max(diameter - 2.0 * robot.wheel_radius - tolerance, 0.0)
    length = robot.link_length
    return 2.0 * math.sqrt(length * length - span * span) if span < length else 0.0


def clamped_halves(world: World, reading: SensorReading, tolerance: float) -> tuple[bool, bool]:
    """(back, front): whether each V is clamped — its clamping distance at most
    :func:`clamp_limit` for the pipe at its apex wheel (wheel 1, wheel 4)."""
    back, front = clamp_margins(world, reading, tolerance)
    return bool(back >= 0.0), bool(front >= 0.0)


def needs_met(need: ClampNeed, back: bool, front: bool) -> bool:
    """Whether the clamped V's (``back``, ``front``) satisfy ``need``."""
    return {"any": back or front, "both": back and front, "front": front, "back": back}[need]


class HeldSuccess:
    """A task's success under its config's ``success_rule``, step by step.

    Each control step the task says whether the thesis's condition holds (``thesis``) and whether
    the ``held`` rule's state holds (``ready``: the goal reached with the V's it needs clamped);
    under ``held`` success comes once ``ready`` has lasted ``hold_seconds`` without a break.
    :attr:`thesis` remembers whether the thesis's condition was met at any step since
    :meth:`reset`: an episode run under ``held`` ends no earlier than under ``thesis``, with the
    same actions up to that step, so it is the episode's success under ``thesis``."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.thesis = False
        self._since: float | None = None

    def update(self, config: EnvConfig, time: float, thesis: bool, ready: bool) -> bool:
        """Success at simulated ``time`` (s)."""
        self.thesis = self.thesis or thesis
        if config.success_rule == "thesis":
            return thesis
        if not ready:
            self._since = None
            return False
        if self._since is None:
            self._since = time
        return time - self._since >= config.hold_seconds - 1e-9


#: Bound of the map state's lengths (m); values are clipped.
MAP_BOUND = 2.0
MAP_STATE_FIELDS: list[StateField] = [
    StateField("bend_offset", 3, -MAP_BOUND, MAP_BOUND, "m",
               "junction centre − front tip, front section's frame (map + odometry)"),
    StateField("bend_in_axis", 3, -1.0, 1.0, "1", "incoming pipe axis, front section's frame"),
    StateField("bend_out_axis", 3, -1.0, 1.0, "1", "target outlet's axis, front section's frame"),
    StateField("turn_coordinates", 16, -MAP_BOUND, MAP_BOUND, "m",
               "(p − junction)·in and (p − junction)·out of the rear tip, wheels 0–5, front tip"),
]


#: Bound of the clamp margins (m); values are clipped.
CLAMP_MARGIN_BOUND = 0.1
CLAMP_MARGIN_FIELDS: list[StateField] = [
    StateField("clamp_margins", 2, -CLAMP_MARGIN_BOUND, CLAMP_MARGIN_BOUND, "m",
               "clamp_limit − clamping distance of the back and the front V (≥ 0: clamped, "
               "as the task counts it; the joint encoders and the map's pipe diameter)"),
]


def clamp_margins(world: World, reading: SensorReading, tolerance: float) -> np.ndarray:
    """(back, front): :func:`clamp_limit` less each V's clamping distance (m): at least 0
    exactly where :func:`clamped_halves` counts the V clamped."""
    wheels = reading.wheel_positions
    out = []
    for distance, apex in ((reading.clamp_back, wheels[1]), (reading.clamp_front, wheels[4])):
        out.append(clamp_limit(world.robot, pipe_diameter_at(world.network, apex), tolerance)
                   - distance)
    return np.array(out)


def section_frame(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix (columns: the section's axes in the world frame) of a unit quaternion
    (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def map_state(junction_centre: np.ndarray, axis_in: np.ndarray, axis_out: np.ndarray,
              front_quat: np.ndarray, points: np.ndarray, front_tip: np.ndarray) -> np.ndarray:
    """The 25 values of :data:`MAP_STATE_FIELDS`; ``points``: rear tip, wheels 0–5, front tip
    (world, m)."""
    to_front = section_frame(front_quat).T
    rel = np.asarray(points, float) - junction_centre
    return np.concatenate([to_front @ (junction_centre - front_tip), to_front @ axis_in,
                           to_front @ axis_out,
                           np.stack([rel @ axis_in, rel @ axis_out], axis=1).ravel()])


class MapStateTask:
    """Mixin for a turn's tasks (put before the task base): with ``config.map_state`` on,
    ``state`` ends with :data:`MAP_STATE_FIELDS` of the bend :meth:`map_frame` names — what a
    robot that carries a map of the network and knows its pose (odometry) says of the bend,
    where each part of the robot is in the turn (beyond the thesis, whose observation leaves
    that to the image); with ``config.observe_clamp``, then :data:`CLAMP_MARGIN_FIELDS`."""

    def map_frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(junction centre, incoming axis, outgoing axis) of the bend (world frame)."""
        raise NotImplementedError

    def extra_state_fields(self) -> list[StateField]:
        task: Any = self  # a Task subclass: its config, the base's fields
        extra = MAP_STATE_FIELDS if task.config.map_state else []
        if task.config.observe_clamp:
            extra = extra + CLAMP_MARGIN_FIELDS
        return super().extra_state_fields() + list(extra)  # type: ignore[misc]

    def extra_state(self, reading: SensorReading) -> list[np.ndarray]:
        task: Any = self
        out: list[np.ndarray] = super().extra_state(reading)  # type: ignore[misc]
        if task.config.map_state:
            junction_centre, axis_in, axis_out = self.map_frame()
            front = task.front()
            points = np.vstack([task.rear()[None], reading.wheel_positions, front[None]])
            out.append(map_state(junction_centre, axis_in, axis_out, reading.module_quats[-1],
                                 points, front))
        if task.config.observe_clamp:
            out.append(clamp_margins(task.world, reading, task.config.clamp_tolerance))
        return out


class ReachTask(DriveTask[DriveCfgT, GoalT]):
    """A driving task that succeeds when a distance still to go falls to a threshold. Reward
    (eq. 4.2's progress and end terms, eq. 4.1's clamping term): ``progress`` =
    1000·(D_{t−1} − D_t), ``clamp`` = −‖p0 − p2‖⁴, ``end`` = +5000 on success.

    Success: ``thesis`` — the distance reached; ``held`` — reached with a V clamped
    (:attr:`clamp_need`) for ``hold_seconds``. ``info["success_thesis"]``: the thesis's success
    was met at some step."""

    term_names = ("progress", "clamp", "end")
    #: The ``info`` key (and measure) of the distance still to go.
    remaining_key: ClassVar[str]
    #: The V's the ``held`` success needs clamped.
    clamp_need: ClassVar[ClampNeed] = "any"

    @abstractmethod
    def remaining(self) -> float:
        """The distance still to go (m)."""

    def done_within(self) -> float:
        """Success once :meth:`remaining` is at most this (m)."""
        return 0.0

    def on_attach(self) -> None:
        self._previous = self.remaining()
        self.outcome = HeldSuccess()

    def measures(self, reading: SensorReading) -> dict[str, float]:
        return {self.remaining_key: self.remaining(), "success_thesis": False}

    def evaluate(self, reading: SensorReading) -> Evaluation:
        c, w = self.config, self.config.rewards
        d = self.remaining()
        travelled = self.track(reading)
        failure = self.failure()
        reached = not failure and d <= self.done_within()
        ready = reached and c.success_rule == "held" \
            and needs_met(self.clamp_need, *clamped_halves(self._world, reading, c.clamp_tolerance))
        success = self.outcome.update(c, reading.time, reached, ready)
        terms = {"progress": rewards.progress(self._previous, d, w.progress),
                 "clamp": self.clamp_term(reading),
                 "end": rewards.end_reward(success, False, w.end)}
        self._previous = d
        return Evaluation(terms, success or bool(failure), success, False, travelled, failure,
                          {self.remaining_key: d, "success_thesis": self.outcome.thesis})
