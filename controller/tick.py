"""The fast per-tick evaluator shared by both controllers: one Pinocchio pass plus closed forms, few numpy calls.

At these sizes (6×7 Jacobians, 3×3 rotations) numpy's per-call overhead, not arithmetic, dominates a control tick.
:class:`TickKinematics` therefore computes, for one measured ``q``, everything both controllers need — tool poses and
torso-relative Jacobians, the virtual end-effector, the re-anchored ``χ``, ``J_tv``, ``C``, and the Cholesky factors
behind every manipulability measure — with scalar Python for quaternions and batched numpy for the rest.

It is equal (tested in ``tests/test_vkc_controller.py``) to the readable reference path:
:meth:`RobotKinematics.compute` + :func:`~controller.vkc.virtual_end_effector` +
:meth:`~controller.vkc.VirtualKinematicChain.compute` (the Pinocchio model of the extended chain) + the functions of
:mod:`controller.manipulability` and :mod:`controller.rotations`.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dpotrf as _dpotrf
from scipy.linalg.lapack import dpotrs as _dpotrs
from scipy.linalg.lapack import dsyev as _dsyev
from scipy.linalg.lapack import dtrtri as _dtrtri

from controller.kinematics import LEFT_TOOL_FRAME, NQ, RIGHT_TOOL_FRAME, TORSO_FRAME, RobotKinematics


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


_I120 = np.array([1, 2, 0])
_I201 = np.array([2, 0, 1])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column-wise cross product of two 3×n arrays with four fancy indexings (fewer numpy calls than ``cross``)."""
    return a[_I120] * b[_I201] - a[_I201] * b[_I120]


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


def qerror_fast(Q, Qd):
    """(Δε of (5), M of (6), N) in Python floats; same as :func:`quaternion_error`/:func:`quaternion_error_jacobian`."""
    if Q[0] * Qd[0] + Q[1] * Qd[1] + Q[2] * Qd[2] + Q[3] * Qd[3] < 0:
        Qd = (-Qd[0], -Qd[1], -Qd[2], -Qd[3])
    e, x, y, z = Q
    ed, xd, yd, zd = Qd
    err = (
        e * xd - ed * x - (y * zd - z * yd),
        e * yd - ed * y - (z * xd - x * zd),
        e * zd - ed * z - (x * yd - y * xd),
    )
    # (η*I − S(ε*)) (ηI − S(ε)) = G_d G,  G = [[η, z, −y], [−z, η, x], [y, −x, η]]
    G = ((e, z, -y), (-z, e, x), (y, -x, e))
    Gd = ((ed, zd, -yd), (-zd, ed, xd), (yd, -xd, ed))
    eps, epsd = (x, y, z), (xd, yd, zd)
    M = np.array(
        [
            [-0.5 * (epsd[i] * eps[j] + Gd[i][0] * G[0][j] + Gd[i][1] * G[1][j] + Gd[i][2] * G[2][j]) for j in range(3)]
            for i in range(3)
        ]
    )
    return np.array(err), M, Qd


def qerror_feedforward_fast(Q, Qd) -> np.ndarray:
    """``N = ½(ε *εᵀ + (ηI − S(ε))(*ηI − S(*ε)))`` of :func:`~controller.rotations.quaternion_error_jacobian`."""
    return np.array(_feedforward_rows(Q, Qd))


def _feedforward_rows(Q, Qd) -> list[list[float]]:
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
        return np.zeros((6, 6)), np.zeros_like(J)
    B, info = _dpotrs(L, J, lower=1)
    if info != 0 or not math.isfinite(B.sum()):
        return np.zeros((6, 6)), np.zeros_like(J)
    return L, B


class Tick:
    """Everything one controller tick needs, from one Pinocchio pass and closed forms, with few numpy calls.

    Attributes are named by frame (``R_te1``, ``p_wv``, ``J_tv_ang``, ``C`` ...; see :meth:`TickKinematics.compute`).

    Equal (tested) to :meth:`RobotKinematics.compute` + :func:`virtual_end_effector` +
    :meth:`VirtualKinematicChain.compute` + the manipulability functions; those are the readable reference, this is
    the fast path (numpy call overhead, not arithmetic, dominates at these sizes).
    """


