"""The scripted controller as each task's baseline, measured by the task itself."""

from __future__ import annotations

import pytest

from piratenav.envs.baseline import scripted_episode
from piratenav.errors import InputError
from tests.envs.helpers import BACK, CLAMP, ROTATE, TURN, make


def test_clamp_drive_baseline_reaches_the_end() -> None:
    r = scripted_episode(make(CLAMP, segment_length=(8, 8)), seed=2)
    assert r.success and r.ended_by == "task"
    assert r.distance > 0.2 and r.reward > 5000.0


def test_rotate_baseline_reaches_the_setpoint() -> None:
    r = scripted_episode(make(ROTATE), seed=2)
    assert r.success and r.ended_by == "task"


def test_facing_curriculum_has_no_scripted_baseline() -> None:
    with pytest.raises(InputError, match="curriculum"):
        scripted_episode(make(TURN, curriculum="facing"), seed=0)


@pytest.mark.slow
@pytest.mark.parametrize(("env_id", "seed"), [(TURN, 0), (TURN, 2), (BACK, 1)])
def test_turn_baselines(env_id: str, seed: int) -> None:
    r = scripted_episode(make(env_id), seed=seed)
    assert r.success and not r.wrong_target


def test_the_episode_is_public_after_reset_only() -> None:
    env = make(ROTATE)
    with pytest.raises(RuntimeError, match="reset"):
        env.episode  # noqa: B018
    env.reset(seed=0)
    assert env.episode.goal is not None and env.episode.start is not None
