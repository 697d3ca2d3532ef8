"""The two-QP VKC whole-body controller (Tables 1-2, Algorithm 1 of the paper).

Per tick (:meth:`VKCController.step`):

1. one kinematics pass at the measured ``q``: tool frames, their torso-relative Jacobians ``J_te1, J_te2``;
2. re-anchor the VKC to the measured tool frames (``χ`` from the virtual end-effector ``v``), evaluate ``J_tv`` and
   the base-VKC Jacobian ``C`` of the extended chain;
3. **QP 1** over ``[q̇_b (3), χ̇ (6), ν (6)]``: the task rows (pose (6-7), velocity ``C u = V_bv*``, or admittance
   (19)) with slack, base and VKC velocity bounds (a differential base: and its wheels' speed limits), objective
   ``q̇_bᵀQ_b q̇_b + χ̇ᵀQ_χ χ̇ + νᵀQ_ν ν`` (with ``vkc_posture_gain`` k_p > 0 the VKC term is
   ``‖χ̇ − k_p (χ_0 − χ)‖²_{Q_χ}``, χ_0 taken at :meth:`reset`);
4. **QP 2** over ``[q̇_1 (n), q̇_2 (n), ν_vkc (12), ν_rel (6)]`` (n joints per arm, 7 for the PR2): the VKC
   constraint (8) (each tool moves with v's twist ``J_tv χ̇`` transferred to its origin), the relative-pose rows
   (9-10), joint velocity limits and joint position limits as velocity bounds for the next tick, objective ``q̇ᵀW q̇
   + ν_vkcᵀQ ν_vkc + ν_relᵀQ_r ν_rel + λ ∇γ_v · q̇`` (``γ_v`` negative as in (13), so this enlarges the VKC-oriented
   ellipsoids).

Failure and recovery (documented; the same in :class:`~controller.master_slave.MasterSlaveController`):

* **references** are first made safe: a task twist (the right-hand side of the task rows) or a relative-pose
  correction beyond ``config.reference_twist_limit`` is scaled down, direction kept, and ``cmd.status`` says
  ``reference clipped`` (task constructors already refuse components beyond ±1e6, naming them);
* **each QP** is solved by the recovery ladder of :mod:`controller.qp` (:meth:`QPWorkspace.solve_with_recovery`):
  the nominal warm-started attempt, then the same rows with every slack weight × 1e-2, then × 1e-4, each from a
  cold start. A relaxed success is a real solution with every hard bound; the tick is ``ok`` and ``cmd.status``
  reads ``ok: qp2 recovered (relaxed slack ×0.01 after solved inaccurate)``. The next tick starts nominal again,
  warm-started from that solution, so one stalled solve never becomes a stalled robot (issue 11: a 20 N sideways
  push froze the arm for good; now it runs its 10 s without a failed tick, and a 100 N one, 80 % failed ticks
  before, has 14 of 2000 ticks recovered and none failed);
* **only if all three attempts of a QP fail** (QP 1 failing skips QP 2): the command is the last good command ×
  ``config.fallback_scale``, clipped into this tick's limits; ``cmd.ok`` is False and ``cmd.status`` says which QP
  failed and why. The workspace is cold-started, and the next tick runs the whole ladder again.

The state machine per QP workspace and tick, for a re-implementation::

    NOMINAL:  solve(weights W, warm start)                 → solved: DONE(attempt 0)   else: clear warm start, R1
    R1:       slack weights × 1e-2, x = y = 0, ρ = ρ₀      → solved: DONE(attempt 1)   else: R2
    R2:       slack weights × 1e-4, x = y = 0, ρ = ρ₀      → solved: DONE(attempt 2)   else: FAIL
    DONE(k):  restore W; next tick NOMINAL warm-started from this solution
    FAIL:     restore W; x = y = 0, ρ = ρ₀; this tick's command is the fallback; next tick NOMINAL

("solved" is OSQP's ``solved`` status with a finite solution; each attempt may use ``max_iter`` iterations; an
attempt on data OSQP would refuse — non-finite, some ``l > u``, ``l ≥ 1e30`` or ``u ≤ −1e30`` — fails without
calling OSQP, and an error OSQP raises fails the attempt and sets the workspace up afresh.) A
command never contains NaN and never exceeds a velocity or position-limit bound.
"""

