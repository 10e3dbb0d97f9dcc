"""The one table of the four sub-policy tasks (§4.1 fig. 4.1, §5.3): every spelling of a task and
where its pieces live; and the top level (§4.4), the fifth trainable agent.

A task goes by four names — the agent name of training and the CLI (``clamp-drive``), the class
stem (``ClampDrive``), the Gymnasium id (``piratenav/ClampDrive-v0``) and the hierarchy's option
name (``clamp_drive``) — and :func:`task` finds its row from any of them. The row's other fields
are ``"module:attribute"`` references, imported only by :meth:`TaskSpec.load`, so reading the
table (and ``import piratenav``, which registers the ids with Gymnasium) loads no simulator.

:data:`TOP_LEVEL` is not a row of :data:`TASKS` (it has no option of its own: its env runs the
tasks' policies as options), but it trains, evaluates and ships like one: :data:`TRAINABLE` and
:data:`TRAIN_AGENTS` hold all five, and :func:`task` / :func:`agent_task` find it too.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Literal

from piratenav.errors import InputError

#: The :class:`TaskSpec` fields that name a ``"module:attribute"``.
RefField = Literal["env", "config", "task", "baseline"]


@dataclass(frozen=True)
class TaskSpec:
    """One task: its names and the references of its env, config, task and scripted baseline."""

    #: Agent name of training, evaluation and the CLI (``clamp-drive``).
    agent: str
    #: Class stem (``ClampDrive``).
    name: str
    #: Gymnasium id (``piratenav/ClampDrive-v0``).
    env_id: str
    #: The hierarchy's option name, also the task class's ``name`` (``clamp_drive``).
    option: str
    #: ``module:attribute`` of the env class, its config, its task and its scripted baseline.
    env: str
    config: str
    task: str
    baseline: str
    #: The policy model the agent trains with by default (§4.3.5: the new CNN for the turn
    #: agent, the previous work's CNN elsewhere).
    default_model: str
    #: One line on what the task is for.
    summary: str

    @property
    def spellings(self) -> tuple[str, str, str, str]:
        """Every key :func:`task` accepts for this row."""
        return (self.agent, self.name, self.env_id, self.option)

    def load(self, field: RefField) -> Any:
        """Import the ``module:attribute`` that ``field`` names."""
        module, _, attr = str(getattr(self, field)).partition(":")
        return getattr(importlib.import_module(module), attr)


def _row(agent: str, default_model: str, summary: str) -> TaskSpec:
    name = "".join(part.capitalize() for part in agent.split("-"))
    option = agent.replace("-", "_")
    module = f"piratenav.envs.{option}"
    return TaskSpec(agent=agent, name=name, env_id=f"piratenav/{name}-v0", option=option,
                    env=f"{module}:{name}Env", config=f"{module}:{name}Config",
                    task=f"{module}:{name}Task",
                    baseline=f"piratenav.envs.baseline:scripted_{option}",
                    default_model=default_model, summary=summary)


TASKS: tuple[TaskSpec, ...] = (
    _row("clamp-drive", "old-cnn", "drive through a straight segment (§6.4, §5.3.2)"),
    _row("enter-turn", "new-cnn", "steer into the chosen outlet of a corner or tee (§4.3, §5.3.3)"),
    _row("back-turn", "old-cnn", "leave the bend the robot is in (§6.3, §5.3.1)"),
    _row("rotate", "old-cnn", "roll to a setpoint (§4.2, §6.5)"),
)

#: The agent names, in table order.
AGENTS: tuple[str, ...] = tuple(t.agent for t in TASKS)

#: The top level (§4.4): its action picks an option and its subgoal, one env step per option;
#: its "baseline" is the rules walker's choice expressed as that action.
TOP_LEVEL = TaskSpec(
    agent="traverse", name="Traverse", env_id="piratenav/Traverse-v0", option="traverse",
    env="piratenav.hierarchy.traverse_env:TraverseEnv",
    config="piratenav.hierarchy.traverse_env:TraverseConfig",
    task="piratenav.hierarchy.traverse:TopLevel",
    baseline="piratenav.hierarchy.traverse_env:rules_action", default_model="state-mlp",
    summary="pick the option and its subgoal along a planned route (§4.4, §5.3.4)")

#: Every agent that trains: the four tasks, then the top level.
TRAINABLE: tuple[TaskSpec, ...] = (*TASKS, TOP_LEVEL)
TRAIN_AGENTS: tuple[str, ...] = tuple(t.agent for t in TRAINABLE)

_BY_KEY: dict[str, TaskSpec] = {key: t for t in TRAINABLE for key in t.spellings}


def task(key: str, field: str = "task") -> TaskSpec:
    """The row of ``key``, in any of its spellings (agent, name, Gymnasium id, option); an
    :class:`InputError` on ``field`` listing the agent names otherwise."""
    try:
        return _BY_KEY[key]
    except (KeyError, TypeError):
        raise InputError(field, f"unknown task {key!r}; allowed: {', '.join(TRAIN_AGENTS)} "
                                f"(or {', '.join(t.name for t in TRAINABLE)}, their Gymnasium ids "
                                f"or option names)") from None


def agent_task(agent: str, field: str = "agent") -> TaskSpec:
    """The row of agent name ``agent`` (that spelling only, as training and the CLI take it); an
    :class:`InputError` on ``field`` listing the agent names otherwise."""
    row = _BY_KEY.get(agent) if isinstance(agent, str) else None
    if row is None or row.agent != agent:
        raise InputError(field, f"unknown agent {agent!r}; allowed: {', '.join(TRAIN_AGENTS)}")
    return row


def task_of_env(env: object) -> TaskSpec:
    """The row of ``env``'s task, by the class of the unwrapped env (a Gymnasium wrapper's
    ``unwrapped``, or ``env`` itself); an :class:`InputError` on ``env`` when it is no task's."""
    cls = type(getattr(env, "unwrapped", env))
    ref = f"{cls.__module__}:{cls.__qualname__}"
    for row in TASKS:
        if row.env == ref:
            return row
    for row in TASKS:  # a subclass of a task's env
        if issubclass(cls, row.load("env")):
            return row
    raise InputError("env", f"{cls.__name__} is not the env of a task; allowed: "
                            f"{', '.join(t.name + 'Env' for t in TASKS)}")
