"""What several tasks share: drawing §5.3's scenario networks, the bend an episode is about, the
static-preset check, and the driving task that ends at a distance to go (ClampDrive, BackTurn)."""

from __future__ import annotations

from abc import abstractmethod
from typing import Callable, ClassVar

import numpy as np

from piratenav.envs import rewards
from piratenav.envs.base import DriveCfgT, DriveTask, Evaluation, GoalT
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
from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.elements import TeeOrientation
from piratenav.sim.sensors import SensorReading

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


class ReachTask(DriveTask[DriveCfgT, GoalT]):
    """A driving task that succeeds when a distance still to go falls to a threshold. Reward
    (eq. 4.2's progress and end terms, eq. 4.1's clamping term): ``progress`` =
    1000·(D_{t−1} − D_t), ``clamp`` = −‖p0 − p2‖⁴, ``end`` = +5000 on success."""

    term_names = ("progress", "clamp", "end")
    #: The ``info`` key (and measure) of the distance still to go.
    remaining_key: ClassVar[str]

    @abstractmethod
    def remaining(self) -> float:
        """The distance still to go (m)."""

    def done_within(self) -> float:
        """Success once :meth:`remaining` is at most this (m)."""
        return 0.0

    def on_attach(self) -> None:
        self._previous = self.remaining()

    def measures(self, reading: SensorReading) -> dict[str, float]:
        return {self.remaining_key: self.remaining()}

    def evaluate(self, reading: SensorReading) -> Evaluation:
        w = self.config.rewards
        d = self.remaining()
        travelled = self.track(reading)
        failure = self.failure()
        success = not failure and d <= self.done_within()
        terms = {"progress": rewards.progress(self._previous, d, w.progress),
                 "clamp": self.clamp_term(reading),
                 "end": rewards.end_reward(success, False, w.end)}
        self._previous = d
        return Evaluation(terms, success or bool(failure), success, False, travelled, failure,
                          {self.remaining_key: d})
