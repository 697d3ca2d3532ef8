"""The master-slave baseline (Table 3, Sec. 6.1): one QP, one arm chained to the base, the other closing the loop.

One QP over ``[q̇_b (3), q̇_1 (n), q̇_2 (n), ν_task (6), ν_rel (6)]`` (n joints per arm, 7 for the PR2):

* task rows (18) ``B_m [q̇_b; q̇_m] = V*``: the master arm ``m`` and the base realise the task twist at ``v`` (v is
  rigidly attached to the master's tool frame, so ``B_m`` is the master's world Jacobian moved to v's origin). For
  :class:`PoseTask`/:class:`AdmittanceTask` the rows and feedback twists are exactly those of the VKC controller
  (:func:`~controller.rows.task_rows`), so both controllers track the same references;
* relative-pose rows (9-10): the slave follows the master through the closed chain;
* bounds: the same base velocity limits (a differential base: and its wheels' speed limits), joint velocity limits
  and position-limit velocity bounds;
* objective ``q̇_bᵀQ_b q̇_b + q̇ᵀW q̇ + ν_taskᵀQ ν_task + ν_relᵀQ_r ν_rel + λ (∇γ_1·q̇_1 + ∇γ_2·q̇_2)``: Yoshikawa's
  (12) for both arms (negative γ, so this maximises the ellipsoids), same weights, gains and solver settings as the
  VKC controller (:class:`~controller.config.ControllerConfig`).

Failure and recovery are the VKC controller's (:mod:`controller.vkc_controller`): clipped references, the recovery
ladder of :mod:`controller.qp` on the one QP (its twelve slacks relaxed), the fallback only if all attempts fail.
Same interface as :class:`~controller.vkc_controller.VKCController`; ``cmd.vkc_velocity`` is zero, ``cmd.qp1_status``
is the status of the one QP and ``cmd.qp2_status`` is ``"not used"``. The VKC-oriented manipulabilities in the
command are evaluated with the VKC re-anchored at the measured hands, for comparison.
"""

from __future__ import annotations

import math

import numpy as np

from controller import native, qp_layout
from controller.backend import PythonBackend
from controller.config import ControllerConfig
from controller.controller_base import QP1_FAILED, QP1_RECOVERED, REL_CLIPPED, TASK_CLIPPED, ControllerBase, Solved
from controller.errors import InputError
from controller.kinematics import RobotKinematics
from controller.manipulability import vkc_manipulability_13
from controller.qp import QPWorkspace, solver_settings
from controller.rotations import cross
from controller.rows import clip_twist, task_rows
from controller.tick import TickKinematics


class MasterSlaveController(ControllerBase):
    """Master-slave whole-body controller (Table 3). ``master`` is ``"left"`` or ``"right"``. Same ``step`` as
    :class:`~controller.vkc_controller.VKCController`; the tick runs on the compiled core
    (:class:`~controller.native.CompiledBackend`) or the readable :class:`PythonMasterSlaveBackend`."""

    _TWO_QPS = False

    def __init__(self, kin: RobotKinematics, config: ControllerConfig | None = None, master: str = "left"):
        if master not in ("left", "right"):
            raise InputError(f"master must be 'left' or 'right', got {master!r}")
        super().__init__(kin, config)
        self._arguments["master"] = master
        self.master = master
        if native.use_compiled(self._config.backend, self.tick, "MasterSlaveController"):
            self._backend = native.CompiledBackend(self.tick, kin, self._config, master=1 if master == "left" else 2)
        else:
            self._backend = PythonMasterSlaveBackend(kin, self.tick, self._config, master)


