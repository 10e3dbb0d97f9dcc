"""The task table's interface (piratenav.tasks), as the baselines, the hierarchy and the
benchmarks use it: every spelling finds its row, each row's names load and agree."""

from __future__ import annotations

import pytest

from piratenav.errors import InputError
from piratenav.tasks import TASKS, task, task_of_env


def test_every_spelling_finds_the_row() -> None:
    for row in TASKS:
        for key in (row.agent, row.name, row.env_id, row.option):
            assert task(key) is row
    assert task("clamp_drive").agent == "clamp-drive" and task("ClampDrive").option == "clamp_drive"
    with pytest.raises(InputError, match="task"):
        task("drive")


def test_rows_load_their_env_config_task_and_baseline() -> None:
    from piratenav.envs.base import PirateEnv, Task

    for row in TASKS:
        env = row.load("env")
        assert issubclass(env, PirateEnv) and env.config_type is row.load("config")
        assert issubclass(row.load("task"), Task) and env.task_type is row.load("task")
        assert row.load("task").name == row.option
        assert callable(row.load("baseline")) and row.load("baseline").__name__.endswith(row.option)
        assert task_of_env(env.__new__(env)) is row
    with pytest.raises(InputError, match="env"):
        task_of_env(object())