from __future__ import annotations

import math

import numpy as np

from controller import native
from controller.backend import PythonBackend
from controller.config import ControllerConfig
from controller.controller_base import (
    QP1_FAILED,
    QP1_RECOVERED,
    QP2_FAILED,
    QP2_RECOVERED,
    REL_CLIPPED,
    TASK_CLIPPED,
    ControllerBase,
    Solved,
)
from controller.kinematics import RobotKinematics
from controller.manipulability import vkc_manipulability_13
from controller.qp import QPWorkspace, solver_settings
from controller.rotations import matvec3
from controller.rows import clip_twist, vkc_task_rows
from controller.tick import TickKinematics, trace_contraction
from controller.vkc import vkc_constraint_8


class VKCController(ControllerBase):
    """The analytic two-QP VKC controller. ``step(q, task, dt)`` → :class:`ControlCommand`.

    ``q`` (nq,) is the measured configuration (base x, y, yaw, left arm, right arm), ``task`` a
    :class:`PoseTask`, :class:`VelocityTask` or :class:`AdmittanceTask`, ``dt`` the controller period [s] (used
    only to turn joint position limits into velocity bounds). The first ``step`` without a :meth:`reset` resets
    at that ``q``. The tick runs on the backend ``config.backend`` resolves to (:attr:`backend`): the compiled
    core (:class:`~controller.native.CompiledBackend`) or the readable :class:`PythonVKCBackend`.
    """

    def __init__(self, kin: RobotKinematics, config: ControllerConfig | None = None):
        super().__init__(kin, config)
        if native.use_compiled(self._config.backend, self.tick, "VKCController"):
            self._backend = native.CompiledBackend(self.tick, kin, self._config, master=0)
        else:
            self._backend = PythonVKCBackend(kin, self.tick, self._config)


