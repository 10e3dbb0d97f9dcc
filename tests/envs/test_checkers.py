"""Gymnasium's and SB3's env checkers accept every id and variant."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from tests.envs.helpers import BACK, CLAMP, IDS, ROTATE, TURN, make

VARIANTS: list[tuple[str, dict[str, Any]]] = [
    (CLAMP, {}),
    (CLAMP, {"action_space": "9"}),
    (CLAMP, {"action_space": "9-backward", "forced_clamp": False}),
    (CLAMP, {"action_space": "10", "randomize": True}),
    (TURN, {}),
    (TURN, {"goal": "none", "action_space": "12"}),
    (TURN, {"goal": "binary-index", "action_space": "10"}),
    (TURN, {"goal": "directional", "action_space": "9-backward"}),
    (TURN, {"goal": "position", "clamp_joint": "bend_4"}),
    (TURN, {"tee_orientation": "longitudinal", "p_tee": 1.0}),
    (TURN, {"curriculum": "facing"}),
    (TURN, {"curriculum": "between"}),
    (TURN, {"curriculum": "far", "goal": "directional"}),
    (TURN, {"static": "tee-downwards", "randomize": True}),
    (BACK, {}),
    (BACK, {"forced_clamp": False, "action_space": "9"}),
    (BACK, {"static": "corner"}),
    (ROTATE, {}),
    (ROTATE, {"action_space": "6", "goal_mode": "uniform", "success_halves": "both"}),
]


@pytest.mark.parametrize(("env_id", "kwargs"), VARIANTS, ids=[f"{i}-{k}" for i, k in VARIANTS])
def test_checkers_pass(env_id: str, kwargs: dict[str, Any]) -> None:
    env = make(env_id, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a checker's warning is a failure too
        check_env(env, skip_render_check=False)
        sb3_check_env(env, warn=True)
    env.close()


def test_every_id_is_registered_and_covered() -> None:
    for env_id in IDS:
        assert env_id in gym.registry
    assert {v[0] for v in VARIANTS} == set(IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_gym_make_with_wrappers_runs(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    frame = env.render()
    assert frame.shape == (64, 64, 3) and frame.dtype.name == "uint8"
    env.close()