class TickKinematics:
    """The fast per-tick evaluator shared by both controllers (see :class:`Tick`)."""

    def __init__(self, kin: RobotKinematics, T_bt: np.ndarray):
        self.kin = kin
        self.model, self.data = kin.model, kin.model.createData()
        self.fid_t = kin._fid[TORSO_FRAME]
        self.fid_1 = kin._fid[LEFT_TOOL_FRAME]
        self.fid_2 = kin._fid[RIGHT_TOOL_FRAME]
        if not np.array_equal(kin.idx_v, np.arange(NQ)) or not np.array_equal(kin.idx_q, np.arange(NQ)):
            self._order = kin.idx_v
        else:
            self._order = None
        self.T_bt = T_bt
        self._C = np.zeros((6, 9))
        self._C[0, 0] = self._C[1, 1] = self._C[5, 2] = 1.0

    def compute(self, q: np.ndarray, need_world: bool = False) -> Tick:
        model, data = self.model, self.data
        q_pin = self.kin._to_pin(q) if self._order is not None else q
        pin.computeJointJacobians(model, data, q_pin)
        pin.updateFramePlacements(model, data)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J1 = pin.getFrameJacobian(model, data, self.fid_1, lwa)
        J2 = pin.getFrameJacobian(model, data, self.fid_2, lwa)
        if self._order is not None:
            J1, J2 = J1[:, self._order], J2[:, self._order]
        oMt, oM1, oM2 = data.oMf[self.fid_t], data.oMf[self.fid_1], data.oMf[self.fid_2]
        t = Tick()
        R_wt = oMt.rotation
        p_wt = oMt.translation
        R_tw = R_wt.T
        t.R_wt, t.p_wt = R_wt, p_wt
        # arm Jacobians re-expressed in the torso: one batched matmul over the (v; ω) halves of [J_1 | J_2]
        Jt = (R_tw @ np.concatenate((J1[:, 3:10], J2[:, 10:17]), axis=1).reshape(2, 3, 14)).reshape(6, 14)
        t.J_arms = Jt
        t.J_te1 = Jt[:, :7]
        t.J_te2 = Jt[:, 7:]
        if need_world:
            t.J_we1, t.J_we2 = J1, J2
            t.p_we1, t.p_we2 = oM1.translation, oM2.translation
        # tool poses in the torso: rows of P are t_te1, t_te2 ((R_tw x)ᵀ = xᵀ R_wt)
        Rt = R_tw @ np.concatenate((oM1.rotation, oM2.rotation), axis=1)
        P = (np.array((oM1.translation, oM2.translation)) - p_wt) @ R_wt
        R1, R2 = Rt[:, :3], Rt[:, 3:]
        p1, p2 = P[0], P[1]
        t.R_te1, t.R_te2, t.p_te1, t.p_te2 = R1, R2, p1, p2
        yaw = float(q[2])
        cy, sy = math.cos(yaw), math.sin(yaw)
        t.R_wb = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        # virtual end-effector: midpoint, half-way rotation Q_tv = Q1 ⊗ √(Q1⁻¹ ⊗ Q2)
        r = Rt.tolist()
        Q1 = quat_fast([row[:3] for row in r])
        Q2 = quat_fast([row[3:] for row in r])
        Q12, Q_tv = half_way_quat(Q1, Q2)
        t.Q_te1, t.Q12, t.Q_tv = Q1, Q12, Q_tv
        Rv = matrix_rows_from_quat(Q_tv)
        # positions in Python floats: t_tv = (t_1 + t_2)/2, p_12 = R_1ᵀ(t_2 − t_1)
        (x1, y1, z1), (x2, y2, z2) = P.tolist()
        dx, dy, dz = x2 - x1, y2 - y1, z2 - z1
        p_tv = (0.5 * (x1 + x2), 0.5 * (y1 + y2), 0.5 * (z1 + z2))
        p12 = [r[0][k] * dx + r[1][k] * dy + r[2][k] * dz for k in range(3)]
        # re-anchored χ (Z-Y-X wrist) and the wrist's angular Jacobian columns e_z, R_z e_y, R_z R_y e_x
        b = math.asin(max(-1.0, min(1.0, -Rv[2][0])))
        a = math.atan2(Rv[1][0], Rv[0][0])
        c = math.atan2(Rv[2][1], Rv[2][2])
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        # one array for R_tv, J_tv_ang, p_tv, p_12, χ (views into it)
        buf = np.array([*Rv, [0.0, -sa, ca * cb], [0.0, ca, sa * cb], [1.0, 0.0, -sb], list(p_tv), p12, [a, b, c]])
        t.R_tv, t.J_tv_ang = buf[0:3], buf[3:6]
        t.p_tv, t.p12 = buf[6], buf[7]
        t.chi = buf[6:9].ravel()[[0, 1, 2, 6, 7, 8]]
        t.det_tv2 = cb * cb  # det(J_tv)² = cos² b
        # world pose of v and the base-VKC Jacobian C (world-aligned):
        # C = [e_x, e_y, e_z × (t_wv − t_wb) | R_wt | 0 ; 0, 0, e_z | 0 | R_wt J_ang]
        RwJ = R_wt @ np.concatenate((t.R_tv, t.J_tv_ang, buf[6:7].T), axis=1)  # [R_wv | R_wt J_ang | R_wt t_tv]
        t.R_wv = RwJ[:, 0:3]
        p_wv = p_wt + RwJ[:, 6]
        t.p_wv = p_wv
        C = self._C.copy()
        C[0, 2] = q[1] - p_wv[1]
        C[1, 2] = p_wv[0] - q[0]
        C[:3, 3:6] = R_wt
        C[3:, 6:9] = RwJ[:, 3:6]
        t.C = C
        # manipulability ingredients of both arms: Cholesky of J Jᵀ, (J Jᵀ)⁻¹ J, det(J Jᵀ)
        # (at an exactly singular arm J Jᵀ is not positive definite: det = 0 and that arm's gradient term is dropped)
        J1t, J2t = t.J_te1, t.J_te2
        L1, B1 = _cholesky_solve(J1t)
        L2, B2 = _cholesky_solve(J2t)
        t.L = (L1, L2)
        t.B = np.concatenate((B1, B2), axis=1)
        d1 = 1.0
        d2 = 1.0
        for x in L1.diagonal().tolist():
            d1 *= x
        for x in L2.diagonal().tolist():
            d2 *= x
        t.det = np.array((d1 * d1, d2 * d2))
        return t

    @staticmethod
    def trace_contractions(t: Tick) -> np.ndarray:
        """``g[i, j] = Σ B_i ∘ ∂J_i/∂q_j`` for both arms (2×7); see ``manipulability._trace_contraction``."""
        J, B = t.J_arms, t.B  # 6×14: left | right
        v, w, bv, bw = J[:3], J[3:], B[:3], B[3:]
        # a_k = v_k × b_k + ω_k × β_k, c_k = b_k × ω_k, in one batched cross product
        X = cross3(np.concatenate((v, w, bv), axis=1), np.concatenate((bv, bw, w), axis=1))
        a = (X[:, 0:14] + X[:, 14:28]).reshape(3, 2, 7)
        c = X[:, 28:42].reshape(3, 2, 7)
        after = np.zeros((3, 2, 7))
        after[:, :, :-1] = np.cumsum(a[:, :, :0:-1], axis=2)[:, :, ::-1]
        prod = w.reshape(3, 2, 7) * after
        prod += v.reshape(3, 2, 7) * np.cumsum(c, axis=2)
        return prod.sum(axis=0)

    @staticmethod
    def dual_arm(t: Tick) -> float:
        """:func:`dual_arm_manipulability` from the Cholesky factors already computed."""
        L1, L2 = t.L
        if t.det[0] == 0.0 or t.det[1] == 0.0:
            return 0.0
        Li, _ = _dtrtri(L2, lower=1)
        X = Li @ L1
        lam, _, _ = _dsyev(X @ X.T, compute_v=0)
        return float(np.sqrt(t.det[1]) * np.sqrt(np.minimum(np.maximum(lam, 0.0), 1.0)).prod())
