"""The per-step scripted turn (DAgger's labeller for EnterTurn-v0): it takes a tee through
``env.step`` alone, its phases only move on, and a DAgger roll-out labels every step with it."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from piratenav.envs.expert import EnterTurnExpert
from piratenav.errors import InputError
from tests.envs.helpers import TURN

ENV = {"randomize": False, "action_space": "12-signed", "forced_clamp": False,
       "start_roll": "aligned", "map_state": True, "observe_previous_action": False}


def run_expert(env, seed: int) -> tuple[dict, list[str], int]:
    expert = EnterTurnExpert(env)
    env.reset(seed=seed)
    expert.reset()
    phases: list[str] = []
    info: dict = {}
    for step in range(env.config.max_steps):
        phase = expert.phase()
        if not phases or phases[-1] != phase:
            phases.append(phase)
        action = expert.action()
        assert action.shape == env.action_space.shape and np.all(np.abs(action) <= 1.0)
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info, phases, step
    return info, phases, env.config.max_steps


def test_the_expert_takes_a_transversal_tee_through_env_step() -> None:
    env = gym.make(TURN, p_tee=1.0, tee_orientation="transversal", **ENV).unwrapped
    info, phases, _ = run_expert(env, seed=3)
    assert info["success"] and not info["wrong_target"]
    assert phases == ["approach", "follow", "clamp front", "pull"]


def test_the_expert_drives_through_a_smooth_corner_clamped() -> None:
    env = gym.make(TURN, static="corner", **ENV).unwrapped
    info, phases, _ = run_expert(env, seed=0)
    assert info["success"] and phases == ["drive"]


@pytest.mark.parametrize("bad", [{"start_roll": "random"}, {"forced_clamp": True},
                                 {"curriculum": "between"}])
def test_the_expert_needs_the_aligned_servo_clamped_task(bad: dict) -> None:
    env = gym.make(TURN, **{**ENV, **bad}).unwrapped
    with pytest.raises(InputError, match="env"):
        EnterTurnExpert(env)


def test_a_dagger_roll_out_labels_every_step_with_the_expert(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    from piratenav.rl.config import make_config
    from piratenav.rl.demos import load_demos, record_demos
    from piratenav.rl.policies import policy_spec

    env = {**ENV, "static": "corner", "max_episode_seconds": 8.0}
    record_demos("enter-turn", 1, tmp_path / "operator", env_overrides=env, max_attempts=2)
    config = make_config("enter-turn", {"policy.model": "state-mlp"})
    policy, kwargs = policy_spec(config.policy, log_std_init=-2.3)
    PPO(policy, gym.make(TURN, **env), policy_kwargs=kwargs, n_steps=4, batch_size=4,
        device="cpu", seed=0).save(tmp_path / "learner.zip")
    record_demos("enter-turn", 1, tmp_path / "round", env_overrides=env,
                 dagger_policy=tmp_path / "learner.zip", aggregate=tmp_path / "operator")
    manifest, episodes = load_demos(tmp_path / "round", "enter-turn")
    assert len(episodes) == 2 and manifest["dagger"]["rounds"][0]["episodes"] == 1
    rolled = episodes[1]
    assert "executed" in rolled and len(rolled["actions"]) == len(rolled["executed"])
    # the labels are the expert's (both V's clamped, wheels forward), not the learner's actions
    assert np.all(rolled["actions"][:, 6:] > 0.0)
    assert not np.allclose(rolled["actions"], rolled["executed"])
    assert "label_error" in manifest["episodes"][1]
