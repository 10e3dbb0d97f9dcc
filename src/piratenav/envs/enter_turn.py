"""``piratenav/EnterTurn-v0``: steer into the chosen outlet of a corner or tee (§4.3, §5.3.3).

Scenario (§5.3.3): ``lead_in`` straights, then a tee in ``p_tee`` = 75% of episodes (transversal
by default, §6.6.1; ``tee_orientation`` selects longitudinal or a 50/50 mix) or a corner, in a
random quarter-turn rotation, after a start pipe that is wide in 50% and points horizontally, up
or down (§5.3). The target outlet is drawn uniformly among the bend's outlets (§4.3); the target
*position* lies ``target_distance`` from the junction along that outlet (the centre of its first
straight by default).

Subgoal variants (``goal``, §4.3.3), in ``obs["goal"]``:

* ``none`` — no goal key; reaching any outlet's target counts as success (no wrong target);
* ``binary`` — −π/2 for left, +π/2 for right (:data:`~piratenav.pipes.goals.BINARY_OBSERVATION`);
* ``binary-index`` — 1 for left, 2 for right (the variant of §6.6.4's Table 6.5);
* ``directional`` — the Table 4.1 Euler vector of the target outlet's direction;
* ``position`` — target position minus the front tip's position, world frame (m).

Reward (eq. 4.2): ``progress`` = 1000·(D_{t−1} − D_t), D the front tip's distance to the target;
``spread`` = 10·(σR + σG + σB) of the image in [0, 1]; ``end`` = +5000 on reaching the target,
−5000 on reaching another outlet's target (``wrong_target``). Both end the episode. The front
tip *reaches* a target when it is inside the outlet pipe within ``target_tolerance`` of the
target's cross-section (the head may ride on the wall, 5 cm off the axis in a wide pipe).

Success, by ``success_rule``: ``held`` (default) — the front V (wheels 3–5) inside the target
outlet past the bend and clamped (:func:`~piratenav.envs.common.clamped_halves`), for
``hold_seconds`` (default 0): the robot is in the chosen outlet, holds there and can drive on;
``thesis`` — the front tip reaches the target. Under both a wrong target is the thesis's (the
front tip reaches another outlet's target) and ends the episode.

Map state (``map_state``, beyond the thesis): what a robot that carries a map of the network and
knows its pose (odometry) can say of the bend ahead, appended to ``state``
(:data:`MAP_STATE_FIELDS`): the junction centre relative to the front tip, the incoming pipe's
axis and the target outlet's axis, all three in the front section's frame, and, for the rear
tip, the six wheels and the front tip, their coordinates along the incoming axis and along the
target's axis measured from the junction — where each part of the robot is in the turn. The
thesis's observation (camera, joints, goal) leaves that to the image.

Start roll (``start_roll``): ``random`` by default (uniform, as in the thesis: the policy must
roll as well as turn); ``aligned`` starts at the roll the turn asks for, give or take
``roll_noise`` — the hand-over from the top level's rotate option, which rolls the robot before
every turn (§4.1), so the policy learns the turn alone.

Curriculum (§4.3.4, ``curriculum``; all on the static horizontal tee unless ``static`` says
otherwise): ``facing`` — the robot starts inside the tee, bent into the goal outlet (front tip
just past the turn's arc, apex wheels on the inner wall); ``between`` — straight, front tip 3 cm
before the junction, its bending plane across the tee's run (rolled ±90° from the goal), so it
must pick left or right; ``far`` — ``between`` with the target at ``far_target_distance``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from piratenav.envs import rewards
from piratenav.envs.base import DriveTask, Episode, Evaluation, PirateEnv, StateField
from piratenav.envs.common import (
    MAP_STATE_FIELDS,  # noqa: F401  (re-exported: the map state's fields, documented here)
    HeldSuccess,
    MapStateTask,
    map_state,  # noqa: F401
    section_frame,  # noqa: F401
    bend_spec,
    check_static,
    clamped_halves,
    scenario_bend,
    static_spec,
)
from piratenav.envs.config import DriveConfig
from piratenav.envs.scenarios import (
    NetworkSpec,
    PathStart,
    StraightStart,
    bend_configuration,
    binary_label,
    direction_of,
    junction,
    lead_out_for,
    straight_before,
    travel_in,
    turn_path,
    turn_roll,
)
from piratenav.errors import InputError
from piratenav.pipes.goals import (
    BINARY_OBSERVATION,
    BINARY_OBSERVATION_INDEX,
    DIRECTION_EULER,
    DIRECTION_LABELS,
    Goal,
    outlets,
    resolve_goal,
)
from piratenav.pipes.network import PipeNetwork
from piratenav.robot.model import RobotConfig, posture_frame, station_offsets
from piratenav.sim.sensors import SensorReading
from piratenav.validation import Probability

GoalVariant = Literal["none", "binary", "binary-index", "directional", "position"]
Curriculum = Literal["none", "facing", "between", "far"]
#: Bound of the position goal's components (m); values are clipped.
POSITION_BOUND = 2.0
#: The ``between`` start: the front tip this far (m) before the junction.
BETWEEN_GAP = 0.03
#: The ``facing`` start: the front tip this far (m) past the end of the turn's arc.
FACING_PAST_ARC = 0.03

GOAL_FIELDS: dict[str, StateField] = {
    "binary": StateField("goal_binary", 1, -math.pi / 2, math.pi / 2, "rad",
                         "−π/2 left, +π/2 right (§4.3.3)"),
    "binary-index": StateField("goal_binary_index", 1, 1.0, 2.0, "1", "1 left, 2 right"),
    "directional": StateField("goal_direction", 3, -math.pi, math.pi, "rad",
                              "Table 4.1 Euler vector of the target outlet's direction"),
    "position": StateField("goal_position", 3, -POSITION_BOUND, POSITION_BOUND, "m",
                           "target position − front tip position, world frame"),
}


class EnterTurnConfig(DriveConfig):
    """EnterTurn options (defaults: §4.3, §5.3, §5.3.3)."""

    goal: GoalVariant = "binary"
    #: §5.3.3: ~75% of episodes have a tee, the rest a corner.
    p_tee: Probability = 0.75
    #: §5.3.3/§6.6.1: transversal tees in later experiments; longitudinal selectable.
    tee_orientation: Literal["transversal", "longitudinal", "random"] = "transversal"
    curriculum: Curriculum = "none"
    #: The start roll of curriculum ``none``: ``random`` (uniform, the thesis's task: rolling is
    #: part of it) or ``aligned`` — the roll the turn asks for (the apex wheels towards the
    #: target outlet, :func:`~piratenav.envs.scenarios.turn_roll`) within ±``roll_noise``: what
    #: the top level's rotate option hands the turn over with (§4.1).
    start_roll: Literal["random", "aligned"] = "random"
    #: The ``aligned`` start's roll error bound (rad), drawn uniformly: inside the rotate
    #: option's 5° tolerance (§4.2), so a turn never starts with a roll move of its own.
    roll_noise: float = Field(default=math.radians(4.0), ge=0.0, le=math.pi / 2)
    #: Append the map state (module doc, :data:`MAP_STATE_FIELDS`) to ``state``.
    map_state: bool = False
    #: Append both V's clamp margins (:data:`~piratenav.envs.common.CLAMP_MARGIN_FIELDS`) to
    #: ``state``: how far each is from counting as clamped, as the task measures it.
    observe_clamp: bool = False
    #: A static configuration of fig. 5.4 (a preset name) instead of random networks (§5.3.3).
    static: str | None = None
    lead_in: int = Field(default=4, ge=4, le=20)
    #: Target position: this far (m) from the junction along the target outlet.
    target_distance: float = Field(default=0.225, ge=0.1, le=1.5)
    #: The ``far`` curriculum step's target distance (m).
    far_target_distance: float = Field(default=0.45, ge=0.1, le=1.5)
    #: The front tip reaches a target within this distance (m) of it along the outlet's axis,
    #: anywhere across the pipe.
    target_tolerance: float = Field(default=0.05, gt=0.0, le=0.2)

    @model_validator(mode="after")
    def _check(self) -> EnterTurnConfig:
        check_static(self.static)
        return self

    @property
    def scenario_static(self) -> str | None:
        """The static preset in use: ``static``, or the horizontal tee for a curriculum step."""
        if self.static is None and self.curriculum != "none":
            return "tee-horizontal"
        return self.static

    @property
    def effective_target_distance(self) -> float:
        return self.far_target_distance if self.curriculum == "far" else self.target_distance


@dataclass(frozen=True)
class TurnGoal:
    """The goal at a bend: target outlet, target point, the other outlets' points (wrong
    targets) and the target's binary and Table 4.1 encodings. ``axes``: the outlet direction of
    the target and of each other point; ``radius``: the outlets' inner radius; ``mouths``: the
    bend's port of the target and of each other outlet, where its outlet pipe begins."""

    bend: int
    port: int
    target: np.ndarray
    others: tuple[np.ndarray, ...]
    binary: str
    direction: int
    any_outlet: bool = False
    axes: tuple[np.ndarray, ...] = ()
    radius: float = 0.05
    mouths: tuple[np.ndarray, ...] = ()
    junction: np.ndarray | None = None
    axis_in: np.ndarray | None = None

    def inside(self, points: np.ndarray) -> tuple[bool, bool]:
        """(right, wrong): every one of ``points`` lies in the target's outlet pipe past the
        bend (right) or in another outlet's (wrong)."""
        hits = []
        for mouth, axis in zip(self.mouths, self.axes):
            r = np.asarray(points) - mouth
            along = r @ axis
            lateral = np.linalg.norm(r - along[:, None] * axis, axis=1)
            hits.append(bool(np.all(along >= 0.0) and np.all(lateral <= self.radius)))
        if self.any_outlet:
            return any(hits), False
        return hits[0], any(hits[1:])

    def reached(self, point: np.ndarray, tolerance: float) -> tuple[bool, bool]:
        """(right, wrong): ``point`` lies in the pipe within ``tolerance`` along the outlet
        axis of the target (right) or of another outlet's point (wrong)."""
        hits = []
        for centre, axis in zip((self.target,) + self.others, self.axes):
            r = point - centre
            along = float(np.dot(r, axis))
            lateral = float(np.linalg.norm(r - along * axis))
            hits.append(abs(along) <= tolerance and lateral <= self.radius)
        if self.any_outlet:
            return any(hits), False
        return hits[0], any(hits[1:])


