"""Manipulability measures (Sec. 5.2): Yoshikawa's (12), the VKC-oriented measure (13), its closed-form gradient (14),
and a dual-arm measure (Lee 1989, used in Sec. 6.1), all from a singular value decomposition of the Jacobians.

Sign convention: :func:`yoshikawa` and :func:`vkc_manipulability` return the paper's **negative** values
(``γ = −det(JJᵀ)^½``, ``γ_v = −det((J_tv J_tvᵀ)⁻¹ J_i J_iᵀ)``) so that *minimising* them enlarges the velocity
ellipsoid, and their gradients are gradients of those negative values. Everything the controllers report in a
command (``cmd.manipulability_*``) and everything plotted is the positive magnitude ``|γ|``.
:func:`dual_arm_manipulability` is a volume and is positive.

Numerics (issue 11, "stable measures"). With ``J = U Σ Vᵀ`` (thin SVD, singular values ``σ_1 ≥ … ≥ σ_6``)::

    |γ| = Π σ_k,      |γ| (JJᵀ)⁻¹J = U diag(p) Vᵀ  with  p_k = Π_{i≠k} σ_i   (scaled_pinv_transpose),

so ``∂γ/∂q_j = −Σ_{a,k} [U diag(p) Vᵀ]_{ak} ∂J_{ak}/∂q_j`` needs no inverse: it is finite, and exact, at a singular
arm (only the column of the vanishing ``σ`` survives there). ``det(JJᵀ)`` squares the condition number; the SVD
resolves ``σ_min`` to ``ε σ_max``, so the measures and gradients keep ~1e-8 relative accuracy at
``σ_min/σ_max = 1e-8`` (tested against central differences in 50-digit arithmetic).

``det(JJᵀ)`` of a 6×n Jacobian does not change when the Jacobian is re-expressed in another frame or about another
reference point (the 6×6 maps between those conventions have determinant ±1), so γ and γ_v are convention-free. The
dual-arm measure is not: the intersection of two ellipsoids depends on the point both twists are referred to, so
:func:`dual_arm_manipulability` takes both Jacobians at one common point (v, the held object's frame) and frame
(:func:`refer_to_point`).
"""

from __future__ import annotations

import numpy as np

from controller.rotations import cross


