"""The virtual kinematic chain (VKC): the virtual end-effector ``v``, the 6-DoF chain torso → v, the extended chain
base + VKC with its base-VKC Jacobian ``C``, and the constraint rows (6)-(10) of the two QPs as pure functions.

Velocity convention (as everywhere in :mod:`controller`): a twist ``[v; ω]`` is the linear velocity of the frame
*origin* plus the angular velocity, both expressed in a named frame.

The VKC (Sec. 4 of the paper) is a small Pinocchio model built here in code:

    base_x (prismatic, world x) → base_y (prismatic, world y) → base_yaw (revolute, z)
    → fixed ``T_bt`` (base footprint → torso lift link, read from the robot model)
    → vkc_x, vkc_y, vkc_z (prismatic along the torso axes) → vkc_rz, vkc_ry, vkc_rx (revolute, a spherical wrist at v)
    → frame ``v``.

Axis order of the wrist: ``R_tv = R_z(a) R_y(b) R_x(c)``. The revolute axes line up (``J_tv`` singular) only at
``b = ±π/2``, i.e. when v's x axis points straight up or down in the torso frame. The nominal table-carrying pose has
v's x axis pointing forward like the grippers (``R_tv ≈ I``, ``b ≈ 0``), the farthest point from that singularity;
``|det J_tv| = cos b``. VKC coordinates: ``χ = (x, y, z, a, b, c)`` [m, m, m, rad, rad, rad].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from controller.errors import ModelError
from controller.rotations import (
    euler_zyx_from_matrix,
    exp_map,
    log_map,
    matrix_from_euler_zyx,
    quat_from_matrix,
    quaternion_error,
    quaternion_error_jacobian,
    skew,
)

VKC_JOINT_NAMES = ("vkc_x", "vkc_y", "vkc_z", "vkc_rz", "vkc_ry", "vkc_rx")
EXTENDED_JOINT_NAMES = ("base_x", "base_y", "base_yaw", *VKC_JOINT_NAMES)
VKC_FRAME = "v"


def virtual_end_effector(T_te1: np.ndarray, T_te2: np.ndarray) -> np.ndarray:
    """Pose of ``v`` in the torso: ``t_tv = (t_te1 + t_te2)/2``, ``R_tv = R_te1 R(k, θ/2)`` with ``(k, θ)`` the
    axis-angle of ``R_te1ᵀ R_te2`` (the half-way rotation, slerp at 0.5). Works in any common reference frame."""
    R1, R2 = T_te1[:3, :3], T_te2[:3, :3]
    T = np.eye(4)
    T[:3, :3] = R1 @ exp_map(0.5 * log_map(R1.T @ R2))
    T[:3, 3] = 0.5 * (T_te1[:3, 3] + T_te2[:3, 3])
    return T


def chi_from_pose(T_tv: np.ndarray) -> np.ndarray:
    """Re-anchoring in closed form: ``χ = (t_tv, Z-Y-X Euler angles of R_tv)``."""
    return np.concatenate((T_tv[:3, 3], euler_zyx_from_matrix(T_tv[:3, :3])))


def pose_from_chi(chi) -> np.ndarray:
    """Forward kinematics of the VKC alone: ``T_tv(χ)``."""
    T = np.eye(4)
    T[:3, :3] = matrix_from_euler_zyx(chi[3:])
    T[:3, 3] = chi[:3]
    return T


def relative_position_9(R_1, p_1, p_2) -> list[float]:
    """The relative position of (9), ``p_12 = R_1ᵀ(p_2 − p_1)`` (e2 seen from e1; the paper's printed sign is
    reversed), in Python floats from ``R_1`` as three rows and the two origins (any common frame). The one
    implementation: :func:`relative_pose`, the per-tick path (:meth:`~controller.tick.TickKinematics.compute`) and the
    environments' relative-pose error call it (the relative rotation's quaternion is
    :func:`~controller.rotations.half_way_quat`'s ``Q_12``)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R_1
    dx, dy, dz = p_2[0] - p_1[0], p_2[1] - p_1[1], p_2[2] - p_1[2]
    return [r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz, r02 * dx + r12 * dy + r22 * dz]


