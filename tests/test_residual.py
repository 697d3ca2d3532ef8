"""vkc_gym.residual: action → controller weights. Zero is the analytic configuration; the mapping is log-scale."""

from __future__ import annotations

import numpy as np
import pytest

from controller import ControllerConfig
from controller.errors import InputError
from vkc_gym.residual import COMMON_GROUPS, WEIGHT_GROUPS, ResidualMapping

GROUPS = (*COMMON_GROUPS, "admittance_damping", "tracking_gain")


@pytest.fixture
def mapping():
    return ResidualMapping(GROUPS, ControllerConfig())


def test_zero_action_is_the_base_config_itself(mapping):
    a, clipped = mapping.check(np.zeros(len(GROUPS)))
    assert not clipped
    assert mapping.config(a) is mapping.base_config
    np.testing.assert_array_equal(mapping.multipliers(a), 1.0)


def test_multipliers_are_range_to_the_action(mapping):
    a = np.array([1.0, -1.0, 0.5, -0.5, 1.0, -1.0])
    ranges = np.array([WEIGHT_GROUPS[g].range for g in GROUPS])
    np.testing.assert_allclose(mapping.multipliers(a), ranges**a)


def test_each_group_scales_its_fields(mapping):
    base = mapping.base_config
    a = np.array([1.0, 0.5, -0.5, 1.0, -1.0, 0.25])
    c = mapping.config(a)
    m = mapping.multipliers(a)
    # base_vs_vkc: the ratio Q_b : Q_χ changes by m, the product is kept
    ratio = np.array(c.base_weight)[0] / np.array(c.vkc_weight)[0]
    assert ratio == pytest.approx(m[0] * base.base_weight[0] / base.vkc_weight[0])
    assert c.base_weight[0] * c.vkc_weight[0] == pytest.approx(base.base_weight[0] * base.vkc_weight[0])
    assert c.qp1_slack_weight == pytest.approx(base.qp1_slack_weight * m[1])
    assert c.vkc_slack_weight == pytest.approx(base.vkc_slack_weight * m[2])
    assert c.relative_slack_weight == pytest.approx(base.relative_slack_weight * m[2])
    assert c.manipulability_gain == pytest.approx(base.manipulability_gain * m[3])
    np.testing.assert_allclose(c.admittance_damping, np.array(base.admittance_damping) * m[4])
    assert c.gain_translation == pytest.approx(base.gain_translation * m[5])
    assert c.gain_orientation == pytest.approx(base.gain_orientation * m[5])
    # untouched fields stay
    assert c.joint_velocity_weight == base.joint_velocity_weight


def test_out_of_range_is_clipped_and_reported(mapping):
    a, clipped = mapping.check([2.0, -3.0, 0.0, 0.0, 0.0, 0.0])
    assert clipped
    np.testing.assert_array_equal(a[:2], [1.0, -1.0])


def test_bad_actions_raise_naming_the_problem(mapping):
    with pytest.raises(InputError, match=r"shape \(6,\)"):
        mapping.check(np.zeros(5))
    with pytest.raises(InputError, match=r"action\[1\] \(qp1_slack\) is not finite: nan"):
        mapping.check([0.0, np.nan, 0, 0, 0, 0])
    with pytest.raises(InputError, match="inf"):
        mapping.check([np.inf, 0, 0, 0, 0, 0])


def test_unknown_or_repeated_group():
    with pytest.raises(InputError, match=r"'gain_everything'.*base_vs_vkc"):
        ResidualMapping(("gain_everything",), ControllerConfig())
    with pytest.raises(InputError, match="repeat"):
        ResidualMapping(("qp1_slack", "qp1_slack"), ControllerConfig())


