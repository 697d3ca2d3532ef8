"""The fast per-tick evaluator shared by both controllers: one Pinocchio pass plus closed forms, few numpy calls.

At these sizes (6×7 Jacobians, 3×3 rotations) numpy's per-call overhead, not arithmetic, dominates a control tick.
:class:`TickKinematics` therefore computes, for one measured ``q``, everything both controllers need — tool poses and
torso-relative Jacobians, the virtual end-effector, the re-anchored ``χ``, ``J_tv``, ``C``, and the Cholesky factors
behind every manipulability measure — with scalar Python for quaternions and batched numpy for the rest.

It is equal (tested in ``tests/test_tick.py``) to the readable reference path:
:meth:`RobotKinematics.compute` + :func:`~controller.vkc.virtual_end_effector` +
:meth:`~controller.vkc.VirtualKinematicChain.compute` (the Pinocchio model of the extended chain) + the functions of
:mod:`controller.manipulability` and :mod:`controller.rotations`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dpotrf as _dpotrf
from scipy.linalg.lapack import dpotrs as _dpotrs
from scipy.linalg.lapack import dsyev as _dsyev
from scipy.linalg.lapack import dtrtri as _dtrtri

from controller.errors import ModelError
from controller.kinematics import (
    BASE_FRAME,
    BASE_JOINT_NAMES,
    JOINT_NAMES,
    LEFT_TOOL_FRAME,
    NQ,
    RIGHT_TOOL_FRAME,
    RobotKinematics,
)


# ---------------------------------------------------------------------------------------------- the per-tick path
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


def _qmul(a, b):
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
    Q12 = _qmul((Q1[0], -Q1[1], -Q1[2], -Q1[3]), Q2)
    if Q12[0] < 0:
        Q12 = (-Q12[0], -Q12[1], -Q12[2], -Q12[3])
    h0 = 1.0 + Q12[0]
    hn = math.sqrt(h0 * h0 + Q12[1] ** 2 + Q12[2] ** 2 + Q12[3] ** 2)
    return Q12, _qmul(Q1, (h0 / hn, Q12[1] / hn, Q12[2] / hn, Q12[3] / hn))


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
    if Q[0] * Qd[0] + Q[1] * Qd[1] + Q[2] * Qd[2] + Q[3] * Qd[3] < 0:
        Qd = (-Qd[0], -Qd[1], -Qd[2], -Qd[3])
    e, x, y, z = Q
    ed, xd, yd, zd = Qd
    err = (
        e * xd - ed * x - (y * zd - z * yd),
        e * yd - ed * y - (z * xd - x * zd),
        e * zd - ed * z - (x * yd - y * xd),
    )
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


def _cholesky_solve(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``L`` with ``L Lᵀ = J Jᵀ`` and ``B = (J Jᵀ)⁻¹ J``; ``(0, 0)`` when ``J Jᵀ`` is singular (a singular arm)."""
    L, info = _dpotrf(J @ J.T, lower=1, clean=1)
    if info != 0:
        return np.zeros((J.shape[0], J.shape[0])), np.zeros_like(J)
    B, info = _dpotrs(L, J, lower=1)
    if info != 0 or not math.isfinite(B.sum()):
        return np.zeros((J.shape[0], J.shape[0])), np.zeros_like(J)
    return L, B


# ------------------------------------------------------------------------------------ the trace contraction (14)
# Rows of Z = [v; ω; b; β] (12×14: J_arms over B, both arms side by side). The five 3-row blocks taken at once are
# (v, ω, b) rotated (1,2,0), (b, β, ω) rotated (2,0,1), (v, ω, b) rotated (2,0,1), (b, β, ω) rotated (1,2,0) — so that
# x × y = x₁₂₀ ∘ y₂₀₁ − x₂₀₁ ∘ y₁₂₀ gives v×b, ω×β, b×ω in one go — and (ω, ω, v), the vectors they are dotted with.
def _rot120(r):
    return [r[1], r[2], r[0]]


def _rot201(r):
    return [r[2], r[0], r[1]]


_V, _W, _B, _BETA = [0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11]
_CONTRACTION_ROWS = np.array(
    [i for r in (_V, _W, _B) for i in _rot120(r)]
    + [i for r in (_B, _BETA, _W) for i in _rot201(r)]
    + [i for r in (_V, _W, _B) for i in _rot201(r)]
    + [i for r in (_B, _BETA, _W) for i in _rot120(r)]
    + _W
    + _W
    + _V
)


