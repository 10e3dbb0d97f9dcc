"""The table of the four sub-policy tasks: one row joins every name a task goes by.

A task has an agent name (``clamp-drive``, the CLI's and the policies'), a class-like name
(``ClampDrive``), a Gymnasium id, the hierarchy's option name (``clamp_drive``), its env, config
and task classes, its scripted baseline and the default network of its policy. Everything that
lists the tasks reads :data:`TASKS`; :func:`task` accepts any of the spellings.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from piratenav.errors import InputError

__all__ = ["TASKS", "TaskSpec", "task", "task_of_env"]

_FIELDS = ("env", "config", "task", "baseline")


@dataclass(frozen=True)
class TaskSpec:
    """One row of the task table (the ``module:attr`` fields load with :meth:`load`)."""

    agent: str
    name: str
    env_id: str
    option: str
    env: str
    config: str
    task: str
    baseline: str
    default_model: str

    def load(self, field: str) -> Any:
        """Import the ``module:attr`` of ``field`` (``env``, ``config``, ``task``, ``baseline``)."""
        if field not in _FIELDS:
            raise InputError("field", f"must be one of {', '.join(_FIELDS)}, got {field!r}")
        module, _, attr = getattr(self, field).partition(":")
        return getattr(importlib.import_module(module), attr)


def _row(agent: str, name: str, module: str, default_model: str) -> TaskSpec:
    option = agent.replace("-", "_")
    return TaskSpec(agent=agent, name=name, env_id=f"piratenav/{name}-v0", option=option,
                    env=f"piratenav.envs.{module}:{name}Env",
                    config=f"piratenav.envs.{module}:{name}Config",
                    task=f"piratenav.envs.{module}:{name}Task",
                    baseline=f"piratenav.envs.baseline:scripted_{option}",
                    default_model=default_model)


TASKS: tuple[TaskSpec, ...] = (
    _row("clamp-drive", "ClampDrive", "clamp_drive", "old-cnn"),
    _row("enter-turn", "EnterTurn", "enter_turn", "new-cnn"),
    _row("back-turn", "BackTurn", "back_turn", "old-cnn"),
    _row("rotate", "Rotate", "rotate", "old-cnn"),
)


def task(key: str) -> TaskSpec:
    """The row whose agent, name, env id or option is ``key``."""
    for row in TASKS:
        if key in (row.agent, row.name, row.env_id, row.option):
            return row
    raise InputError("task", f"unknown task {key!r}; allowed: "
                             f"{', '.join(row.agent for row in TASKS)}")


def task_of_env(env: object) -> TaskSpec:
    """The row of ``env`` (a Gymnasium env, wrapped or not), by its unwrapped class."""
    cls = type(getattr(env, "unwrapped", env))
    for row in TASKS:
        if issubclass(cls, row.load("env")):
            return row
    raise InputError("env", f"no task for {cls.__name__}")