def test_the_admittance_groups_scale_d_and_m_through_the_config_and_give_their_multiplier():
    groups = ("admittance_damping", "admittance_mass")
    base = ControllerConfig(admittance_mass=(20.0, 20.0, 20.0, 5.0, 5.0, 5.0))
    mapping = ResidualMapping(groups, base)
    a = np.array([0.0, 0.5])
    c = mapping.config(a)
    m = WEIGHT_GROUPS["admittance_mass"].range ** 0.5
    np.testing.assert_allclose(c.admittance_mass, np.array(base.admittance_mass) * m)
    assert c.admittance_damping == base.admittance_damping
    assert mapping.group_multiplier("admittance_mass", a) == pytest.approx(m)
    assert mapping.env_multiplier("admittance_mass", a) == mapping.group_multiplier("admittance_mass", a)  # kept
    assert mapping.group_multiplier("not_in_action", a) == 1.0
    c = mapping.config(np.array([-1.0, 1.0]))
    np.testing.assert_allclose(c.admittance_damping, np.array(base.admittance_damping) / 3.0)
    np.testing.assert_allclose(c.admittance_mass, np.array(base.admittance_mass) * 4.0)
    assert mapping.config(np.zeros(2)) is base


def test_an_environment_group_leaves_the_controller_config(monkeypatch):
    from vkc_gym import residual

    env_group = residual.WeightGroup("table_grip", (("grip", 1.0),), 2.0, "an env-side parameter", target="env")
    monkeypatch.setitem(residual.WEIGHT_GROUPS, "table_grip", env_group)
    mapping = ResidualMapping(("admittance_damping", "table_grip"), ControllerConfig())
    a = np.array([0.0, 0.5])
    assert mapping.config(a) is mapping.base_config  # not a ControllerConfig field
    assert mapping.group_multiplier("table_grip", a) == pytest.approx(2.0**0.5)


def test_action_for_inverts_the_multipliers():
    mapping = ResidualMapping(("admittance_damping", "admittance_mass"), ControllerConfig())
    a = mapping.action_for({"admittance_damping": 1 / 3, "admittance_mass": 2.0})
    np.testing.assert_allclose(mapping.multipliers(a), [1 / 3, 2.0])
    with pytest.raises(InputError, match="outside its range"):
        mapping.action_for({"admittance_mass": 10.0})
    with pytest.raises(InputError, match="not in this action"):
        mapping.action_for({"tracking_gain": 2.0})


def test_rate_limited_action_rule():
    from vkc_gym.residual import rate_limited_action

    a_prev = np.array([0.0, 0.99, -0.5])
    a = rate_limited_action(a_prev, np.array([1.0, 1.0, -3.0]), 0.025)
    np.testing.assert_allclose(a, [0.025, 1.0, -0.525])  # u clipped to [-1, 1], a to [-1, 1]


def test_target_limited_action_rule():
    from vkc_gym.residual import target_limited_action

    a_prev = np.array([0.0, 0.99, -0.5, 0.3])
    a = target_limited_action(a_prev, np.array([1.0, 3.0, -0.51, 0.3]), 0.025)
    np.testing.assert_allclose(a, [0.025, 1.0, -0.51, 0.3])  # ≤ 0.025 per step towards clip(u, -1, 1); u = a holds
    a = target_limited_action(a_prev, np.array([1.0, 3.0, -0.51, 0.3]), 0.025, gain=0.1)
    np.testing.assert_allclose(a, [0.025, 0.991, -0.501, 0.3])  # the low-pass: 0.1 of the gap, within the bound


def test_per_group_ranges_override_the_defaults_and_bad_ones_are_refused():
    groups = ("admittance_damping", "admittance_mass")
    mapping = ResidualMapping(groups, ControllerConfig(), ranges={"admittance_mass": 2.0})
    assert mapping.ranges == (3.0, 2.0)
    np.testing.assert_allclose(mapping.multipliers(np.array([1.0, -1.0])), [3.0, 0.5])
    with pytest.raises(InputError, match=r"'admittance_mass' must be a number > 1, got 0\.5"):
        ResidualMapping(groups, ControllerConfig(), ranges={"admittance_mass": 0.5})
    with pytest.raises(InputError, match="'tracking_gain', which is not in the action"):
        ResidualMapping(groups, ControllerConfig(), ranges={"tracking_gain": 2.0})
