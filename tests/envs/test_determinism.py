"""Same seed, same episode: observations, rewards and info agree exactly."""

from __future__ import annotations

import numpy as np
import pytest

from tests.envs.helpers import BACK, CLAMP, IDS, ROTATE, TURN, make, rollout


def assert_same(a: list, b: list) -> None:
    assert len(a) == len(b)
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b):
        for k in oa:
            np.testing.assert_array_equal(oa[k], ob[k], err_msg=k)
        assert ra == rb
        assert ia.keys() == ib.keys()
        for k in ia:
            assert ia[k] == ib[k], k


@pytest.mark.parametrize("env_id", IDS)
def test_two_envs_same_seed_identical(env_id: str) -> None:
    a = rollout(make(env_id), seed=7, steps=25)
    b = rollout(make(env_id), seed=7, steps=25)
    assert_same(a, b)


def test_randomized_env_is_reproducible_and_varies() -> None:
    a = rollout(make(TURN, randomize=True), seed=3, steps=10)
    b = rollout(make(TURN, randomize=True), seed=3, steps=10)
    assert_same(a, b)
    c = rollout(make(TURN, randomize=True), seed=4, steps=10)
    assert a[0][2]["dr_friction"] != c[0][2]["dr_friction"]


@pytest.mark.parametrize("env_id", [CLAMP, BACK])
def test_reused_world_matches_fresh_build(env_id: str) -> None:
    """A world taken from the cache after other episodes replays as a freshly built one."""
    env = make(env_id)
    first = rollout(env, seed=11, steps=8)
    rollout(env, seed=12, steps=8)  # another episode, possibly another network
    again = rollout(env, seed=11, steps=8)
    fresh = rollout(make(env_id, world_cache=0), seed=11, steps=8)
    assert_same(first, again)
    assert_same(first, fresh)


def test_different_seeds_differ() -> None:
    a = make(ROTATE).reset(seed=0)[0]
    b = make(ROTATE).reset(seed=1)[0]
    assert not np.array_equal(a["state"], b["state"])