class PythonVKCBackend(PythonBackend):
    """The readable Python path of :class:`VKCController` (Tables 1-2, Algorithm 1): its two OSQP workspaces and
    their rows; ``solve(q, task, dt)`` → :class:`~controller.controller_base.Solved` (the module docstring)."""

    N1 = 15  # [q̇_b 3, χ̇ 6, ν 6]

    def __init__(self, kin: RobotKinematics, tick: TickKinematics, config: ControllerConfig):
        super().__init__(kin, tick, config)
        settings = solver_settings(self._config)
        n, m = kin.n_arm, 2 * kin.n_arm
        self.N2 = m + 18  # [q̇_1 n, q̇_2 n, ν_vkc 12, ν_rel 6]
        # ---- QP 1: rows 0-5 task (6×9 dense | −I slack), rows 6-14 bounds on q̇_b, χ̇; slacks are free;
        # a differential base adds rows 15-16, its wheels' speed limits over (v_forward, ψ̇)
        A1 = np.zeros((17 if self._differential else 15, self.N1), dtype=bool)
        A1[:6, :9] = True
        A1[:6, 9:] = np.eye(6, dtype=bool)
        A1[6:15, :9] = np.eye(9, dtype=bool)
        if self._differential:
            A1[15:17, [0, 2]] = True
        self._qp1 = QPWorkspace(np.eye(self.N1, dtype=bool), A1, settings, slack=np.arange(9, 15))
        pat1 = self._qp1.A
        pat1.data[pat1.entries(np.arange(6), 9 + np.arange(6))] = -1.0
        pat1.data[pat1.entries(6 + np.arange(9), np.arange(9))] = 1.0
        if self._differential:
            wheel_rows, _ = self._wheel_rows()
            pat1.data[pat1.index(slice(15, 17), [0, 2])] = wheel_rows.ravel()
            self._i_task1 = pat1.index(slice(0, 6), slice(0, 9))
        # ---- QP 2: rows 0-11 VKC (8), rows 12-17 relative (9-10), rows 18-(17+2n) joint bounds; slacks are free
        A2 = np.zeros((18 + m, self.N2), dtype=bool)
        A2[0:6, 0:n] = True
        A2[6:12, n:m] = True
        A2[0:12, m : m + 12] = np.eye(12, dtype=bool)
        A2[12:18, 0:m] = True
        A2[12:18, m + 12 : m + 18] = np.eye(6, dtype=bool)
        A2[18 : 18 + m, 0:m] = np.eye(m, dtype=bool)
        self._qp2 = QPWorkspace(np.eye(self.N2, dtype=bool), A2, settings, slack=np.arange(m, m + 18))
        pat2 = self._qp2.A
        pat2.data[pat2.entries(np.arange(12), m + np.arange(12))] = -1.0
        pat2.data[pat2.entries(12 + np.arange(6), m + 12 + np.arange(6))] = -1.0
        pat2.data[pat2.entries(18 + np.arange(m), np.arange(m))] = 1.0
        self._write_weights()
        self._write_constant_bounds()
        # CSC data is column-major: column j of QP 1 holds rows (0-5 task, 6+j bound), column j of QP 2 holds
        # rows (its arm's six VKC rows, 12-17 relative, 18+j bound). So the first 63 (13·2n) data entries, read as
        # 7×9 (13×2n) column-major views, are the task block (the VKC + relative blocks) in place: a tick writes
        # its rows straight into OSQP's data vector.
        # (A differential base's wheel rows add entries to columns 0 and 2 of QP 1: its task block is written
        # through an index instead.)
        if not self._differential:
            self._D1 = _column_major_view(pat1, rows_per_column=7, columns=9)
            _check_column_rows(pat1, [[*range(6), 6 + j] for j in range(9)])
        self._D2 = _column_major_view(pat2, rows_per_column=13, columns=m)
        expect2 = [[*(range(6) if j < n else range(6, 12)), *range(12, 18), 18 + j] for j in range(m)]
        _check_column_rows(pat2, expect2)

    def _workspaces(self):
        return (self._qp1, self._qp2)

    def _write_constant_bounds(self) -> None:
        if hasattr(self, "_qp1"):
            self._qp1.l[6:9], self._qp1.u[6:9] = -self._base_max, self._base_max
            self._qp1.l[9:15], self._qp1.u[9:15] = -self._vkc_max, self._vkc_max
            if self._differential:
                self._qp1.l[15:17], self._qp1.u[15:17] = -self._rim_max, self._rim_max

    def _write_weights(self) -> None:
        c = self._config
        P1 = np.concatenate((c.base_weight, c.vkc_weight, np.full(6, c.qp1_slack_weight)))
        self._qp1.P.data[:] = 2.0 * P1  # diagonal pattern: data order = diagonal order
        self._qp1.P_changed = True
        P2 = np.concatenate(
            (
                np.full(2 * self.kin.n_arm, c.joint_velocity_weight),
                np.full(12, c.vkc_slack_weight),
                np.full(6, c.relative_slack_weight),
            )
        )
        self._qp2.P.data[:] = 2.0 * P2
        self._qp2.P_changed = True
        self._posture_scale = [-2.0 * c.vkc_posture_gain * w for w in c.vkc_weight]
        if c.vkc_posture_gain == 0.0:
            self._qp1.q[3:9] = 0.0  # no posture term: the linear cost on χ̇ stays zero (written per tick otherwise)

    # ------------------------------------------------------------------ the tick
    def solve(self, q, task, dt: float) -> Solved:
        """One tick on checked inputs: kinematics → QP 1 → QP 2 (see the module docstring)."""
        self._set_yaw(q)
        c = self._config
        t = self.tick.compute(q)

        # ---- QP 1 (Table 1) over [q̇_b, χ̇, ν]; the base does not turn v relative to the torso
        A_task, b_task, err_t, err_o = vkc_task_rows(task, c, t)
        b_task, clipped_task = clip_twist(b_task, c.reference_twist_limit)
        qp1 = self._qp1
        if self._differential:
            A_task = np.array(A_task, dtype=float)
            self._base_columns_to_base_axes(A_task)
            qp1.A.data[self._i_task1] = A_task.ravel()
        else:
            self._D1[:6] = A_task
        qp1.A_changed = True
        qp1.lu[:, :6] = b_task
        k_p = c.vkc_posture_gain
        if k_p > 0.0:
            # ‖χ̇ − k_p (χ_0 − χ)‖²_{Q_χ} = χ̇ᵀQ_χ χ̇ − 2 k_p (χ_0 − χ)ᵀQ_χ χ̇ + const (angles wrapped to [−π, π))
            chi, chi0, w = t.chi_list, self._chi0_list, self._posture_scale
            d = [chi0[i] - chi[i] for i in range(6)]
            for i in (3, 4, 5):
                d[i] = (d[i] + math.pi) % _TWO_PI - math.pi
            qp1.q[3:9] = [w[i] * d[i] for i in range(6)]
        qp2 = self._qp2
        lo, hi = self._arm_limits(q, dt, qp2.lu[:, 18:])
        A_rel, b_rel, err_rp, err_ro = self._relative_rows(t)
        b_rel, clipped_rel = clip_twist(b_rel, c.reference_twist_limit)
        errs = (*err_t, *err_o, *err_rp, *err_ro)
        # manipulability (13) of both arms: γ_vi = −det(J_i J_iᵀ)/det(J_tv)² (its gradient (14) below)
        d1, d2 = t.det_list
        gamma_v = (vkc_manipulability_13(d1, t.det_tv2), vkc_manipulability_13(d2, t.det_tv2))
        measures = (math.sqrt(d1), math.sqrt(d2), -gamma_v[0], -gamma_v[1])
        x1, ok1, s1 = qp1.solve_with_recovery()
        if not ok1:
            qdot, chi_dot = self._fallback(lo, hi)
            return self._done(qdot, chi_dot, QP1_FAILED, (s1,), measures, (qp1.iterations, 0), errs, t)
        u = x1[:9].tolist()
        bm, vm = self._base_max_list, self._vkc_max_list
        if self._differential:
            qdot_b = self._base_velocity_to_world(self._clip_base(u[:3]))
        else:
            qdot_b = [min(max(u[i], -bm[i]), bm[i]) for i in range(3)]
        chi_dot = [min(max(u[3 + i], -vm[i]), vm[i]) for i in range(6)]

        # ---- QP 2 (Table 2) over [q̇_1, q̇_2, ν_vkc, ν_rel]
        # (8): V_tv = J_tv χ̇ (J_tv = blockdiag(I, J_ang) in the torso) moved to each tool origin
        rows = vkc_constraint_8((*chi_dot[:3], *matvec3(t.J_ang, chi_dot[3:])), t.tv, t.t1, t.t2)
        rows += b_rel
        D2 = self._D2
        D2[0:6] = t.J_arms
        D2[6:12] = A_rel
        qp2.A_changed = True
        qp2.lu[:, 0:18] = rows
        # (14): ∂γ_vi/∂q = −2|γ_i|/det(J_tv)² · |γ_i| g_i, in the objective with weight λ (scaled, see the config)
        q2 = qp2.q
        n = t.n
        q2[0 : 2 * n] = trace_contraction(t.ZG)
        k1, k2 = self._gradient_coefficients(t, vkc=True)
        q2[0:n] *= k1
        q2[n : 2 * n] *= k2
        x2, ok2, s2 = qp2.solve_with_recovery()
        its = (qp1.iterations, qp2.iterations)
        flag = QP1_RECOVERED if qp1.attempt > 0 else 0
        if not ok2:
            qdot, chi_fb = self._fallback(lo, hi)
            return self._done(qdot, chi_fb, flag | QP2_FAILED, (s1, s2), measures, its, errs, t)
        qdot = np.empty(3 + 2 * n)
        qdot[0:3] = qdot_b
        np.minimum(np.maximum(x2[: 2 * n], lo), hi, out=qdot[3:])
        flag |= (QP2_RECOVERED if qp2.attempt > 0 else 0) | (TASK_CLIPPED if clipped_task else 0)
        flag |= REL_CLIPPED if clipped_rel else 0
        return self._done(qdot, np.array(chi_dot), flag, (s1, s2) if flag else None, measures, its, errs, t)


_TWO_PI = 2.0 * math.pi


def _column_major_view(pattern, rows_per_column: int, columns: int) -> np.ndarray:
    """The first ``rows_per_column × columns`` entries of a CSC data vector as a (rows × columns) view."""
    return pattern.data[: rows_per_column * columns].reshape(columns, rows_per_column).T


def _check_column_rows(pattern, expected_rows) -> None:
    """Assert that column ``j`` of ``pattern`` starts its data with the rows ``expected_rows[j]``, contiguously."""
    k = 0
    for j, rows in enumerate(expected_rows):
        for i in rows:
            if pattern._position[i, j] != k:
                raise AssertionError(f"QP pattern: entry ({i}, {j}) is not at data position {k}")
            k += 1
