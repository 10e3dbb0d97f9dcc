"""The generator's configuration (§5.1.1–5.1.3), validated on construction."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, ValidationError, model_validator

from piratenav.validation import FrozenModel, input_error

StartOrientation = Literal["horizontal", "up", "down", "random"]


class NetworkConfig(FrozenModel):
    """Everything :func:`piratenav.pipes.generate.generate` needs besides the random generator.

    Lengths of segments are counted in straight elements (§5.1.1). ``closed`` builds the looping
    networks of §5.1.3 (``loops`` of them; ``segments`` is then unused). ``static`` is the list of
    numbers 0–3 of §5.1.2: the first sets the start direction (multiples of π/2 from +X towards
    +Z: 0 = +X, 1 = up, 2 = −X, 3 = down), each further one adds a tee rotated by that many
    quarter turns.
    """

    start: StartOrientation = "horizontal"
    first_length: int = Field(default=4, ge=1, le=100)
    min_length: int = Field(default=2, ge=1, le=100)
    max_length: int = Field(default=5, ge=1, le=100)
    segments: int = Field(default=5, ge=0, le=500)
    sharp_corners: bool = False
    p_tee: float = Field(default=0.5, ge=0.0, le=1.0)
    p_transversal: float = Field(default=0.5, ge=0.0, le=1.0)
    p_reducer: float = Field(default=0.2, ge=0.0, le=1.0)
    p_wide_start: float = Field(default=0.5, ge=0.0, le=1.0)
    closed: bool = False
    loops: Literal[1, 2, "random"] = "random"
    static: tuple[int, ...] | None = None
    static_tee: Literal["transversal", "longitudinal"] = "transversal"
    nominal_diameter: float = Field(default=0.1, gt=0.03, le=1.0)
    wide_factor: float = Field(default=1.2, gt=1.0, le=2.0)
    element_length: float = Field(default=0.15, gt=0.0, le=5.0)
    bend_radius: float = Field(default=0.15, gt=0.0, le=5.0)
    tee_arm: float = Field(default=0.15, gt=0.0, le=5.0)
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
