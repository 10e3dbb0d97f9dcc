"""The per-step scripted turn (DAgger's labeller for EnterTurn-v0): it takes a tee through
``env.step`` alone, its phases only move on, and a DAgger roll-out labels every step with it."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from piratenav.envs.expert import BackTurnExpert, EnterTurnExpert, expert_for
from piratenav.errors import InputError
from tests.envs.helpers import BACK, TURN, drive_expert

ENV = {"randomize": False, "action_space": "12-signed", "forced_clamp": False,
       "start_roll": "aligned", "map_state": True, "observe_previous_action": False}


def run_expert(env, seed: int) -> tuple[dict, list[str]]:
    return drive_expert(env, EnterTurnExpert(env), seed)


def test_the_expert_takes_a_transversal_tee_through_env_step() -> None:
    env = gym.make(TURN, p_tee=1.0, tee_orientation="transversal", **ENV).unwrapped
    info, phases = run_expert(env, seed=3)
    assert info["success"] and not info["wrong_target"]
    assert phases == ["approach", "follow", "clamp front", "pull"]


def test_the_expert_drives_through_a_smooth_corner_clamped() -> None:
    env = gym.make(TURN, static="corner", **ENV).unwrapped
    info, phases = run_expert(env, seed=0)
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


BACK_ENV = {"randomize": False, "action_space": "12-signed", "forced_clamp": False,
            "observe_previous_action": False}


def run_back_expert(env, seed: int) -> tuple[dict, list[str]]:
    expert = expert_for(env)
    assert isinstance(expert, BackTurnExpert)
    return drive_expert(env, expert, seed)


def first_seed(env, rising: bool) -> int:
    for seed in range(40):
        env.reset(seed=seed)
        if (env.episode.goal.axis[2] > 0.9) == rising:
            return seed
    raise AssertionError("no such exit in the first 40 seeds")


def test_the_back_turn_expert_clamps_the_front_pulls_and_drives_out() -> None:
    env = gym.make(BACK, p_tee=0.0, **BACK_ENV).unwrapped
    info, phases = run_back_expert(env, seed=first_seed(env, rising=False))
    assert info["success"]
    assert phases == ["clamp front", "pull", "out"]


def test_the_back_turn_expert_climbs_into_a_rising_exit() -> None:
    env = gym.make(BACK, **BACK_ENV).unwrapped
    info, phases = run_back_expert(env, seed=first_seed(env, rising=True))
    assert info["success"] and phases == ["climb"]


def test_the_back_turn_expert_needs_the_servo_clamp() -> None:
    env = gym.make(BACK, **{**BACK_ENV, "forced_clamp": True}).unwrapped
    with pytest.raises(InputError, match="env"):
        expert_for(env)


def test_expert_demos_of_back_turn_replay(tmp_path: Path) -> None:
    from piratenav.rl.demos import load_demos, record_demos

    env = {**BACK_ENV, "p_tee": 0.0}
    manifest = record_demos("back-turn", 1, tmp_path / "expert", env_overrides=env,
                            max_attempts=2, expert=True)
    assert manifest["labeller"] == "expert" and manifest["replay_success_rate"] == 1.0
    _, episodes = load_demos(tmp_path / "expert", "back-turn")
    wheels = episodes[0]["actions"][:, 6:]
    # clamp the front with the wheels stopped, then pull and drive out forward
    assert len(episodes) == 1 and np.all(wheels[0] == 0.0) and np.all(wheels[-1] > 0.0)


@pytest.mark.parametrize("kwargs", [{"noise": 0.1}, {"dagger_policy": "model.zip"}])
def test_expert_demos_refuse_noise_and_a_learner(tmp_path: Path, kwargs: dict) -> None:
    from piratenav.rl.demos import record_demos

    (tmp_path / "model.zip").write_bytes(b"")
    if "dagger_policy" in kwargs:
        kwargs = {"dagger_policy": tmp_path / "model.zip"}
    with pytest.raises(InputError, match="--expert"):
        record_demos("back-turn", 1, tmp_path / "out", env_overrides=BACK_ENV, expert=True,
                     **kwargs)


def test_back_turn_map_state_places_the_robot_in_the_bend() -> None:
    """BackTurn-v0's map state: the robot starts bent through the turn — rear tip before the
    junction along the incoming axis, front tip past it along the exit axis — and the exit
    axis is the front section's heading."""
    from piratenav.envs.enter_turn import MAP_STATE_FIELDS

    plain = gym.make(BACK, **BACK_ENV).unwrapped
    env = gym.make(BACK, map_state=True, **BACK_ENV).unwrapped
    n = sum(f.size for f in MAP_STATE_FIELDS)
    obs, _ = env.reset(seed=0)
    plain_obs, _ = plain.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["state"].shape[0] == plain_obs["state"].shape[0] + n
    m = obs["state"][-n:]
    axis_out, coords = m[6:9], m[9:].reshape(8, 2)
    assert axis_out[0] > 0.8
    assert coords[0, 0] < -0.1 and coords[-1, 1] > 0.2


