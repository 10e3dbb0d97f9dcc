"""``piratenav/Traverse-v0``: the learned top level's environment — spaces, determinism, the
options and their initiation conditions, the rewards of §4.4, and a PPO smoke test."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import piratenav  # noqa: F401  (registers the ids)
from piratenav.errors import InputError
from piratenav.hierarchy.traverse import subgoal_of
from piratenav.hierarchy.traverse_env import (
    OPTION_NAMES,
    TraverseConfig,
    TraverseEnv,
    require_top_policy,
    rules_action,
    subgoal_value,
)

#: Two short segments: two bends, a few options to the target.
SMALL = dict(segments=2, first_length=4, min_length=2, max_length=2, options="scripted")


def _subgoal_slot(env: TraverseEnv) -> int:
    """The action slot of the route's subgoal at the next bend."""
    bend = env._bends[env._next_bend()]
    goal = subgoal_of(env.top.ctl.world.network, bend)
    return goal if isinstance(goal, int) else (6 if goal == "left" else 7)


def test_the_env_passes_gymnasiums_checker() -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make("piratenav/Traverse-v0", **SMALL)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space == gym.spaces.MultiDiscrete([len(OPTION_NAMES), 8])


def test_the_same_seed_gives_the_same_network_and_observation() -> None:
    a, b = TraverseEnv(**SMALL), TraverseEnv(**SMALL)
    oa, ia = a.reset(seed=7)
    ob, ib = b.reset(seed=7)
    assert ia == ib and np.array_equal(oa["state"], ob["state"])
    assert np.array_equal(oa["image"], ob["image"])
    _, ic = b.reset(seed=8)
    assert ic["network_seed"] != ia["network_seed"]


def test_the_rules_walkers_decisions_reach_the_target_with_rewards() -> None:
    env = TraverseEnv(**SMALL)
    env.reset(seed=3)
    total, rewards, info, picked = 0.0, [], {}, []
    for _ in range(30):
        action = rules_action(env)
        picked.append(OPTION_NAMES[int(action[0])])
        _, r, term, trunc, info = env.step(action)
        rewards.append(r)
        total += r
        if term or trunc:
            break
    assert info["success"] and info["reason"] == "reached target"
    assert "failure" not in info and info["distance"] > 1.0
    assert rewards[-1] > 5.0  # the target's reward
    assert env._cleared == len(env._bends)
    assert total > 10.0
    assert picked[0] == "clamp_drive" and picked.count("enter_turn") == len(env._bends)


def test_the_walker_backs_up_after_an_option_that_failed_and_rolls_once() -> None:
    env = TraverseEnv(**SMALL)
    env.reset(seed=3)
    env._last_ok, env.last_option = 0.0, "clamp_drive"
    assert OPTION_NAMES[int(rules_action(env)[0])] == "back_up"
    env.last_option = "back_up"  # backed up: the walker goes on
    assert OPTION_NAMES[int(rules_action(env)[0])] == "clamp_drive"
    env._last_ok = 1.0
    env.step(rules_action(env))  # to the stop point before the first bend
    bend = env._bends[0]
    if not env.top.ctl.roll_ok(env.top.ctl.required_roll(bend)):
        assert OPTION_NAMES[int(rules_action(env)[0])] == "rotate"
    env.last_option = "rotate"  # rolled once: enter, even if the slot is a little off
    action = rules_action(env)
    assert OPTION_NAMES[int(action[0])] == "enter_turn"
    goal = subgoal_of(env.top.ctl.world.network, bend)
    assert subgoal_value("enter_turn", int(action[1])) == goal


def test_a_turn_subgoal_off_the_route_ends_the_episode_with_the_penalty() -> None:
    env = TraverseEnv(**{**SMALL, "p_tee": 1.0})  # a tee first: a subgoal picks its outlet
    env.reset(seed=3)
    env.step(np.array([0, 0]))  # to the stop point before the first bend
    assert env._bends[0].kind == "tee"
    right = _subgoal_slot(env)
    wrong = 6 if right == 7 else 7 if right == 6 else 6
    _, r, term, _, info = env.step(np.array([2, wrong]))
    assert term and info["reason"] == "left the route" and r <= env.config.penalty
    assert info["failure"] == "left the route"


def test_an_option_that_cannot_start_costs_a_little_and_runs_nothing() -> None:
    env = TraverseEnv(**SMALL)
    env.reset(seed=3)
    t0 = env.top.ctl.time
    _, r, term, _, _ = env.step(np.array([3, 0]))  # back turn: no bend entered
    assert not term and env.top.ctl.time == t0 and r == pytest.approx(-env.config.idle_penalty)
    _, r, _, _, info = env.step(np.array([4, 0]))  # back up: the recovery primitive runs
    assert info["option"] == "back_up" and env.top.recoveries == 1
    for _ in range(env.config.max_failures):  # nothing that can start, again and again
        _, r, term, _, info = env.step(np.array([3, 0]))
    assert term and info["reason"] == "stuck" and r < env.config.penalty


def test_subgoal_slots_and_config_checks() -> None:
    assert subgoal_value("rotate", 4) == 0.0 and subgoal_value("rotate", 6) == pytest.approx(
        np.pi / 2)
    assert subgoal_value("enter_turn", 6) == "left" and subgoal_value("enter_turn", 2) == 2
    assert subgoal_value("clamp_drive", 3) is None
    with pytest.raises(InputError, match="options"):
        TraverseConfig(options="magic")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="segments"):
        TraverseConfig(segments=0)
    with pytest.raises(InputError, match=r"^bends: unknown option for TraverseConfig; allowed: "):
        TraverseConfig.from_options({"bends": 3})
    with pytest.raises(InputError, match="^bends: "):
        TraverseEnv(bends=3)
    assert TraverseConfig.from_options({"segments": 2}) == TraverseConfig(segments=2)


def test_the_shipped_top_level_is_found_or_named_missing(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from piratenav import policies

    assert require_top_policy() == policies.policy_dir("traverse") / "model.zip"
    monkeypatch.setattr(policies, "ROOT", tmp_path)
    with pytest.raises(InputError, match="^--top: learned: no trained top-level policy ships"):
        require_top_policy()


def test_ppo_trains_on_it_for_a_few_steps() -> None:
    from stable_baselines3 import PPO

    env = TraverseEnv(**SMALL, max_options=3)
    model = PPO("MultiInputPolicy", env, n_steps=4, batch_size=4, n_epochs=1, seed=0,
                device="cpu")
    model.learn(total_timesteps=4)
    assert model.num_timesteps == 4
    action, _ = model.predict(env.reset(seed=1)[0], deterministic=True)
    assert env.action_space.contains(action)


def test_a_trained_top_level_drives_a_given_network(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from stable_baselines3 import PPO

    from piratenav.hierarchy.traverse_env import run_learned_top
    from piratenav.pipes.presets import preset

    env = TraverseEnv(**SMALL)
    path = tmp_path / "top.zip"
    PPO("MultiInputPolicy", env, n_steps=4, batch_size=4, seed=0, device="cpu").save(path)
    net = preset("straight")
    result = run_learned_top(net, path, seed=2, options="scripted", max_sim_time=10.0)
    # an untrained policy: whatever it picks, the run is on the given network and reports
    assert result.route == list(range(len(net.elements))) and result.seed == 2
    assert result.reason and result.sim_time > 0.0
    assert result.success == (result.reason == "reached target")
