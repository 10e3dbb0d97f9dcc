"""The PBT search space of a tuning run (thesis §5.4, Table 5.1).

The space is the agent config's ``tune.space`` (:class:`piratenav.rl.config.TuneConfig`, by
default :data:`piratenav.rl.config.TABLE_5_1`), edited by ``--set tune.space.KEY=...`` like any
config field and then once more by ``--space KEY=SPEC``. Every entry is a
:class:`~piratenav.rl.config.SearchParam`; every value, as SB3 gets it
(:func:`~piratenav.rl.config.sb3_value`), is checked against the rest of the config.
"""

from __future__ import annotations

from typing import Any

from piratenav.errors import InputError
from piratenav.rl.config import SPACE_OFF, RunConfig, SearchParam, make_config, sb3_value


def search_config(agent: str, edits: dict[str, str | SearchParam] | None = None,
                  fixed: dict[str, Any] | None = None,
                  base: RunConfig | None = None) -> RunConfig:
    """The agent's config (or ``base``) with the flat dotted overrides ``fixed`` (which may
    edit ``tune.*`` too), and then the ``--space`` ``edits`` (key → ``"LOW:HIGH"``,
    ``"V1,V2"``, a :class:`SearchParam`, or ``"off"`` to stop searching a key) on its
    ``tune.space``.
    Errors name ``--set KEY`` for ``fixed`` and ``--space`` for ``edits``."""
    try:
        config = make_config(agent, dict(fixed or {}), base=base)
    except InputError as err:
        raise InputError(f"--set {err.field}", err.message) from None
    sets: dict[str, Any] = {}
    for key, spec in (edits or {}).items():
        if isinstance(spec, SearchParam):
            spec = spec.model_dump()
        elif isinstance(spec, str) and spec.strip().lower() in SPACE_OFF:
            spec = None
        sets[f"tune.space.{key}"] = spec
    if sets:
        try:
            config = make_config(agent, sets, base=config)
        except InputError as err:
            key = err.field.removeprefix("tune.space.")
            raise InputError("--space", f"{key}: {err.message}") from None
    return config


def search_space(agent: str, edits: dict[str, str | SearchParam] | None = None,
                 fixed: dict[str, Any] | None = None,
                 base: RunConfig | None = None) -> dict[str, SearchParam]:
    """The searched entries: ``tune.space`` of :func:`search_config` (by default
    Table 5.1); every value, as SB3 gets it, is checked against the rest of that config."""
    config = search_config(agent, edits, fixed, base)
    space = dict(config.tune.space)
    if not space:
        raise InputError("--space" if edits else "tune.space", "nothing left to search")
    for key, param in space.items():
        field = "--space" if key in (edits or {}) else f"tune.space.{key}"
        for v in param.values:
            try:
                make_config(agent, {key: sb3_value(key, v)}, base=config)
            except InputError as err:
                what = err.message if err.field == key else f"{err.field} {err.message}"
                raise InputError(field, f"{key}={v:g}: {what}") from None
    return space


class ClipToSpace:
    """``custom_explore_fn`` of the scheduler: perturbed values back into their range."""

    def __init__(self, space: dict[str, SearchParam]) -> None:
        self.space = dict(space)

    def __call__(self, config: dict[str, Any]) -> dict[str, Any]:
        for key, param in self.space.items():
            if key in config:
                config[key] = param.clip(config[key])
        return config