def test_expert_for_picks_the_rotate_expert() -> None:
    from piratenav.envs.rotate_expert import RotateExpert
    from tests.envs.helpers import ROTATE

    env = gym.make(ROTATE, action_space="6+2+2", randomize=False).unwrapped
    assert isinstance(expert_for(env), RotateExpert)
    assert isinstance(expert_for(gym.make(TURN, **ENV)), EnterTurnExpert)


def test_the_front_clamp_ends_when_the_front_v_counts_as_clamped() -> None:
    """``clamp_until="clamped"`` (the default) is a function of the pose: the pull starts, or the
    robot stays still in the held state, once the task counts the front V clamped; ``"time"``
    keeps the operator's timed clamp; anything else is refused."""
    env = gym.make(TURN, p_tee=1.0, tee_orientation="transversal", **ENV).unwrapped
    expert = EnterTurnExpert(env)
    assert expert.clamp_until == "clamped"
    env.reset(seed=3)
    expert.reset()
    info: dict = {}
    previous, clamp_start, phases = "", 0.0, []
    for _ in range(env.config.max_steps):
        phase = expert.phase()
        now = float(env.world.data.time)
        if phase == "clamp front" and previous != phase:
            clamp_start = now
        if phase == "pull" and previous == "clamp front":
            clamped, inside = expert._front_clamped()
            assert (clamped and not inside) or now - clamp_start >= expert.CLAMP_PATIENCE
        if phase == "clamp front" and now - clamp_start < expert.CLAMP_PATIENCE:
            assert not (expert._front_clamped()[0] and not expert._front_clamped()[1])
        phases.append(phase)
        previous = phase
        _, _, terminated, truncated, info = env.step(expert.action())
        if terminated or truncated:
            break
    assert info["success"] and "clamp front" in phases
    timed = EnterTurnExpert(env, clamp_until="time")
    assert timed.clamp_until == "time"
    with pytest.raises(InputError, match="clamp_until"):
        EnterTurnExpert(env, clamp_until="never")


def test_an_entered_back_turn_starts_where_the_enter_turn_expert_succeeded() -> None:
    """``start="entered"``: the reset drives the robot into the bend with the per-step
    enter-turn expert until EnterTurn's success (the front V clamped in the exit outlet), and
    the back-turn episode (steps 0, its own reward) begins there; the back-turn expert takes it
    out."""
    from piratenav.envs.common import clamped_halves

    env = gym.make(BACK, p_tee=0.0, start="entered", **BACK_ENV).unwrapped
    obs, info = env.reset(seed=3)
    assert info["steps"] == 0 and info["sim_time"] > 1.0  # the enter half ran in the reset
    assert env.observation_space.contains(obs)
    reading = env.sensors.read(with_image=False)
    assert clamped_halves(env.world, reading, env.config.clamp_tolerance)[1]  # the front V
    goal = env.episode.goal
    # the front tip is in the exit outlet, the rear tip still before it
    assert float(np.dot(env.task.front() - goal.point, goal.axis)) > 0.0
    assert env.task.remaining() > 0.0
    info, phases = run_back_expert(env, seed=3)
    assert info["success"], info
    # handed over with the front V clamped, the expert pulls at once (no timed clamp)
    assert phases[0] in ("pull", "climb") and "clamp front" not in phases
    again, _ = env.reset(seed=3)  # a seed gives one episode
    np.testing.assert_array_equal(again["state"], obs["state"])
    env.close()
