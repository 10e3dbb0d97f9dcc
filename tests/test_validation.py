"""The shared pydantic conventions: the frozen base and the one ValidationError translator."""

from __future__ import annotations

import pydantic
import pytest
from pydantic import Field, ValidationError, model_validator

from piratenav.errors import InputError
from piratenav.validation import FrozenModel, first_problem, input_error


class Inner(FrozenModel):
    x: float = Field(default=0.0, ge=0.0)


class Outer(FrozenModel):
    lo: int = 0
    hi: int = 1
    inner: Inner = Inner()
    items: list[Inner] = []

    @model_validator(mode="after")
    def _order(self) -> Outer:
        if self.lo > self.hi:
            raise ValueError(f"hi: must be at least lo ({self.lo}), got {self.hi}")
        if self.lo < -5:
            raise ValueError("far too low")
        return self


def error(**kwargs: object) -> ValidationError:
    with pytest.raises(ValidationError) as err:
        Outer(**kwargs)
    return err.value


def test_frozen_and_strict() -> None:
    with pytest.raises(ValidationError):
        Outer(unknown=1)
    with pytest.raises(pydantic.ValidationError):
        Outer().lo = 3  # type: ignore[misc]


def test_the_field_is_the_dotted_path() -> None:
    p = first_problem(error(inner={"x": -1}))
    assert (p.field, p.kind, p.input) == ("inner.x", "greater_than_equal", -1)
    assert p.message == "Input should be greater than or equal to 0"
    assert first_problem(error(items=[{}, {"x": -1}])).field == "items.1.x"
    assert first_problem(error(items=[{}, {"x": -1}]), brackets=True).field == "items[1].x"


def test_a_check_across_fields_names_its_field_or_the_root() -> None:
    p = first_problem(error(lo=3, hi=2))
    assert (p.field, p.message, p.loc) == ("hi", "must be at least lo (3), got 2", ())
    assert isinstance(p.cause, ValueError)
    p = first_problem(error(lo=-6), root="outer")
    assert (p.field, p.message) == ("outer", "far too low")


def test_input_error_words_unknown_fields_and_details() -> None:
    err = input_error(error(nope=1), unknown=lambda p: f"no option {p.loc[-1]}")
    assert isinstance(err, InputError) and str(err) == "nope: no option nope"
    err = input_error(error(inner={"x": -1}), detail=lambda p: f"{p.message}; got {p.input!r}")
    assert str(err) == "inner.x: Input should be greater than or equal to 0; got -1"
    # a check across fields keeps its own words
    err = input_error(error(lo=3, hi=2), detail=lambda p: "never used")
    assert str(err) == "hi: must be at least lo (3), got 2"
