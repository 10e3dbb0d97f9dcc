"""Rewards: the env's reward is the sum of the info terms; the terms follow eq. 4.1 and 4.2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from piratenav.envs import rewards
from tests.envs.helpers import IDS, TURN, make, rollout


@pytest.mark.parametrize("env_id", IDS)
def test_reward_is_sum_of_info_terms(env_id: str) -> None:
    env = make(env_id)
    names = {f"reward_{n}" for n in env.task.term_names}
    for _, reward, info in rollout(env, seed=5, steps=30)[1:]:
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert set(terms) == names
        assert reward == pytest.approx(sum(terms.values()), rel=1e-12, abs=1e-12)


def test_reset_info_has_every_term_at_zero() -> None:
    _, info = make(TURN).reset(seed=0)
    assert {k: v for k, v in info.items() if k.startswith("reward_")} == {
        "reward_progress": 0.0, "reward_spread": 0.0, "reward_end": 0.0}


def test_eq_4_2_terms() -> None:
    assert rewards.progress(0.30, 0.25) == pytest.approx(50.0)
    assert rewards.progress(0.25, 0.30) == pytest.approx(-50.0)
    flat = np.full((64, 64, 3), 128, np.uint8)
    assert rewards.image_spread(flat) == pytest.approx(0.0, abs=1e-9)
    half = np.zeros((64, 64, 3), np.uint8)
    half[:32] = 255  # every channel: half 0, half 1 → σ = 0.5
    assert rewards.image_spread(half) == pytest.approx(10.0 * 1.5)
    assert rewards.end_reward(True, False) == 5000.0
    assert rewards.end_reward(False, True) == -5000.0
    assert rewards.end_reward(False, False) == 0.0


def test_eq_4_1_terms() -> None:
    p0, p2 = np.zeros(3), np.array([0.0, 0.0, 2.0])
    assert rewards.clamping(p0, p2) == pytest.approx(-16.0)
    assert rewards.roll_error(0.1, -0.1) == pytest.approx(-0.8)
    # the angle difference is wrapped: 179° and −179° are 2° apart
    assert rewards.roll_error(math.radians(179), math.radians(-179)) == pytest.approx(
        -4 * math.radians(2))
    assert rewards.wrap_angle(-math.pi) == pytest.approx(math.pi)
