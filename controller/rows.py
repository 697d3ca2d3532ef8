"""The task rows of QP 1 (or of the master-slave QP) and the relative-pose rows (9-10) of QP 2.

:func:`task_rows` is the generic form over any velocity vector (the master-slave controller);
:func:`vkc_task_rows` and :func:`relative_rows` are the VKC controller's fast paths from a
:class:`~controller.tick.Tick` (equal to the generic forms, tested in ``tests/test_rows.py``).
"""

from __future__ import annotations

import math

import numpy as np

from controller.config import ControllerConfig
from controller.errors import TaskError
from controller.rotations import matmul3, matvec3, qerror_fast, qerror_feedforward_times, qerror_rows, quat_fast
from controller.tasks import TASK_TYPES, AdmittanceTask, PoseTask, VelocityTask
from controller.tick import Tick


def task_rows(task, config: ControllerConfig, J_v, J_omega_tv, p_wv, R_wv, Q_tv, R_wb):
    """The six task rows of QP 1 (or of the master-slave QP) over some velocity vector ``u``.

    Args:
        J_v: 6×n world-aligned twist Jacobian of ``v``'s origin, ``[ṫ_wv^w; ω_wv^w] = J_v u``.
        J_omega_tv: 3×n Jacobian of ``ω_tv^t`` (angular velocity of v relative to the torso, torso frame).
        p_wv, R_wv: measured pose of v in the world; Q_tv: its orientation in the torso as a (w-first) quaternion;
        R_wb: base orientation in the world.

    Returns ``(A 6×n, b 6, translation error, orientation error)``:
        PoseTask: (7) ``ᵗJ_v u = −k Δt_wv (+ *ṫ_wv)`` and (6) ``M J_ω u = −k Δε (− N *ω_tv)`` with Δε the vector
        part of ``Q_tv⁻¹ ⊗ *Q_tv`` (5) and ``M, N`` its propagation matrices
        (:func:`~controller.rotations.quaternion_error_jacobian`), so that ``Δε̇ = −k Δε`` in closed loop;
        VelocityTask: ``blockdiag(R_wbᵀ) J_v u = *V_bv`` (the world twist of v in base axes);
        AdmittanceTask (19): ``J_v u = blockdiag(R_wv) D⁻¹ h^v`` — in the origin-velocity convention ``Ad_g_bv``
        reduces to a rotation, since ``D⁻¹ h^v`` is already the twist of v's own origin.
    """
    n = J_v.shape[1]
    A = np.empty((6, n))
    if isinstance(task, PoseTask):
        A[:3] = J_v[:3]
        Q_des = quat_fast(task.R_tv.tolist())
        err_o, M, Q_des = qerror_fast(Q_tv, Q_des)
        A[3:] = M @ J_omega_tv
        err_t = p_wv - task.p_wv
        b = np.empty(6)
        b[:3] = -config.gain_translation * err_t
        b[3:] = -config.gain_orientation * err_o
        if config.feedforward:
            b[:3] += task.v_wv
            b[3:] -= qerror_feedforward_times(Q_tv, Q_des, task.omega_tv.tolist())
        return A, b, err_t, err_o
    if isinstance(task, VelocityTask):
        R_bw = R_wb.T
        A[:3] = R_bw @ J_v[:3]
        A[3:] = R_bw @ J_v[3:]
        return A, task.V_bv, _ZEROS, _ZEROS
    if isinstance(task, AdmittanceTask):
        V_v = task.h_v / np.asarray(config.admittance_damping)
        b = np.empty(6)
        b[:3] = R_wv @ V_v[:3]
        b[3:] = R_wv @ V_v[3:]
        return J_v, b, _ZEROS, _ZEROS
    raise TaskError(
        f"unknown task type {type(task).__name__!r}; valid task types: {', '.join(t.__name__ for t in TASK_TYPES)}"
    )


_ZEROS = (0.0, 0.0, 0.0)  # the error of a task that has none