def relative_pose(T_te1: np.ndarray, T_te2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``p_e1e2 = R_te1ᵀ(t_te2 − t_te1)`` (:func:`relative_position_9`) and ``R_e1e2 = R_te1ᵀ R_te2``."""
    R1 = T_te1[:3, :3]
    p12 = relative_position_9(R1.tolist(), T_te1[:3, 3].tolist(), T_te2[:3, 3].tolist())
    return np.array(p12), R1.T @ T_te2[:3, :3]


@dataclass(frozen=True)
class VKCState:
    """The VKC at one tick.

    Attributes:
        chi: VKC coordinates (6,) re-anchored to the measured tool frames.
        T_tv: pose of ``v`` in the torso (4×4); T_wv: in the world (4×4).
        J_tv: 6×6 VKC Jacobian, torso frame, origin velocity of v: ``V_tv^t = J_tv χ̇``.
        C: 6×9 base-VKC Jacobian of the extended chain at ``v``, expressed in world-aligned axes (Pinocchio
            ``LOCAL_WORLD_ALIGNED``): ``[ṫ_wv^w; ω_wv^w] = C [q̇_b; χ̇]``.
    """

    chi: np.ndarray
    T_tv: np.ndarray
    T_wv: np.ndarray
    J_tv: np.ndarray
    C: np.ndarray


class VirtualKinematicChain:
    """The extended serial chain base (x, y, yaw) + fixed ``T_bt`` + VKC, as a Pinocchio model built in code."""

    def __init__(self, T_bt: np.ndarray):
        T_bt = np.asarray(T_bt, dtype=float)
        self.T_bt = T_bt.copy()
        model = pin.Model()
        parent = 0
        joints = (
            (pin.JointModelPX(), pin.SE3.Identity()),
            (pin.JointModelPY(), pin.SE3.Identity()),
            (pin.JointModelRZ(), pin.SE3.Identity()),
            (pin.JointModelPX(), pin.SE3(T_bt[:3, :3].copy(), T_bt[:3, 3].copy())),
            (pin.JointModelPY(), pin.SE3.Identity()),
            (pin.JointModelPZ(), pin.SE3.Identity()),
            (pin.JointModelRZ(), pin.SE3.Identity()),
            (pin.JointModelRY(), pin.SE3.Identity()),
            (pin.JointModelRX(), pin.SE3.Identity()),
        )
        for (jm, placement), name in zip(joints, EXTENDED_JOINT_NAMES, strict=True):
            parent = model.addJoint(parent, jm, placement, name)
            model.appendBodyToJoint(parent, pin.Inertia.Identity(), pin.SE3.Identity())
        self.frame_id = model.addFrame(pin.Frame(VKC_FRAME, parent, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
        self.model = model
        self.data = model.createData()
        self._q = np.zeros(9)

    @classmethod
    def from_kinematics(cls, kin) -> VirtualKinematicChain:
        """Read ``T_bt`` from the robot model (never re-typed) and check the base joints are world x/y slides + yaw."""
        s0 = kin.compute(kin.home)
        T_bt = np.linalg.inv(s0.T_wb) @ s0.T_wt
        base = np.array([0.3, -0.2, 0.7])
        s1 = kin.compute(kin.home_configuration(base))
        c, sn = np.cos(base[2]), np.sin(base[2])
        T_expected = np.array([[c, -sn, 0, base[0]], [sn, c, 0, base[1]], [0, 0, 1, 0], [0, 0, 0, 1.0]])
        if np.abs(s1.T_wb - T_expected).max() > 1e-9:
            raise ModelError("the robot's base joints are not world x/y slides followed by a yaw about z")
        return cls(T_bt)

    def compute(self, q_base: np.ndarray, T_tv: np.ndarray) -> VKCState:
        """Re-anchor ``χ`` to ``T_tv`` and evaluate FK, ``J_tv`` and ``C`` at base pose ``q_base`` (x, y, yaw)."""
        chi = chi_from_pose(T_tv)
        q = self._q
        q[:3] = q_base
        q[3:] = chi
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        C = pin.getFrameJacobian(model, data, self.frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        T_wv = data.oMf[self.frame_id].homogeneous
        R_tw = (self._R_wb(q_base) @ self.T_bt[:3, :3]).T
        J_tv = np.vstack((R_tw @ C[:3, 3:], R_tw @ C[3:, 3:]))
        return VKCState(chi=chi, T_tv=pose_from_chi(chi), T_wv=T_wv, J_tv=J_tv, C=C)

    @staticmethod
    def _R_wb(q_base) -> np.ndarray:
        c, s = np.cos(q_base[2]), np.sin(q_base[2])
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ---------------------------------------------------------------------------------------------- constraint rows
def world_translation_rows(C: np.ndarray, p_wv: np.ndarray, p_wv_des: np.ndarray, gain: float, v_ff=None):
    """Translation (7), world frame: ``ᵗC [q̇_b; χ̇] = −k (t_wv − *t_wv) (+ *ṫ_wv)``. Returns ``(A 3×9, b 3)``.

    ``C`` is world-aligned, so the world error needs no rotation (the paper's base-frame form has a typo)."""
    b = -gain * (p_wv - p_wv_des)
    if v_ff is not None:
        b = b + v_ff
    return C[:3], b


def orientation_rows(J_tv: np.ndarray, R_tv: np.ndarray, R_tv_des: np.ndarray, gain: float, omega_ff=None):
    """Orientation of ``v`` relative to the torso (6): ``M ω_tv^t = −k Δε (− N *ω)`` with ``ω_tv^t = ʷJ_tv χ̇``.

    Δε is the vector part of ``Q_tv⁻¹ ⊗ *Q_tv`` (5), ``M, N`` from :func:`quaternion_error_jacobian`.
    Returns ``(A 3×6 over χ̇, b 3, Δε)``."""
    Q, Q_des = quat_from_matrix(R_tv), quat_from_matrix(R_tv_des)
    err = quaternion_error(Q, Q_des)
    M, N = quaternion_error_jacobian(Q, Q_des)
    b = -gain * err
    if omega_ff is not None:
        b = b - N @ omega_ff
    return M @ J_tv[3:], b, err


def vkc_constraint_8(V_tv, p_tv, p_te1, p_te2) -> list[float]:
    """The right-hand sides of the VKC constraint (8), in the origin-velocity convention: each tool frame moves
    rigidly with ``v``, ``V_tei^t = [v_tv + ω_tv × (t_tei − t_tv); ω_tv]``, from v's twist ``V_tv = [v_tv; ω_tv]``
    (= ``J_tv χ̇``) and the origins of v and of both tools (all in the torso frame; 3- and 6-sequences of floats).
    Returns ``[V_te1; V_te2]`` (12 Python floats: QP 2's rows 0-11). The one implementation of (8): the Python
    backend's tick and :func:`vkc_constraint_targets` call it."""
    vx, vy, vz, wx, wy, wz = (float(x) for x in V_tv)
    cx, cy, cz = (float(x) for x in p_tv)
    rows = []
    for p in (p_te1, p_te2):
        rx, ry, rz = float(p[0]) - cx, float(p[1]) - cy, float(p[2]) - cz
        rows += (vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx, wx, wy, wz)
    return rows


def vkc_constraint_targets(V_tv: np.ndarray, T_tv: np.ndarray, T_te1: np.ndarray, T_te2: np.ndarray):
    """The VKC constraint (8) (:func:`vkc_constraint_8`) from poses: each tool frame moves rigidly with ``v``,
    ``V_tei^t = [v_tv + ω_tv × (t_tei − t_tv); ω_tv]``. Returns the two target twists (torso frame)."""
    rows = np.array(vkc_constraint_8(V_tv, T_tv[:3, 3], T_te1[:3, 3], T_te2[:3, 3]))
    return rows[:6], rows[6:]


def relative_pose_rows(J_te1, J_te2, T_te1, T_te2, p_e1e2_des, R_e1e2_des, gain_translation, gain_orientation):
    """Relative pose of the hands, (9-10) derived (the printed (10) is garbled, its sign of ``t_e1e2`` reversed)::

        p_12 = R_1ᵀ(p_2 − p_1):   d/dt p_12 = R_1ᵀ(v_2 − v_1) + S(p_12) R_1ᵀ ω_1,
        ω_12 = R_1ᵀ(ω_2 − ω_1)    (angular velocity of e2 relative to e1, in e1),
        Δε_12 = vec(Q_12⁻¹ ⊗ *Q_12),  d/dt Δε_12 = M ω_12.

    All quantities in the torso frame (the torso is common to both arms). Returns ``(A 6×2n over [q̇_1; q̇_2],
    b 6, translation error (3,), orientation error (3,))`` with rows ``[translation; orientation]`` and
    ``b = −k [Δp_12; Δε_12]``.
    """
    R1 = T_te1[:3, :3]
    p12, R12 = relative_pose(T_te1, T_te2)
    R1T = R1.T
    n = J_te1.shape[1]
    A = np.empty((6, 2 * n))
    A[:3, :n] = -R1T @ J_te1[:3] + skew(p12) @ (R1T @ J_te1[3:])
    A[:3, n:] = R1T @ J_te2[:3]
    Q, Q_des = quat_from_matrix(R12), quat_from_matrix(R_e1e2_des)
    err_o = quaternion_error(Q, Q_des)
    M, _ = quaternion_error_jacobian(Q, Q_des)
    MR = M @ R1T
    A[3:, :n] = -MR @ J_te1[3:]
    A[3:, n:] = MR @ J_te2[3:]
    err_p = p12 - p_e1e2_des
    b = np.concatenate((-gain_translation * err_p, -gain_orientation * err_o))
    return A, b, err_p, err_o
