"""controller.manipulability: (12), (13), the closed-form gradient (14) and the dual-arm measure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller.manipulability import (
    dual_arm_at_point,
    dual_arm_manipulability,
    jacobian_derivative,
    leave_one_out_products,
    refer_to_point,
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


def _at_v(s):
    p1, p2 = s.T_te1[:3, 3], s.T_te2[:3, 3]
    pv = 0.5 * (p1 + p2)
    return refer_to_point(s.J_te1, p1, pv), refer_to_point(s.J_te2, p2, pv)


def test_dual_arm_is_symmetric_and_below_each_arm(kin):
    for q in _configs(kin, 10):
        s = kin.compute(q)
        J1, J2 = _at_v(s)
        m = dual_arm_manipulability(J1, J2)
        assert m == pytest.approx(dual_arm_manipulability(J2, J1), rel=1e-9)
        assert m == pytest.approx(dual_arm_at_point(s.J_te1, s.T_te1[:3, 3], s.J_te2, s.T_te2[:3, 3]), rel=1e-12)
        assert 0 < m <= min(-yoshikawa(s.J_te1), -yoshikawa(s.J_te2)) * (1 + 1e-9)


def test_refer_to_point_keeps_each_arms_measure_but_moves_the_dual_measure(kin):
    """Referring both arms to v leaves γ₁, γ₂ unchanged (det is point-free) and changes the intersection (issue 12:
    at home ≈ 4.7× smaller than with each Jacobian at its own tool origin)."""
    s = kin.compute(kin.home)
    J1, J2 = _at_v(s)
    assert yoshikawa(J1) == pytest.approx(yoshikawa(s.J_te1), rel=1e-12)
    assert yoshikawa(J2) == pytest.approx(yoshikawa(s.J_te2), rel=1e-12)
    at_tools, at_v = dual_arm_manipulability(s.J_te1, s.J_te2), dual_arm_manipulability(J1, J2)
    assert at_v < 0.5 * at_tools
    # the point transfer is the rigid-body one: v_c = v + ω × r, checked on one twist
    qd = np.random.default_rng(1).normal(size=7)
    r = 0.5 * (s.T_te2[:3, 3] - s.T_te1[:3, 3])
    V = s.J_te1 @ qd
    np.testing.assert_allclose(J1 @ qd, np.concatenate((V[:3] + np.cross(V[3:], r), V[3:])), atol=1e-14)


def test_dual_arm_is_invariant_to_the_common_frames_orientation(kin, rng):
    for q in _configs(kin, 5, seed=21):
        J1, J2 = _at_v(kin.compute(q))
        R = exp_map(rng.normal(size=3))
        rot = np.kron(np.eye(2), R)
        assert dual_arm_manipulability(rot @ J1, rot @ J2) == pytest.approx(dual_arm_manipulability(J1, J2), rel=1e-10)


#: The mirror in the torso's x-z plane acting on twists [v; ω]: y flips for v, x and z flip for ω (a pseudovector).
TWIST_MIRROR = np.diag([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


def test_dual_arm_of_identical_arms_in_mirror_poses(kin, rng):
    """Two identical arms in mirror poses (the PR2's arms at a mirrored configuration, v on the mirror plane): the
    right arm's Jacobian at v is the mirror image of the left's, both arms have the same measure, and the dual-arm
    measure is the arm's own measure exactly when the ellipsoid is itself mirror-symmetric (then the two ellipsoids
    coincide); otherwise it is smaller (they are mirror images, not the same ellipsoid)."""
    from controller.optimization import ARM_MIRROR

    s = kin.compute(kin.home)  # the home posture is mirrored
    J1, J2 = _at_v(s)
    np.testing.assert_allclose(TWIST_MIRROR @ J1 * ARM_MIRROR, J2, atol=1e-12)
    assert yoshikawa(J1) == pytest.approx(yoshikawa(J2), rel=1e-12)
    m = dual_arm_manipulability(J1, J2)
    assert 0 < m < -yoshikawa(J1)
    # a mirror-symmetric ellipsoid: singular directions inside the mirror's ±1 eigenspaces
    even, odd = [0, 2, 4], [1, 3, 5]
    U = np.zeros((6, 6))
    U[np.ix_(even, even)] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    U[np.ix_(odd, odd)] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    Vt = np.linalg.qr(rng.normal(size=(7, 7)))[0][:6]
    J = U @ np.diag(rng.uniform(0.2, 2.0, 6)) @ Vt
    Jm = TWIST_MIRROR @ J * ARM_MIRROR
    assert dual_arm_manipulability(J, Jm) == pytest.approx(-yoshikawa(J), rel=1e-10)
    assert dual_arm_manipulability(J, Jm) == pytest.approx(-yoshikawa(Jm), rel=1e-10)


def test_dual_arm_is_finite_at_a_singular_arm(kin):
    q = kin.home.copy()
    q[3 + 3] = 0.0  # left elbow straight: singular
    s = kin.compute(q)
    J1, J2 = _at_v(s)
    J1[2] = 0.0  # and an exactly singular one
    for a, b in ((J1, J2), (J2, J1), (J1, J1)):
        m = dual_arm_manipulability(a, b)
        assert np.isfinite(m) and 0.0 <= m <= 1e-15


# ------------------------------------------------------------------------------------ stable measures (issue 11)
def _near_singular(kin, delta: float) -> np.ndarray:
    """The home posture with the left elbow ``δ`` from straight (elbow flex 0): σ_min/σ_max ≈ 0.08 δ."""
    q = kin.home.copy()
    q[3 + 3] = -delta
    return q


def _mp_reference(J, H, d_tv: float):
    """γ, γ_v and their gradients by central differences along ``J ± h ∂J/∂q_j`` in 60-digit arithmetic (the
    measures' definitions from det(JJᵀ), with h = 1e-25: exact to double precision for the given J, H)."""
    mpmath = pytest.importorskip("mpmath")
    mp = mpmath.mp
    mp.dps = 60
    Jm = mpmath.matrix(J.tolist())
    h = mpmath.mpf("1e-25")

    def measures(A):
        d = mpmath.det(A * A.T)
        return -mpmath.sqrt(d), -d / mpmath.mpf(d_tv) ** 2

    g0, gv0 = measures(Jm)
    grad, grad_v = np.zeros(J.shape[1]), np.zeros(J.shape[1])
    for j in range(J.shape[1]):
        Hj = mpmath.matrix(H[:, :, j].tolist())
        (gp, gvp), (gm, gvm) = measures(Jm + h * Hj), measures(Jm - h * Hj)
        grad[j] = float((gp - gm) / (2 * h))
        grad_v[j] = float((gvp - gvm) / (2 * h))
    return float(g0), float(gv0), grad, grad_v


@pytest.mark.parametrize("delta", [1e-1, 1e-3, 1e-5, 1e-6, 1.3e-7])
def test_measures_and_gradients_stay_accurate_near_a_singular_arm(kin, vkc, delta):
    """Issue 11 "stable measures": relative error ≤ 1e-6 against central differences for σ_min/σ_max ≥ 1e-8
    (det(JJᵀ) squared the condition number: 2.8e-2 errors below 1e-7)."""
    s = kin.compute(_near_singular(kin, delta), hessians=True)
    J, H = s.J_te1, s.H_te1
    sv = np.linalg.svd(J, compute_uv=False)
    assert 1e-8 <= sv[-1] / sv[0] <= delta  # really that close to the singularity
    J_tv = vkc.compute(kin.home[:3], virtual_end_effector(s.T_te1, s.T_te2)).J_tv
    d_tv = abs(np.linalg.det(J_tv))
    g, gv, grad, grad_v = _mp_reference(J, H, d_tv)
    assert yoshikawa(J) == pytest.approx(g, rel=1e-6)
    assert vkc_manipulability(J, J_tv) == pytest.approx(gv, rel=1e-6)
    ours = yoshikawa_gradient(J, H)
    assert np.linalg.norm(ours - grad) / np.linalg.norm(grad) < 1e-6
    ours_v = vkc_manipulability_gradient(J, H, J_tv)
    assert np.linalg.norm(ours_v - grad_v) / np.linalg.norm(grad_v) < 1e-6


def test_gradients_match_q_space_differences_at_moderate_conditioning(kin, vkc):
    """The same against central differences over q itself (Pinocchio at q ± h), where those are reliable."""
    q = _near_singular(kin, 1e-3)
    s = kin.compute(q, hessians=True)
    J_tv = vkc.compute(q[:3], virtual_end_effector(s.T_te1, s.T_te2)).J_tv
    h = 1e-7
    fd, fd_v = np.zeros(7), np.zeros(7)
    for j in range(7):
        dq = np.zeros(17)
        dq[3 + j] = h
        Jp, Jm = kin.compute(q + dq).J_te1, kin.compute(q - dq).J_te1
        fd[j] = (yoshikawa(Jp) - yoshikawa(Jm)) / (2 * h)
        fd_v[j] = (vkc_manipulability(Jp, J_tv) - vkc_manipulability(Jm, J_tv)) / (2 * h)
    assert np.linalg.norm(yoshikawa_gradient(s.J_te1, s.H_te1) - fd) / np.linalg.norm(fd) < 1e-6
    grad_v = vkc_manipulability_gradient(s.J_te1, s.H_te1, J_tv)
    assert np.linalg.norm(grad_v - fd_v) / np.linalg.norm(fd_v) < 1e-6


def test_measures_and_gradients_are_finite_at_an_exactly_singular_arm(kin, vkc):
    q = _near_singular(kin, 0.0)
    s = kin.compute(q, hessians=True)
    J_tv = vkc.compute(q[:3], virtual_end_effector(s.T_te1, s.T_te2)).J_tv
    J, H = s.J_te1.copy(), s.H_te1.copy()
    J[2], H[2] = 0.0, 0.0  # exactly rank-deficient (no z velocity at all)
    for JJ, HH in ((s.J_te1, s.H_te1), (J, H)):
        assert np.isfinite(yoshikawa(JJ)) and abs(yoshikawa(JJ)) < 1e-12
        assert np.isfinite(vkc_manipulability(JJ, J_tv))
        assert np.all(np.isfinite(yoshikawa_gradient(JJ, HH)))
        assert np.all(np.isfinite(vkc_manipulability_gradient(JJ, HH, J_tv)))
    # at the singular point ∂γ_v/∂q = 0 (γ_v is quadratic in σ_min) while ∂γ/∂q keeps the one-sided slope
    assert np.abs(vkc_manipulability_gradient(J, H, J_tv)).max() < 1e-12
    # γ = −c|δ| has a kink at the straight elbow: its gradient there is bounded by the one-sided slopes next to it
    near = kin.compute(_near_singular(kin, 1e-10), hessians=True)
    g_near = yoshikawa_gradient(near.J_te1, near.H_te1)
    g_at = yoshikawa_gradient(s.J_te1, s.H_te1)
    assert np.all(np.abs(g_at) <= np.abs(g_near) + 1e-9)


def test_leave_one_out_products_need_no_division():
    s = np.array([3.0, 2.0, 0.0, 5.0])
    np.testing.assert_array_equal(leave_one_out_products(s), [0.0, 0.0, 30.0, 0.0])
    s = np.random.default_rng(0).uniform(0.1, 2, size=(2, 6))
    np.testing.assert_allclose(leave_one_out_products(s), np.prod(s, axis=1, keepdims=True) / s, rtol=1e-14)


# ------------------------------------------------ the blocks (13) and (14), per robot: oracle, Python path, compiled
TIAGO = Path(__file__).resolve().parents[1] / "vkc_gym" / "assets" / "tiago_dual.xml"
BLOCK_TOL = 1e-12


@pytest.fixture(scope="module", params=["pr2", "tiago_dual"])
def robot(request, kin):
    """Each robot with its VKC and per-tick evaluator, and eight well-conditioned configurations (each arm's
    σ_min/σ_max ≥ 0.05, the VKC wrist's |cos b| ≥ 0.5: where a numpy-determinant oracle is itself good to 1e-14)."""
    from controller import RobotKinematics
    from controller.tick import TickKinematics

    k = kin if request.param == "pr2" else RobotKinematics.from_mjcf(TIAGO)
    chain = VirtualKinematicChain.from_kinematics(k)
    tick = TickKinematics(k, chain.T_bt)
    rng = np.random.default_rng(11)
    qs = []
    while len(qs) < 8:
        q = k.random_configuration(rng, margin=0.1)
        t = tick.compute(q)
        if min(s[-1] / s[0] for s in t.sv) >= 0.05 and t.det_tv2 >= 0.25:
            qs.append(q)
    return request.param, k, chain, tick, qs


def _oracle_13_14(s, J_tv):
    """The readable reference of (13) and (14) for both arms: ``γ_vi = −det((J_tv J_tvᵀ)⁻¹ J_i J_iᵀ)`` and
    ``∂γ_vi/∂q_j = −det(μ) Tr(μ⁻¹ ∂μ/∂q_j)``, ``∂μ/∂q_j = (J_tv J_tvᵀ)⁻¹ (∂J_i/∂q_j J_iᵀ + J_i ∂J_i/∂q_jᵀ)``,
    with numpy's determinant and inverse and Pinocchio's kinematic Hessian."""
    A_inv = np.linalg.inv(J_tv @ J_tv.T)
    out = []
    for J, H in ((s.J_te1, s.H_te1), (s.J_te2, s.H_te2)):
        mu = A_inv @ J @ J.T
        gamma_v = -np.linalg.det(mu)
        mu_inv = np.linalg.inv(mu)
        grad = [gamma_v * np.trace(mu_inv @ A_inv @ (H[:, :, j] @ J.T + J @ H[:, :, j].T)) for j in range(J.shape[1])]
        out.append((gamma_v, np.array(grad)))
    return out


def test_13_and_14_equal_their_readable_reference_on_both_robots(robot):
    """:func:`vkc_manipulability_13` and :func:`vkc_gradient_factor_14` × the per-tick contraction (what the Python
    path runs) against the determinant-and-trace reference, to 1e-12 (relative); (14) against central differences of
    (13) too."""
    from controller.manipulability import vkc_gradient_factor_14, vkc_manipulability_13

    _, k, chain, tick, qs = robot
    n = k.n_arm
    for q in qs:
        s = k.compute(q, hessians=True)
        J_tv = chain.compute(q[:3], virtual_end_effector(s.T_te1, s.T_te2)).J_tv
        t = tick.compute(q)
        grads = vkc_gradient_factor_14(np.array(t.gamma_list), t.det_tv2)[:, None] * tick.scaled_trace_contractions(t)
        for i, (gamma_ref, grad_ref) in enumerate(_oracle_13_14(s, J_tv)):
            assert vkc_manipulability_13(t.det_list[i], t.det_tv2) == pytest.approx(gamma_ref, rel=BLOCK_TOL)
            J = s.J_te1 if i == 0 else s.J_te2
            assert vkc_manipulability(J, J_tv) == pytest.approx(gamma_ref, rel=BLOCK_TOL)
            assert np.abs(grads[i] - grad_ref).max() <= BLOCK_TOL * np.abs(grad_ref).max()
        h = 1e-6
        for i in range(2):
            fd = np.empty(n)
            for j in range(n):
                dq = np.zeros(k.nq)
                dq[3 + i * n + j] = h
                tp, tm = tick.compute(q + dq), tick.compute(q - dq)
                # J_tv held (the gradient (14) is over the arm joints at a fixed VKC)
                fd[j] = (
                    vkc_manipulability_13(tp.det_list[i], t.det_tv2) - vkc_manipulability_13(tm.det_list[i], t.det_tv2)
                ) / (2 * h)
            assert np.linalg.norm(grads[i] - fd) <= 1e-6 * np.linalg.norm(fd)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_13_and_14_reach_each_backends_tick(robot, backend):
    """Through the per-tick QP-data entry point (``ctrl.capture_qp_data()``/``ctrl.qp_data(cmd)``): each backend's
    ``|γ_vi|`` (the command) and ``∇γ_vi`` (QP 2's gradient coefficients, ``paper`` scaling: ``λ`` × the factor of
    (14), times the contraction ``|γ_i| g_i``) equal :func:`vkc_manipulability_13` and the (14) of the readable
    reference, to 1e-12 (relative)."""
    from controller import ControllerConfig, VelocityTask, VKCController, native

    if backend == "compiled" and not native.AVAILABLE:
        pytest.skip(native.UNAVAILABLE_REASON)
    _, k, chain, _, qs = robot
    lam = 0.3
    config = ControllerConfig(backend=backend, manipulability_gain=lam, manipulability_gain_scaling="paper")
    ctrl = VKCController(k, config)
    ctrl.capture_qp_data()
    n = k.n_arm
    for q in qs:
        ctrl.reset(q)
        cmd = ctrl.step(q, VelocityTask(np.zeros(6)), 0.005)
        d = ctrl.qp_data(cmd)
        s = k.compute(q, hessians=True)
        J_tv = chain.compute(q[:3], virtual_end_effector(s.T_te1, s.T_te2)).J_tv
        ref = _oracle_13_14(s, J_tv)
        got_gamma = (cmd.vkc_manipulability_left, cmd.vkc_manipulability_right)
        for i, (gamma_ref, grad_ref) in enumerate(ref):
            assert -got_gamma[i] == pytest.approx(gamma_ref, rel=BLOCK_TOL)
            grad = d["gradient_coefficients"][i] / lam * d["gradient"][i * n : (i + 1) * n]
            assert np.abs(grad - grad_ref).max() <= BLOCK_TOL * np.abs(grad_ref).max()


def _oracle_12(s):
    """The readable reference of (12) and its gradient for both arms: ``γ = −det(J Jᵀ)^½`` and
    ``∂γ/∂q_j = γ Tr((J Jᵀ)⁻¹ ∂J/∂q_j Jᵀ)`` with numpy's determinant and inverse and Pinocchio's kinematic Hessian."""
    out = []
    for J, H in ((s.J_te1, s.H_te1), (s.J_te2, s.H_te2)):
        A_inv = np.linalg.inv(J @ J.T)
        gamma = -np.sqrt(np.linalg.det(J @ J.T))
        out.append((gamma, np.array([gamma * np.trace(A_inv @ H[:, :, j] @ J.T) for j in range(J.shape[1])])))
    return out


def test_12_equals_its_readable_reference_on_both_robots(robot):
    """:func:`yoshikawa`, :func:`yoshikawa_gradient` and the per-tick ``|γ_i|`` and ``−|γ_i| g_i`` (what the
    master-slave controller's Python path runs) against the determinant-and-trace reference, to 1e-12."""
    _, k, _, tick, qs = robot
    for q in qs:
        s = k.compute(q, hessians=True)
        t = tick.compute(q)
        contraction = tick.scaled_trace_contractions(t)
        for i, (gamma_ref, grad_ref) in enumerate(_oracle_12(s)):
            J, H = (s.J_te1, s.H_te1) if i == 0 else (s.J_te2, s.H_te2)
            assert yoshikawa(J) == pytest.approx(gamma_ref, rel=BLOCK_TOL)
            assert -t.gamma_list[i] == pytest.approx(gamma_ref, rel=BLOCK_TOL)
            scale = np.abs(grad_ref).max()
            assert np.abs(yoshikawa_gradient(J, H) - grad_ref).max() <= BLOCK_TOL * scale
            assert np.abs(-contraction[i] - grad_ref).max() <= BLOCK_TOL * scale


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_12_reaches_each_backends_master_slave_tick(robot, backend):
    """Through the per-tick QP-data entry point: the master-slave controller's ``|γ_i|`` (the command) and the
    gradient it puts in its QP (``paper`` scaling: ``−λ`` × the contraction ``|γ_i| g_i``, also the QP's linear
    term over the arm joints) equal the (12) reference, to 1e-12, on each backend."""
    from controller import ControllerConfig, MasterSlaveController, VelocityTask, native

    if backend == "compiled" and not native.AVAILABLE:
        pytest.skip(native.UNAVAILABLE_REASON)
    _, k, _, _, qs = robot
    lam = 0.3
    config = ControllerConfig(backend=backend, manipulability_gain=lam, manipulability_gain_scaling="paper")
    ctrl = MasterSlaveController(k, config)
    ctrl.capture_qp_data()
    n = k.n_arm
    for q in qs:
        ctrl.reset(q)
        cmd = ctrl.step(q, VelocityTask(np.zeros(6)), 0.005)
        d = ctrl.qp_data(cmd)
        s = k.compute(q, hessians=True)
        for i, (gamma_ref, grad_ref) in enumerate(_oracle_12(s)):
            got = cmd.manipulability_left if i == 0 else cmd.manipulability_right
            assert -got == pytest.approx(gamma_ref, rel=BLOCK_TOL)
            scale = np.abs(grad_ref).max()
            assert np.abs(-d["gradient"][i * n : (i + 1) * n] - grad_ref).max() <= BLOCK_TOL * scale
            linear = d["qp1"]["q"][3 + i * n : 3 + (i + 1) * n]  # the one QP's [q̇_b, q̇_1, q̇_2, ...] linear term
            assert np.abs(linear / lam - grad_ref).max() <= BLOCK_TOL * scale
