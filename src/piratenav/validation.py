"""The project's pydantic conventions, one home each: the frozen strict base of every config and
file model, and the translation of a pydantic ``ValidationError`` into the one-line
:class:`~piratenav.errors.InputError` that names the offending field."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, Callable

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from piratenav.errors import InputError


class FrozenModel(BaseModel):
    """Immutable, and unknown fields are errors (``extra="forbid"``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


#: A chance (or a share) in [0, 1]: ``p_tee: Probability = 0.5``.
Probability = Annotated[float, Field(ge=0.0, le=1.0)]


@dataclass(frozen=True)
class Problem:
    """The first error of a ``ValidationError``, read once.

    ``field``: the dotted path of the offending field (``randomization.friction``; list indices
    as ``.0``, or as ``[0]`` with ``brackets``). A check across fields (empty path) names its field
    at the head of its message, ``"field: why"``: then ``field`` is that name (``root`` when the
    message names none) and ``message`` the rest. ``message``: pydantic's text without its
    ``"Value error, "`` prefix. ``cause``: the exception a validator raised, if any.
    """

    field: str
    message: str
    kind: str
    loc: tuple[Any, ...]
    input: Any
    cause: BaseException | None


def first_problem(err: ValidationError, root: str = "config", brackets: bool = False) -> Problem:
    """The :class:`Problem` of ``err``'s first error (see there for ``root`` and ``brackets``)."""
    first = err.errors()[0]
    loc = tuple(first["loc"])
    field = ""
    for part in loc:
        if brackets and isinstance(part, int):
            field += f"[{part}]"
        else:
            field += f".{part}" if field else str(part)
    message = str(first["msg"]).removeprefix("Value error, ")
    if not field:
        field, _, message = message.partition(": ") if ": " in message else (root, "", message)
    return Problem(field, message, str(first["type"]), loc, first.get("input"),
                   (first.get("ctx") or {}).get("error"))


def input_error(err: ValidationError, root: str = "config", *, brackets: bool = False,
                unknown: Callable[[Problem], str] | None = None,
                detail: Callable[[Problem], str] | None = None) -> InputError:
    """``err`` as ``InputError(field, message)`` (:func:`first_problem`). ``unknown`` words the
    message of an unknown field (pydantic's ``extra_forbidden``); ``detail`` the message of an
    error at a field (not of a check across fields)."""
    p = first_problem(err, root, brackets)
    if unknown is not None and p.kind == "extra_forbidden":
        return InputError(p.field, unknown(p))
    if detail is not None and p.loc:
        return InputError(p.field, detail(p))
    return InputError(p.field, p.message)
