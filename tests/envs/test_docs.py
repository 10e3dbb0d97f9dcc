"""The documented observation tables list every field the code produces, with its size."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import piratenav.envs
from piratenav.envs import ENVS
from piratenav.envs.enter_turn import GOAL_FIELDS, MAP_STATE_FIELDS

README = Path(piratenav.envs.__file__).with_name("README.md").read_text()
DOCSTRING = piratenav.envs.__doc__ or ""


def all_fields():
    for env_id, cls in ENVS.items():
        task = cls.task_type(cls.config_type())
        for f in task.state_fields() + task.goal_fields():
            yield env_id, f
    for f in list(GOAL_FIELDS.values()) + MAP_STATE_FIELDS:
        yield "piratenav/EnterTurn-v0", f


@pytest.mark.parametrize(("env_id", "field"), list(all_fields()),
                         ids=lambda x: x if isinstance(x, str) else x.name)
def test_field_documented(env_id: str, field) -> None:
    size = "action size" if field.name == "previous_action" else str(field.size)
    row = re.search(rf"^\|[^\n]*`{field.name}` \| {size} \|[^\n]*\| {re.escape(field.unit)} \|",
                    README, re.M)
    assert row, f"README lacks a row for {field.name} ({size}, {field.unit})"
    assert f"``{field.name}``" in DOCSTRING


def test_state_sizes_documented() -> None:
    for env_id, cls in ENVS.items():
        task = cls.task_type(cls.config_type())
        name = env_id.split("/")[1].split("-")[0]
        assert f"{name} {task.observation_space['state'].shape[0]}" in README