def turn_goal(network: PipeNetwork, bend: int, goal: Goal | None = None, port: int | None = None,
              distance: float = 0.225, any_outlet: bool = False) -> TurnGoal:
    """The :class:`TurnGoal` at corner/tee ``bend`` for ``goal`` (left/right or a Table 4.1
    value, resolved by :func:`~piratenav.pipes.goals.resolve_goal`) or outlet ``port``."""
    if goal is not None:
        port = resolve_goal(network, bend, goal)[1]
    ports = outlets(network, bend)
    if port is None or port not in ports:
        raise InputError("port", f"must be an outlet of element {bend} ({ports}), got {port!r}")
    e = network.elements[bend]
    j = junction(network, bend)
    points = {p: j + distance * e.ports[p].dir for p in ports}
    order = [port] + [p for p in ports if p != port]
    return TurnGoal(bend, port, points[port], tuple(points[p] for p in order[1:]),
                    binary_label(network, bend, port), direction_of(e.ports[port].dir), any_outlet,
                    tuple(e.ports[p].dir for p in order),
                    min(e.ports[p].diameter for p in ports) / 2.0,
                    tuple(e.ports[p].pos for p in order), j, travel_in(network, bend))


class EnterTurnTask(MapStateTask, DriveTask[EnterTurnConfig, TurnGoal]):
    """Reach the target past a bend (see module doc)."""

    name = "enter_turn"
    term_names = ("progress", "spread", "end")

    def goal_for(self, network: PipeNetwork, bend: int, goal: Goal | None = None,
                 port: int | None = None) -> TurnGoal:
        """The goal for this task's config (target distance, ``goal="none"``)."""
        c = self.config
        return turn_goal(network, bend, goal, port, c.effective_target_distance,
                         any_outlet=c.goal == "none")

    def map_frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        g = self.goal
        assert g is not None and g.junction is not None and g.axis_in is not None
        return g.junction, g.axis_in, g.axes[0]

    def goal_fields(self) -> list[StateField]:
        v = self.config.goal
        return [] if v == "none" else [GOAL_FIELDS[v]]

    def goal_observation(self, reading: SensorReading) -> np.ndarray:
        g = self.goal
        assert g is not None
        v = self.config.goal
        if v == "binary":
            return np.array([BINARY_OBSERVATION[g.binary]])
        if v == "binary-index":
            return np.array([BINARY_OBSERVATION_INDEX[g.binary]])
        if v == "directional":
            return np.array(DIRECTION_EULER[g.direction])
        return g.target - self.front()

    def _distances(self) -> tuple[float, list[float]]:
        g = self.goal
        assert g is not None
        p = self.front()
        right = float(np.linalg.norm(p - g.target))
        wrong = [float(np.linalg.norm(p - o)) for o in g.others]
        if g.any_outlet:
            return min([right] + wrong), []
        return right, wrong

    def on_attach(self) -> None:
        self._previous = self._distances()[0]
        self.outcome = HeldSuccess()

    def measures(self, reading: SensorReading) -> dict[str, float]:
        return {"distance_to_target": self._distances()[0], "success_thesis": False}

    def in_outlet(self, reading: SensorReading) -> bool:
        """The ``held`` state: the front V inside the target's outlet past the bend, clamped."""
        c, g = self.config, self.goal
        assert g is not None
        return g.inside(reading.wheel_positions[3:6])[0] \
            and clamped_halves(self._world, reading, c.clamp_tolerance)[1]

    def evaluate(self, reading: SensorReading) -> Evaluation:
        c, w = self.config, self.config.rewards
        d, _ = self._distances()
        travelled = self.track(reading)
        failure = self.failure()
        assert self.goal is not None
        right, other = self.goal.reached(self.front(), c.target_tolerance)
        wrong = not failure and other and not right
        ready = not failure and not wrong and c.success_rule == "held" and self.in_outlet(reading)
        success = self.outcome.update(c, reading.time, not failure and right, ready)
        assert reading.image is not None
        terms = {"progress": rewards.progress(self._previous, d, w.progress),
                 "spread": rewards.image_spread(reading.image, w.spread),
                 "end": rewards.end_reward(success, wrong, w.end)}
        self._previous = d
        return Evaluation(terms, success or wrong or bool(failure), success, wrong, travelled,
                          failure, {"distance_to_target": d, "success_thesis": self.outcome.thesis})


