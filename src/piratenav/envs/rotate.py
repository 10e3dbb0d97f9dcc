"""``piratenav/Rotate-v0``: roll the robot to a setpoint inside the pipe (§4.2, §6.5).

Scenario: ``lead_in`` straights and a corner or tee ahead (§5.3's start pipe: random direction,
50% wide). The roll goal θ_g (§4.2) is, with ``goal_mode="bend"``, the orientation of the bend's
(randomly drawn) turning outlet relative to the pipe — the roll that puts the bending plane in the
turn's plane with the apex wheels on the inner wall; with ``"uniform"`` a uniform angle. The robot
starts clamped 0.4 m into the lead-in (roll joint), rolled 2·tolerance … π away from the goal
(either way).

Observation: ``state`` adds θ (front roll, the §4.2 "relative rotation on the Z axis of the front
of the robot with respect to the pipe"), the back half's roll and the clamping distances, and
on request the joints' angular velocities (``observe_joint_velocities``) and both halves' wrapped
roll errors (``observe_roll_errors``); ``goal`` is θ_g. Reward (eq. 4.1): ``clamp`` =
−‖p0 − p2‖⁴, ``angle`` = −4·|θ − θ_g|.
Success (terminates), by ``success_rule``: ``held`` (default) — the roll within ``tolerance_deg``
with both V's clamped (:func:`~piratenav.envs.common.clamped_halves`), without a break for
``hold_seconds`` (0.5 s): the clamped, rolled robot the next option starts from; ``thesis`` —
|θ − θ_g| < ``tolerance_deg`` (5°, §4.2) at one step. The roll is the front's, as in the thesis,
or both halves' with ``success_halves="both"``. Actions (§4.2): ``6`` joint setpoints, or ``5+1``:
``bend_1`` velocity-driven (forced clamping, §6.5) and five setpoints, wheels held at 0; or
``6+2+2``, which can express the scripted operator's swaps: six setpoints, a mode switch per apex
(forced clamp or servo) and a wheels-free action per half (free or braked); or
``6+2+2-relative``, the same with setpoints relative to the joint angles, or ``6+2+2-mixed``,
relative but for the two apexes (absolute, so a clamp presses by the servo's error); see
:mod:`piratenav.envs.actions`. Or ``moves``: nine scores, one per move of §4.2's swap
(:data:`~piratenav.envs.rotate_expert.MOVES`: centre, each half's release, turn and clamp,
uncentre, hold); the move with the largest score acts for the step, its ``6+2+2-mixed``
setpoints and switches computed from the pose (the per-step expert's primitives,
:meth:`~piratenav.envs.rotate_expert.RotateExpert.move_action`), so a policy learns when to do
which move and the primitives how.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from gymnasium import spaces
from pydantic import Field, model_validator

from piratenav.envs import rewards
from piratenav.envs.actions import ActionMap, rotate_action_map
from piratenav.envs.base import Episode, Evaluation, PirateEnv, StateField, Task
from piratenav.envs.config import EnvConfig
from piratenav.envs.rotate_expert import EXPERT_SPACES, MOVES, RotateExpert
from piratenav.envs.back_turn import exit_port
from piratenav.envs.common import HeldSuccess, bend_spec, clamped_halves, scenario_bend
from piratenav.envs.scenarios import NetworkSpec, StraightStart, bend_configuration, turn_roll
from piratenav.pipes.network import PipeNetwork
from piratenav.pipes.route import roll_angle
from piratenav.robot import names as N
from piratenav.sim.sensors import SensorReading
from piratenav.validation import Probability


#: Bound of the joint-velocity observation (rad/s); values are clipped.
JOINT_SPEED_BOUND = 10.0

#: The map a ``moves`` action's primitive writes its setpoints through: relative bends and
#: roll, absolute apexes (a clamp presses by the servo's error to an overbent apex).
MOVES_EXECUTE_IN = "6+2+2-mixed"

#: The start: the roll joint at this arclength (m) of element 2 (0.4 m from the start port).
START_S = 0.1


class RotateConfig(EnvConfig):
    """Rotate options (defaults: §4.2, §5.3, §6.5)."""

    action_space: Literal["6", "5+1", "6+2+2", "6+2+2-relative", "6+2+2-mixed",
                          "moves"] = "5+1"
    max_episode_seconds: float = Field(default=20.0, gt=0.0, le=3600.0)
    #: ``held``: the roll must stay within the tolerance, both V's clamped, this long (s).
    hold_seconds: float = Field(default=0.5, ge=0.0, le=10.0)
    goal_mode: Literal["bend", "uniform"] = "bend"
    #: §4.2: the subgoal is reached within 5°.
    tolerance_deg: float = Field(default=5.0, gt=0.0, le=90.0)
    success_halves: Literal["front", "both"] = "front"
    p_tee: Probability = 0.5
    p_transversal: Probability = 0.5
    lead_in: int = Field(default=5, ge=5, le=20)
    #: Add the six joints' angular velocities (encoder rates) to the state: whether a clamping
    #: V has settled, which the joint angles alone do not show.
    observe_joint_velocities: bool = False
    #: Add both halves' roll errors θ − θ_g (wrapped to (−π, π]) to the state, so a policy
    #: need not compute the wrapped difference of two angles.
    observe_roll_errors: bool = False
    #: Add what the swap's moves are decided on (``RotateExpert.move_state``): both halves'
    #: roll-joint turn still to go, both V's openings and the centredness — functions of the
    #: pose and the goal that a robot with joint encoders and a roll estimate computes.
    observe_move_state: bool = False

    @property
    def tolerance(self) -> float:
        return math.radians(self.tolerance_deg)

    @model_validator(mode="after")
    def _check(self) -> RotateConfig:
        if self.observe_move_state and self.action_space not in EXPERT_SPACES:
            raise ValueError(f"observe_move_state needs an action_space of the swap's moves "
                             f"({', '.join(EXPERT_SPACES)}), not {self.action_space!r}")
        return self


@dataclass(frozen=True)
class RollGoal:
    """The roll setpoint θ_g (rad, relative to the pipe's reference perpendicular, §4.2)."""

    roll: float


class RotateTask(Task[RotateConfig, RollGoal]):
    """Roll to θ_g (see module doc)."""

    name = "rotate"
    term_names = ("clamp", "angle")
    #: ``moves``: the primitives the chosen move acts through; ``observe_move_state``: what
    #: the move state is read from (both made on attach).
    _mover: RotateExpert | None = None
    _probe: RotateExpert | None = None

    def make_action_map(self) -> ActionMap:
        """The map that writes ``ctrl``; ``moves`` acts through ``6+2+2-mixed``."""
        variant = self.config.action_space
        return rotate_action_map(MOVES_EXECUTE_IN if variant == "moves" else variant)

    def make_action_space(self) -> spaces.Box:
        """``moves``: one score per move of :data:`~piratenav.envs.rotate_expert.MOVES`."""
        if self.config.action_space == "moves":
            return spaces.Box(-1.0, 1.0, shape=(len(MOVES),), dtype=np.float32)
        return self.action_map.space()

    def on_attach(self) -> None:
        self.outcome = HeldSuccess()
        self._mover = RotateExpert(self) if self.config.action_space == "moves" else None
        self._probe = (self._mover or RotateExpert(self)) if self.config.observe_move_state \
            else None

    def apply(self, action: np.ndarray) -> None:
        """``moves``: the move with the largest score acts, its setpoints and switches from the
        pose now (:meth:`~piratenav.envs.rotate_expert.RotateExpert.move_action`); the other
        spaces write the action itself."""
        if self._mover is None:
            super().apply(action)
            return
        a = np.asarray(action, dtype=np.float32).reshape(self.action_space.shape)
        a = np.clip(np.nan_to_num(a, nan=0.0), -1.0, 1.0)
        move = self._mover.move_action(MOVES[int(np.argmax(a))])
        self._world.data.ctrl[:] = self.action_map.ctrl(move, self._world, self.wheel_hold)
        self.previous_action = a

    def extra_state_fields(self) -> list[StateField]:
        fields = [
            StateField("roll", 1, -math.pi, math.pi, "rad",
                       "θ: roll of the front (camera up) about the pipe axis (§4.2)"),
            StateField("roll_back", 1, -math.pi, math.pi, "rad",
                       "roll of the back half (section 2's bending-plane normal)"),
            StateField("clamp_distances", 2, 0.0, 0.5, "m",
                       "§4.2 clamping distances ‖p0 − p2‖ (back) and ‖p3 − p5‖ (front)"),
        ]
        if self.config.observe_joint_velocities:
            fields.append(StateField("joint_velocities", 6, -JOINT_SPEED_BOUND, JOINT_SPEED_BOUND,
                                     "rad/s", "angular velocities of the six joints"))
        if self.config.observe_roll_errors:
            fields.append(StateField("roll_errors", 2, -math.pi, math.pi, "rad",
                                     "θ − θ_g of the front and of the back half, wrapped"))
        if self.config.observe_move_state:
            fields += [
                StateField("swap_turns", 2, -math.pi, math.pi, "rad",
                           "roll-joint turn still to go of the front's and the back's swap"),
                StateField("openings", 2, 0.0, 1.0, "1",
                           "back and front V opening: 0 clamped at the centred fit, 1 hovering"),
                StateField("centredness", 1, 0.0, 1.0, "1",
                           "0 in the standard clamp, 1 centred (roll axis on the pipe's)")]
        return fields

    def goal_fields(self) -> list[StateField]:
        return [StateField("goal_roll", 1, -math.pi, math.pi, "rad", "θ_g, the roll setpoint")]

    @staticmethod
    def goal_for(roll: float) -> RollGoal:
        return RollGoal(rewards.wrap_angle(roll))

    def back_roll(self, reading: SensorReading) -> float:
        w = self._world
        z = w.data.xmat[w.bodies[N.SECTIONS[2]]].reshape(3, 3)[:, 2]
        return roll_angle(reading.front.axis, z)

    def extra_state(self, reading: SensorReading) -> list[np.ndarray]:
        back = self.back_roll(reading)
        out = [np.array([reading.front.roll, back, reading.clamp_back, reading.clamp_front])]
        if self.config.observe_joint_velocities:
            w = self._world
            out.append(w.data.qvel[w.joint_dof].copy())
        if self.config.observe_roll_errors:
            assert self.goal is not None
            g = self.goal.roll
            out.append(np.array([rewards.wrap_angle(reading.front.roll - g),
                                 rewards.wrap_angle(back - g)]))
        if self._probe is not None:
            out.append(self._probe.move_state())
        return out

    def goal_observation(self, reading: SensorReading) -> np.ndarray:
        assert self.goal is not None
        return np.array([self.goal.roll])

    def errors(self, reading: SensorReading) -> tuple[float, float]:
        assert self.goal is not None
        g = self.goal.roll
        return (abs(rewards.wrap_angle(reading.front.roll - g)),
                abs(rewards.wrap_angle(self.back_roll(reading) - g)))

    def measures(self, reading: SensorReading) -> dict[str, float]:
        front, back = self.errors(reading)
        return {"roll_error": front, "roll_error_back": back, "success_thesis": False}

    def evaluate(self, reading: SensorReading) -> Evaluation:
        c, w = self.config, self.config.rewards
        assert self.goal is not None
        front, back = self.errors(reading)
        travelled = self.track(reading)
        failure = self.failure()
        reached = not failure and front < c.tolerance \
            and (c.success_halves == "front" or back < c.tolerance)
        ready = reached and c.success_rule == "held" \
            and all(clamped_halves(self._world, reading, c.clamp_tolerance))
        success = self.outcome.update(c, reading.time, reached, ready)
        terms = {"clamp": rewards.clamping(reading.wheel_positions[0], reading.wheel_positions[2],
                                           w.clamp),
                 "angle": rewards.roll_error(reading.front.roll, self.goal.roll, w.angle)}
        return Evaluation(terms, success or bool(failure), success, False, travelled, failure,
                          {"roll_error": front, "roll_error_back": back,
                           "success_thesis": self.outcome.thesis})


class RotateEnv(PirateEnv[RotateConfig]):
    """``piratenav/Rotate-v0`` (see :mod:`piratenav.envs.rotate`)."""

    config_type = RotateConfig
    task_type = RotateTask

    def sample_spec(self, rng: np.random.Generator) -> NetworkSpec:
        c = self.config
        return bend_spec(c, rng, c.lead_in, c.p_tee, c.p_transversal)

    def sample_episode(self, network: PipeNetwork, spec: NetworkSpec,
                       rng: np.random.Generator) -> Episode:
        c = self.config
        bend = scenario_bend(network)
        port = exit_port(network, bend, rng)
        uniform = float(rng.uniform(-np.pi, np.pi))
        goal = turn_roll(network, bend, port) if c.goal_mode == "bend" else uniform
        delta = float(rng.uniform(2.0 * c.tolerance, np.pi)) * (1.0 if rng.random() < 0.5 else -1.0)
        # the roll joint 0.4 m in: the rear tip ~0.15 m inside the start port, the front short of
        # the bend
        start = StraightStart(2, START_S, rewards.wrap_angle(goal + delta))
        # the outlet decides the goal only with goal_mode="bend"
        outlet = port if c.goal_mode == "bend" else None
        return Episode(start, RotateTask.goal_for(goal), {"bend": bend, "goal_roll": goal},
                       bend_configuration(network, bend, outlet))
