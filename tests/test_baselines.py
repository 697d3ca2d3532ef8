"""vkc_gym.baselines: the objective, the episode scores, the seeds, and the variable-admittance law's direction."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import vkc_gym  # noqa: F401
from controller.errors import InputError
from vkc_gym.baselines import (
    HELD_OUT_SEED,
    OSCILLATION_WEIGHT,
    TERMINATION_PENALTY_N,
    TUNING_SEED_BASE,
    ConstantWeights,
    VariableAdmittance,
    VariableAdmittanceParams,
    episode_scores,
    episodes,
    make_policy,
    objective,
    run_episode,
)


def test_objective_and_episode_scores():
    assert objective(10.0, 1.0, False) == pytest.approx(10.0 + OSCILLATION_WEIGHT)
    assert objective(10.0, 1.0, True) == pytest.approx(10.0 + OSCILLATION_WEIGHT + TERMINATION_PENALTY_N)
    s = episode_scores([1.0, 3.0, np.nan], [0.0, 3.0, 4.0], [1.0, 1.0, 1.0], terminated=True, reason="force_limit")
    assert s["interaction_force_mean_n"] == pytest.approx(4.0 / 3) and s["interaction_force_max_n"] == 3.0
    assert s["oscillation"] == pytest.approx(np.sqrt(25.0 / 3))
    assert not s["success"] and s["termination_reason"] == "force_limit"
    assert s["objective"] == pytest.approx(objective(4.0 / 3, np.sqrt(25.0 / 3), True))
    with pytest.raises(InputError, match="no steps"):
        episode_scores([], [], [], False)


def test_seed_sets_are_disjoint():
    held = {s for _, s in episodes(HELD_OUT_SEED, 100)}
    tuning = {s for _, s in episodes(TUNING_SEED_BASE, 100)}
    assert not held & tuning
    assert max(held) < 500_000 and min(tuning) > 1_000_000  # below validation, above training's lower bound


class _Env:
    """Just what VariableAdmittance reads: the residual's groups and ranges, the observation layout, dt."""

    def __init__(self):
        from controller import ControllerConfig
        from vkc_gym.residual import ResidualMapping

        self.residual = ResidualMapping(("admittance_damping", "admittance_mass"), ControllerConfig())
        self.observation_structure = {"base_velocity": slice(0, 3)}
        self.dt = 0.05


def test_variable_admittance_lowers_damping_when_the_person_speeds_up_and_raises_it_when_they_slow():
    va = VariableAdmittance(_Env(), VariableAdmittanceParams(gain=1.0, base_action=(0.0, 0.25)))
    speeds = np.r_[np.linspace(0.0, 0.8, 20), np.full(60, 0.8), np.linspace(0.8, 0.0, 20)]
    d = []
    for v in speeds:
        a = va(np.array([v, 0.0, 0.0]))
        d.append(a[0])
        assert a[1] == pytest.approx(0.25)  # the mass stays at the constant it modulates around
    d = np.array(d)
    assert d[10:20].max() < 0 < d[88:98].min()  # accelerating: less damping; decelerating: more
    assert abs(d[78]) < 0.05  # cruising: the constant
    assert d.min() >= np.log(0.75) / np.log(3) - 1e-6  # never below 0.75 D_c
    va.reset()
    assert va(np.zeros(3))[0] == 0.0
    with pytest.raises(InputError, match="base_action"):
        VariableAdmittance(_Env(), VariableAdmittanceParams(base_action=(0.0,)))


def test_run_episode_scores_a_short_table_carry_episode():
    env = gym.make("vkc_gym/TableCarry-v0", max_episode_steps=10**9)
    out = run_episode(env, ConstantWeights(np.zeros(env.action_space.shape)), 3, 0.5, {"family": "turn"})
    assert out["steps"] == 10 and out["success"]
    assert out["objective"] >= out["interaction_force_mean_n"] > 0
    assert set(out["conditions"]) >= {"delay_ticks", "arm_stiffness_n_per_m"}
    va = make_policy(env.unwrapped, ("variable_admittance", 1.0, None))
    again = run_episode(env, va, 3, 0.5, {"family": "turn"}, record=("interaction_force",))
    assert again["series"]["interaction_force"].shape == (10,)
    with pytest.raises(InputError, match="unknown baseline"):
        make_policy(env.unwrapped, ("pid",))
