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
    env = gym.make("vkc_gym/TableCarry-v0", max_episode_steps=10**9, action_rate_limit=None)  # absolute actions
    out = run_episode(env, ConstantWeights(np.zeros(env.action_space.shape)), 3, 0.5, {"family": "turn"})
    assert out["steps"] == 10 and out["success"]
    assert out["objective"] >= out["interaction_force_mean_n"] > 0
    assert set(out["conditions"]) >= {"delay_ticks", "arm_stiffness_n_per_m"}
    va = make_policy(env.unwrapped, ("variable_admittance", 1.0, None))
    again = run_episode(env, va, 3, 0.5, {"family": "turn"}, record=("interaction_force",))
    assert again["series"]["interaction_force"].shape == (10,)
    with pytest.raises(InputError, match="unknown baseline"):
        make_policy(env.unwrapped, ("pid",))


# ------------------------------------------------------------------------------- the stability observer's index
def test_instability_index_reads_a_sinusoid_above_the_cutoff_as_its_rms_and_ignores_one_below():
    from vkc_gym.baselines import instability_index

    dt = 0.05
    t = np.arange(24) * dt  # 1.2 s at the agent's 20 Hz
    above = instability_index(10.0 * np.sin(2 * np.pi * 5.0 * t), dt, cutoff_hz=2.0)
    below = instability_index(10.0 * np.sin(2 * np.pi * 0.5 * t), dt, cutoff_hz=2.0)
    assert above == pytest.approx(10.0 / np.sqrt(2), rel=0.02)  # the RMS above f_c, in units of F_ref = 1 N
    assert below < 0.03 * above
    assert instability_index(10.0 * np.sin(2 * np.pi * 5.0 * t), dt, reference_force_n=2.0) == pytest.approx(above / 2)
    # a constant pull and a slow ramp (a person walking off) are not instability; a step is broadband, below a shake
    assert instability_index(np.full(24, 30.0), dt) == 0.0
    assert instability_index(5.0 * t, dt) < 0.05
    step = instability_index(np.where(t > 0.6, 10.0, 0.0), dt)
    assert 0.3 < step < 0.5 * above
    # three axes: the energies add
    xyz = np.stack([10.0 * np.sin(2 * np.pi * 5.0 * t)] * 2 + [np.zeros(24)], axis=1)
    assert instability_index(xyz, dt) == pytest.approx(np.sqrt(2) * above, rel=1e-9)
    assert instability_index(np.ones(3), dt) == 0.0  # too short a window
    with pytest.raises(InputError, match="finite"):
        instability_index([1.0, np.nan, 1.0, 1.0], dt)
    with pytest.raises(InputError, match="cutoff_hz"):
        instability_index(np.ones(8), dt, cutoff_hz=0.0)


class _ObserverEnv(_Env):
    """What StabilityObserver reads besides: the wrench's slice, its scale, the absolute action mode."""

    def __init__(self):
        from vkc_gym.envs.reward import RewardScales

        super().__init__()
        self.observation_structure = {"wrench_v": slice(0, 6)}
        self.reward_scales = RewardScales(interaction_n=100.0)
        self.action_rate_limit = None


