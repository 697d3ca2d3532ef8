"""vkc_gym.wrappers: the learning formulations' env wrappers (shapes, determinism, bad values, the env checkers)."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest

import vkc_gym  # noqa: F401  (registers the envs)
from vkc_gym.wrappers import (
    EPISODE_SERIES,
    WRAPPERS,
    ObservationHistory,
    ResidualRamp,
    SensingDecision,
    apply_wrappers,
)

ENV_ID = "vkc_gym/TableCarryJ-v0"


def _env(steps: int = 12, **kwargs):
    return gym.make(ENV_ID, max_episode_steps=steps, **kwargs)


def _rollout(env, actions, seed=7):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs, reward, info))
        if terminated or truncated:
            break
    return out


# ------------------------------------------------------------------------------------------ ObservationHistory
def test_history_shape_order_and_reset_fill():
    inner = _env()
    n = inner.observation_space.shape[0]
    env = ObservationHistory(inner, k=3)
    assert env.observation_space.shape == (3 * n,)
    obs, _ = env.reset(seed=3)
    first = obs[:n]
    np.testing.assert_array_equal(obs.reshape(3, n), np.tile(first, (3, 1)))  # filled with the reset observation
    seen = [first, first]  # the fill: the reset observation in every row
    for _ in range(4):
        obs, *_ = env.step(np.zeros(2, np.float32))
        stack = obs.reshape(3, n)
        seen.insert(0, stack[0])
        np.testing.assert_array_equal(stack[1], seen[1])  # newest first: row 1 is the previous step's observation
        np.testing.assert_array_equal(stack[2], seen[2])
    assert env.observation_space.contains(obs)
    env.close()


def test_history_is_deterministic():
    actions = [np.array([0.3, -0.2], np.float32)] * 5
    a = _rollout(ObservationHistory(_env(), k=4), actions)
    b = _rollout(ObservationHistory(_env(), k=4), actions)
    np.testing.assert_array_equal(a[0], b[0])
    for (oa, ra, _), (ob, rb, _) in zip(a[1:], b[1:]):
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb


@pytest.mark.parametrize("k", [0, -1, 2.5, True, "8"])
def test_history_refuses_bad_k(k):
    with pytest.raises(ValueError, match=f"ObservationHistory k must be an integer >= 1, got {k!r}"):
        ObservationHistory(_env(), k=k)


# ------------------------------------------------------------------------------------------ SensingDecision
def test_sensing_decision_is_one_step_with_the_episode_series():
    env = SensingDecision(_env(steps=20), sensing_s=0.25)  # 5 sensing steps of 50 ms
    n = env.env.observation_space.shape[0]
    assert env.sensing_steps == 5
    assert env.observation_space.shape == (2 * n,)
    obs, _ = env.reset(seed=11)
    assert obs.shape == (2 * n,) and np.all(np.isfinite(obs))
    _, reward, terminated, truncated, info = env.step(np.array([0.1, 0.1], np.float32))
    assert truncated and not terminated  # the inner time limit ends the one-step episode
    assert info["inner_steps"] == 20 and info["sensing_steps"] == 5
    for key in EPISODE_SERIES:
        assert info[f"episode_{key}"].shape == (20,)
    assert np.isfinite(reward)
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(np.zeros(2, np.float32))


def test_sensing_decision_reward_is_the_decision_phase_and_zero_action_matches_the_plain_env():
    """The zero decision replays the plain env at the zero action: the same series, the reward the sum of its
    post-sensing rewards."""
    plain = _env(steps=16)
    plain.reset(seed=5)
    rewards, forces = [], []
    for _ in range(16):
        _, r, _term, _trunc, info = plain.step(np.zeros(2, np.float32))
        rewards.append(r)
        forces.append(info["interaction_force"])
    env = SensingDecision(_env(steps=16), sensing_s=0.2)
    env.reset(seed=5)
    _, reward, _, _, info = env.step(np.zeros(2, np.float32))
    np.testing.assert_array_equal(info["episode_interaction_force"], forces)
    assert reward == pytest.approx(sum(rewards[env.sensing_steps :]), rel=1e-12)


def test_sensing_decision_is_deterministic():
    def run():
        env = SensingDecision(_env(steps=14), sensing_s=0.2)
        obs, _ = env.reset(seed=9)
        out = env.step(np.array([-0.4, 0.2], np.float32))
        return obs, out[1], out[4]["episode_interaction_force"]

    a, b = run(), run()
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]
    np.testing.assert_array_equal(a[2], b[2])


@pytest.mark.parametrize("value", [0, -1.0, 10.5, float("nan"), "1.5", True])
def test_sensing_decision_refuses_bad_sensing_time(value):
    with pytest.raises(ValueError, match=r"SensingDecision sensing_s must be a number in \(0, 10\]"):
        SensingDecision(_env(), sensing_s=value)


# ------------------------------------------------------------------------------------------ ResidualRamp
def test_ramp_interpolates_the_damping_over_the_ticks_and_ends_on_the_step():
    env = ResidualRamp(_env())
    base = env.unwrapped
    env.reset(seed=2)
    env.step(np.array([1.0, 1.0], np.float32))  # move the residual off zero (0.01 per step at most)
    before = base.applied_residual
    d0 = base._config.admittance_damping[0]
    seen = []
    hook_of_step = None

    def spy(tick):
        seen.append((tick, base._config.admittance_damping[0], base.applied_residual))

    original = base._simulate

    def simulate():
        nonlocal hook_of_step
        hook_of_step = base.tick_hook

        def both(tick):
            hook_of_step(tick)
            spy(tick)

        base.tick_hook = both
        return original()

    base._simulate = simulate
    obs, *_ = env.step(np.array([1.0, 1.0], np.float32))
    del base._simulate
    after = base.applied_residual
    assert base.tick_hook is None  # cleared after the step
    n = base.control_ticks_per_action
    assert [t for t, *_ in seen] == list(range(n))
    for tick, damping, a in seen:
        np.testing.assert_allclose(a, before + (tick + 1) / n * (after - before), atol=1e-15)
        assert damping != d0 or tick == -1
    np.testing.assert_array_equal(seen[-1][2], after)  # the last tick runs this step's residual exactly
    damping = [d for _, d, _ in seen]
    assert all(b > a for a, b in itertools.pairwise(damping))  # D rises tick by tick (action +1 raises it)
    np.testing.assert_array_equal(obs[base.observation_structure["weight_multipliers"]], after.astype(np.float32))


def test_ramp_changes_the_episode_only_when_the_residual_moves_and_is_deterministic():
    zero = [np.zeros(2, np.float32)] * 4
    plain = _rollout(_env(), zero)
    ramped = _rollout(ResidualRamp(_env()), zero)
    for (op, rp, _), (o, r, _) in zip(plain[1:], ramped[1:]):  # a constant residual: the same episode bitwise
        np.testing.assert_array_equal(op, o)
        assert rp == r
    moving = [np.array([1.0, -1.0], np.float32)] * 4
    a = _rollout(ResidualRamp(_env()), moving)
    b = _rollout(ResidualRamp(_env()), moving)
    c = _rollout(_env(), moving)
    for (oa, _, _), (ob, _, _) in zip(a[1:], b[1:]):
        np.testing.assert_array_equal(oa, ob)
    assert not np.array_equal(a[-1][0], c[-1][0])  # ramping, not stepping, changes the motion


def test_ramp_refuses_a_non_vkc_env():
    with pytest.raises(ValueError, match="ResidualRamp needs a vkc_gym env"):
        ResidualRamp(gym.make("Pendulum-v1"))


# ------------------------------------------------------------------------------------------ registry and checkers
def test_apply_wrappers_names_bad_entries():
    with pytest.raises(ValueError, match=r"unknown env wrapper 'vkc_gym\.wrappers\.Nope'"):
        apply_wrappers(_env(), [{"vkc_gym.wrappers.Nope": {}}])
    with pytest.raises(ValueError, match="bad arguments"):
        apply_wrappers(_env(), [{"vkc_gym.wrappers.ObservationHistory": {"kk": 3}}])
    with pytest.raises(ValueError, match="must be a mapping"):
        apply_wrappers(_env(), [{"vkc_gym.wrappers.ObservationHistory": [3]}])
    env = apply_wrappers(
        _env(), [{"vkc_gym.wrappers.ResidualRamp": {}}, {"vkc_gym.wrappers.ObservationHistory": {"k": 2}}]
    )
    assert isinstance(env, ObservationHistory) and isinstance(env.env, ResidualRamp)
    assert set(WRAPPERS) == {
        f"vkc_gym.wrappers.{c.__name__}" for c in (ObservationHistory, SensingDecision, ResidualRamp)
    }


@pytest.mark.parametrize(
    "make",
    [
        lambda: ObservationHistory(_env(), k=3),
        lambda: SensingDecision(_env(steps=12), sensing_s=0.1),
        lambda: ResidualRamp(_env()),
    ],
    ids=["history", "sensing_decision", "ramp"],
)
def test_stable_baselines3_check_env(make):
    from stable_baselines3.common.env_checker import check_env

    check_env(make(), warn=True)
