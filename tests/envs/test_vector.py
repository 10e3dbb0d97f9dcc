"""The envs pickle and run in subprocesses (SB3 SubprocVecEnv, Gymnasium AsyncVectorEnv)."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv
from stable_baselines3.common.vec_env import SubprocVecEnv

from tests.envs.helpers import BACK, CLAMP, ROTATE, TURN, make


def test_pickle_round_trip_continues_the_episode() -> None:
    env = make(TURN, goal="position")
    env.reset(seed=2)
    env.action_space.seed(2)
    env.step(env.action_space.sample())
    copy = pickle.loads(pickle.dumps(env))
    action = env.action_space.sample()
    a, b = env.step(action), copy.step(action)
    for k in a[0]:
        np.testing.assert_array_equal(a[0][k], b[0][k])
    assert a[1] == b[1]
    fresh = pickle.loads(pickle.dumps(make(BACK)))  # never reset
    fresh.reset(seed=0)


def _clamp_drive() -> gym.Env:
    return gym.make(CLAMP, action_space="9")


def _rotate() -> gym.Env:
    return gym.make(ROTATE)


def test_sb3_subproc_vec_env() -> None:
    venv = SubprocVecEnv([_clamp_drive, _clamp_drive])
    try:
        venv.seed(0)
        obs = venv.reset()
        assert obs["image"].shape == (2, 64, 64, 3) and obs["state"].shape == (2, 44)
        for _ in range(3):
            actions = np.stack([venv.action_space.sample() for _ in range(2)])
            obs, rewards, dones, infos = venv.step(actions)
        assert rewards.shape == (2,) and all("reward_progress" in i for i in infos)
    finally:
        venv.close()


def test_gymnasium_async_vector_env() -> None:
    venv = AsyncVectorEnv([_rotate, _rotate])
    try:
        obs, info = venv.reset(seed=[0, 1])
        assert obs["goal"].shape == (2, 1)
        for _ in range(3):
            obs, rewards, terminated, truncated, info = venv.step(venv.action_space.sample())
        assert rewards.shape == (2,) and "reward_angle" in info
    finally:
        venv.close()
