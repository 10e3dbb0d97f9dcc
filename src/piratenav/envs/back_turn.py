"""``piratenav/BackTurn-v0``: leave the bend the robot is already in (§6.3, §5.3.1).

Scenario (§5.3.1): a corner in 25% of episodes, otherwise a tee split evenly between longitudinal
and transversal placements; random start direction and 50% wide start pipe (§5.3). The exit is
the bend's turn (a corner's outlet, a transversal tee's run outlet drawn at random, a
longitudinal tee's branch). The robot starts *inside the bend*: bent along the turn's path
(:class:`~piratenav.envs.scenarios.PathStart`) with its front tip ``tip_past_arc`` (drawn
uniformly) past the end of the arc, the back still in the entry pipe, the joints holding that
shape; it is not clamped yet.

Success (terminates), by ``success_rule``: ``held`` (default) — the whole robot out of the bend
(the rear tip ``exit_margin`` past the bend's outlet port) with a V clamped in the exit pipe
(either, :func:`~piratenav.envs.common.clamped_halves`), for ``hold_seconds`` (default 0): the
next option drives on from there; ``thesis`` — the rear tip ``exit_margin`` past the outlet
port. Reward (no formula in the thesis; eq. 4.2's progress and end terms and
eq. 4.1's clamping term): ``progress`` = 1000·(D_{t−1} − D_t) with D the rear tip's distance to
that point along the exit axis, ``clamp`` = −‖p0 − p2‖⁴, ``end`` = +5000 on success.
``forced_clamp`` switches §6.3's forced clamping (the clamp joint velocity-driven) on or off.

Start (``start``): ``path`` (above, §5.3.1), or ``entered``: the state the top level hands the
back half over in. The robot starts in the lead-in (at least
:data:`ENTERED_LEAD_IN` straights), rolled for the turn within ±``roll_noise`` (EnterTurn-v0's
aligned start), and the per-step enter-turn expert
(:class:`~piratenav.envs.expert.EnterTurnExpert`) drives it into the bend until EnterTurn's own
success: the front V clamped in the exit outlet and held. The back-turn episode (its steps,
reward, time limit) begins there. An enter half that fails (rarely: the expert's own misses)
is drawn again from the env's generator, so a seed still gives one episode.

Map state (``map_state``, beyond the thesis, as EnterTurn-v0's): the 25 values of
:data:`~piratenav.envs.common.MAP_STATE_FIELDS` for the bend being left — the junction
centre relative to the front tip, the incoming axis and the exit axis in the front section's
frame, and the rear tip's, wheels' and front tip's coordinates along both axes from the
junction: where each part of the robot is in the turn, as a robot with a map and odometry
knows it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from piratenav.envs.base import Episode, PirateEnv
from piratenav.envs.common import (
    MapStateTask,
    ReachTask,
    bend_spec,
    check_static,
    scenario_bend,
    static_spec,
)
from piratenav.envs.config import DriveActionSpace, DriveConfig, check_span
from piratenav.envs.scenarios import (
    BendKind,
    NetworkSpec,
    PathStart,
    StraightStart,
    bend_configuration,
    junction,
    travel_in,
    turn_path,
    turn_roll,
)
from piratenav.pipes.elements import TeeOrientation
from piratenav.pipes.goals import outlets
from piratenav.pipes.network import PipeNetwork
from piratenav.validation import Probability

#: Straights on the exit outlet: the whole robot (~0.54 m) plus margins fits past the bend.
EXIT_LEAD_OUT = 5

#: ``start="entered"``: at least this many lead-in straights (EnterTurn-v0's least), so the
#: whole robot starts before the bend.
ENTERED_LEAD_IN = 4

#: ``start="entered"``: draws of the enter half before the reset gives up.
ENTERED_TRIES = 10


class BackTurnConfig(DriveConfig):
    """BackTurn options (defaults: §5.3, §5.3.1, §6.3)."""

    action_space: DriveActionSpace = "12"
    #: §5.3.1: 75% tees, 25% corners; tees 50/50 longitudinal/transversal.
    p_tee: Probability = 0.75
    p_transversal: Probability = 0.5
    static: str | None = None
    lead_in: int = Field(default=3, ge=3, le=20)
    #: The front tip starts this far (m) past the end of the turn's arc, drawn from [min, max].
    tip_past_arc: tuple[float, float] = (0.2, 0.3)
    #: Success when the rear tip is this far (m) past the bend's outlet port.
    exit_margin: float = Field(default=0.02, ge=0.0, le=0.3)
    #: Append the map state (module doc) to ``state``.
    map_state: bool = False
    #: Append both V's clamp margins (:data:`~piratenav.envs.common.CLAMP_MARGIN_FIELDS`) to
    #: ``state``: how far each is from counting as clamped, as the task measures it.
    observe_clamp: bool = False
    #: ``path``: bent along the turn (§5.3.1); ``entered``: after the enter-turn expert's
    #: success (module doc).
    start: Literal["path", "entered"] = "path"
    #: ``entered``: the start roll's error about the turn's roll (rad, uniform ±).
    roll_noise: float = Field(default=math.radians(4.0), ge=0.0, le=math.pi / 2)

    @model_validator(mode="after")
    def _check(self) -> BackTurnConfig:
        check_static(self.static)
        check_span("tip_past_arc", self.tip_past_arc, 0.05, 0.4, "m")
        return self


@dataclass(frozen=True)
class ExitGoal:
    """The bend to leave: its outlet port's position and the exit direction."""

    bend: int
    port: int
    point: np.ndarray
    axis: np.ndarray
    #: The bend's junction centre and incoming axis (the map state's frame).
    junction: np.ndarray | None = None
    axis_in: np.ndarray | None = None


