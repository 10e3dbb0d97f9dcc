"""Every task env reports its episode's scenario in ``info`` (start, wide, reducer and the
configuration words the evaluation splits success by, Table 6.4 style), and it matches the
network the episode runs in."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import piratenav  # noqa: F401
from piratenav.envs.scenarios import heading
from piratenav.pipes.goals import DIRECTION_LABELS

SEEDS = range(6)


def words(info: dict) -> dict[str, str]:
    return dict(w.split("=", 1) for w in info["configuration"].split())


def bend_word(env: gym.Env, bend: int) -> str:
    e = env.unwrapped.network.elements[bend]
    return "corner" if e.kind == "corner" else f"tee-{e.orientation}"


def outlet_word(env: gym.Env, bend: int, port: int) -> str:
    return heading(env.unwrapped.network.elements[bend].ports[port].dir)


def start_word(env: gym.Env) -> str:
    z = -float(env.unwrapped.network.start_port.dir[2])
    return "up" if z > 0.5 else "down" if z < -0.5 else "horizontal"


@pytest.mark.parametrize("goal", ["binary", "binary-index", "directional", "position"])
def test_enter_turn_reports_bend_outlet_and_goal(goal: str) -> None:
    env = gym.make("piratenav/EnterTurn-v0", goal=goal, tee_orientation="random")
    seen = set()
    for seed in SEEDS:
        _, info = env.reset(seed=seed)
        w = words(info)
        assert w["bend"] == bend_word(env, info["bend"])
        assert w["outlet"] == outlet_word(env, info["bend"], info["target_port"])
        want = {"binary": info["goal_binary"], "binary-index": info["goal_binary"],
                "directional": DIRECTION_LABELS[info["goal_direction"]]}.get(goal)
        assert w.get("goal") == want
        assert info["start"] == start_word(env) and isinstance(info["wide"], bool)
        seen.add(w["bend"])
    env.close()
    assert len(seen) >= 2  # the seeds draw corners and tees alike


def test_static_longitudinal_tee_and_the_final_info() -> None:
    env = gym.make("piratenav/EnterTurn-v0", static="tee-longitudinal", max_episode_seconds=0.1)
    _, info = env.reset(seed=0)
    assert words(info)["bend"] == "tee-longitudinal"
    done = False
    while not done:
        _, _, term, trunc, last = env.step(np.zeros(env.action_space.shape, np.float32))
        done = term or trunc
    assert last["configuration"] == info["configuration"] and last["start"] == info["start"]
    env.close()


def test_back_turn_and_rotate_report_their_exit() -> None:
    env = gym.make("piratenav/BackTurn-v0")
    for seed in SEEDS:
        _, info = env.reset(seed=seed)
        assert words(info) == {"bend": bend_word(env, info["bend"]),
                               "outlet": outlet_word(env, info["bend"], info["exit_port"])}
    env.close()
    env = gym.make("piratenav/Rotate-v0")
    for seed in SEEDS:
        _, info = env.reset(seed=seed)
        w = words(info)
        assert w["bend"] == bend_word(env, info["bend"]) and w["outlet"] in ("up", "down",
                                                                             "sideways")
    env.close()
    # with a uniform roll goal the outlet does not decide the goal: not reported
    env = gym.make("piratenav/Rotate-v0", goal_mode="uniform")
    _, info = env.reset(seed=0)
    assert set(words(info)) == {"bend"}
    env.close()


def test_clamp_drive_splits_by_start_wide_and_reducer() -> None:
    env = gym.make("piratenav/ClampDrive-v0", p_reducer=1.0, p_wide_start=1.0,
                   start_orientation="up")
    _, info = env.reset(seed=0)
    assert info["configuration"] == "" and info["reducer"] and info["wide"]
    assert info["start"] == "up"
    env.close()