class PythonMasterSlaveBackend(PythonBackend):
    """The readable Python path of :class:`MasterSlaveController` (Table 3): its one OSQP workspace and its rows;
    ``solve(q, task, dt)`` → :class:`~controller.controller_base.Solved` (the module docstring)."""

    _vkc = False

    def __init__(self, kin: RobotKinematics, tick: TickKinematics, config: ControllerConfig, master: str):
        super().__init__(kin, tick, config)
        self.master = master
        self._arm = kin.left_arm if master == "left" else kin.right_arm
        n, nq = kin.n_arm, kin.nq
        self.N = nq + 12  # [q̇_b 3, q̇_1 n, q̇_2 n, ν_task 6, ν_rel 6]
        # the one QP, as controller.qp_layout describes it (the compiled core is handed the same layout)
        (layout,) = qp_layout.controller_layouts(kin, 1 if master == "left" else 2)
        self._qp = QPWorkspace.from_layout(layout, solver_settings(self._config))
        self._master_cols = np.r_[0:3, self._arm.start + np.arange(n)]
        self._i_task = layout.blocks["task"].ravel()
        self._i_rel = layout.blocks["relative"].ravel()
        self._rows = layout.rows
        self._write_weights()

    def _workspaces(self):
        return (self._qp,)

    def _write_weights(self) -> None:
        self._qp.P.data[:] = self._qp.layout.P_diagonal(self._config)
        self._qp.P_changed = True

    def solve(self, q, task, dt: float) -> Solved:
        """One tick of Table 3 on checked inputs (the module docstring)."""
        self._set_yaw(q)
        c = self._config
        t = self.tick.compute(q)
        arm = 1 if self.master == "left" else 2
        J_m, p_we = t.world_jacobian(arm)[:, self._master_cols], t.p_we(arm)
        J_te = t.J_te1 if arm == 1 else t.J_te2
        J_v = J_m.copy()
        J_v[:3] += cross(J_m[3:], (t.p_wv - p_we)[:, None])
        J_omega_tv = np.zeros((3, 3 + t.n))
        J_omega_tv[:, 3:] = J_te[3:]  # v turns with the master's tool relative to the torso
        A_task, b_task, err_t, err_o = task_rows(task, c, J_v, J_omega_tv, t.p_wv, t.R_wv, t.Q_tv, t.R_wb)
        if self._differential:
            A_task = A_task.copy()  # (task_rows may return J_v itself)
            self._base_columns_to_base_axes(A_task)
        b_task, clipped_task = clip_twist(b_task, c.reference_twist_limit)
        A_rel, b_rel, err_rp, err_ro = self._relative_rows(t)
        b_rel, clipped_rel = clip_twist(b_rel, c.reference_twist_limit)
        lo, hi = self._arm_limits(q, dt)
        qp = self._qp
        qp.A.data[self._i_task] = A_task.ravel()
        qp.A.data[self._i_rel] = A_rel.ravel()
        qp.A_changed = True
        rows = self._rows
        qp.lu[:, rows["task"]] = b_task
        qp.lu[:, rows["relative"]] = b_rel
        qp.lu[:, rows["base bounds"]] = -self._base_max, self._base_max
        nq = 3 + 2 * t.n
        qp.lu[:, rows["joint bounds"]] = lo, hi
        if self._differential:
            qp.lu[:, rows["wheels"]] = ((-self._rim_max,), (self._rim_max,))
        # Yoshikawa (12) of both arms and its gradient: ∂γ/∂q_j = γ Tr((JJᵀ)⁻¹ ∂J/∂q_j Jᵀ) = −|γ| g_j (stable form)
        k = self._gradient_coefficients(t, vkc=False)
        qp.q[self._qp.layout.variables["arms"]] = (
            np.array(k)[:, None] * self.tick.scaled_trace_contractions(t)
        ).ravel()
        x, ok, status = qp.solve_with_recovery()
        gamma_v = tuple(vkc_manipulability_13(t.det, t.det_tv2).tolist())
        errs = (*err_t, *err_o, *err_rp, *err_ro)
        d1, d2 = t.det_list
        measures = (math.sqrt(d1), math.sqrt(d2), -gamma_v[0], -gamma_v[1])
        its = (qp.iterations, 0)
        if not ok:
            qdot, chi_dot = self._fallback(lo, hi)
            return self._done(qdot, chi_dot, QP1_FAILED, (status,), measures, its, errs, t)
        qdot = np.empty(nq)
        if self._differential:
            qdot[:3] = self._base_velocity_to_world(self._clip_base(x[0:3]))
        else:
            qdot[:3] = np.minimum(np.maximum(x[0:3], -self._base_max), self._base_max)
        qdot[3:] = np.minimum(np.maximum(x[3:nq], lo), hi)
        flag = (QP1_RECOVERED if qp.attempt > 0 else 0) | (TASK_CLIPPED if clipped_task else 0)
        flag |= REL_CLIPPED if clipped_rel else 0
        return self._done(qdot, np.zeros(6), flag, (status,) if flag else None, measures, its, errs, t)
