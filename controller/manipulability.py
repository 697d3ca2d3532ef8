"""Manipulability measures (Sec. 5.2): Yoshikawa's (12), the VKC-oriented measure (13), its closed-form gradient (14),
and a dual-arm measure (Lee 1989, used in Sec. 6.1).

Sign convention: :func:`yoshikawa` and :func:`vkc_manipulability` return the paper's **negative** values
(``γ = −det(JJᵀ)^½``, ``γ_v = −det((J_tv J_tvᵀ)⁻¹ J_i J_iᵀ)``) so that *minimising* them enlarges the velocity
ellipsoid, and their gradients are gradients of those negative values. Everything the controllers report in a
command (``cmd.manipulability_*``) and everything plotted is the positive magnitude ``|γ|``.
:func:`dual_arm_manipulability` is a volume and is positive.

``det(JJᵀ)`` of a 6×n Jacobian does not change when the Jacobian is re-expressed in another frame or about another
reference point (the 6×6 maps between those conventions have determinant ±1), so the measures are convention-free.
"""

from __future__ import annotations

import numpy as np

from controller.rotations import cross


def yoshikawa(J: np.ndarray) -> float:
    """Yoshikawa's measure as in (12): ``γ = −det(J Jᵀ)^½`` (negative; the magnitude is the ellipsoid volume)."""
    return -float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


