"""controller.manipulability: (12), (13), the closed-form gradient (14) and the dual-arm measure."""

from __future__ import annotations

import numpy as np
import pytest

from controller.manipulability import (
    dual_arm_manipulability,
    jacobian_derivative,
    vkc_manipulability,
    vkc_manipulability_gradient,
    yoshikawa,
    yoshikawa_gradient,
)
from controller.rotations import exp_map, skew
from controller.vkc import VirtualKinematicChain, virtual_end_effector


@pytest.fixture(scope="module")
def vkc(kin):
    return VirtualKinematicChain.from_kinematics(kin)


def _configs(kin, n=20, seed=7):
    rng = np.random.default_rng(seed)
    return [kin.random_configuration(rng, margin=0.1) for _ in range(n)]


def test_signs_follow_the_paper(kin, vkc):
    s = kin.compute(kin.home)
    J_tv = vkc.compute(kin.home[:3], virtual_end_effector(s.T_te1, s.T_te2)).J_tv
    assert yoshikawa(s.J_te1) < 0 and vkc_manipulability(s.J_te1, J_tv) < 0
    assert yoshikawa(s.J_te1) == pytest.approx(-np.sqrt(np.linalg.det(s.J_te1 @ s.J_te1.T)))
    # square J_tv: (13) is −det(JJᵀ)/det(J_tv)²
    assert vkc_manipulability(s.J_te1, J_tv) == pytest.approx(
        -np.linalg.det(s.J_te1 @ s.J_te1.T) / np.linalg.det(J_tv) ** 2, rel=1e-10
    )


def test_jacobian_derivative_matches_pinocchio_hessian(kin):
    for q in _configs(kin, 10):
        s = kin.compute(q, hessians=True)
        np.testing.assert_allclose(jacobian_derivative(s.J_te1), s.H_te1, atol=1e-12)
        np.testing.assert_allclose(jacobian_derivative(s.J_te2), s.H_te2, atol=1e-12)


@pytest.mark.parametrize("arm", ["left", "right"])
def test_vkc_gradient_matches_central_differences(kin, vkc, arm):
    """(14) against central differences of (13) at 20 random configurations, relative error < 1e-6."""
    h = 1e-6
    cols = slice(3, 10) if arm == "left" else slice(10, 17)
    for q in _configs(kin):
        s = kin.compute(q, hessians=True)
        J_tv = vkc.compute(q[:3], virtual_end_effector(s.T_te1, s.T_te2)).J_tv
        J, H = (s.J_te1, s.H_te1) if arm == "left" else (s.J_te2, s.H_te2)
        grad = vkc_manipulability_gradient(J, H, J_tv)
        np.testing.assert_allclose(
            vkc_manipulability_gradient(J, jacobian_derivative(J), J_tv), grad, rtol=0, atol=1e-14
        )
        fd = np.zeros(7)
        for j in range(7):
            dq = np.zeros(17)
            dq[cols.start + j] = h
            Jp = getattr(kin.compute(q + dq), "J_te1" if arm == "left" else "J_te2")
            Jm = getattr(kin.compute(q - dq), "J_te1" if arm == "left" else "J_te2")
            fd[j] = (vkc_manipulability(Jp, J_tv) - vkc_manipulability(Jm, J_tv)) / (2 * h)
        assert np.linalg.norm(grad - fd) / np.linalg.norm(fd) < 1e-6


def test_yoshikawa_gradient_matches_central_differences(kin):
    h = 1e-6
    for q in _configs(kin, 20, seed=3):
        s = kin.compute(q, hessians=True)
        grad = yoshikawa_gradient(s.J_te2, s.H_te2)
        fd = np.zeros(7)
        for j in range(7):
            dq = np.zeros(17)
            dq[10 + j] = h
            fd[j] = (yoshikawa(kin.compute(q + dq).J_te2) - yoshikawa(kin.compute(q - dq).J_te2)) / (2 * h)
        assert np.linalg.norm(grad - fd) / np.linalg.norm(fd) < 1e-6


def test_measures_are_invariant_to_frame_and_reference_point(kin, rng):
    """Re-expressing J in another frame (R) and about another point (r) leaves det(JJᵀ) unchanged."""
    J = kin.compute(kin.random_configuration(rng)).J_te1
    J_tv = np.linalg.qr(rng.normal(size=(6, 6)))[0] @ np.diag(rng.uniform(0.5, 2, 6))
    R = exp_map(rng.normal(size=3))
    r = rng.normal(size=3)
    point = np.block([[np.eye(3), -skew(r)], [np.zeros((3, 3)), np.eye(3)]])  # v' = v + ω × r
    rot = np.block([[R, np.zeros((3, 3))], [np.zeros((3, 3)), R]])
    J2 = rot @ point @ J
    assert yoshikawa(J2) == pytest.approx(yoshikawa(J), rel=1e-10)
    assert vkc_manipulability(J2, rot @ point @ J_tv) == pytest.approx(vkc_manipulability(J, J_tv), rel=1e-10)


def test_dual_arm_is_exact_for_identical_and_nested_diagonal_ellipsoids(kin, rng):
    J = kin.compute(kin.home).J_te1
    assert dual_arm_manipulability(J, J) == pytest.approx(-yoshikawa(J), rel=1e-10)
    a = np.diag(rng.uniform(0.5, 1.0, 6))
    b = np.diag(rng.uniform(1.0, 2.0, 6))  # ellipsoid of a inside that of b: intersection = ellipsoid a
    assert dual_arm_manipulability(a, b) == pytest.approx(np.prod(np.diag(a)), rel=1e-12)
    assert dual_arm_manipulability(b, a) == pytest.approx(np.prod(np.diag(a)), rel=1e-12)
    # crossing diagonal ellipsoids: semi-axes min(a_k, b_k) (the largest axis-aligned ellipsoid in both)
    c, d = np.diag([1.0, 2.0, 1, 1, 1, 1]), np.diag([2.0, 1.0, 1, 1, 1, 1])
    assert dual_arm_manipulability(c, d) == pytest.approx(1.0, rel=1e-12)


def test_dual_arm_is_symmetric_and_below_each_arm(kin):
    for q in _configs(kin, 10):
        s = kin.compute(q)
        m = dual_arm_manipulability(s.J_te1, s.J_te2)
        assert m == pytest.approx(dual_arm_manipulability(s.J_te2, s.J_te1), rel=1e-9)
        assert 0 < m <= min(-yoshikawa(s.J_te1), -yoshikawa(s.J_te2)) * (1 + 1e-9)
