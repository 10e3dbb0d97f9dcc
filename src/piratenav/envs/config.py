"""Typed, frozen configuration of the sub-policy environments (§5.3), built from ``gym.make``
keyword arguments.

Every task has a pydantic config (``ClampDriveConfig``, ``EnterTurnConfig``, ``BackTurnConfig``,
``RotateConfig``) deriving from :class:`EnvConfig`. Keyword arguments of ``gym.make`` override
its fields; nested fields are reached with flat dotted keys (``**{"randomization.friction":
0.3}``) or a dict (``randomization={"friction": 0.3}``). Anything unknown or out of range raises
:class:`~piratenav.errors.InputError` naming the keyword and what is allowed.
"""

from __future__ import annotations

import math
import typing
from typing import Any, Literal, TypeVar

from pydantic import BaseModel, Field, ValidationError, field_validator

from piratenav.errors import InputError
from piratenav.sim.world import TIMESTEP
from piratenav.validation import FrozenModel, Probability, Problem, input_error

StartOrientation = Literal["random", "horizontal", "up", "down"]
DriveActionSpace = Literal["9", "9-backward", "10", "12", "12-signed"]
ClampJoint = Literal["bend_1", "bend_4"]
#: How a task decides success: ``held`` — the state the next option starts from, clamped and
#: held for ``hold_seconds``; ``thesis`` — the thesis's instantaneous definitions (§4.2, §4.3.1).
SuccessRule = Literal["held", "thesis"]

C = TypeVar("C", bound="EnvConfig")


class RandomizationConfig(FrozenModel):
    """Ranges of the domain randomisation, drawn once per episode when ``randomize`` is on.

    Relative ranges are half-widths: a factor is drawn uniformly from ``[1 − r, 1 + r]``.
    """

    #: Sliding friction of the robot's wheels and sections (relative).
    friction: float = Field(default=0.2, ge=0.0, lt=1.0)
    #: Mass and inertia of each robot body (relative, one factor per body).
    mass: float = Field(default=0.1, ge=0.0, lt=1.0)
    #: Gains of every actuator: servo kp/kv, wheel and apex velocity gains (relative, one
    #: factor per actuator).
    motor_gain: float = Field(default=0.1, ge=0.0, lt=1.0)
    #: Standard deviation of the Gaussian depth noise of the camera (m).
    camera_noise: float = Field(default=0.005, ge=0.0, le=0.1)
    #: Nominal pipe diameter (relative); the wide pipe and reducers scale with it. Keep small:
    #: the robot clamps in 0.052–0.125 m only.
    diameter: float = Field(default=0.03, ge=0.0, le=0.04)


class RewardWeights(FrozenModel):
    """Weights of the reward terms (§4.2 eq. 4.1, §4.3.1 eq. 4.2)."""

    #: Eq. 4.2: ``progress · (D_{t−1} − D_t)`` with D in metres.
    progress: float = Field(default=1000.0, ge=0.0)
    #: Eq. 4.2: ``spread · (σR + σG + σB)`` of the image scaled to [0, 1].
    spread: float = Field(default=10.0, ge=0.0)
    #: Eq. 4.2's R_e: +end for the right target, −end for the wrong one.
    end: float = Field(default=5000.0, ge=0.0)
    #: Eq. 4.1: ``−clamp · ‖p0 − p2‖⁴`` (metres).
    clamp: float = Field(default=1.0, ge=0.0)
    #: Eq. 4.1: ``−angle · |θ − θ_g|`` (rad).
    angle: float = Field(default=4.0, ge=0.0)


class EnvConfig(FrozenModel):
    """What every sub-policy environment shares (§5.3, §4.3.1)."""

    #: Control period (s); the physics (dt :data:`~piratenav.sim.world.TIMESTEP`) steps
    #: ``control_dt / dt`` times per step.
    control_dt: float = Field(default=0.05, ge=0.004, le=0.5)
    #: Episode time limit in simulated seconds (§4.3.1: "a reset is called if the agent does
    #: not reach the target in a certain amount of time"); then ``truncated`` is True.
    max_episode_seconds: float = Field(default=30.0, gt=0.0, le=3600.0)
    #: §5.3: chance of the 1.2× wide start pipe.
    p_wide_start: Probability = 0.5
    #: §5.3: the start pipe's direction, drawn uniformly from horizontal/up/down by default.
    start_orientation: StartOrientation = "random"
    #: Nominal pipe diameter (m) and the generator's geometry (see NetworkConfig).
    nominal_diameter: float = Field(default=0.1, ge=0.08, le=0.1)
    element_length: float = Field(default=0.15, ge=0.1, le=0.5)
    #: Domain randomisation switch and its ranges.
    randomize: bool = False
    randomization: RandomizationConfig = RandomizationConfig()
    rewards: RewardWeights = RewardWeights()
    #: Compiled worlds kept for reuse when a scenario's network repeats (0: rebuild always).
    world_cache: int = Field(default=16, ge=0, le=256)
    #: ``held`` (default): success is the state the next option starts from — the task's goal
    #: reached with the V's it names clamped, continuously for ``hold_seconds``; ``thesis``: the
    #: thesis's instantaneous definition (each task's doc says both).
    success_rule: SuccessRule = "held"
    #: ``held`` only: how long (simulated s) the success state must last before it counts.
    hold_seconds: float = Field(default=0.0, ge=0.0, le=10.0)
    #: ``held`` only: a V is clamped when its apex wheel spans the pipe to within this (m) of
    #: the wall-to-wall distance of the wheel centres (see :func:`~piratenav.envs.common.clamp_limit`).
    clamp_tolerance: float = Field(default=0.005, ge=0.0, le=0.03)
    #: False: the state's ``previous_action`` entries are zeros (the shape stays). A policy
    #: cloned from demonstrations that sees its previous action can learn to repeat it — the
    #: "copycat" shortcut of causal confusion in imitation (de Haan et al. 2019): it stalls
    #: where the operator paused.
    observe_previous_action: bool = True

    @field_validator("*", mode="before")
    @classmethod
    def _ints_as_literal_strings(cls, value: Any, info: Any) -> Any:
        # action_space=9 means "9": Literal string fields accept the integer spelling
        field = cls.model_fields.get(info.field_name)
        if field is not None and isinstance(value, int) and not isinstance(value, bool):
            args = typing.get_args(field.annotation)
            if args and all(isinstance(a, str) for a in args) and str(value) in args:
                return str(value)
        return value

    @property
    def substeps(self) -> int:
        """Physics steps per control step (the world's timestep, :data:`~piratenav.sim.world.TIMESTEP`)."""
        return max(1, int(round(self.control_dt / TIMESTEP)))

    @property
    def max_steps(self) -> int:
        """Control steps in one episode before truncation."""
        return max(1, int(math.ceil(self.max_episode_seconds / (self.substeps * TIMESTEP) - 1e-9)))


