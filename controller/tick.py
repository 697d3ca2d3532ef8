"""The fast per-tick evaluator shared by both controllers: one Pinocchio pass plus closed forms, few numpy calls.

At these sizes (6×7 Jacobians, 3×3 rotations) numpy's per-call overhead, not arithmetic, dominates a control tick.
:class:`TickKinematics` therefore computes, for one measured ``q``, everything both controllers need — tool poses and
torso-relative Jacobians, the virtual end-effector, the re-anchored ``χ``, ``J_tv``, ``C``, and the singular value
decompositions behind every manipulability measure — with the scalar quaternion functions of
:mod:`controller.rotations` and batched numpy for the rest.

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
from scipy.linalg.lapack import dgesvd as _dgesvd

from controller.errors import ModelError
from controller.kinematics import RobotKinematics
from controller.manipulability import dual_arm_manipulability, refer_to_point
from controller.rotations import (
    euler_zyx_from_rows,
    half_way_quat,
    matmul3,
    matrix_rows_from_quat,
    matvec3,
    quat_fast,
)
from controller.vkc import relative_position_9


# ------------------------------------------------------------------------------------ the trace contraction (14)
# Rows of Z = [v; ω; b; β] (12×2n: J_arms over B, both n-joint arms side by side). The five 3-row blocks taken at
# once are (v, ω, b) rotated (1,2,0), (b, β, ω) rotated (2,0,1), (v, ω, b) rotated (2,0,1), (b, β, ω) rotated
# (1,2,0) — so that x × y = x₁₂₀ ∘ y₂₀₁ − x₂₀₁ ∘ y₁₂₀ gives v×b, ω×β, b×ω in one go — and (ω, ω, v), the vectors
# they are dotted with.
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


@functools.cache
def _contraction_masks(n: int) -> np.ndarray:
    """``(U, U, L)`` (3×2n×2n): ``U[k, j] = 1`` for ``k > j``, ``L[k, j] = 1`` for ``k ≤ j``, within one arm."""
    k = np.arange(2 * n)
    same_arm = (k[:, None] // n) == (k[None, :] // n)
    U = (same_arm & (k[:, None] > k[None, :])).astype(float)
    L = (same_arm & (k[:, None] <= k[None, :])).astype(float)
    return np.stack((U, U, L))


def trace_contraction(Z: np.ndarray) -> np.ndarray:
    """``g_j = Σ_{a,k} B[a,k] ∂J[a,k]/∂q_j`` (2n,) for both n-joint revolute arms at once, ``Z = [J_arms; B]``
    (12×2n).

    The O(n) closed form of the per-arm contraction (its readable reference: ``tests/oracles.py``): with ``a_k = v_k ×
    b_k + ω_k × β_k`` and ``c_k = b_k × ω_k``, ``g_j = ω_j · Σ_{k>j} a_k + v_j · Σ_{k≤j} c_k`` (sums within one arm),
    the partial sums as one batched product with the triangular masks. ``∂γ_v/∂q = 2 γ_v g`` (14), ``∂γ/∂q = γ g`` (12).
    """
    m = Z.shape[1]
    P = Z.take(_CONTRACTION_ROWS, axis=0).reshape(5, 3, 3, m)
    X = P[0] * P[1] - P[2] * P[3]  # v×b, ω×β, b×ω (3 pairs × 3 × 2n)
    return (P[4] * np.matmul(X, _contraction_masks(m // 2))).sum(axis=(0, 1))


_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Tick:
    """Everything one controller tick needs at one ``q``, from one Pinocchio pass and closed forms.

    Arrays the QPs read every tick are built eagerly (names by frame, ``t`` torso, ``w`` world, ``b`` base):

    * ``Jbd`` (12×2n): ``blockdiag(J_te1, J_te2)``, the arm Jacobians relative to the torso in torso axes,
      rows ``[v_1; ω_1; v_2; ω_2]``; ``J_arms = [J_te1 | J_te2]`` (6×2n);
    * each arm's SVD ``J_i = U_i diag(σ_i) V_iᵀ`` (LAPACK ``dgesvd``): ``sv = (σ_1, σ_2)``, ``U = (U_1, U_2)``,
      ``gamma_list = (|γ_1|, |γ_2|)`` of (12) (``Π σ``) and ``det_list = (det J_1J_1ᵀ, det J_2J_2ᵀ) = |γ_i|²``;
    * ``G = [|γ_1|(J_1J_1ᵀ)⁻¹J_1 | |γ_2|(J_2J_2ᵀ)⁻¹J_2]`` (6×2n, ``U diag(p) Vᵀ`` with ``p_k = Π_{i≠k} σ_i`` as
      :func:`~controller.manipulability.scaled_pinv_transpose`, finite at a singular arm) and ``ZG = [J_arms; G]``
      (12×2n): the factor of every manipulability gradient (:meth:`TickKinematics.scaled_trace_contractions`);

    and the poses as Python floats (``R1``, ``R2`` torso-frame tool rotations as row lists, ``t1``, ``t2`` their
    origins, ``Q_te1``, ``Q12``, ``Q_tv`` quaternions, ``Rv`` = ``R_tv`` rows, ``tv`` = ``t_tv``, ``p12_list`` =
    ``R_te1ᵀ(t_te2 − t_te1)``, ``chi_list``, ``J_ang`` = the VKC wrist's angular Jacobian rows, ``det_tv2`` =
    ``det(J_tv)²``, ``R_wt_rows``, ``p_wt_t``, ``p_wv_t``, ``base`` = (x, y, cos yaw, sin yaw)). Everything else
    (``J_te1``, ``R_te1``, ``p_wv``, ``R_wv``, ``C``, ``B`` = ``(J_iJ_iᵀ)⁻¹J_i`` side by side, ``Z = [J_arms; B]`` ...)
    is a numpy array built on first access.
    """

    # ---- arrays built on access (tests, reporting, the master-slave controller, the optimisation)
    @functools.cached_property
    def J_te1(self) -> np.ndarray:
        return self.J_arms[:, : self.n]

    @functools.cached_property
    def J_te2(self) -> np.ndarray:
        return self.J_arms[:, self.n :]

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
    def B(self) -> np.ndarray:
        """``[(J_1J_1ᵀ)⁻¹J_1 | (J_2J_2ᵀ)⁻¹J_2] = G / |γ_i|`` (6×2n; zero for a singular arm)."""
        n = self.n
        B = np.zeros((6, 2 * n))
        for i, g in enumerate(self.gamma_list):
            if g > 0.0:
                B[:, n * i : n * i + n] = self.G[:, n * i : n * i + n] / g
        return B

    @functools.cached_property
    def Z(self) -> np.ndarray:
        """``[J_arms; B]`` (12×2n)."""
        return np.concatenate((self.J_arms, self.B))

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

    def dual_arm(self) -> float:
        """:meth:`TickKinematics.dual_arm` of this tick."""
        return TickKinematics.dual_arm(self)

    def world_jacobian(self, arm: int) -> np.ndarray:
        """World-aligned Jacobian (6×nq) of tool frame ``arm`` (1 or 2) over all joints, in controller order:
        base columns ``[e_x; 0], [e_y; 0], [e_z × (t_we − t_wb); e_z]``, arm columns ``blockdiag(R_wt) J_tei``."""
        x, y, _, _ = self.base
        n = self.n
        J = np.zeros((6, 3 + 2 * n))
        cols = slice(3, 3 + n) if arm == 1 else slice(3 + n, 3 + 2 * n)
        J_t = self.J_te1 if arm == 1 else self.J_te2
        J[:, cols] = (self.R_wt @ J_t.reshape(2, 3, n)).reshape(6, n)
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
        base_joints = [kin.model.getJointId(n) for n in kin.base_joint_names]
        self.model = pin.buildReducedModel(kin.model, base_joints, kin._to_pin(np.zeros(kin.nq)))
        self.data = self.model.createData()
        model = self.model
        arm_joints = [model.getJointId(n) for n in kin.joint_names[kin.arms]]
        self.n = n = kin.n_arm
        idx_q = np.array([model.joints[j].idx_q for j in arm_joints])
        idx_v = np.array([model.joints[j].idx_v for j in arm_joints])
        identity_order = model.nq == model.nv == 2 * n and np.array_equal(idx_q, np.arange(2 * n))
        identity_order = identity_order and np.array_equal(idx_v, np.arange(2 * n))
        self._arm_q = None if identity_order else idx_q
        self._order = None if identity_order else idx_v  # column i of a Jacobian = Pinocchio column idx_v[i]
        self._q = np.zeros(model.nq)
        self.fid_1 = model.getFrameId(kin.left_tool_frame)
        self.fid_2 = model.getFrameId(kin.right_tool_frame)
        T_bt = np.asarray(T_bt, dtype=float)
        self.T_bt = T_bt
        R_bt = T_bt[:3, :3]
        self._R_bt = R_bt.tolist()
        self._p_bt = T_bt[:3, 3].tolist()
        # torso axes ≠ base axes: rotate the base-frame results into the torso (identity for the PR2)
        self._R_tb = None if np.array_equal(R_bt, np.eye(3)) else R_bt.T.copy()
        pin.framesForwardKinematics(model, self.data, self._q)
        base = self.data.oMf[model.getFrameId(kin.base_frame)].homogeneous
        if np.abs(base - np.eye(4)).max() > 1e-12:
            raise ModelError("the base frame is not the world frame at zero base joints")

    def compute(self, q: np.ndarray) -> Tick:
        """Evaluate the :class:`Tick` at ``q`` (a checked (nq,) configuration)."""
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
        t.n = self.n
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
            Jbd = (R_tb @ Jbd.reshape(4, 3, 2 * self.n)).reshape(12, 2 * self.n)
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
        tv = (0.5 * (t1[0] + t2[0]), 0.5 * (t1[1] + t2[1]), 0.5 * (t1[2] + t2[2]))
        t.tv = tv
        t.p12_list = relative_position_9(R1, t1, t2)
        # re-anchored χ (Z-Y-X wrist) and the wrist's angular Jacobian columns e_z, R_z e_y, R_z R_y e_x
        a, b, c = euler_zyx_from_rows(Rv)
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
        # manipulability of both arms: an SVD of each arm Jacobian (issue 11: never det(JJᵀ))
        n = self.n
        J1, J2 = Jbd[:6, :n], Jbd[6:, n:]
        u1, s1, vt1, i1 = _dgesvd(J1, 1, 0)  # (compute_uv, full_matrices): positional, keywords cost ~1 µs
        u2, s2, vt2, i2 = _dgesvd(J2, 1, 0)
        if i1 != 0 or i2 != 0:
            raise ModelError(f"the SVD of an arm Jacobian did not converge (LAPACK info {i1}, {i2})")
        t.sv = (s1, s2)
        t.U = (u1, u2)
        p1, p2 = leave_one_out_list(s1.tolist()), leave_one_out_list(s2.tolist())
        g1, g2 = p1[0] * s1[0], p2[0] * s2[0]
        t.gamma_list = (float(g1), float(g2))  # |γ_1|, |γ_2| of (12)
        t.det_list = (float(g1 * g1), float(g2 * g2))  # det(J_i J_iᵀ)
        J_arms = np.concatenate((J1, J2), axis=1)
        t.J_arms = J_arms
        ZG = np.empty((12, 2 * n))
        ZG[:6] = J_arms
        np.matmul(u1 * p1, vt1, out=ZG[6:, :n])  # |γ_i| (J_iJ_iᵀ)⁻¹J_i = U diag(p) Vᵀ, finite at a singular arm
        np.matmul(u2 * p2, vt2, out=ZG[6:, n:])
        t.ZG = ZG
        t.G = ZG[6:]
        return t

    @staticmethod
    def trace_contractions(t: Tick) -> np.ndarray:
        """``g[i, j] = Σ B_i ∘ ∂J_i/∂q_j`` for both arms (2×n); see :func:`trace_contraction`."""
        return trace_contraction(t.Z).reshape(2, t.n)

    @staticmethod
    def scaled_trace_contractions(t: Tick) -> np.ndarray:
        """``|γ_i| g[i, j]`` (2×n) from ``ZG = [J_arms; G]``: ``∂γ_i/∂q = −|γ_i| g_i`` (12) and
        ``∂γ_vi/∂q = −2 |γ_i| / det(J_tv)² · |γ_i| g_i`` (14), finite at a singular arm."""
        return trace_contraction(t.ZG).reshape(2, t.n)

    @staticmethod
    def dual_arm(t: Tick) -> float:
        """:func:`~controller.manipulability.dual_arm_manipulability` with both arms' Jacobians referred to v's
        origin, in torso axes (the common point and frame)."""
        J1 = refer_to_point(t.J_te1, t.t1, t.tv)
        J2 = refer_to_point(t.J_te2, t.t2, t.tv)
        return dual_arm_manipulability(J1, J2)


def leave_one_out_list(s: list[float]) -> list[float]:
    """:func:`~controller.manipulability.leave_one_out_products` of six Python floats (prefix × suffix products,
    no division)."""
    a, b, c, d, e, f = s
    ab, de = a * b, d * e
    abc, def_ = ab * c, de * f
    return [b * c * def_, a * c * def_, ab * def_, abc * e * f, abc * d * f, abc * de]