def vkc_task_rows(task, config: ControllerConfig, t: Tick):
    """The six task rows of QP 1 over ``[q̇_b, χ̇]`` as Python row lists, from a :class:`~controller.tick.Tick`:
    the VKC controller's fast path of :func:`task_rows` with ``J_v = C`` and ``J_ω = [0 | 0 | J_ang]`` (equal to it,
    tested). Returns ``(A 6×9, b 6, translation error, orientation error)``.

    With ``R_wt = R_wb R_bt`` the velocity task's ``blockdiag(R_bw) C`` has the closed form
    ``[R_bw e_x, R_bw e_y, R_bw (e_z × (t_wv − t_wb)) | R_bt | 0 ; 0, 0, e_z | 0 | R_bt J_ang]``.
    """
    if isinstance(task, PoseTask):
        A = t.C_rows()
        Q_des = quat_fast(task.R_tv.tolist())
        err_o, M, Q_des = qerror_rows(t.Q_tv, Q_des)
        MJ = matmul3(M, t.J_ang)
        A[3] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *MJ[0]]
        A[4] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *MJ[1]]
        A[5] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *MJ[2]]
        px, py, pz = t.p_wv_t
        dx, dy, dz = task.p_wv.tolist()
        err_t = (px - dx, py - dy, pz - dz)
        kt, ko = config.gain_translation, config.gain_orientation
        b = [-kt * err_t[0], -kt * err_t[1], -kt * err_t[2], -ko * err_o[0], -ko * err_o[1], -ko * err_o[2]]
        if config.feedforward:
            v = task.v_wv.tolist()
            n = qerror_feedforward_times(t.Q_tv, Q_des, task.omega_tv.tolist())
            b = [b[0] + v[0], b[1] + v[1], b[2] + v[2], b[3] - n[0], b[4] - n[1], b[5] - n[2]]
        return A, b, err_t, err_o
    if isinstance(task, VelocityTask):
        x, y, c, s = t.base
        px, py, _ = t.p_wv_t
        c02, c12 = y - py, px - x
        R_bt = t.R_bt_rows
        RJ = matmul3(R_bt, t.J_ang)
        A = [
            [c, s, c * c02 + s * c12, *R_bt[0], 0.0, 0.0, 0.0],
            [-s, c, c * c12 - s * c02, *R_bt[1], 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, *R_bt[2], 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *RJ[0]],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *RJ[1]],
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, *RJ[2]],
        ]
        return A, task.V_bv.tolist(), _ZEROS, _ZEROS
    if isinstance(task, AdmittanceTask):
        h = task.h_v.tolist()
        D = config.admittance_damping
        V = [h[i] / D[i] for i in range(6)]
        R_wv = matmul3(t.R_wt_rows, t.Rv)
        b = [*matvec3(R_wv, V[:3]), *matvec3(R_wv, V[3:])]
        return t.C_rows(), b, _ZEROS, _ZEROS
    raise TaskError(
        f"unknown task type {type(task).__name__!r}; valid task types: {', '.join(t.__name__ for t in TASK_TYPES)}"
    )


def relative_rows(t: Tick, p_des, Q_des, gain_translation: float, gain_orientation: float):
    """The relative-pose rows (9-10) over ``[q̇_1; q̇_2]`` from a :class:`~controller.tick.Tick` (fast path of
    :func:`~controller.vkc.relative_pose_rows`, equal to it): ``(A 6×14, b 6, Δp_12, Δε_12)``.

    ``A = G · blockdiag(J_te1, J_te2)`` with ``G = [[−R_1ᵀ, S(p_12) R_1ᵀ, R_1ᵀ, 0], [0, −M R_1ᵀ, 0, M R_1ᵀ]]``
    (6×12, from ``ṗ_12 = R_1ᵀ(v_2 − v_1) + S(p_12) R_1ᵀ ω_1`` and ``Δε̇ = M R_1ᵀ(ω_2 − ω_1)``).
    """
    err_o, M, _ = qerror_rows(t.Q12, Q_des)
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = t.R1
    rt = ((a0, b0, c0), (a1, b1, c1), (a2, b2, c2))  # R_1ᵀ
    x, y, z = t.p12_list
    SR = matmul3(((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0)), rt)
    MR = matmul3(M, rt)
    G = [[-r[0], -r[1], -r[2], *sr, *r, 0.0, 0.0, 0.0] for r, sr in zip(rt, SR, strict=True)]
    G += [[0.0, 0.0, 0.0, -m[0], -m[1], -m[2], 0.0, 0.0, 0.0, *m] for m in MR]
    A = np.array(G) @ t.Jbd
    d0, d1, d2 = p_des
    err_p = (x - d0, y - d1, z - d2)
    kt, ko = gain_translation, gain_orientation
    b = [-kt * err_p[0], -kt * err_p[1], -kt * err_p[2], -ko * err_o[0], -ko * err_o[1], -ko * err_o[2]]
    return A, b, err_p, err_o


def clip_twist(b, limit) -> tuple:
    """``(b, clipped)``: the 6 right-hand sides ``b = [linear; angular]`` of task or relative-pose rows, each half
    scaled down (direction kept) to the norm ``limit = (linear, angular)``
    (``ControllerConfig.reference_twist_limit``); ``b`` itself when both halves are within it."""
    b0, b1, b2, b3, b4, b5 = (float(v) for v in b)
    lin, ang = limit
    n_lin = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    n_ang = math.sqrt(b3 * b3 + b4 * b4 + b5 * b5)
    if n_lin <= lin and n_ang <= ang:
        return b, False
    s = lin / n_lin if n_lin > lin else 1.0
    r = ang / n_ang if n_ang > ang else 1.0
    return [b0 * s, b1 * s, b2 * s, b3 * r, b4 * r, b5 * r], True
