"""The per-step scripted roll (DAgger's labeller for Rotate-v0, ``6+2+2``): it rolls to the goal
through ``env.step`` alone, its labels are valid actions, and it refuses other envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from piratenav.envs.rotate_expert import RotateExpert
from piratenav.errors import InputError
from tests.envs.helpers import ROTATE, TURN, drive_expert

ENV = {"randomize": False, "success_rule": "held", "success_halves": "both",
       "action_space": "6+2+2"}


def run_expert(env, seed: int) -> tuple[dict, list[str]]:
    return drive_expert(env, RotateExpert(env), seed)


@pytest.fixture(scope="module")
def rotate_env():
    env = gym.make(ROTATE, **ENV).unwrapped
    yield env
    env.close()


def test_the_expert_rolls_to_the_goal_through_env_step(rotate_env) -> None:
    info, phases = run_expert(rotate_env, seed=0)
    assert info["success"], info
    assert info["roll_error"] < np.radians(5.0) and info["roll_error_back"] < np.radians(5.0)
    assert phases[0] == "centre" and phases[-1] == "hold"
    assert {"front turn", "back turn", "uncentre"} <= set(phases)
    assert info["sim_time"] < rotate_env.config.max_episode_seconds


def test_a_fresh_expert_reads_the_phase_off_the_pose(rotate_env) -> None:
    """DAgger hands the expert states it did not drive to: from a rolled, clamped robot a new
    expert holds the clamp; from the start pose it centres."""
    info, _ = run_expert(rotate_env, seed=0)
    assert info["success"]
    expert = RotateExpert(rotate_env)
    expert.reset()  # the pose the first expert left: rolled and clamped
    assert expert.phase() == "hold"
    action = expert.action()
    assert action[6] >= 0.0 and action[7] >= 0.0  # both apexes forced (clamped)
    assert action[8] < 0.0 and action[9] < 0.0  # wheels braked
    rotate_env.reset(seed=0)
    expert.reset()
    assert expert.phase() == "centre"


def test_the_expert_needs_rotate_with_the_6_2_2_action_space() -> None:
    with pytest.raises(InputError, match="env"):
        RotateExpert(gym.make(ROTATE, action_space="5+1").unwrapped)
    with pytest.raises(InputError, match="env"):
        RotateExpert(gym.make(TURN).unwrapped)


def test_action_before_reset_is_an_error(rotate_env) -> None:
    with pytest.raises(RuntimeError, match="reset"):
        RotateExpert(rotate_env).phase()


@pytest.mark.parametrize("variant", ["6+2+2-relative", "6+2+2-mixed"])
def test_the_expert_rolls_with_relative_setpoints(variant: str) -> None:
    """``6+2+2-relative``: the same moves, its setpoints given as changes of the joint angles;
    ``6+2+2-mixed``: the same, but the apexes' setpoints absolute."""
    env = gym.make(ROTATE, **{**ENV, "action_space": variant}).unwrapped
    info, phases = run_expert(env, seed=0)
    assert info["success"], info
    assert phases[0] == "centre" and phases[-1] == "hold"
    env.close()


def test_an_expert_with_observed_memory_labels_from_what_a_policy_sees() -> None:
    """``memory="observed"`` (the default where the env shows the previous action): the move
    comes from the pose and the previous action alone, so a fresh expert labels every state as
    the one that drove there (DAgger's labels are a function of the learner's observation), and
    the previous action's move reads back off its switches."""
    env = gym.make(ROTATE, **{**ENV, "action_space": "6+2+2-mixed",
                              "observe_previous_action": True}).unwrapped
    expert = RotateExpert(env)
    assert expert.memory == "observed"
    env.reset(seed=0)
    expert.reset()
    same = {"uncentre": "centre"}  # one mode, the same switches
    info: dict = {}
    for t in range(env.config.max_steps):
        phase = expert.phase()
        action = expert.action()
        if t % 5 == 0:
            fresh = RotateExpert(env)
            fresh.reset()
            assert fresh.phase() == phase
            np.testing.assert_array_equal(fresh.action(), action)
        _, _, terminated, truncated, info = env.step(action)
        assert expert.previous_move() == same.get(phase, phase)
        if terminated or truncated:
            break
    assert info["success"], info
    env.close()


