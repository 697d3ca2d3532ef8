"""Rotations, the one module for the whole project: skew matrices, unit quaternions (scalar first, ``Q = (η, ε)``),
the paper's quaternion error (5) with its propagation matrices, the SO(3) log/exp maps, the Z-Y-X Euler angles used
by the VKC's spherical wrist, and the scalar (Python-float) versions of these that the per-tick path runs.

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
    """Unit quaternion ``(η, ε)`` (w first, ``η ≥ 0``) of a rotation matrix (Shepperd's method,
    :func:`quat_from_elements`)."""
    return np.array(quat_from_elements(*np.asarray(R, dtype=float).ravel().tolist()))


def matrix_from_quat(Q) -> np.ndarray:
    """Rotation matrix of a (w-first) quaternion; ``Q`` is normalised first (:func:`matrix_rows_from_quat`)."""
    return np.array(matrix_rows_from_quat((np.asarray(Q, dtype=float) / np.linalg.norm(Q)).tolist()))


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` (w first): ``(a0 b0 − a·b, a0 b + b0 a + a × b)``; ``R(a⊗b) = R(a) R(b)``."""
    return np.array(quat_multiply_floats(np.asarray(a, dtype=float).tolist(), np.asarray(b, dtype=float).tolist()))


def quat_conjugate(Q) -> np.ndarray:
    """``Q⁻¹ = (η, −ε)`` of a unit quaternion."""
    Q = np.asarray(Q, dtype=float)
    return np.array([Q[0], -Q[1], -Q[2], -Q[3]])


def _same_hemisphere(Q, Q_des) -> np.ndarray:
    """``Q_des`` or ``−Q_des``, whichever makes the error quaternion's scalar part ≥ 0 (the short way round)."""
    return -Q_des if float(np.dot(Q, Q_des)) < 0 else Q_des


def quaternion_error_5(Q, Qd) -> tuple[tuple, tuple]:
    """The paper's orientation error (5): ``(Δε, *Q)`` with ``Δε`` the vector part of ``Q⁻¹ ⊗ *Q``,
    ``Δε = η *ε − *η ε − S(ε) *ε``, and ``*Q`` flipped if needed (``Q·*Q ≥ 0``) so that the error takes the short
    way round. The components of ``Q`` and ``*Q`` are Python floats, or arrays of equal shape (one error per
    entry: the recorded series of :mod:`evaluation.metrics`). The one implementation of (5):
    :func:`quaternion_error`, the per-tick :func:`qerror_rows`, the environments' error
    (``vkc_gym.envs.base.quat_error_vector``) and ``evaluation.metrics.quaternion_vector_error`` call it."""
    e, x, y, z = Q
    ed, xd, yd, zd = Qd
    s = 1 - 2 * (e * ed + x * xd + y * yd + z * zd < 0)  # −1 flips *Q, entry by entry for arrays (exact)
    ed, xd, yd, zd = s * ed, s * xd, s * yd, s * zd
    err = (
        e * xd - ed * x - (y * zd - z * yd),
        e * yd - ed * y - (z * xd - x * zd),
        e * zd - ed * z - (x * yd - y * xd),
    )
    return err, (ed, xd, yd, zd)


def quaternion_error(Q, Q_des) -> np.ndarray:
    """The paper's orientation error (5): the vector part of ``Q⁻¹ ⊗ *Q``,

    ``Δε = η *ε − *η ε − S(ε) *ε``,

    zero iff the two rotations agree. ``*Q`` is flipped if needed so that the error takes the short way round
    (:func:`quaternion_error_5`).
    """
    err, _ = quaternion_error_5(np.asarray(Q, dtype=float).tolist(), np.asarray(Q_des, dtype=float).tolist())
    return np.array(err)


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
    return np.array(euler_zyx_from_rows(np.asarray(R, dtype=float).tolist()))


def euler_zyx_from_rows(R) -> tuple[float, float, float]:
    """:func:`euler_zyx_from_matrix` of a rotation given as row lists, in Python floats."""
    b = math.asin(max(-1.0, min(1.0, -R[2][0])))
    a = math.atan2(R[1][0], R[0][0])
    c = math.atan2(R[2][1], R[2][2])
    return a, b, c