def exit_port(network: PipeNetwork, bend: int, rng: np.random.Generator | None = None) -> int:
    """The turning outlet of ``bend``: a corner's, a longitudinal tee's branch, a transversal
    tee's run outlet (random with ``rng``, else the first)."""
    ports = outlets(network, bend)
    axis = travel_in(network, bend)
    turning = [p for p in ports if abs(float(np.dot(network.elements[bend].ports[p].dir, axis)))
               < 0.5]
    if rng is None or len(turning) == 1:
        return turning[0]
    return turning[int(rng.integers(len(turning)))]


class BackTurnTask(MapStateTask, ReachTask[BackTurnConfig, ExitGoal]):
    """Get the whole robot out of the bend (see module doc)."""

    name = "back_turn"
    remaining_key = "distance_to_exit"

    @staticmethod
    def goal_for(network: PipeNetwork, bend: int, port: int | None = None) -> ExitGoal:
        """Leave ``bend`` through outlet ``port`` (default: its turning outlet)."""
        port = exit_port(network, bend) if port is None else port
        p = network.elements[bend].ports[port]
        return ExitGoal(bend, port, p.pos, p.dir, junction(network, bend),
                        travel_in(network, bend))

    def map_frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        g = self.goal
        assert g is not None and g.junction is not None and g.axis_in is not None
        return g.junction, g.axis_in, g.axis

    def remaining(self) -> float:
        g = self.goal
        assert g is not None
        return self.config.exit_margin - float(np.dot(self.rear() - g.point, g.axis))


class BackTurnEnv(PirateEnv[BackTurnConfig]):
    """``piratenav/BackTurn-v0`` (see :mod:`piratenav.envs.back_turn`)."""

    config_type = BackTurnConfig
    task_type = BackTurnTask

    def sample_spec(self, rng: np.random.Generator) -> NetworkSpec:
        c = self.config
        exit_first = bool(rng.random() < 0.5)
        if c.static is not None:
            return static_spec(c, c.static, c.lead_in, (EXIT_LEAD_OUT, EXIT_LEAD_OUT))

        def lead_out(bend: BendKind, tee: TeeOrientation) -> tuple[int, ...]:
            if bend == "tee" and tee == "transversal":
                # both run outlets turn: a long lead-out on the one drawn, one straight on the other
                return (EXIT_LEAD_OUT, 1) if exit_first else (1, EXIT_LEAD_OUT)
            if bend == "tee":
                return (1, EXIT_LEAD_OUT)  # longitudinal: straight on (port 1), branch (port 2)
            return (EXIT_LEAD_OUT, EXIT_LEAD_OUT)

        lead_in = max(c.lead_in, ENTERED_LEAD_IN) if c.start == "entered" else c.lead_in
        return bend_spec(c, rng, lead_in, c.p_tee, c.p_transversal, lead_out)

    def sample_episode(self, network: PipeNetwork, spec: NetworkSpec,
                       rng: np.random.Generator) -> Episode:
        c = self.config
        bend = scenario_bend(network)
        ports = outlets(network, bend)
        if spec.static is None and network.elements[bend].kind == "tee" \
                and network.elements[bend].orientation == "transversal":
            port = ports[0] if spec.lead_out[0] > spec.lead_out[1] else ports[1]
        else:
            port = exit_port(network, bend, rng)
        start: StraightStart | PathStart
        if c.start == "entered":
            error = float(rng.uniform(-c.roll_noise, c.roll_noise))
            start = StraightStart(None, 0.0, turn_roll(network, bend, port) + error)
        else:
            path = turn_path(network, bend, port)
            tip = 0.5 * np.pi * path.radius + float(rng.uniform(*c.tip_past_arc))
            start = PathStart(bend, port, tip, path.radius)
        kind = network.elements[bend].kind
        return Episode(start, self.task.goal_for(network, bend, port),
                       {"bend": bend, "exit_port": port, "bend_kind": kind},
                       bend_configuration(network, bend, port))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        if self.config.start == "path":
            return obs, info
        for _ in range(ENTERED_TRIES):
            if self._enter():
                self.task.attach(self.world, self.sensors, self.episode.goal)
                self._reading = self.sensors.read()
                return self.task.observe(self._reading), self._info(None)
            obs, info = super().reset(options=options)  # the next draw of the same stream
        raise RuntimeError(f"the enter-turn expert failed {ENTERED_TRIES} draws in a row")

    def _enter(self) -> bool:
        """Drive the robot into the bend with the per-step enter-turn expert until EnterTurn's
        success (module doc); whether it got there."""
        from piratenav.envs.enter_turn import EnterTurnConfig, EnterTurnTask
        from piratenav.envs.expert import EnterTurnExpert, task_view

        c, world, sensors = self.config, self.world, self.sensors
        config = EnterTurnConfig(action_space="12-signed", forced_clamp=False,
                                 start_roll="aligned", clamp_tolerance=c.clamp_tolerance,
                                 control_dt=c.control_dt)
        task = EnterTurnTask(config)
        goal = self.episode.goal
        task.attach(world, sensors, task.goal_for(world.network, goal.bend, port=goal.port))
        expert = EnterTurnExpert(task_view(task, task.goal))
        expert.reset()
        for _ in range(config.max_steps):
            task.apply(expert.action())
            world.step(n=config.substeps)
            ev = task.evaluate(sensors.read())
            if ev.success:
                return True
            if ev.terminated:
                return False
        return False