class DriveConfig(EnvConfig):
    """Options of the driving tasks' action spaces (§4.3.2, §6.6.2; see
    :mod:`piratenav.envs.actions`)."""

    #: ``9``: clamp velocity, 5 joints, 3 back wheels forced forward; ``9-backward``: the
    #: majority-sign rule; ``10``: plus a direction action; ``12``: all six wheels.
    action_space: DriveActionSpace = "9"
    #: The apex joint driven in velocity mode (§4.3.2's forced clamping).
    clamp_joint: ClampJoint = "bend_1"
    #: Velocity-driven clamp joint (True) or a position setpoint like the others (False).
    forced_clamp: bool = True


def check_span(name: str, span: tuple[float, float], low: float, high: float, unit: str) -> None:
    """A ``(min, max)`` option ``name`` lies in ``low <= min <= max <= high``; else a
    ``ValueError`` "name: need …" (a model check names its field first)."""
    lo, hi = span
    if not low <= lo <= hi <= high:
        raise ValueError(f"{name}: need {low:g} <= min <= max <= {high:g} {unit}")


def _nest(kwargs: dict[str, Any]) -> dict[str, Any]:
    """``{"a.b": 1}`` → ``{"a": {"b": 1}}`` (merging with an ``a`` dict given as well)."""
    out: dict[str, Any] = {}
    for key, value in kwargs.items():
        if "." not in key:
            if isinstance(value, BaseModel):
                value = value.model_dump()
            if isinstance(value, dict) and isinstance(out.get(key), dict):
                out[key].update(value)
            else:
                out[key] = dict(value) if isinstance(value, dict) else value
            continue
        head, rest = key.split(".", 1)
        sub = out.setdefault(head, {})
        if not isinstance(sub, dict):
            raise InputError(key, f"{head} is not a group of options")
        sub.update(_nest({rest: value}))
    return out


def _model_at(model: type[BaseModel], path: list[str]) -> type[BaseModel]:
    """The nested config model reached by ``path`` (field names)."""
    for part in path:
        field = model.model_fields.get(part)
        ann = field.annotation if field is not None else None
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            break
        model = ann
    return model


def _describe(model: type[BaseModel], loc: tuple[Any, ...]) -> str:
    """What a field accepts, from its annotation and bounds."""
    target: Any = model
    field = None
    for part in loc:
        if not (isinstance(target, type) and issubclass(target, BaseModel)):
            break
        field = target.model_fields.get(str(part))
        if field is None:
            break
        target = field.annotation
    if field is None:
        return ""
    args = typing.get_args(field.annotation)
    if typing.get_origin(field.annotation) is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    bounds = []
    for m in field.metadata:
        for name, sym in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
            if getattr(m, name, None) is not None:
                bounds.append(f"{sym} {getattr(m, name)}")
    return " and ".join(bounds)


def parse_config(config_type: type[C], kwargs: dict[str, Any]) -> C:
    """Build ``config_type`` from ``gym.make`` keyword arguments; errors as :class:`InputError`."""

    def unknown(p: Problem) -> str:
        model = _model_at(config_type, [str(part) for part in p.loc[:-1]])
        return (f"unknown option for {model.__name__}; allowed: "
                f"{', '.join(sorted(model.model_fields))}")

    def detail(p: Problem) -> str:
        allowed = _describe(config_type, p.loc)
        return p.message + (f" (allowed: {allowed})" if allowed else "") + f"; got {p.input!r}"

    try:
        return config_type(**_nest(kwargs))
    except ValidationError as err:
        raise input_error(err, unknown=unknown, detail=detail) from None
