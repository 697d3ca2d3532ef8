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

from controller import native, qp_layout
from controller.backend import PythonBackend, posture_scale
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
        self.N2 = 2 * kin.n_arm + 18  # [q̇_1 n, q̇_2 n, ν_vkc 12, ν_rel 6]
        # ---- the two QPs, as controller.qp_layout describes them (the compiled core is handed the same layouts)
        self._qp1, self._qp2 = (QPWorkspace.from_layout(lay, settings) for lay in qp_layout.controller_layouts(kin))
        self._write_weights()
        self._write_constant_bounds()
        # a tick writes its rows straight into OSQP's data vector, through views of the written blocks where their
        # positions are a strided run (QPLayout.block_view), else through their positions
        self._D1 = self._qp1.layout.block_view(self._qp1.A.data, "task")
        self._i_task1 = self._qp1.layout.blocks["task"].ravel()
        self._D2 = self._qp2.layout.block_view(self._qp2.A.data, "vkc")
        self._D2_rel = self._qp2.layout.block_view(self._qp2.A.data, "relative")
        self._rows1, self._rows2 = self._qp1.layout.rows, self._qp2.layout.rows

    def _workspaces(self):
        return (self._qp1, self._qp2)

    def _write_constant_bounds(self) -> None:
        if hasattr(self, "_qp1"):
            rows, lu = self._qp1.layout.rows, self._qp1.lu
            lu[:, rows["base bounds"]] = -self._base_max, self._base_max
            lu[:, rows["vkc bounds"]] = -self._vkc_max, self._vkc_max
            if self._differential:
                lu[:, rows["wheels"]] = ((-self._rim_max,), (self._rim_max,))

    def _write_weights(self) -> None:
        c = self._config
        for qp in (self._qp1, self._qp2):
            qp.P.data[:] = qp.layout.P_diagonal(c)  # diagonal pattern: data order = diagonal order
            qp.P_changed = True
        self._posture_scale = posture_scale(c)
        if c.vkc_posture_gain == 0.0:
            self._qp1.q[self._qp1.layout.variables["vkc"]] = (
                0.0  # no posture term: the linear cost on χ̇ stays zero (written per tick otherwise)
            )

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
        if self._D1 is not None:
            self._D1[:] = A_task
        else:
            qp1.A.data[self._i_task1] = np.ravel(A_task)
        qp1.A_changed = True
        qp1.lu[:, self._rows1["task"]] = b_task
        k_p = c.vkc_posture_gain
        if k_p > 0.0:
            # ‖χ̇ − k_p (χ_0 − χ)‖²_{Q_χ} = χ̇ᵀQ_χ χ̇ − 2 k_p (χ_0 − χ)ᵀQ_χ χ̇ + const (angles wrapped to [−π, π))
            chi, chi0, w = t.chi_list, self._chi0_list, self._posture_scale
            d = [chi0[i] - chi[i] for i in range(6)]
            for i in (3, 4, 5):
                d[i] = (d[i] + math.pi) % _TWO_PI - math.pi
            qp1.q[self._qp1.layout.variables["vkc"]] = [w[i] * d[i] for i in range(6)]
        qp2 = self._qp2
        lo, hi = self._arm_limits(q, dt, qp2.lu[:, self._rows2["joint bounds"]])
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
        self._D2[:] = t.J_arms
        self._D2_rel[:] = A_rel
        qp2.A_changed = True
        qp2.lu[:, self._rows2["vkc"].start : self._rows2["relative"].stop] = rows
        # (14): ∂γ_vi/∂q = −2|γ_i|/det(J_tv)² · |γ_i| g_i, in the objective with weight λ (scaled, see the config)
        q2 = qp2.q
        n = t.n
        q2 = q2[self._qp2.layout.variables["arms"]]  # (a view)
        q2[:] = trace_contraction(t.ZG)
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
        np.minimum(np.maximum(x2[self._qp2.layout.variables["arms"]], lo), hi, out=qdot[3:])
        flag |= (QP2_RECOVERED if qp2.attempt > 0 else 0) | (TASK_CLIPPED if clipped_task else 0)
        flag |= REL_CLIPPED if clipped_rel else 0
        return self._done(qdot, np.array(chi_dot), flag, (s1, s2) if flag else None, measures, its, errs, t)


_TWO_PI = 2.0 * math.pi