def yoshikawa_gradient(J: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``∂γ/∂q_j`` of (12) with ``H[:, k, j] = ∂J_k/∂q_j``: ``∂γ/∂q_j = γ Tr((JJᵀ)⁻¹ ∂J/∂q_j Jᵀ)``."""
    A = J @ J.T
    B = np.linalg.solve(A, J)  # (JJᵀ)⁻¹ J
    return yoshikawa(J) * np.einsum("ak,akj->j", B, H)


def vkc_manipulability(J_i: np.ndarray, J_tv: np.ndarray) -> float:
    """The VKC-oriented measure (13): ``γ_vi = −det((J_tv J_tvᵀ)⁻¹ (J_i J_iᵀ))`` (negative).

    ``J_i`` is the 6×n arm Jacobian relative to the torso, ``J_tv`` the 6×6 VKC Jacobian; with a square ``J_tv``
    this is ``−det(J_i J_iᵀ) / det(J_tv)²``: the product of the generalized eigenvalues of ``(J_i J_iᵀ, J_tv J_tvᵀ)``.
    """
    return -float(np.linalg.det(np.linalg.solve(J_tv @ J_tv.T, J_i @ J_i.T)))


def vkc_manipulability_gradient(J_i: np.ndarray, H_i: np.ndarray, J_tv: np.ndarray) -> np.ndarray:
    """Closed-form gradient (14) of :func:`vkc_manipulability` with respect to the arm joints (``J_tv`` held):

        ∂γ_vi/∂q_j = −det(μ) Tr(μ⁻¹ ∂μ/∂q_j),   μ = (J_tv J_tvᵀ)⁻¹ J_i J_iᵀ,
        ∂μ/∂q_j = (J_tv J_tvᵀ)⁻¹ (∂J_i/∂q_j J_iᵀ + J_i ∂J_i/∂q_jᵀ),

    evaluated as ``γ_vi · 2 Tr((J_i J_iᵀ)⁻¹ ∂J_i/∂q_j J_iᵀ)`` (the ``(J_tv J_tvᵀ)`` factors cancel inside the trace).
    ``H_i[:, k, j] = ∂J_ik/∂q_j`` (6×n×n), e.g. ``KinematicsState.H_te1`` or :func:`jacobian_derivative`.
    """
    A = J_i @ J_i.T
    B = np.linalg.solve(A, J_i)
    return 2.0 * vkc_manipulability(J_i, J_tv) * np.einsum("ak,akj->j", B, H_i)


def _trace_contraction(J: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``g_j = Σ_{a,k} B[a,k] ∂J[a,k]/∂q_j`` for a revolute serial chain, in O(n) from :func:`jacobian_derivative`'s
    closed form: with ``a_k = v_k × b_k + ω_k × β_k`` and ``c_k = b_k × ω_k`` (``B`` columns ``[b_k; β_k]``),
    ``g_j = ω_j · Σ_{k>j} a_k + v_j · Σ_{k≤j} c_k``."""
    v, w = J[:3], J[3:]
    bv, bw = B[:3], B[3:]
    a = cross(v, bv) + cross(w, bw)
    c = cross(bv, w)
    suffix = np.cumsum(a[:, ::-1], axis=1)[:, ::-1]  # Σ_{k≥j}
    after = np.zeros_like(a)
    after[:, :-1] = suffix[:, 1:]  # Σ_{k>j}
    prefix = np.cumsum(c, axis=1)
    return np.einsum("aj,aj->j", w, after) + np.einsum("aj,aj->j", v, prefix)


def dual_arm_manipulability(J_1: np.ndarray, J_2: np.ndarray) -> float:
    """Approximate volume of the intersection of the two arms' velocity ellipsoids ``Vᵀ(J_i J_iᵀ)⁻¹V ≤ 1``.

    Approximation (documented): with ``A_i = J_i J_iᵀ`` and the generalized eigen-decomposition
    ``A_1 w_k = λ_k A_2 w_k`` (``Wᵀ A_2 W = I``), the substitution ``V = W⁻ᵀ y`` maps ellipsoid 2 to the unit ball
    and ellipsoid 1 to the axis-aligned ellipsoid of semi-axes ``√λ_k``. The ellipsoid with semi-axes
    ``min(√λ_k, 1)`` in those coordinates lies inside both; its volume (without the unit-ball constant) is

        m_12 = det(A_2)^½ · Π_k min(√λ_k, 1),

    symmetric in the two arms. It is exact when one ellipsoid contains the other (e.g. identical arms: ``m_12`` is
    then Yoshikawa's ``det(JJᵀ)^½``), and a lower bound of the intersection volume otherwise. Positive.
    """
    A1 = J_1 @ J_1.T
    A2 = J_2 @ J_2.T
    L = np.linalg.cholesky(A2)
    X = np.linalg.solve(L, np.linalg.solve(L, A1).T)  # L⁻¹ A1 L⁻ᵀ (symmetric)
    lam = np.linalg.eigvalsh(0.5 * (X + X.T))
    return float(np.prod(np.diag(L)) * np.prod(np.sqrt(np.clip(lam, 0.0, 1.0))))


def jacobian_derivative(J: np.ndarray) -> np.ndarray:
    """``H[:, k, j] = ∂J_k/∂q_j`` of a serial chain of revolute joints, from its Jacobian alone (6×n, columns in
    chain order, rows ``[v; ω]`` = origin velocity of the end frame and angular velocity, any fixed frame):

        j < k:  ∂ω_k/∂q_j = ω_j × ω_k,  ∂v_k/∂q_j = ω_j × v_k
        j ≥ k:  ∂ω_k/∂q_j = 0,          ∂v_k/∂q_j = ω_k × v_j

    (differentiating ``v_k = ω_k × (p − o_k)`` with ``∂p/∂q_j = v_j``; the Jacobi identity gives the first line).
    Cheaper than Pinocchio's kinematic Hessian of the whole robot; checked against it and against finite differences.
    """
    v, w = J[:3], J[3:]
    n = J.shape[1]
    H = np.zeros((6, n, n))
    # cross products for every (k, j) pair: X[:, k, j] = w_j × v_k, Y[:, k, j] = w_k × v_j, Z[:, k, j] = w_j × w_k
    wj = w[:, None, :]
    X = np.cross(wj, v[:, :, None], axis=0)
    Y = np.cross(w[:, :, None], v[:, None, :], axis=0)
    Z = np.cross(wj, w[:, :, None], axis=0)
    lower = np.tri(n, n, -1, dtype=bool)  # [k, j] with j < k
    H[:3] = np.where(lower, X, Y)
    H[3:] = np.where(lower, Z, 0.0)
    return H
