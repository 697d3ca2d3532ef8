"""controller.optimization (Sec. 6.2): both arms' γ_v improve while v and the hands' relative pose stay put."""

from __future__ import annotations

import numpy as np
import pytest

from controller.errors import InputError, ModelError
from controller.manipulability import vkc_manipulability
from controller.optimization import arm_mirror, fig4_start_configuration, optimize_configuration
from controller.rotations import log_map
from controller.vkc import VirtualKinematicChain, relative_pose, virtual_end_effector


@pytest.fixture(scope="module")
def fig4(kin):
    q0 = fig4_start_configuration(kin)
    return q0, optimize_configuration(kin, q0)


def test_both_arms_improve_by_a_reported_factor(kin, fig4):
    q0, res = fig4
    # the paper's sign: γ_v < 0, "more negative" = larger ellipsoid
    assert np.all(res.gamma_v_initial < 0) and np.all(res.gamma_v_final < res.gamma_v_initial)
    assert np.all(res.ratio > 3.0)  # measured ×3.87 for both arms (the paper's Fig. 4: ×3.7)
    # independent evaluation of (13) at the returned configurations
    vkc = VirtualKinematicChain.from_kinematics(kin)
    for q, expected in ((q0, res.gamma_v_initial), (res.q_final, res.gamma_v_final)):
        s = kin.compute(q)
        J_tv = vkc.compute(q[:3], virtual_end_effector(s.T_te1, s.T_te2)).J_tv
        assert vkc_manipulability(s.J_te1, J_tv) == pytest.approx(expected[0], rel=1e-9)
        assert vkc_manipulability(s.J_te2, J_tv) == pytest.approx(expected[1], rel=1e-9)
    # the history ends where the result says, and mostly climbs
    np.testing.assert_allclose(res.history_gamma_v[-1], res.gamma_v_final)
    assert np.mean(np.diff(-res.history_gamma_v[:, 0]) >= -1e-9) > 0.99


def test_v_and_the_relative_pose_are_unchanged(kin, fig4):
    q0, res = fig4
    s0, s1 = kin.compute(q0), kin.compute(res.q_final)
    np.testing.assert_array_equal(res.q_final[:3], q0[:3])  # base still
    p0, R0 = relative_pose(s0.T_te1, s0.T_te2)
    p1, R1 = relative_pose(s1.T_te1, s1.T_te2)
    assert np.linalg.norm(p1 - p0) < 1e-4 and np.linalg.norm(log_map(R0.T @ R1)) < 1e-4
    Tv0, Tv1 = virtual_end_effector(s0.T_te1, s0.T_te2), virtual_end_effector(s1.T_te1, s1.T_te2)
    assert np.linalg.norm(Tv1[:3, 3] - Tv0[:3, 3]) < 1e-4
    assert np.linalg.norm(log_map(Tv0[:3, :3].T @ Tv1[:3, :3])) < 1e-4
    assert res.relative_drift_m < 1e-4 and res.relative_drift_rad < 1e-4 and res.tool_drift_m < 1e-4
    assert np.abs(res.q_final - q0).max() > 0.3  # the arms really moved along their self motion


def test_optimum_is_stationary_and_limits_hold(kin, fig4):
    _, res = fig4
    again = optimize_configuration(kin, res.q_final, iterations=200)
    assert np.all(np.abs(again.gamma_v_final - res.gamma_v_final) < 1e-3 * np.abs(res.gamma_v_final))
    finite = np.isfinite(kin.q_lower)
    assert np.all(res.history_q[:, finite] >= kin.q_lower[finite])
    assert np.all(res.history_q[:, finite] <= kin.q_upper[finite])


def test_bad_arguments(kin):
    with pytest.raises(InputError):
        optimize_configuration(kin, kin.home, iterations=0)
    with pytest.raises(InputError):
        optimize_configuration(kin, np.full(17, np.nan))


def test_arm_mirror_signs_come_from_the_joint_axes(kin, rng):
    """Right arm at ``s ∘ θ`` is the mirror image (torso x-z plane) of the left arm at θ, for random θ."""
    s = arm_mirror(kin)
    np.testing.assert_array_equal(s, [-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # pan, lift, roll, flex ... (PR2)
    M = np.diag([1.0, -1.0, 1.0])
    for _ in range(5):
        q = np.zeros(17)
        q[kin.left_arm] = rng.uniform(-1.0, 1.0, 7)
        q[kin.right_arm] = s * q[kin.left_arm]
        st = kin.compute(q)
        np.testing.assert_allclose(M @ st.T_te1[:3, 3], st.T_te2[:3, 3], atol=1e-12)
        np.testing.assert_allclose(M @ st.T_te1[:3, :3] @ M, st.T_te2[:3, :3], atol=1e-12)


def test_fig4_start_needs_seven_joint_arms(kin6):
    with pytest.raises(ModelError, match="6-joint arms"):
        fig4_start_configuration(kin6)
