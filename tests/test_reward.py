"""The shared reward (vkc_gym/envs/reward.py): each term as documented, the oscillation term's defaults per task."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import vkc_gym  # noqa: F401
from vkc_gym.baselines import OSCILLATION_WEIGHT
from vkc_gym.envs.reward import TERMS, RewardScales, RewardWeights, reward_terms

INFO = {
    "translation_error": 0.01,
    "orientation_error": 0.02,
    "interaction_force": 30.0,
    "relative_translation_error": 0.001,
    "relative_orientation_error": 0.002,
    "manipulability_left": 0.08,
    "manipulability_right": 0.06,
    "commanded_speed_sq": 0.5,
    "force_oscillation_n": 4.0,
}


def test_every_term_as_documented():
    w = RewardWeights(alive=1.0, tracking=0.5, interaction=2.0, relative_pose=0.5, manipulability=0.1, effort=0.01,
                      oscillation=3.0)  # fmt: skip
    s = RewardScales(interaction_n=100.0)
    total, terms = reward_terms(INFO, w, s)
    assert set(terms) == {f"reward_{t}" for t in TERMS}
    assert terms["reward_interaction"] == pytest.approx(-2.0 * 30.0 / 100.0)
    assert terms["reward_oscillation"] == pytest.approx(-3.0 * 4.0 / 100.0)
    assert terms["reward_tracking"] == pytest.approx(-0.5 * (0.01 / 0.05 + 0.02 / 0.05))
    assert total == pytest.approx(sum(terms.values()))


def test_oscillation_is_zero_without_the_signal_or_the_weight():
    info = {k: v for k, v in INFO.items() if k != "force_oscillation_n"}
    _, terms = reward_terms(info, RewardWeights(oscillation=2.0), RewardScales())
    assert terms["reward_oscillation"] == 0.0
    _, terms = reward_terms(INFO, RewardWeights(), RewardScales())  # default weight 0
    assert terms["reward_oscillation"] == 0.0


def test_a_non_finite_oscillation_counts_minus_1000():
    _, terms = reward_terms(
        {**INFO, "force_oscillation_n": float("nan")}, RewardWeights(oscillation=1.0), RewardScales()
    )
    assert terms["reward_oscillation"] == -1e3


def test_table_carry_weighs_oscillation_as_the_objective_does():
    """Default: OSCILLATION_WEIGHT × interaction_weight, so interaction + oscillation is −1/scale × (f + 2 osc)."""
    env = gym.make("vkc_gym/TableCarry-v0", interaction_weight=0.5)
    try:
        u = env.unwrapped
        assert u.reward_weights.oscillation == pytest.approx(OSCILLATION_WEIGHT * 0.5)
        _, info = env.reset(seed=3)
        assert info["reward_oscillation"] == 0.0  # the reset's info has every term
        for _ in range(5):
            _, reward, _, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        expect = -OSCILLATION_WEIGHT * 0.5 * info["force_oscillation_n"] / u.reward_scales.interaction_n
        assert info["reward_oscillation"] == pytest.approx(expect)
        assert reward == pytest.approx(sum(info[f"reward_{t}"] for t in TERMS))
    finally:
        env.close()
    env = gym.make("vkc_gym/TableCarry-v0", oscillation_weight=0.0)
    assert env.unwrapped.reward_weights.oscillation == 0.0
    env.close()


def test_other_tasks_keep_their_reward():
    env = gym.make("vkc_gym/LissajousTrace-v0")
    try:
        assert env.unwrapped.reward_weights.oscillation == 0.0
    finally:
        env.close()
