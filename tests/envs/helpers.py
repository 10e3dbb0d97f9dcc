"""Shared helpers of the env tests."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

import piratenav  # noqa: F401  (registers the ids)

CLAMP, TURN, BACK, ROTATE = (
    "piratenav/ClampDrive-v0", "piratenav/EnterTurn-v0", "piratenav/BackTurn-v0",
    "piratenav/Rotate-v0",
)
IDS = (CLAMP, TURN, BACK, ROTATE)


def make(env_id: str, **kwargs: Any) -> Any:
    """The unwrapped env (the checkers want the bare env)."""
    return gym.make(env_id, **kwargs).unwrapped


def rollout(env: Any, seed: int, steps: int) -> list[tuple[dict[str, np.ndarray], float, dict]]:
    """Reset with ``seed`` and take ``steps`` seeded random actions (resetting when an episode
    ends); returns (obs, reward, info) per step."""
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [(obs, 0.0, info)]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append((obs, reward, info))
        if terminated or truncated:
            obs, info = env.reset()
    return out


def drive_expert(env, expert, seed: int) -> tuple[dict, list[str]]:
    """Reset ``env`` (unwrapped) with ``seed`` and step it with a per-step expert's actions
    until the episode ends, checking every action fits the action space; (last info, the
    expert's phases in the order they began)."""
    env.reset(seed=seed)
    expert.reset()
    phases: list[str] = []
    info: dict = {}
    for _ in range(env.config.max_steps):
        phase = expert.phase()
        if not phases or phases[-1] != phase:
            phases.append(phase)
        action = expert.action()
        assert action.shape == env.action_space.shape and action.dtype == np.float32
        assert np.all(np.abs(action) <= 1.0)
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return info, phases