def _contraction_masks(n: int = 7) -> np.ndarray:
    """``(U, U, L)`` (3×2n×2n): ``U[k, j] = 1`` for ``k > j``, ``L[k, j] = 1`` for ``k ≤ j``, within one arm."""
    k = np.arange(2 * n)
    same_arm = (k[:, None] // n) == (k[None, :] // n)
    U = (same_arm & (k[:, None] > k[None, :])).astype(float)
    L = (same_arm & (k[:, None] <= k[None, :])).astype(float)
    return np.stack((U, U, L))


_CONTRACTION_MASKS = _contraction_masks()


def trace_contraction(Z: np.ndarray) -> np.ndarray:
    """``g_j = Σ_{a,k} B[a,k] ∂J[a,k]/∂q_j`` (14,) for both 7-joint revolute arms at once, ``Z = [J_arms; B]`` (12×14).

    The O(n) closed form of ``manipulability._trace_contraction``: with ``a_k = v_k × b_k + ω_k × β_k`` and
    ``c_k = b_k × ω_k``, ``g_j = ω_j · Σ_{k>j} a_k + v_j · Σ_{k≤j} c_k`` (sums within one arm), the partial sums as
    one batched product with the triangular masks. ``∂γ_v/∂q = 2 γ_v g`` (14), ``∂γ/∂q = γ g`` (12).
    """
    P = Z.take(_CONTRACTION_ROWS, axis=0).reshape(5, 3, 3, 14)
    X = P[0] * P[1] - P[2] * P[3]  # v×b, ω×β, b×ω (3 pairs × 3 × 14)
    return (P[4] * np.matmul(X, _CONTRACTION_MASKS)).sum(axis=(0, 1))


_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: [I I 0 0; 0 0 I I] (12×24): folds [blockdiag(J_1, J_2); blockdiag(B_1, B_2)] onto [J_1 J_2; B_1 B_2] exactly
_FOLD = np.kron(np.eye(2), np.hstack((np.eye(6), np.eye(6))))


class Tick:
    """Everything one controller tick needs at one ``q``, from one Pinocchio pass and closed forms.

    Arrays the QPs read every tick are built eagerly (names by frame, ``t`` torso, ``w`` world, ``b`` base):

    * ``Jbd`` (12×14): ``blockdiag(J_te1, J_te2)``, the arm Jacobians relative to the torso in torso axes,
      rows ``[v_1; ω_1; v_2; ω_2]``; ``J_arms = [J_te1 | J_te2]`` (6×14);
    * ``B = [(J_1J_1ᵀ)⁻¹J_1 | (J_2J_2ᵀ)⁻¹J_2]`` (6×14), ``Z = [J_arms; B]`` (12×14), ``det_list`` =
      ``(det J_1J_1ᵀ, det J_2J_2ᵀ)`` (0 for a singular arm, whose ``B`` is then 0);

    and the poses as Python floats (``R1``, ``R2`` torso-frame tool rotations as row lists, ``t1``, ``t2`` their
    origins, ``Q_te1``, ``Q12``, ``Q_tv`` quaternions, ``Rv`` = ``R_tv`` rows, ``tv`` = ``t_tv``, ``p12_list`` =
    ``R_te1ᵀ(t_te2 − t_te1)``, ``chi_list``, ``J_ang`` = the VKC wrist's angular Jacobian rows, ``det_tv2`` =
    ``det(J_tv)²``, ``R_wt_rows``, ``p_wt_t``, ``p_wv_t``, ``base`` = (x, y, cos yaw, sin yaw)). Everything else
    (``J_te1``, ``R_te1``, ``p_wv``, ``R_wv``, ``C``, ``L`` ...) is a numpy array built on first access.
    """

    # ---- arrays built on access (tests, reporting, the master-slave controller, the optimisation)
    @functools.cached_property
    def J_te1(self) -> np.ndarray:
        return self.J_arms[:, :7]

    @functools.cached_property
    def J_te2(self) -> np.ndarray:
        return self.J_arms[:, 7:]

    @functools.cached_property
    def R_te1(self) -> np.ndarray:
        return np.array(self.R1)

    @functools.cached_property
    def R_te2(self) -> np.ndarray:
        return np.array(self.R2)

    @functools.cached_property
    def p_te1(self) -> np.ndarray:
        return np.array(self.t1)

    @functools.cached_property
    def p_te2(self) -> np.ndarray:
        return np.array(self.t2)

    @functools.cached_property
    def R_tv(self) -> np.ndarray:
        return np.array(self.Rv)

    @functools.cached_property
    def p_tv(self) -> np.ndarray:
        return np.array(self.tv)

    @functools.cached_property
    def p12(self) -> np.ndarray:
        return np.array(self.p12_list)

    @functools.cached_property
    def chi(self) -> np.ndarray:
        return np.array(self.chi_list)

    @functools.cached_property
    def J_tv_ang(self) -> np.ndarray:
        return np.array(self.J_ang)

    @functools.cached_property
    def det(self) -> np.ndarray:
        return np.array(self.det_list)

    @functools.cached_property
    def R_wb(self) -> np.ndarray:
        _, _, c, s = self.base
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    @functools.cached_property
    def R_wt(self) -> np.ndarray:
        return np.array(self.R_wt_rows)

    @functools.cached_property
    def p_wt(self) -> np.ndarray:
        return np.array(self.p_wt_t)

    @functools.cached_property
    def R_wv(self) -> np.ndarray:
        return self.R_wt @ self.R_tv

    @functools.cached_property
    def p_wv(self) -> np.ndarray:
        return np.array(self.p_wv_t)

    @functools.cached_property
    def C(self) -> np.ndarray:
        """The base-VKC Jacobian of the extended chain, world-aligned, over ``[q̇_b, χ̇]`` (6×9):
        ``[e_x, e_y, e_z × (t_wv − t_wb) | R_wt | 0 ; 0, 0, e_z | 0 | R_wt J_ang]``."""
        return np.array(self.C_rows())

    def C_rows(self) -> list[list[float]]:
        """:attr:`C` as Python row lists."""
        x, y, _, _ = self.base
        px, py, _ = self.p_wv_t
        (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = self.R_wt_rows
        RJ = matmul3(self.R_wt_rows, self.J_ang)
        return [
            [1.0, 0.0, y - py, a0, a1, a2, 0.0, 0.0, 0.0],
            [0.0, 1.0, px - x, b0, b1, b2, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, c0, c1, c2, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *RJ[0]],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *RJ[1]],
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, *RJ[2]],
        ]

    @functools.cached_property
    def L(self) -> tuple[np.ndarray, np.ndarray]:
        """Cholesky factors of ``J_1J_1ᵀ`` and ``J_2J_2ᵀ`` (zeros for a singular arm)."""
        L = self._L12
        return L[:6, :6], L[6:, 6:]

    def dual_arm(self) -> float:
        """:meth:`TickKinematics.dual_arm` of this tick."""
        return TickKinematics.dual_arm(self)

    def world_jacobian(self, arm: int) -> np.ndarray:
        """World-aligned Jacobian (6×17) of tool frame ``arm`` (1 or 2) over all joints, in controller order:
        base columns ``[e_x; 0], [e_y; 0], [e_z × (t_we − t_wb); e_z]``, arm columns ``blockdiag(R_wt) J_tei``."""
        x, y, _, _ = self.base
        J = np.zeros((6, NQ))
        cols = slice(3, 10) if arm == 1 else slice(10, 17)
        J_t = self.J_te1 if arm == 1 else self.J_te2
        J[:, cols] = (self.R_wt @ J_t.reshape(2, 3, 7)).reshape(6, 7)
        p = self.p_we(arm)
        J[0, 0] = J[1, 1] = J[5, 2] = 1.0
        J[0, 2], J[1, 2] = y - p[1], p[0] - x
        return J

    def p_we(self, arm: int) -> np.ndarray:
        """World position of tool frame ``arm`` (1 or 2)."""
        return self.p_wt + self.R_wt @ (self.p_te1 if arm == 1 else self.p_te2)