def test_the_memory_follows_what_the_env_shows() -> None:
    hidden = gym.make(ROTATE, **{**ENV, "observe_previous_action": False}).unwrapped
    assert RotateExpert(hidden).memory == "own"
    assert RotateExpert(hidden, memory="observed").memory == "observed"
    assert RotateExpert(hidden, memory="none").memory == "none"
    with pytest.raises(InputError, match="memory"):
        RotateExpert(hidden, memory="nothing")
    hidden.close()


def test_the_moves_space_runs_the_chosen_move_with_the_experts_primitives() -> None:
    """``moves``: nine scores; the largest one's move acts with the setpoints the expert
    commands for it in ``6+2+2-mixed``. The expert's labels are +1 on its move, −1 elsewhere,
    and an episode of them rolls to the goal with the same ``ctrl`` at every step as the
    mixed-space expert's own actions."""
    from piratenav.envs.rotate_expert import MOVES

    moves = gym.make(ROTATE, **{**ENV, "action_space": "moves",
                                "observe_previous_action": True}).unwrapped
    assert moves.action_space.shape == (len(MOVES),)
    state = moves.observation_space["state"].shape[0]
    mixed = gym.make(ROTATE, **{**ENV, "action_space": "6+2+2-mixed",
                                "observe_previous_action": True}).unwrapped
    assert state == mixed.observation_space["state"].shape[0] - 10 + len(MOVES)
    expert = RotateExpert(moves)
    moves.reset(seed=0)
    expert.reset()
    info: dict = {}
    for _ in range(moves.config.max_steps):
        label = expert.action()
        phase = expert.phase()
        assert sorted(label.tolist()) == [-1.0] * (len(MOVES) - 1) + [1.0]
        assert MOVES[int(np.argmax(label))] == phase
        primitive = expert.move_action(phase)
        ctrl = moves.task.action_map.ctrl(primitive, moves.world, moves.task.wheel_hold.copy())
        _, _, terminated, truncated, info = moves.step(label)
        np.testing.assert_allclose(moves.world.data.ctrl, ctrl)
        assert expert.previous_move() == phase
        if terminated or truncated:
            break
    assert info["success"], info
    moves.close()
    mixed.close()


def test_a_moves_action_is_its_largest_score() -> None:
    """Noise on the scores that keeps the largest one where it is acts as the clean label."""
    env = gym.make(ROTATE, **{**ENV, "action_space": "moves"}).unwrapped
    env.reset(seed=1)
    expert = RotateExpert(env)
    expert.reset()
    label = expert.action()
    noisy = label * 0.3 + np.random.default_rng(0).normal(0.0, 0.05, label.shape)
    env.task.apply(noisy.astype(np.float32))
    ctrl_noisy = env.world.data.ctrl.copy()
    env.task.apply(label)
    np.testing.assert_allclose(env.world.data.ctrl, ctrl_noisy)
    env.close()


def test_the_move_state_observation_is_what_the_expert_decides_on() -> None:
    """``observe_move_state``: the state ends with both halves' swap turns, both V's
    openings and the centredness, as the expert computes them; only in the moves' spaces."""
    from piratenav.envs.base import field_slice

    env = gym.make(ROTATE, **{**ENV, "action_space": "moves",
                              "observe_move_state": True}).unwrapped
    obs, _ = env.reset(seed=2)
    expert = RotateExpert(env)
    expert.reset()
    fields = env.task.state_fields()
    tail = np.concatenate([obs["state"][field_slice(fields, name)]
                           for name in ("swap_turns", "openings", "centredness")])
    np.testing.assert_allclose(tail, expert.move_state(), atol=1e-6)
    assert 0.0 <= tail[4] <= 1.0
    obs, *_ = env.step(expert.action())
    np.testing.assert_allclose(obs["state"][-5:], expert.move_state(), atol=1e-6)
    env.close()
    with pytest.raises(InputError, match="observe_move_state"):
        gym.make(ROTATE, action_space="5+1", observe_move_state=True)