def tip_ahead_of_roll(robot: RobotConfig, diameter: float) -> float:
    """How far (m) the front tip lies ahead of the roll joint in the clamp fit."""
    _, pitch, joints = posture_frame(robot, diameter, "fit")
    st = station_offsets(robot, pitch, joints)
    return float(st[7, 0] - st[3, 0])


class EnterTurnEnv(PirateEnv[EnterTurnConfig]):
    """``piratenav/EnterTurn-v0`` (see :mod:`piratenav.envs.enter_turn`)."""

    config_type = EnterTurnConfig
    task_type = EnterTurnTask
    task: EnterTurnTask

    def sample_spec(self, rng: np.random.Generator) -> NetworkSpec:
        c = self.config
        n = lead_out_for(c.effective_target_distance, c.element_length)
        static = c.scenario_static
        if static is not None:
            return static_spec(c, static, c.lead_in, (n, n))
        p_trans = {"transversal": 1.0, "longitudinal": 0.0, "random": 0.5}[c.tee_orientation]
        return bend_spec(c, rng, c.lead_in, c.p_tee, p_trans, (n, n))

    def sample_episode(self, network: PipeNetwork, spec: NetworkSpec,
                       rng: np.random.Generator) -> Episode:
        c = self.config
        bend = scenario_bend(network)
        ports = outlets(network, bend)
        port = ports[int(rng.integers(len(ports)))]
        goal = self.task.goal_for(network, bend, port=port)
        roll = float(rng.uniform(-np.pi, np.pi))
        side = 1.0 if rng.random() < 0.5 else -1.0
        start: StraightStart | PathStart
        if c.curriculum == "facing":
            path = turn_path(network, bend, port)
            start = PathStart(bend, port, 0.5 * np.pi * path.radius + FACING_PAST_ARC, path.radius)
        elif c.curriculum in ("between", "far"):
            before = straight_before(network, bend)
            e = network.elements[before]
            diameter = min(p.diameter for p in e.ports)
            along = float(np.dot(junction(network, bend) - e.ports[0].pos,
                                 travel_in(network, bend)))
            s = along - BETWEEN_GAP - tip_ahead_of_roll(self.world_robot, diameter)
            start = StraightStart(before, s, turn_roll(network, bend, port) + side * np.pi / 2)
        elif c.start_roll == "aligned":
            error = float(rng.uniform(-c.roll_noise, c.roll_noise))
            start = StraightStart(None, 0.0, turn_roll(network, bend, port) + error)
        else:
            start = StraightStart(None, 0.0, roll)
        kind = network.elements[bend].kind
        return Episode(start, goal, {"bend": bend, "target_port": port, "bend_kind": kind,
                                     "goal_binary": goal.binary, "goal_direction": goal.direction},
                       self.configuration(network, goal))

    def configuration(self, network: PipeNetwork, goal: TurnGoal) -> dict[str, str]:
        """The bend and its target outlet (:func:`bend_configuration`) and the goal as the
        policy sees it: ``left``/``right`` (binary goals) or the Table 4.1 direction's name
        (``+z``, directional); none for the ``none`` and ``position`` goals."""
        out = bend_configuration(network, goal.bend, goal.port)
        if self.config.goal in ("binary", "binary-index"):
            out["goal"] = goal.binary
        elif self.config.goal == "directional":
            out["goal"] = DIRECTION_LABELS[goal.direction]
        return out

    @property
    def world_robot(self) -> RobotConfig:
        return self.world.robot if self._slot is not None else RobotConfig()
