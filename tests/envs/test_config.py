"""Options: defaults of the thesis, overrides, and clear errors for bad keyword arguments."""

from __future__ import annotations

import gymnasium as gym
import pytest

from piratenav.envs import EnterTurnConfig, RotateConfig
from piratenav.envs.clamp_drive import ClampDriveConfig
from piratenav.errors import InputError
from tests.envs.helpers import BACK, CLAMP, IDS, ROTATE, TURN


@pytest.mark.parametrize(("env_id", "kwargs", "field", "fragment"), [
    (TURN, {"goal": "sideways"}, "goal", "'binary-index'"),
    (TURN, {"action_space": "11"}, "action_space", "'9-backward'"),
    (TURN, {"curriculum": "hard"}, "curriculum", "'facing'"),
    (TURN, {"colour": "red"}, "colour", "allowed: action_space"),
    (TURN, {"static": "spiral"}, "static", "tee-horizontal"),
    (TURN, {"target_tolerance": -1.0}, "target_tolerance", "> 0.0"),
    (CLAMP, {"segment_length": (3, 4)}, "segment_length", "6 <= min"),
    (BACK, {"clamp_joint": "roll"}, "clamp_joint", "'bend_1'"),
    (ROTATE, {"action_space": "9"}, "action_space", "'5+1'"),
    (ROTATE, {"randomization.friction": 2.0}, "randomization.friction", "< 1.0"),
    (ROTATE, {"randomization.colour": 0.1}, "randomization.colour", "RandomizationConfig"),
    (ROTATE, {"render_mode": "movie"}, "render_mode", "rgb_array"),
])
@pytest.mark.filterwarnings("ignore:.*render_mode")  # gym.make's own note on render_mode
def test_bad_kwargs_raise_input_error(env_id: str, kwargs: dict, field: str, fragment: str) -> None:
    with pytest.raises(InputError) as err:
        gym.make(env_id, **kwargs)
    assert err.value.field == field
    assert fragment in str(err.value)


def test_thesis_defaults() -> None:
    t = EnterTurnConfig()
    assert (t.p_tee, t.tee_orientation, t.p_wide_start, t.start_orientation) == (
        0.75, "transversal", 0.5, "random")
    assert (t.rewards.progress, t.rewards.spread, t.rewards.end) == (1000.0, 10.0, 5000.0)
    assert ClampDriveConfig().p_reducer == 0.2
    r = RotateConfig()
    assert r.tolerance_deg == 5.0 and (r.rewards.clamp, r.rewards.angle) == (1.0, 4.0)
    assert t.max_steps == 600 and r.max_steps == 400


def test_overrides_flat_dotted_and_nested() -> None:
    env = gym.make(TURN, action_space=12, goal="directional",
                   **{"randomization.mass": 0.3, "rewards.end": 100.0}).unwrapped
    c = env.config
    assert c.action_space == "12" and c.goal == "directional"
    assert c.randomization.mass == 0.3 and c.randomization.friction == 0.2
    assert c.rewards.end == 100.0
    assert env.action_space.shape == (12,) and env.observation_space["goal"].shape == (3,)
    env2 = gym.make(TURN, randomization={"mass": 0.3}).unwrapped
    assert env2.config.randomization == c.randomization


@pytest.mark.parametrize("env_id", IDS)
def test_truncation_at_the_time_limit(env_id: str) -> None:
    env = gym.make(env_id, max_episode_seconds=0.2, control_dt=0.05).unwrapped
    env.reset(seed=0)
    done = False
    for step in range(1, 5):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample() * 0.0)
        done = terminated or truncated
        if done:
            break
    assert done and (terminated or step == 4)