# ------------------------------------------------------------------------------- scalar versions (the per-tick path)
# For one 3×3 matrix or one quaternion numpy's per-call overhead costs more than the arithmetic, so the controllers'
# per-tick path uses these Python-float versions of the functions above (tested equal in tests/test_rotations.py).
def quat_fast(r) -> tuple[float, float, float, float]:
    """(η, εx, εy, εz), η ≥ 0, of a rotation given as nested lists (``R.tolist()``): Shepperd, in Python floats."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r
    return quat_from_elements(r00, r01, r02, r10, r11, r12, r20, r21, r22)


def quat_from_elements(r00, r01, r02, r10, r11, r12, r20, r21, r22) -> tuple[float, float, float, float]:
    """(η, εx, εy, εz), η ≥ 0, of the rotation with these row-major elements (Shepperd's method, as ``mju_mat2Quat``).

    Python floats throughout: for one 3×3 matrix numpy's per-call overhead costs more than the arithmetic.
    """
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        w, x, y, z = 0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        w, x, y, z = (r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        w, x, y, z = (r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        w, x, y, z = (r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0:
        n = -n
    return w / n, x / n, y / n, z / n


def quat_multiply_floats(a, b):
    """Hamilton product ``a ⊗ b`` of two w-first 4-sequences, in Python floats."""
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + b0 * a1 + a2 * b3 - a3 * b2,
        a0 * b2 + b0 * a2 + a3 * b1 - a1 * b3,
        a0 * b3 + b0 * a3 + a1 * b2 - a2 * b1,
    )


def half_way_quat(Q1, Q2) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(Q_12, Q_v)`` in Python floats: ``Q_12 = Q_1⁻¹ ⊗ Q_2`` taken the short way (``η ≥ 0``) and the virtual
    end-effector's half-way rotation ``Q_v = Q_1 ⊗ √Q_12`` (``√Q = normalise(1 + η, ε)``), i.e. ``R_1 R(k, θ/2)``."""
    Q12 = quat_multiply_floats((Q1[0], -Q1[1], -Q1[2], -Q1[3]), Q2)
    if Q12[0] < 0:
        Q12 = (-Q12[0], -Q12[1], -Q12[2], -Q12[3])
    h0 = 1.0 + Q12[0]
    hn = math.sqrt(h0 * h0 + Q12[1] ** 2 + Q12[2] ** 2 + Q12[3] ** 2)
    return Q12, quat_multiply_floats(Q1, (h0 / hn, Q12[1] / hn, Q12[2] / hn, Q12[3] / hn))


def matrix_rows_from_quat(Q) -> list[list[float]]:
    """Rotation matrix rows of a unit (w-first) quaternion, in Python floats."""
    w, x, y, z = Q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]


def qerror_rows(Q, Qd):
    """``(Δε, M, *Q)`` of (5)-(6) in Python floats (``M`` as row lists; ``*Q`` flipped to the short way): the same
    as :func:`~controller.rotations.quaternion_error` and :func:`~controller.rotations.quaternion_error_jacobian`."""
    err, Qd = quaternion_error_5(Q, Qd)
    e, x, y, z = Q
    ed, xd, yd, zd = Qd
    # M = −½ (ε* εᵀ + (η*I − S(ε*)) (ηI − S(ε))) = −½ (ε* εᵀ + G_d G),  G = [[η, z, −y], [−z, η, x], [y, −x, η]]
    M = [
        [
            -0.5 * (xd * x + ed * e - zd * z - yd * y),
            -0.5 * (xd * y + ed * z + zd * e + yd * x),
            -0.5 * (xd * z - ed * y + zd * x - yd * e),
        ],
        [
            -0.5 * (yd * x - zd * e - ed * z + xd * y),
            -0.5 * (yd * y - zd * z + ed * e - xd * x),
            -0.5 * (yd * z + zd * y + ed * x + xd * e),
        ],
        [
            -0.5 * (zd * x + yd * e + xd * z + ed * y),
            -0.5 * (zd * y + yd * z - xd * e - ed * x),
            -0.5 * (zd * z - yd * y - xd * x + ed * e),
        ],
    ]
    return err, M, Qd


def qerror_fast(Q, Qd):
    """:func:`qerror_rows` with ``Δε`` and ``M`` as arrays."""
    err, M, Qd = qerror_rows(Q, Qd)
    return np.array(err), np.array(M), Qd


def _feedforward_rows(Q, Qd) -> list[list[float]]:
    """``N = ½(ε *εᵀ + (ηI − S(ε))(*ηI − S(*ε)))`` of :func:`~controller.rotations.quaternion_error_jacobian`."""
    if Q[0] * Qd[0] + Q[1] * Qd[1] + Q[2] * Qd[2] + Q[3] * Qd[3] < 0:
        Qd = (-Qd[0], -Qd[1], -Qd[2], -Qd[3])
    e, x, y, z = Q
    ed, xd, yd, zd = Qd
    G = ((e, z, -y), (-z, e, x), (y, -x, e))
    Gd = ((ed, zd, -yd), (-zd, ed, xd), (yd, -xd, ed))
    eps, epsd = (x, y, z), (xd, yd, zd)
    return [
        [0.5 * (eps[i] * epsd[j] + G[i][0] * Gd[0][j] + G[i][1] * Gd[1][j] + G[i][2] * Gd[2][j]) for j in range(3)]
        for i in range(3)
    ]


def qerror_feedforward_times(Q, Qd, w) -> list[float]:
    """``N *ω`` in Python floats (the feed-forward term of (6)), ``w`` a 3-sequence."""
    N = _feedforward_rows(Q, Qd)
    w0, w1, w2 = w
    return [row[0] * w0 + row[1] * w1 + row[2] * w2 for row in N]


def matmul3(A, B) -> list[list[float]]:
    """``A B`` of two 3×3 row lists (Python floats)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = A
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = B
    return [
        [a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21, a00 * b02 + a01 * b12 + a02 * b22],
        [a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21, a10 * b02 + a11 * b12 + a12 * b22],
        [a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21, a20 * b02 + a21 * b12 + a22 * b22],
    ]


def matvec3(A, x) -> tuple[float, float, float]:
    """``A x`` of a 3×3 row list and a 3-sequence (Python floats)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = A
    x0, x1, x2 = x
    return (a00 * x0 + a01 * x1 + a02 * x2, a10 * x0 + a11 * x1 + a12 * x2, a20 * x0 + a21 * x1 + a22 * x2)
