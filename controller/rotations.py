"""Rotations: skew matrices, unit quaternions (scalar first, ``Q = (η, ε)``), the paper's quaternion error (5) with
its propagation matrix, the SO(3) log/exp maps and the Z-Y-X Euler angles used by the VKC's spherical wrist.

Conventions:
    * quaternions are **w-first** ``(η, ε_x, ε_y, ε_z)``, unit norm, and returned with ``η ≥ 0``;
    * ``ω`` in a propagation formula is the angular velocity expressed in the *reference* (space) frame of the
      rotation, e.g. ``ω_tv^t`` for ``R_tv``: ``Q̇ = ½ (0, ω) ⊗ Q``, i.e. ``η̇ = −½ εᵀω``, ``ε̇ = ½(ηI − S(ε))ω``.
"""

from __future__ import annotations

import math

import numpy as np


def skew(v) -> np.ndarray:
    """``S(v)`` with ``S(v) w = v × w``."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def cross(a, b) -> np.ndarray:
    """``a × b`` for 3-vectors or column-wise for 3×n stacks (``np.cross`` costs ~10× more on small arrays)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def quat_from_matrix(R) -> np.ndarray:
    """Unit quaternion ``(η, ε)`` (w first, ``η ≥ 0``) of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        Q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        Q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        Q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        Q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    Q /= np.linalg.norm(Q)
    return -Q if Q[0] < 0 else Q


def matrix_from_quat(Q) -> np.ndarray:
    """Rotation matrix of a (w-first) quaternion; ``Q`` is normalised first."""
    w, x, y, z = np.asarray(Q, dtype=float) / np.linalg.norm(Q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` (w first): ``(a0 b0 − a·b, a0 b + b0 a + a × b)``; ``R(a⊗b) = R(a) R(b)``."""
    a0, av = a[0], np.asarray(a[1:], dtype=float)
    b0, bv = b[0], np.asarray(b[1:], dtype=float)
    return np.concatenate(([a0 * b0 - av @ bv], a0 * bv + b0 * av + cross(av, bv)))


def quat_conjugate(Q) -> np.ndarray:
    """``Q⁻¹ = (η, −ε)`` of a unit quaternion."""
    Q = np.asarray(Q, dtype=float)
    return np.array([Q[0], -Q[1], -Q[2], -Q[3]])


def _same_hemisphere(Q, Q_des) -> np.ndarray:
    """``Q_des`` or ``−Q_des``, whichever makes the error quaternion's scalar part ≥ 0 (the short way round)."""
    return -Q_des if float(np.dot(Q, Q_des)) < 0 else Q_des


def quaternion_error(Q, Q_des) -> np.ndarray:
    """The paper's orientation error (5): the vector part of ``Q⁻¹ ⊗ *Q``,

    ``Δε = η *ε − *η ε − S(ε) *ε``,

    zero iff the two rotations agree. ``*Q`` is flipped if needed so that the error takes the short way round.
    """
    Q_des = _same_hemisphere(Q, Q_des)
    eta, eps = Q[0], Q[1:]
    eta_d, eps_d = Q_des[0], Q_des[1:]
    return eta * eps_d - eta_d * eps - cross(eps, eps_d)


def quaternion_error_jacobian(Q, Q_des) -> tuple[np.ndarray, np.ndarray]:
    """Propagation matrices ``(M, N)`` of the error (5): ``d/dt Δε = M ω + N *ω``.

    ``M = −½(*ε εᵀ + (*η I − S(*ε))(η I − S(ε)))`` (the matrix of (6)), ``ω`` the angular velocity of the rotation
    ``Q``; ``N = ½(ε *εᵀ + (η I − S(ε))(*η I − S(*ε)))`` for the reference's own angular velocity ``*ω`` (the
    feed-forward term). Both angular velocities are expressed in the rotations' reference frame.
    Requiring ``M ω = −k Δε − N *ω`` gives ``Δε̇ = −k Δε`` exactly.
    """
    Q_des = _same_hemisphere(Q, Q_des)
    eta, eps = Q[0], Q[1:]
    eta_d, eps_d = Q_des[0], Q_des[1:]
    I3 = np.eye(3)
    M = -0.5 * (np.outer(eps_d, eps) + (eta_d * I3 - skew(eps_d)) @ (eta * I3 - skew(eps)))
    N = 0.5 * (np.outer(eps, eps_d) + (eta * I3 - skew(eps)) @ (eta_d * I3 - skew(eps_d)))
    return M, N


def log_map(R) -> np.ndarray:
    """Rotation vector ``θ k`` of ``R`` (``θ ∈ [0, π]``); the inverse of :func:`exp_map`."""
    R = np.asarray(R, dtype=float)
    cos_theta = max(-1.0, min(1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    theta = math.acos(cos_theta)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-6:
        return 0.5 * w  # sin θ ≈ θ
    if theta > math.pi - 1e-4:  # near π: read the axis from R + I
        Q = quat_from_matrix(R)
        axis = Q[1:] / np.linalg.norm(Q[1:])
        return 2.0 * math.atan2(np.linalg.norm(Q[1:]), Q[0]) * axis
    return theta / (2.0 * math.sin(theta)) * w


def exp_map(w) -> np.ndarray:
    """Rodrigues: the rotation ``exp(S(w))`` by ``|w|`` [rad] about ``w/|w|``."""
    w = np.asarray(w, dtype=float)
    theta = float(np.linalg.norm(w))
    K = skew(w)
    if theta < 1e-9:
        return np.eye(3) + K
    return np.eye(3) + math.sin(theta) / theta * K + (1.0 - math.cos(theta)) / theta**2 * (K @ K)


def rotation_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotation_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def matrix_from_euler_zyx(angles) -> np.ndarray:
    """``R = R_z(a) R_y(b) R_x(c)`` for ``angles = (a, b, c)`` [rad] (intrinsic Z, then Y, then X)."""
    a, b, c = angles
    return rotation_z(a) @ rotation_y(b) @ rotation_x(c)


def euler_zyx_from_matrix(R) -> np.ndarray:
    """``(a, b, c)`` with ``R = R_z(a) R_y(b) R_x(c)``, ``b ∈ [−π/2, π/2]``; singular (gimbal lock) at ``b = ±π/2``."""
    R = np.asarray(R, dtype=float)
    b = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    a = math.atan2(R[1, 0], R[0, 0])
    c = math.atan2(R[2, 1], R[2, 2])
    return np.array([a, b, c])