def arm_svd(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thin SVD ``J = U diag(σ) Vᵀ`` of one 6×n Jacobian (or a stack ``(..., 6, n)``): ``(U, σ, Vᵀ)``."""
    return np.linalg.svd(J, full_matrices=False)


def leave_one_out_products(s: np.ndarray) -> np.ndarray:
    """``p_k = Π_{i≠k} s_i`` along the last axis, by prefix and suffix products (no division: exact at ``s_k = 0``)."""
    s = np.asarray(s, dtype=float)
    ones = np.ones((*s.shape[:-1], 1))
    prefix = np.cumprod(np.concatenate((ones, s[..., :-1]), axis=-1), axis=-1)
    suffix = np.cumprod(np.concatenate((ones, s[..., :0:-1]), axis=-1), axis=-1)[..., ::-1]
    return prefix * suffix


def scaled_pinv_transpose(U: np.ndarray, s: np.ndarray, Vt: np.ndarray) -> np.ndarray:
    """``|γ| (JJᵀ)⁻¹ J = U diag(p) Vᵀ`` with ``p_k = Π_{i≠k} σ_i`` (:func:`leave_one_out_products`), from
    :func:`arm_svd` (stacks too): the factor of every manipulability gradient, finite at a singular arm."""
    return (U * leave_one_out_products(s)[..., None, :]) @ Vt


def yoshikawa(J: np.ndarray) -> float:
    """Yoshikawa's measure as in (12): ``γ = −det(J Jᵀ)^½ = −Π σ_k`` (negative; the magnitude is the volume)."""
    return -float(np.prod(np.linalg.svd(J, compute_uv=False)))


def yoshikawa_gradient(J: np.ndarray, H: np.ndarray) -> np.ndarray:
    """``∂γ/∂q_j`` of (12) with ``H[:, k, j] = ∂J_k/∂q_j``: ``γ Tr((JJᵀ)⁻¹ ∂J/∂q_j Jᵀ)``, evaluated as
    ``−Σ [U diag(p) Vᵀ] ∘ ∂J/∂q_j`` (:func:`scaled_pinv_transpose`)."""
    return -np.einsum("ak,akj->j", scaled_pinv_transpose(*arm_svd(J)), H)


def vkc_determinant(J_tv: np.ndarray) -> float:
    """``|det J_tv|`` of the square VKC Jacobian, as the product of its singular values."""
    return float(np.prod(np.linalg.svd(J_tv, compute_uv=False)))


def vkc_manipulability_13(det_arm, det_tv2):
    """(13) with the 6-DoF VKC's square ``J_tv``: ``γ_vi = −det(J_i J_iᵀ) / det(J_tv)²`` (negative), from
    ``det_arm = det(J_i J_iᵀ) = |γ_i|²`` and ``det_tv2 = det(J_tv)²`` (floats or arrays of them). The one place
    the formula is written: :func:`vkc_manipulability`, both controllers' Python backends, the compiled backend's
    ``χ_0`` and the configuration optimisation call it."""
    return -det_arm / det_tv2


def vkc_gradient_factor_14(gamma_abs, det_tv2):
    """The factor of (14): ``∂γ_vi/∂q = −2 |γ_i| / det(J_tv)² · |γ_i| g_i`` (:func:`vkc_manipulability_gradient`,
    ``|γ_i| g_i`` the stable contraction), i.e. ``−2 |γ_i| / det(J_tv)²`` from ``gamma_abs = |γ_i|`` and
    ``det_tv2 = det(J_tv)²`` (floats or arrays). The one place it is written (the gradient here, the Python
    backends' gradient coefficients, the configuration optimisation)."""
    return -2.0 * gamma_abs / det_tv2


def vkc_manipulability(J_i: np.ndarray, J_tv: np.ndarray) -> float:
    """The VKC-oriented measure (13): ``γ_vi = −det((J_tv J_tvᵀ)⁻¹ (J_i J_iᵀ))`` (negative).

    ``J_i`` is the 6×n arm Jacobian relative to the torso, ``J_tv`` the 6×6 VKC Jacobian; with a square ``J_tv``
    this is ``−det(J_i J_iᵀ) / det(J_tv)²`` (:func:`vkc_manipulability_13`) with ``det(J_i J_iᵀ) = (Π σ_k(J_i))²``:
    the product of the generalized eigenvalues of ``(J_i J_iᵀ, J_tv J_tvᵀ)``.
    """
    return vkc_manipulability_13(yoshikawa(J_i) ** 2, vkc_determinant(J_tv) ** 2)


def vkc_manipulability_gradient(J_i: np.ndarray, H_i: np.ndarray, J_tv: np.ndarray) -> np.ndarray:
    """Closed-form gradient (14) of :func:`vkc_manipulability` with respect to the arm joints (``J_tv`` held):

        ∂γ_vi/∂q_j = −det(μ) Tr(μ⁻¹ ∂μ/∂q_j),   μ = (J_tv J_tvᵀ)⁻¹ J_i J_iᵀ,
        ∂μ/∂q_j = (J_tv J_tvᵀ)⁻¹ (∂J_i/∂q_j J_iᵀ + J_i ∂J_i/∂q_jᵀ),

    i.e. ``γ_vi · 2 Tr((J_i J_iᵀ)⁻¹ ∂J_i/∂q_j J_iᵀ)`` (the ``(J_tv J_tvᵀ)`` factors cancel inside the trace),
    evaluated as ``−2 |γ_i| / det(J_tv)² · Σ [U diag(p) Vᵀ] ∘ ∂J_i/∂q_j`` (:func:`vkc_gradient_factor_14` times
    :func:`scaled_pinv_transpose` contracted with ``∂J_i/∂q_j``).
    ``H_i[:, k, j] = ∂J_ik/∂q_j`` (6×n×n), e.g. ``KinematicsState.H_te1`` or :func:`jacobian_derivative`.
    """
    U, s, Vt = arm_svd(J_i)
    factor = vkc_gradient_factor_14(float(np.prod(s)), vkc_determinant(J_tv) ** 2)
    return factor * np.einsum("ak,akj->j", scaled_pinv_transpose(U, s, Vt), H_i)


def refer_to_point(J: np.ndarray, p_tool: np.ndarray, p_common: np.ndarray, R: np.ndarray | None = None) -> np.ndarray:
    """A tool Jacobian (rows ``[v; ω]``: the tool origin's velocity and the angular velocity) referred to another
    point of the same rigid body, ``v_c = v + ω × (p_common − p_tool)``, and optionally re-expressed in other axes
    (``R`` maps the Jacobian's axes to the new ones). All positions in the Jacobian's axes."""
    r = np.asarray(p_common, dtype=float) - np.asarray(p_tool, dtype=float)
    out = np.array(J, dtype=float, copy=True)
    out[:3] += cross(J[3:], r[:, None])
    if R is not None:
        out = (np.asarray(R) @ out.reshape(2, 3, -1)).reshape(6, -1)
    return out


def dual_arm_from_svd(s_1: np.ndarray, U_1: np.ndarray, s_2: np.ndarray, U_2: np.ndarray) -> float:
    """:func:`dual_arm_manipulability` from the two Jacobians' singular values and left singular vectors
    (``A_i = J_i J_iᵀ = U_i diag(σ_i²) U_iᵀ``): the generalized eigenvalues of ``(A_1, A_2)`` are the squared
    singular values ``s_k`` of ``diag(σ_2)⁻¹ U_2ᵀ U_1 diag(σ_1)``, and ``m_12 = Π σ_2 · Π min(s_k, 1)``.
    0 when either arm is singular (its ellipsoid is flat, so is the intersection)."""
    if s_1[-1] <= 0.0 or s_2[-1] <= 0.0:
        return 0.0
    X = (U_2.T @ U_1) * s_1[None, :] / s_2[:, None]
    k = np.linalg.svd(X, compute_uv=False)
    return float(np.prod(s_2) * np.prod(np.minimum(k, 1.0)))


def dual_arm_manipulability(J_1: np.ndarray, J_2: np.ndarray) -> float:
    """Approximate volume of the intersection of the two arms' velocity ellipsoids ``Vᵀ(J_i J_iᵀ)⁻¹V ≤ 1``.

    Both Jacobians must describe the twist of **one common point in one common frame** (Lee 1989): the held
    object's frame v here (:func:`refer_to_point`; the controllers' ``cmd.dual_arm_manipulability`` does so).
    Then the measure does not depend on the orientation of that common frame.

    Approximation (documented): with ``A_i = J_i J_iᵀ`` and the generalized eigen-decomposition
    ``A_1 w_k = λ_k A_2 w_k`` (``Wᵀ A_2 W = I``), the substitution ``V = W⁻ᵀ y`` maps ellipsoid 2 to the unit ball
    and ellipsoid 1 to the axis-aligned ellipsoid of semi-axes ``√λ_k``. The ellipsoid with semi-axes
    ``min(√λ_k, 1)`` in those coordinates lies inside both; its volume (without the unit-ball constant) is

        m_12 = det(A_2)^½ · Π_k min(√λ_k, 1),

    symmetric in the two arms. It is exact when one ellipsoid contains the other (e.g. identical arms: ``m_12`` is
    then Yoshikawa's ``det(JJᵀ)^½``), and a lower bound of the intersection volume otherwise. Positive; 0 when
    either arm is singular. Computed from SVDs (:func:`dual_arm_from_svd`), never from ``det(JJᵀ)``.
    """
    U_1, s_1, _ = arm_svd(J_1)
    U_2, s_2, _ = arm_svd(J_2)
    return dual_arm_from_svd(s_1, U_1, s_2, U_2)


def dual_arm_at_point(J_1, p_1, J_2, p_2, p_common=None) -> float:
    """:func:`dual_arm_manipulability` of two tool Jacobians (same axes; tool origins ``p_1``, ``p_2`` in those
    axes) referred to the common point ``p_common`` (default: the midpoint of the tools, v's origin)."""
    p_1, p_2 = np.asarray(p_1, dtype=float), np.asarray(p_2, dtype=float)
    p_c = 0.5 * (p_1 + p_2) if p_common is None else np.asarray(p_common, dtype=float)
    return dual_arm_manipulability(refer_to_point(J_1, p_1, p_c), refer_to_point(J_2, p_2, p_c))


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
