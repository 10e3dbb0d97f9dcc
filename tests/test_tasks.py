"""The task table: every reference imports, every spelling finds its row, Gymnasium knows each
id."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import pytest

import piratenav
from piratenav.errors import InputError
from piratenav.tasks import (
    AGENTS,
    TASKS,
    TOP_LEVEL,
    TRAIN_AGENTS,
    agent_task,
    task,
    task_of_env,
)


@pytest.mark.parametrize("row", TASKS, ids=lambda t: t.agent)
def test_references_import_and_agree(row) -> None:
    env, config, task_cls = row.load("env"), row.load("config"), row.load("task")
    assert env.config_type is config
    assert env.task_type is task_cls
    assert task_cls.name == row.option
    assert row.env_id.startswith("piratenav/") and row.name in env.__name__


@pytest.mark.parametrize("row", TASKS, ids=lambda t: t.agent)
def test_baseline_imports(row) -> None:
    try:
        baseline = row.load("baseline")
    except AttributeError:
        pytest.skip(f"{row.baseline} is not written yet (the control layer's work)")
    assert callable(baseline)


@pytest.mark.parametrize("row", TASKS, ids=lambda t: t.agent)
def test_every_spelling_round_trips(row) -> None:
    assert row.agent != row.name != row.env_id  # rotate's agent and option are one word
    for key in row.spellings:
        assert task(key) is row
    assert agent_task(row.agent) is row


def test_the_three_spellings_of_clamp_drive() -> None:
    row = task("clamp-drive")
    assert (row.name, row.option, row.env_id) == ("ClampDrive", "clamp_drive",
                                                  "piratenav/ClampDrive-v0")
    assert row.default_model == "old-cnn" and task("EnterTurn").default_model == "new-cnn"
    assert AGENTS == ("clamp-drive", "enter-turn", "back-turn", "rotate")


def test_unknown_keys_name_the_field_and_list_the_agents() -> None:
    with pytest.raises(InputError) as err:
        task("clamp")
    assert err.value.field == "task"
    assert "clamp-drive, enter-turn, back-turn, rotate" in str(err.value)
    with pytest.raises(InputError, match=r"^agent: unknown agent 'ClampDrive'; allowed: "
                                         r"clamp-drive, enter-turn, back-turn, rotate, "
                                         r"traverse$"):
        agent_task("ClampDrive")


def test_the_top_level_trains_like_a_task_but_is_no_row_of_the_table() -> None:
    assert TOP_LEVEL not in TASKS and TRAIN_AGENTS == (*AGENTS, "traverse")
    for key in TOP_LEVEL.spellings:
        assert task(key) is TOP_LEVEL
    assert agent_task("traverse") is TOP_LEVEL
    assert TOP_LEVEL.load("env").__name__ == "TraverseEnv"
    assert callable(TOP_LEVEL.load("baseline")) and TOP_LEVEL.load("config").__name__ == \
        "TraverseConfig"
    assert piratenav.TOP_LEVEL_ENV == (TOP_LEVEL.env_id, TOP_LEVEL.env)


def test_task_of_env_sees_through_wrappers() -> None:
    env = gym.make("piratenav/Rotate-v0")
    try:
        assert task_of_env(env) is task("rotate")
        assert task_of_env(env.unwrapped) is task("rotate")
    finally:
        env.close()
    with pytest.raises(InputError, match="^env: "):
        task_of_env(object())


def test_registration_covers_the_table() -> None:
    ours = {i for i in gym.registry if i.startswith("piratenav/")}
    assert ours == {t.env_id for t in TASKS} | {piratenav.TOP_LEVEL_ENV[0],
                                                piratenav.EXPLORE_ENV[0]}
    assert gym.registry[piratenav.TOP_LEVEL_ENV[0]].entry_point == piratenav.TOP_LEVEL_ENV[1]
    assert gym.registry[piratenav.EXPLORE_ENV[0]].entry_point == piratenav.EXPLORE_ENV[1]
    for row in TASKS:
        assert gym.registry[row.env_id].entry_point == row.env
    from piratenav.envs import ENVS
    assert ENVS == {t.env_id: t.load("env") for t in TASKS}
    assert piratenav.tasks.TASKS is TASKS


def test_import_piratenav_loads_no_simulator() -> None:
    code = ("import sys, piratenav; "
            "print(sorted(m for m in ('mujoco', 'piratenav.envs', 'torch') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
