"""controller.tick: the per-tick fast path equals the readable reference functions (kinematics, vkc, manipulability,
rotations)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import RobotKinematics
from controller.kinematics import default_model_path
from controller.tick import TickKinematics, trace_contraction
from controller.vkc import VirtualKinematicChain, virtual_end_effector


@pytest.fixture
def tk(kin) -> TickKinematics:
    return TickKinematics(kin, VirtualKinematicChain.from_kinematics(kin).T_bt)


def _rotated_torso_model(tmp_path) -> RobotKinematics:
    """The PR2 model with the torso lift link turned by 0.3 rad about (0, 0.6, 0.8) on the base."""
    half = 0.15
    quat = (math.cos(half), 0.0, 0.6 * math.sin(half), 0.8 * math.sin(half))
    text = default_model_path().read_text()
    old = '<body name="torso_lift_link" pos="-0.05 0 0.939675">'
    assert old in text
    text = text.replace(old, old[:-1] + f' quat="{" ".join(repr(x) for x in quat)}">')
    path = tmp_path / "pr2_rotated_torso.xml"
    path.write_text(text)
    return RobotKinematics.from_mjcf(path)


def test_tick_with_a_rotated_torso_equals_the_reference(tmp_path):
    """Torso axes ≠ base axes (not the PR2, but allowed by the model): the tick rotates its base-frame results."""
    kin = _rotated_torso_model(tmp_path)
    vkc = VirtualKinematicChain.from_kinematics(kin)
    assert np.abs(vkc.T_bt[:3, :3] - np.eye(3)).max() > 0.1
    tk = TickKinematics(kin, vkc.T_bt)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = kin.random_configuration(rng)
        t = tk.compute(q)
        s = kin.compute(q)
        T_tv = virtual_end_effector(s.T_te1, s.T_te2)
        st = vkc.compute(q[:3], T_tv)
        np.testing.assert_allclose(t.J_te1, s.J_te1, atol=1e-13)
        np.testing.assert_allclose(t.J_te2, s.J_te2, atol=1e-13)
        np.testing.assert_allclose(t.world_jacobian(1), s.J_we1, atol=1e-13)
        np.testing.assert_allclose(t.world_jacobian(2), s.J_we2, atol=1e-13)
        np.testing.assert_allclose(t.R_te1, s.T_te1[:3, :3], atol=1e-13)
        np.testing.assert_allclose(t.p_te2, s.T_te2[:3, 3], atol=1e-13)
        np.testing.assert_allclose(t.R_tv, T_tv[:3, :3], atol=1e-12)
        np.testing.assert_allclose(t.p_wv, st.T_wv[:3, 3], atol=1e-12)
        np.testing.assert_allclose(t.R_wv, st.T_wv[:3, :3], atol=1e-12)
        np.testing.assert_allclose(t.chi, st.chi, atol=1e-12)
        np.testing.assert_allclose(t.C, st.C, atol=1e-12)
        np.testing.assert_allclose(t.p_we(1), s.T_we1[:3, 3], atol=1e-13)


def test_trace_contraction_is_the_per_arm_closed_form(kin, tk):
    """Both arms at once (one batched product) equal the readable per-arm contraction (``tests/oracles.py``)."""
    from oracles import trace_contraction as _trace_contraction  # (pytest puts tests/ on sys.path)

    rng = np.random.default_rng(11)
    for _ in range(10):
        t = tk.compute(kin.random_configuration(rng))
        g = trace_contraction(t.Z)
        np.testing.assert_allclose(g[:7], _trace_contraction(t.J_te1, t.B[:, :7]), atol=1e-12)
        np.testing.assert_allclose(g[7:], _trace_contraction(t.J_te2, t.B[:, 7:]), atol=1e-12)


def test_fast_tick_path_equals_the_reference_functions(kin, tk):
    """controller.tick (the per-tick path) agrees with kinematics + vkc + manipulability + rotations."""
    _check_fast_path(kin, tk)


def test_fast_tick_path_of_a_six_joint_arm_robot_equals_the_reference_functions(kin6):
    """The same for a second robot (6-joint arms): the tick takes its sizes from the model."""
    _check_fast_path(kin6, TickKinematics(kin6, VirtualKinematicChain.from_kinematics(kin6).T_bt))


def _check_fast_path(kin, tk):
    from controller.manipulability import (
        dual_arm_manipulability,
        refer_to_point,
        vkc_manipulability,
        vkc_manipulability_gradient,
        yoshikawa,
        yoshikawa_gradient,
    )

    vkc = VirtualKinematicChain.from_kinematics(kin)
    rng = np.random.default_rng(99)
    for _ in range(10):
        q = kin.random_configuration(rng)
        t = tk.compute(q)
        s = kin.compute(q, hessians=True)
        T_tv = virtual_end_effector(s.T_te1, s.T_te2)
        st = vkc.compute(q[:3], T_tv)
        np.testing.assert_allclose(t.J_te1, s.J_te1, atol=1e-13)
        np.testing.assert_allclose(t.J_te2, s.J_te2, atol=1e-13)
        np.testing.assert_allclose(t.world_jacobian(1), s.J_we1, atol=1e-13)
        np.testing.assert_allclose(t.R_tv, T_tv[:3, :3], atol=1e-12)
        np.testing.assert_allclose(t.p_wv, st.T_wv[:3, 3], atol=1e-12)
        np.testing.assert_allclose(t.R_wv, st.T_wv[:3, :3], atol=1e-12)
        np.testing.assert_allclose(t.chi, st.chi, atol=1e-12)
        np.testing.assert_allclose(t.C, st.C, atol=1e-12)  # the closed form equals the Pinocchio extended chain
        np.testing.assert_allclose(t.J_tv_ang, st.J_tv[3:, 3:], atol=1e-12)
        assert t.det_tv2 == pytest.approx(np.linalg.det(st.J_tv) ** 2, rel=1e-10)
        gv = -t.det / t.det_tv2
        assert gv[0] == pytest.approx(vkc_manipulability(s.J_te1, st.J_tv), rel=1e-10)
        assert np.sqrt(t.det[1]) == pytest.approx(-yoshikawa(s.J_te2), rel=1e-10)
        grad = (2 * gv)[:, None] * tk.trace_contractions(t)
        np.testing.assert_allclose(grad[0], vkc_manipulability_gradient(s.J_te1, s.H_te1, st.J_tv), atol=1e-14)
        np.testing.assert_allclose(grad[1], vkc_manipulability_gradient(s.J_te2, s.H_te2, st.J_tv), atol=1e-14)
        # the stable gradient factor: ∂γ_i/∂q = −|γ_i| g_i, ∂γ_vi/∂q = −2|γ_i|/det(J_tv)² · |γ_i| g_i
        sg = tk.scaled_trace_contractions(t)
        np.testing.assert_allclose(-sg[0], yoshikawa_gradient(s.J_te1, s.H_te1), atol=1e-14)
        np.testing.assert_allclose(-sg[1], yoshikawa_gradient(s.J_te2, s.H_te2), atol=1e-14)
        gvs = -2.0 * np.array(t.gamma_list) / t.det_tv2
        np.testing.assert_allclose(gvs[0] * sg[0], vkc_manipulability_gradient(s.J_te1, s.H_te1, st.J_tv), atol=1e-14)
        np.testing.assert_allclose(gvs[1] * sg[1], vkc_manipulability_gradient(s.J_te2, s.H_te2, st.J_tv), atol=1e-14)
        # the dual-arm measure with both arms referred to v
        p1, p2 = s.T_te1[:3, 3], s.T_te2[:3, 3]
        J1v = refer_to_point(s.J_te1, p1, T_tv[:3, 3])
        J2v = refer_to_point(s.J_te2, p2, T_tv[:3, 3])
        assert tk.dual_arm(t) == pytest.approx(dual_arm_manipulability(J1v, J2v), rel=1e-10)