def test_stability_observer_raises_damping_and_mass_while_the_index_is_high_and_releases_them_after():
    from vkc_gym.baselines import StabilityObserver, StabilityObserverParams

    p = StabilityObserverParams(index_on=0.5, index_full=1.0, damping_raise=2.0, mass_raise=1.5, base_action=(0.1, 0.0))
    so = StabilityObserver(_ObserverEnv(), p)
    dt, scale = 0.05, 100.0
    obs = np.zeros(6)
    k = np.arange(360)
    force = 20.0 + 5.0 * np.sin(2 * np.pi * 0.3 * k * dt)  # a slow pull: stable
    force[60:120] += 6.0 * np.sin(2 * np.pi * 4.0 * k[60:120] * dt)  # 3 s of a 4 Hz shake, 4.2 N RMS
    actions = []
    for f in force:
        obs[0] = f / scale
        actions.append(so(obs))
    a = np.array(actions)
    assert np.allclose(a[:60], (0.1, 0.0))  # stable: the constant it raises from
    assert so.params.index_on < 1.0
    full = (0.1 + np.log(2.0) / np.log(3.0), np.log(1.5) / np.log(4.0))  # D × 2, M × 1.5 on the constant
    assert np.allclose(a[119], full, atol=1e-3)  # the index is high: the full raise
    assert np.all(np.diff(a[60:120, 0]) >= -1e-9)  # rising without a jump back
    assert np.max(np.abs(np.diff(a[:, 0]))) < 0.3  # no step: τ_rise spreads it over steps
    assert a[-1, 0] < 0.1 + 0.01 and a[-1, 1] < 0.01  # released after the shaking stops
    d, m = so.multipliers()
    assert d == pytest.approx(2.0**so.sigma) and m == pytest.approx(1.5**so.sigma)
    so.reset()
    assert so.sigma == 0.0 and so.index == 0.0


def test_stability_observer_refuses_bad_gains_and_an_unreachable_raise_by_name():
    from vkc_gym.baselines import StabilityObserver, StabilityObserverParams

    with pytest.raises(InputError, match="index_on < index_full"):
        StabilityObserverParams(index_on=1.0, index_full=0.5)
    with pytest.raises(InputError, match="damping_raise"):
        StabilityObserverParams(damping_raise=0.5)
    with pytest.raises(InputError, match="window_s"):
        StabilityObserverParams(window_s=0.0)
    with pytest.raises(InputError, match="leaves the action's range"):
        StabilityObserver(_ObserverEnv(), StabilityObserverParams(damping_raise=3.0, base_action=(0.5, 0.0)))
    with pytest.raises(InputError, match="bad stability_observer parameters"):
        make_policy(_ObserverEnv(), ("stability_observer", (("gain", 1.0),), None))


def test_conditions_aware_holds_the_cell_of_the_drawn_delay():
    from types import SimpleNamespace

    from vkc_gym.baselines import REFERENCE_DAMPING, REFERENCE_MASS, ConditionsAware

    env = _ObserverEnv()
    env.base_config = env.residual.base_config.replace(admittance_damping=tuple(0.16 * d for d in REFERENCE_DAMPING))
    env.admittance_mass = tuple(REFERENCE_MASS)
    rule = ((0, 0.064, 0.5), (1, 0.064, 0.5), (2, 0.16, 1.0), (3, 0.4, 1.0))
    policy = ConditionsAware(env, rule)
    for delay, d, m in rule:
        env.episode_conditions = SimpleNamespace(delay_ticks=delay)
        policy.reset()
        a = policy(np.zeros(6))
        assert env.residual.multipliers(a.astype(float)) == pytest.approx([d / 0.16, m], rel=1e-5)
        env.episode_conditions = SimpleNamespace(delay_ticks=3 - delay)
        assert np.array_equal(policy(np.zeros(6)), a)  # held for the episode
    with pytest.raises(InputError, match="outside its range"):
        ConditionsAware(env, ((0, 0.01, 1.0),))
    env.episode_conditions = SimpleNamespace(delay_ticks=5)
    policy.reset()
    with pytest.raises(InputError, match="no cell for a delay of 5"):
        policy(np.zeros(6))


@pytest.mark.parametrize(
    ("field", "bad"),
    [
        ("index_on", "a"),
        ("reference_force_n", float("inf")),
        ("reference_force_n", 0.0),
        ("damping_raise", True),
        ("mass_raise", 0.5),
        ("cutoff_hz", float("nan")),
        ("window_s", -1.0),
    ],
)
def test_stability_observer_params_refuse_bad_gains_by_name(field, bad):
    from controller.errors import InputError
    from vkc_gym.baselines import StabilityObserverParams

    with pytest.raises(InputError, match=rf"StabilityObserverParams\.{field} must be"):
        StabilityObserverParams(**{field: bad})
