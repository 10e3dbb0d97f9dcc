"""``piratenav/ClampDrive-v0``: drive clamped through a straight segment (§6.4, §5.3.2).

Scenario: a straight segment of ``segment_length`` elements (drawn uniformly), with a reducer in
its middle in ``p_reducer`` = 20% of episodes (§5.3.2), the 1.2× wide start pipe in 50% and a
random start direction (§5.3); a corner or tee at its end with the generator's default odds (the
camera sees the next bend coming). The robot starts clamped at the start port at a uniformly
random roll.

Success (terminates), by ``success_rule``: ``held`` (default) — the front tip at the end of the
segment (within ``end_margin``) with a V still clamped (either,
:func:`~piratenav.envs.common.clamped_halves`), for ``hold_seconds`` (default 0: a clamp is a
state that lasts): the next option starts from a clamped robot; ``thesis`` — the front tip
reaches the end of the segment (within ``end_margin``).
Reward (the thesis gives no formula for this agent; eq. 4.2's progress and end terms and eq. 4.1's
clamping term): ``progress`` = 1000·(D_{t−1} − D_t) with D the front tip's distance to the
segment's end along the axis, ``clamp`` = −‖p0 − p2‖⁴, ``end`` = +5000 on success.
``info["distance"]``: metres the front tip travelled along the pipe (§6.4's distance plot).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field, model_validator

from piratenav.envs.base import Episode, PirateEnv
from piratenav.envs.common import ReachTask, draw_start_pipe
from piratenav.envs.config import DriveActionSpace, DriveConfig, check_span
from piratenav.envs.scenarios import NetworkSpec, StraightStart, draw_bend, end_of_straights
from piratenav.pipes.network import PipeNetwork
from piratenav.validation import Probability


class ClampDriveConfig(DriveConfig):
    """ClampDrive options (defaults: §5.3, §5.3.2)."""

    action_space: DriveActionSpace = "12"
    max_episode_seconds: float = Field(default=30.0, gt=0.0, le=3600.0)
    #: Straights in the segment, drawn uniformly from [min, max] (the robot occupies ~4).
    segment_length: tuple[int, int] = (8, 12)
    #: §5.3.2: share of episodes whose segment has a reducer in its middle.
    p_reducer: Probability = 0.2
    #: A bend after the segment, with the generator's default odds (§5.3.2).
    bend_after: bool = True
    p_tee: Probability = 0.5
    p_transversal: Probability = 0.5
    #: Success when the front tip is this close to the segment's end (m).
    end_margin: float = Field(default=0.02, ge=0.0, le=0.5)

    @model_validator(mode="after")
    def _check(self) -> ClampDriveConfig:
        check_span("segment_length", self.segment_length, 6, 40, "straights")
        return self


@dataclass(frozen=True)
class SegmentGoal:
    """The end of a straight segment: the point and the travel direction there."""

    end: np.ndarray
    axis: np.ndarray


class ClampDriveTask(ReachTask[ClampDriveConfig, SegmentGoal]):
    """Drive to the end of the straight segment (see module doc)."""

    name = "clamp_drive"
    remaining_key = "distance_to_end"

    @staticmethod
    def goal_for(network: PipeNetwork, element: int | None = None,
                 heading: np.ndarray | None = None) -> SegmentGoal:
        """The end of the segment of straights through ``element`` (default: the start element)
        in the direction ``heading`` (default: into the network)."""
        if element is None:
            element, port = network.start
        else:
            e = network.elements[element]
            h = -network.start_port.dir if heading is None else np.asarray(heading, float)
            port = 0 if float(np.dot(e.ports[1].dir, h)) >= 0.0 else 1
        end = network.port(end_of_straights(network, (element, port)))
        return SegmentGoal(end.pos, end.dir)

    def remaining(self) -> float:
        assert self.goal is not None
        return float(np.dot(self.goal.end - self.front(), self.goal.axis))

    def done_within(self) -> float:
        return self.config.end_margin


class ClampDriveEnv(PirateEnv[ClampDriveConfig]):
    """``piratenav/ClampDrive-v0`` (see :mod:`piratenav.envs.clamp_drive`)."""

    config_type = ClampDriveConfig
    task_type = ClampDriveTask

    def sample_spec(self, rng: np.random.Generator) -> NetworkSpec:
        c = self.config
        direction, wide = draw_start_pipe(c, rng)
        length = int(rng.integers(c.segment_length[0], c.segment_length[1] + 1))
        reducer = bool(rng.random() < c.p_reducer)
        bend, rotation, tee = draw_bend(rng, c.p_tee, c.p_transversal)
        return NetworkSpec(direction, wide, length, bend if c.bend_after else "none", rotation, tee,
                           (1, 1), reducer, c.nominal_diameter, c.element_length)

    def sample_episode(self, network: PipeNetwork, spec: NetworkSpec,
                       rng: np.random.Generator) -> Episode:
        roll = float(rng.uniform(-np.pi, np.pi))
        return Episode(StraightStart(None, 0.0, roll), ClampDriveTask.goal_for(network),
                       {"segment": spec.lead_in})