class TickKinematics:
    """The fast per-tick evaluator shared by both controllers (see :class:`Tick`).

    One Pinocchio pass at ``q`` with the base joints at zero: the world frame is then the base frame, the torso is
    fixed on the base (``T_bt``), so the arm columns of the tool Jacobians are the torso-relative Jacobians and
    the base pose enters only through closed forms in ``(x, y, yaw)``.
    """

    def __init__(self, kin: RobotKinematics, T_bt: np.ndarray):
        self.kin = kin
        # the arms alone: the robot model with its base joints locked at zero (world frame = base frame)
        base_joints = [kin.model.getJointId(n) for n in BASE_JOINT_NAMES]
        self.model = pin.buildReducedModel(kin.model, base_joints, kin._to_pin(np.zeros(NQ)))
        self.data = self.model.createData()
        model = self.model
        arm_joints = [model.getJointId(n) for n in JOINT_NAMES[3:]]
        idx_q = np.array([model.joints[j].idx_q for j in arm_joints])
        idx_v = np.array([model.joints[j].idx_v for j in arm_joints])
        identity_order = model.nq == model.nv == 14 and np.array_equal(idx_q, np.arange(14))
        identity_order = identity_order and np.array_equal(idx_v, np.arange(14))
        self._arm_q = None if identity_order else idx_q
        self._order = None if identity_order else idx_v  # column i of a Jacobian = Pinocchio column idx_v[i]
        self._q = np.zeros(model.nq)
        self.fid_1 = model.getFrameId(LEFT_TOOL_FRAME)
        self.fid_2 = model.getFrameId(RIGHT_TOOL_FRAME)
        T_bt = np.asarray(T_bt, dtype=float)
        self.T_bt = T_bt
        R_bt = T_bt[:3, :3]
        self._R_bt = R_bt.tolist()
        self._p_bt = T_bt[:3, 3].tolist()
        # torso axes ≠ base axes: rotate the base-frame results into the torso (identity for the PR2)
        self._R_tb = None if np.array_equal(R_bt, np.eye(3)) else R_bt.T.copy()
        pin.framesForwardKinematics(model, self.data, self._q)
        base = self.data.oMf[model.getFrameId(BASE_FRAME)].homogeneous
        if np.abs(base - np.eye(4)).max() > 1e-12:
            raise ModelError("the base frame is not the world frame at zero base joints")

    def compute(self, q: np.ndarray) -> Tick:
        """Evaluate the :class:`Tick` at ``q`` (a checked (17,) configuration)."""
        model, data = self.model, self.data
        if self._arm_q is None:
            qa = q[3:]
        else:
            qa = self._q
            qa[self._arm_q] = q[3:]
        pin.computeJointJacobians(model, data, qa)
        J1 = pin.getFrameJacobian(model, data, self.fid_1, _LWA)
        J2 = pin.getFrameJacobian(model, data, self.fid_2, _LWA)
        t = Tick()
        # torso-relative arm Jacobians: base axes, arm columns (the other arm's columns are exactly zero)
        Jbd = np.concatenate((J1, J2))
        if self._order is not None:
            Jbd = Jbd[:, self._order]
        H1 = pin.updateFramePlacement(model, data, self.fid_1).homogeneous.tolist()
        H2 = pin.updateFramePlacement(model, data, self.fid_2).homogeneous.tolist()
        (r00, r01, r02, x1), (r10, r11, r12, y1), (r20, r21, r22, z1), _ = H1
        (s00, s01, s02, x2), (s10, s11, s12, y2), (s20, s21, s22, z2), _ = H2
        bx, by, bz = self._p_bt
        R_tb = self._R_tb
        if R_tb is None:
            R1 = [[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]]
            R2 = [[s00, s01, s02], [s10, s11, s12], [s20, s21, s22]]
            t1 = (x1 - bx, y1 - by, z1 - bz)
            t2 = (x2 - bx, y2 - by, z2 - bz)
        else:
            Jbd = (R_tb @ Jbd.reshape(4, 3, 14)).reshape(12, 14)
            Rtb = R_tb.tolist()
            R1 = matmul3(Rtb, [[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]])
            R2 = matmul3(Rtb, [[s00, s01, s02], [s10, s11, s12], [s20, s21, s22]])
            t1 = matvec3(Rtb, (x1 - bx, y1 - by, z1 - bz))
            t2 = matvec3(Rtb, (x2 - bx, y2 - by, z2 - bz))
            (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R1
        t.Jbd = Jbd
        t.R1, t.R2, t.t1, t.t2 = R1, R2, t1, t2
        # virtual end-effector: midpoint, half-way rotation Q_tv = Q1 ⊗ √(Q1⁻¹ ⊗ Q2)
        Q1 = quat_fast(R1)
        Q12, Q_tv = half_way_quat(Q1, quat_fast(R2))
        t.Q_te1, t.Q12, t.Q_tv = Q1, Q12, Q_tv
        Rv = matrix_rows_from_quat(Q_tv)
        t.Rv = Rv
        dx, dy, dz = t2[0] - t1[0], t2[1] - t1[1], t2[2] - t1[2]
        tv = (0.5 * (t1[0] + t2[0]), 0.5 * (t1[1] + t2[1]), 0.5 * (t1[2] + t2[2]))
        t.tv = tv
        t.p12_list = [r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz, r02 * dx + r12 * dy + r22 * dz]
        # re-anchored χ (Z-Y-X wrist) and the wrist's angular Jacobian columns e_z, R_z e_y, R_z R_y e_x
        b = math.asin(max(-1.0, min(1.0, -Rv[2][0])))
        a = math.atan2(Rv[1][0], Rv[0][0])
        c = math.atan2(Rv[2][1], Rv[2][2])
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        t.chi_list = [tv[0], tv[1], tv[2], a, b, c]
        t.J_ang = [[0.0, -sa, ca * cb], [0.0, ca, sa * cb], [1.0, 0.0, -sb]]
        t.det_tv2 = cb * cb  # det(J_tv)² = cos² b
        # the base pose (x, y, yaw) and the world poses of torso and v
        x, y, yaw = q[:3].tolist()
        cy, sy = math.cos(yaw), math.sin(yaw)
        t.base = (x, y, cy, sy)
        (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = self._R_bt
        R_wt = [
            [cy * b00 - sy * b10, cy * b01 - sy * b11, cy * b02 - sy * b12],
            [sy * b00 + cy * b10, sy * b01 + cy * b11, sy * b02 + cy * b12],
            [b20, b21, b22],
        ]
        t.R_wt_rows = R_wt
        t.R_bt_rows = self._R_bt
        p_wt = (x + cy * bx - sy * by, y + sy * bx + cy * by, bz)
        t.p_wt_t = p_wt
        u0, u1, u2 = tv
        t.p_wv_t = (
            p_wt[0] + R_wt[0][0] * u0 + R_wt[0][1] * u1 + R_wt[0][2] * u2,
            p_wt[1] + R_wt[1][0] * u0 + R_wt[1][1] * u1 + R_wt[1][2] * u2,
            p_wt[2] + b20 * u0 + b21 * u1 + b22 * u2,
        )
        # manipulability of both arms: one Cholesky of blockdiag(J_1J_1ᵀ, J_2J_2ᵀ) and one solve for (JJᵀ)⁻¹J
        L, info = _dpotrf(Jbd @ Jbd.T, 1, 1)  # (lower, clean): positional, keyword parsing costs ~1 µs
        B = None
        if info == 0:
            B, info = _dpotrs(L, Jbd, 1)  # lower
        if info == 0:
            dg = L.diagonal().tolist()
            d1 = dg[0] * dg[1] * dg[2] * dg[3] * dg[4] * dg[5]
            d2 = dg[6] * dg[7] * dg[8] * dg[9] * dg[10] * dg[11]
            t.det_list = (d1 * d1, d2 * d2)
            # Z = [J_arms; B]: each arm's block rows folded onto one another (the other arm's entries are exact 0)
            Z = _FOLD @ np.concatenate((Jbd, B))
        else:  # a singular arm (J Jᵀ not positive definite): that arm's measure is 0 and its gradient term dropped
            Jc = Jbd[:6] + Jbd[6:]
            L1, B1 = _cholesky_solve(Jc[:, :7])
            L2, B2 = _cholesky_solve(Jc[:, 7:])
            L = np.zeros((12, 12))
            L[:6, :6], L[6:, 6:] = L1, L2
            t.det_list = tuple(float(np.prod(Lk.diagonal())) ** 2 for Lk in (L1, L2))
            Z = np.concatenate((Jc, np.concatenate((B1, B2), axis=1)))
        t._L12 = L
        t.Z = Z
        t.J_arms = Z[:6]
        t.B = Z[6:]
        return t

    @staticmethod
    def trace_contractions(t: Tick) -> np.ndarray:
        """``g[i, j] = Σ B_i ∘ ∂J_i/∂q_j`` for both arms (2×7); see :func:`trace_contraction`."""
        return trace_contraction(t.Z).reshape(2, 7)

    @staticmethod
    def dual_arm(t: Tick) -> float:
        """:func:`dual_arm_manipulability` from the Cholesky factors already computed:
        ``det(A_2)^½ Π_k min(√λ_k, 1)`` with ``λ`` the eigenvalues of ``L_2⁻¹ A_1 L_2⁻ᵀ = (L_2⁻¹L_1)(L_2⁻¹L_1)ᵀ``."""
        d1, d2 = t.det_list
        if d1 == 0.0 or d2 == 0.0:
            return 0.0
        L = t._L12
        Li, _ = _dtrtri(L[6:, 6:], 1)  # lower
        X = Li @ L[:6, :6]
        lam, _, _ = _dsyev(X @ X.T, 0)  # eigenvalues only
        m = math.sqrt(d2)
        for x in lam.tolist():
            m *= math.sqrt(min(max(x, 0.0), 1.0))
        return m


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
