"""The generator's configuration (§5.1.1–5.1.3), validated on construction."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, ValidationError, model_validator

from piratenav.validation import FrozenModel, Probability, input_error

StartOrientation = Literal["horizontal", "up", "down", "random"]
#: A segment's length in straight elements.
Straights = Annotated[int, Field(ge=1, le=100)]
#: A length of the generator's geometry (m).
Length = Annotated[float, Field(gt=0.0, le=5.0)]


class NetworkConfig(FrozenModel):
    """Everything :func:`piratenav.pipes.generate.generate` needs besides the random generator.

    Lengths of segments are counted in straight elements (§5.1.1). ``closed`` builds the looping
    networks of §5.1.3 (``loops`` of them; ``segments`` is then unused). ``static`` is the list of
    numbers 0–3 of §5.1.2: the first sets the start direction (multiples of π/2 from +X towards
    +Z: 0 = +X, 1 = up, 2 = −X, 3 = down), each further one adds a tee rotated by that many
    quarter turns.
    """

    #: Direction of the start pipe (§5.3: horizontal, up, down, or one of them at random).
    start: StartOrientation = "horizontal"
    #: Straights of the first segment, the one the robot starts in.
    first_length: Straights = 4
    #: Straights of each further segment, drawn uniformly from [min_length, max_length].
    min_length: Straights = 2
    max_length: Straights = 5
    #: Segments of an open network, the first included.
    segments: int = Field(default=5, ge=0, le=500)
    #: Mitred corners instead of smooth bends of ``bend_radius``.
    sharp_corners: bool = False
    #: Chance that a bend is a tee (else a corner), and that a tee lies transversal (else
    #: longitudinal).
    p_tee: Probability = 0.5
    p_transversal: Probability = 0.5
    #: Chance of a reducer in the middle of a segment (§5.1.1), and of the wide start pipe.
    p_reducer: Probability = 0.2
    p_wide_start: Probability = 0.5
    closed: bool = False
    loops: Literal[1, 2, "random"] = "random"
    static: tuple[int, ...] | None = None
    #: The orientation of every tee of a ``static`` network.
    static_tee: Literal["transversal", "longitudinal"] = "transversal"
    #: Inner diameter (m) of the nominal pipe; the wide pipe is ``wide_factor`` times that.
    nominal_diameter: float = Field(default=0.1, gt=0.03, le=1.0)
    wide_factor: float = Field(default=1.2, gt=1.0, le=2.0)
    #: Lengths (m): a straight element, a smooth corner's centreline radius, a tee's arm from
    #: the junction to each port.
    element_length: Length = 0.15
    bend_radius: Length = 0.15
    tee_arm: Length = 0.15
    #: Networks drawn before giving up on one free of self-intersection.
    max_attempts: int = Field(default=200, ge=1, le=100000)

    @model_validator(mode="after")
    def _consistent(self) -> NetworkConfig:
        if self.min_length > self.max_length:
            raise ValueError(f"max_length: must be at least min_length ({self.min_length}), got {self.max_length}")
        wide = self.nominal_diameter * self.wide_factor
        if not self.sharp_corners and self.bend_radius <= wide / 2.0:
            raise ValueError(f"bend_radius: must exceed half the wide diameter ({wide / 2:.4g} m)")
        if self.tee_arm <= wide / 2.0:
            raise ValueError(f"tee_arm: must exceed half the wide diameter ({wide / 2:.4g} m)")
        if self.static is not None:
            if len(self.static) == 0:
                raise ValueError("static: needs at least the start orientation number")
            bad = [k for k in self.static if k not in (0, 1, 2, 3)]
            if bad:
                raise ValueError(f"static: numbers must be 0-3, got {bad[0]}")
        if self.closed:
            # A loop of straights and corners closes only if its legs add up to whole elements.
            for name, value in (("2·tee_arm", 2 * self.tee_arm),
                                ("tee_arm − bend_radius", self.tee_arm - self.bend_radius)):
                ratio = value / self.element_length
                if abs(ratio - round(ratio)) > 1e-6:
                    raise ValueError(
                        f"closed: closed networks need {name} to be a whole number of element_length "
                        f"({value:.4g} / {self.element_length:.4g} is not)")
        return self

    @property
    def wide_diameter(self) -> float:
        return self.nominal_diameter * self.wide_factor

    @classmethod
    def from_options(cls, **options: object) -> NetworkConfig:
        """Build from user input, turning validation failures into one clear :class:`InputError`."""
        try:
            return cls(**{k: v for k, v in options.items() if v is not None})
        except ValidationError as err:
            raise input_error(err, unknown=lambda _: "unknown option") from None
