"""The two-QP VKC whole-body controller (Tables 1-2, Algorithm 1 of the paper).

Per tick (:meth:`VKCController.step`):

1. one kinematics pass at the measured ``q``: tool frames, their torso-relative Jacobians ``J_te1, J_te2``;
2. re-anchor the VKC to the measured tool frames (``χ`` from the virtual end-effector ``v``), evaluate ``J_tv`` and
   the base-VKC Jacobian ``C`` of the extended chain;
3. **QP 1** over ``[q̇_b (3), χ̇ (6), ν (6)]``: the task rows (pose (6-7), velocity ``C u = V_bv*``, or admittance
   (19)) with slack, base and VKC velocity bounds, objective ``q̇_bᵀQ_b q̇_b + χ̇ᵀQ_χ χ̇ + νᵀQ_ν ν``;
4. **QP 2** over ``[q̇_1 (7), q̇_2 (7), ν_vkc (12), ν_rel (6)]``: the VKC constraint (8) (each tool moves with v's
   twist ``J_tv χ̇`` transferred to its origin), the relative-pose rows (9-10), joint velocity limits and joint
   position limits as velocity bounds for the next tick, objective ``q̇ᵀW q̇ + ν_vkcᵀQ ν_vkc + ν_relᵀQ_r ν_rel
   + λ ∇γ_v · q̇`` (``γ_v`` negative as in (13), so this enlarges the VKC-oriented ellipsoids).

Fallback (documented): if either QP fails (any OSQP status other than ``solved``, or a non-finite solution) the
command is the last good command × ``config.fallback_scale``, clipped into this tick's limits; successive failures
therefore decay the command geometrically to zero. ``cmd.ok`` is False and ``cmd.status`` says what failed. A
command never contains NaN.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from controller.config import ControllerConfig
from controller.errors import ConfigError, InputError, TaskError
from controller.kinematics import BASE, LEFT_ARM, NQ, RIGHT_ARM, KinematicsState, RobotKinematics
from controller.manipulability import dual_arm_manipulability, vkc_manipulability_and_gradient, yoshikawa
from controller.qp import QPWorkspace
from controller.tasks import TASK_TYPES, AdmittanceTask, PoseTask, RelativePose, VelocityTask
from controller.vkc import (
    VirtualKinematicChain,
    VKCState,
    orientation_rows,
    relative_pose,
    relative_pose_rows,
    virtual_end_effector,
    vkc_constraint_targets,
    world_translation_rows,
)


@dataclass(frozen=True, eq=False)
class ControlCommand:
    """One tick's output. Velocities are joint velocities [m/s, rad/s]; manipulabilities are positive magnitudes.

    Attributes:
        base_velocity: base x, y (world-axis slide joints) [m/s] and yaw [rad/s] (3,).
        left_arm_velocity, right_arm_velocity: (7,) each [rad/s].
        vkc_velocity: ``χ̇`` from QP 1 (6,) [m/s ×3, rad/s ×3] (zeros for the master-slave controller).
        qdot: all joint velocities in joint order (17,).
        ok: both QPs solved; status: ``"ok"`` or what failed and which fallback was used.
        qp1_status, qp2_status: OSQP status of each QP (``"ok"``, ``"not run"``, or OSQP's status text).
        solve_time_s: wall time of the whole step [s].
        manipulability_left/right: Yoshikawa ``|γ| = det(J_tei J_teiᵀ)^½`` of each arm at ``q``.
        vkc_manipulability_left/right: ``|γ_v1|, |γ_v2|`` of (13).
        dual_arm_manipulability: :func:`~controller.manipulability.dual_arm_manipulability` of the two arms.
        translation_error: ``t_wv − *t_wv`` [m] (PoseTask; zeros for other tasks).
        orientation_error: ``Δε_tv`` of (5) (PoseTask; zeros otherwise).
        relative_translation_error: ``p_e1e2 − *p_e1e2`` [m]; relative_orientation_error: ``Δε_e1e2``.
        T_wv, T_tv: the measured pose of the virtual end-effector in the world and in the torso (4×4).
        qp1_iterations, qp2_iterations: OSQP iterations of each solve.
    """

    base_velocity: np.ndarray
    left_arm_velocity: np.ndarray
    right_arm_velocity: np.ndarray
    vkc_velocity: np.ndarray
    qdot: np.ndarray
    ok: bool
    status: str
    qp1_status: str
    qp2_status: str
    solve_time_s: float
    manipulability_left: float
    manipulability_right: float
    vkc_manipulability_left: float
    vkc_manipulability_right: float
    dual_arm_manipulability: float
    translation_error: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation_error: np.ndarray = field(default_factory=lambda: np.zeros(3))
    relative_translation_error: np.ndarray = field(default_factory=lambda: np.zeros(3))
    relative_orientation_error: np.ndarray = field(default_factory=lambda: np.zeros(3))
    T_wv: np.ndarray = field(default_factory=lambda: np.eye(4))
    T_tv: np.ndarray = field(default_factory=lambda: np.eye(4))
    qp1_iterations: int = 0
    qp2_iterations: int = 0


def solver_settings(config: ControllerConfig) -> dict:
    """OSQP settings shared by every QP of both controllers."""
    return {
        "eps_abs": config.eps_abs,
        "eps_rel": config.eps_rel,
        "max_iter": config.max_iter,
        "polishing": False,
        "warm_starting": True,
        "verbose": False,
        "check_termination": 5,
    }


def task_rows(task, config: ControllerConfig, J_v: np.ndarray, J_omega_tv: np.ndarray, T_wv, T_tv, R_wb):
    """The six task rows of QP 1 (or of the master-slave QP) over some velocity vector ``u``.

    Args:
        J_v: 6×n world-aligned twist Jacobian of ``v``'s origin, ``[ṫ_wv^w; ω_wv^w] = J_v u``.
        J_omega_tv: 3×n Jacobian of ``ω_tv^t`` (angular velocity of v relative to the torso, torso frame).
        T_wv, T_tv: measured pose of v in the world and in the torso; R_wb: base orientation in the world.

    Returns ``(A 6×n, b 6, translation error, orientation error)``:
        PoseTask: (7) ``ᵗJ_v u = −k Δt_wv (+ *ṫ_wv)`` and (6) ``M J_ω u = −k Δε (− N *ω_tv)``;
        VelocityTask: ``blockdiag(R_wbᵀ) J_v u = *V_bv`` (the world twist of v in base axes);
        AdmittanceTask (19): ``J_v u = blockdiag(R_wv) D⁻¹ h^v`` — in the origin-velocity convention ``Ad_g_bv``
        reduces to a rotation, since ``D⁻¹ h^v`` is already the twist of v's own origin.
    """
    zero = np.zeros(3)
    if isinstance(task, PoseTask):
        ff = config.feedforward
        A_t, b_t = world_translation_rows(
            J_v, T_wv[:3, 3], task.p_wv, config.gain_translation, task.v_wv if ff else None
        )
        A_o, b_o, err_o = orientation_rows(
            np.vstack((np.zeros((3, J_omega_tv.shape[1])), J_omega_tv)),
            T_tv[:3, :3],
            task.R_tv,
            config.gain_orientation,
            task.omega_tv if ff else None,
        )
        return np.vstack((A_t, A_o)), np.concatenate((b_t, b_o)), T_wv[:3, 3] - task.p_wv, err_o
    if isinstance(task, VelocityTask):
        A = np.vstack((R_wb.T @ J_v[:3], R_wb.T @ J_v[3:]))
        return A, np.asarray(task.V_bv, dtype=float), zero, zero
    if isinstance(task, AdmittanceTask):
        V_v = task.h_v / np.asarray(config.admittance_damping)
        R_wv = T_wv[:3, :3]
        return J_v, np.concatenate((R_wv @ V_v[:3], R_wv @ V_v[3:])), zero, zero
    raise TaskError(
        f"unknown task type {type(task).__name__!r}; valid task types: {', '.join(t.__name__ for t in TASK_TYPES)}"
    )


def joint_velocity_bounds(q, q_lower, q_upper, v_max, margin, gain, dt):
    """Joint velocity bounds that also keep the positions inside their limits at the next tick.

    ``q̇ ≤ min(v_max, k (q_max − m − q), (q_max − m − q)/dt)`` (and symmetrically below), so a joint approaches its
    margin exponentially and an integrated step never crosses it. Both bounds are clipped to ``[−v_max, v_max]``;
    a joint already outside its limits gets bounds that move it back; where the bounds would cross (a range
    narrower than the margins) both collapse to their midpoint, so always ``lower ≤ upper``.
    """
    room_up = q_upper - margin - q
    room_lo = q_lower + margin - q
    hi = np.minimum(gain * room_up, room_up / dt)
    lo = np.maximum(gain * room_lo, room_lo / dt)
    hi = np.clip(hi, -v_max, v_max)
    lo = np.clip(lo, -v_max, v_max)
    crossed = lo > hi
    if np.any(crossed):
        mid = 0.5 * (lo + hi)
        lo = np.where(crossed, mid, lo)
        hi = np.where(crossed, mid, hi)
    return lo, hi


class ControllerBase:
    """What both controllers share: input guards, the held relative pose, limits, fallback and the command."""

    def __init__(self, kin: RobotKinematics, config: ControllerConfig | None = None):
        if not isinstance(kin, RobotKinematics):
            raise InputError(f"kin must be a RobotKinematics, got {type(kin).__name__}")
        config = ControllerConfig() if config is None else config
        self._check_config(config)
        self.kin = kin
        self.vkc = VirtualKinematicChain.from_kinematics(kin)
        self._config = config
        self._relative: RelativePose | None = None
        self._last_qdot = np.zeros(NQ)
        self._last_chi_dot = np.zeros(6)

    # ------------------------------------------------------------------ public
    @property
    def config(self) -> ControllerConfig:
        """The current :class:`ControllerConfig`."""
        return self._config

    @property
    def relative_pose(self) -> RelativePose | None:
        """The relative pose of the hands currently held (measured at :meth:`reset` unless a task gives one)."""
        return self._relative

    def reset(self, q0) -> None:
        """Clear warm starts and the last command; measure and hold the hands' relative pose at ``q0``."""
        q0 = self.kin.check_configuration(q0)
        s = self.kin.compute(q0)
        p12, R12 = relative_pose(s.T_te1, s.T_te2)
        self._relative = RelativePose(p12, R12)
        self._last_qdot = np.zeros(NQ)
        self._last_chi_dot = np.zeros(6)
        for qp in self._workspaces():
            qp.reset_warm_start()

    def set_config(self, config: ControllerConfig) -> None:
        """Swap weights/gains/limits; updates the QPs' ``P`` values in place (never re-runs OSQP set-up)."""
        self._check_config(config)
        old = self._config
        self._config = config
        self._write_weights()
        changed = {
            k: getattr(config, k) for k in ("eps_abs", "eps_rel", "max_iter") if getattr(old, k) != getattr(config, k)
        }
        if changed:
            for qp in self._workspaces():
                qp.update_settings(**changed)

    # ------------------------------------------------------------------ shared helpers
    @staticmethod
    def _check_config(config) -> None:
        if not isinstance(config, ControllerConfig):
            raise ConfigError(f"config must be a ControllerConfig, got {type(config).__name__}")

    def _workspaces(self) -> tuple[QPWorkspace, ...]:
        raise NotImplementedError

    def _write_weights(self) -> None:
        raise NotImplementedError

    def _check_inputs(self, q, task, dt) -> tuple[np.ndarray, float]:
        q = self.kin.check_configuration(q)
        if not isinstance(task, TASK_TYPES):
            raise TaskError(
                f"unknown task type {type(task).__name__!r}; valid task types: "
                f"{', '.join(t.__name__ for t in TASK_TYPES)}"
            )
        try:
            dt = float(dt)
        except (TypeError, ValueError) as exc:
            raise InputError(f"dt must be a positive number of seconds, got {dt!r}") from exc
        if not (math.isfinite(dt) and dt > 0):
            raise InputError(f"dt must be a positive finite number of seconds, got {dt!r}")
        if task.relative is not None:
            self._relative = task.relative
        elif self._relative is None:
            self.reset(q)
        return q, dt

    def _limits(self, q, dt):
        c = self._config
        v_max = self.kin.v_max * c.velocity_limit_scale
        lo, hi = joint_velocity_bounds(
            q, self.kin.q_lower, self.kin.q_upper, v_max, c.position_limit_margin, c.position_limit_gain, dt
        )
        return lo, hi

    def _measure(self, s: KinematicsState, J_tv: np.ndarray) -> dict:
        g1, grad1 = vkc_manipulability_and_gradient(s.J_te1, J_tv)
        g2, grad2 = vkc_manipulability_and_gradient(s.J_te2, J_tv)
        return {
            "gamma_v1": g1,
            "gamma_v2": g2,
            "grad_v1": grad1,
            "grad_v2": grad2,
        }

    def _command(self, qdot, chi_dot, ok, status, s1, s2, t0, s: KinematicsState, gv1, gv2, st: VKCState, errs, its):
        self._last_qdot = qdot
        self._last_chi_dot = chi_dot
        return ControlCommand(
            base_velocity=qdot[BASE].copy(),
            left_arm_velocity=qdot[LEFT_ARM].copy(),
            right_arm_velocity=qdot[RIGHT_ARM].copy(),
            vkc_velocity=chi_dot.copy(),
            qdot=qdot,
            ok=ok,
            status=status,
            qp1_status=s1,
            qp2_status=s2,
            solve_time_s=time.perf_counter() - t0,
            manipulability_left=-yoshikawa(s.J_te1),
            manipulability_right=-yoshikawa(s.J_te2),
            vkc_manipulability_left=-gv1,
            vkc_manipulability_right=-gv2,
            dual_arm_manipulability=dual_arm_manipulability(s.J_te1, s.J_te2),
            translation_error=errs[0],
            orientation_error=errs[1],
            relative_translation_error=errs[2],
            relative_orientation_error=errs[3],
            T_wv=st.T_wv,
            T_tv=st.T_tv,
            qp1_iterations=its[0],
            qp2_iterations=its[1],
        )

    def _fallback(self, lo, hi, base_max) -> tuple[np.ndarray, np.ndarray]:
        k = self._config.fallback_scale
        qdot = k * self._last_qdot
        qdot[BASE] = np.clip(qdot[BASE], -base_max, base_max)
        qdot[3:] = np.clip(qdot[3:], lo[3:], hi[3:])
        return qdot, k * self._last_chi_dot


class VKCController(ControllerBase):
    """The analytic two-QP VKC controller. ``step(q, task, dt)`` → :class:`ControlCommand`.

    ``q`` (17,) is the measured configuration (base x, y, yaw, left arm, right arm), ``task`` a
    :class:`PoseTask`, :class:`VelocityTask` or :class:`AdmittanceTask`, ``dt`` the controller period [s] (used
    only to turn joint position limits into velocity bounds). The first ``step`` without a :meth:`reset` resets
    at that ``q``.
    """

    N1 = 15  # [q̇_b 3, χ̇ 6, ν 6]
    N2 = 32  # [q̇_1 7, q̇_2 7, ν_vkc 12, ν_rel 6]

    def __init__(self, kin: RobotKinematics, config: ControllerConfig | None = None):
        super().__init__(kin, config)
        settings = solver_settings(self._config)
        # ---- QP 1: rows 0-5 task (6×9 dense | −I slack), rows 6-14 bounds on q̇_b, χ̇
        A1 = np.zeros((15, self.N1), dtype=bool)
        A1[:6, :9] = True
        A1[:6, 9:] = np.eye(6, dtype=bool)
        A1[6:15, :9] = np.eye(9, dtype=bool)
        self._qp1 = QPWorkspace(np.eye(self.N1, dtype=bool), A1, settings)
        self._i1_task = self._qp1.A.index(slice(0, 6), slice(0, 9))
        self._i1_slack = self._qp1.A._position[np.arange(6), 9 + np.arange(6)]
        self._i1_bound = self._qp1.A._position[6 + np.arange(9), np.arange(9)]
        self._qp1.A.data[self._i1_slack] = -1.0
        self._qp1.A.data[self._i1_bound] = 1.0
        # ---- QP 2: rows 0-11 VKC (8), rows 12-17 relative (9-10), rows 18-31 joint bounds
        A2 = np.zeros((32, self.N2), dtype=bool)
        A2[0:6, 0:7] = True
        A2[6:12, 7:14] = True
        A2[0:12, 14:26] = np.eye(12, dtype=bool)
        A2[12:18, 0:14] = True
        A2[12:18, 26:32] = np.eye(6, dtype=bool)
        A2[18:32, 0:14] = np.eye(14, dtype=bool)
        self._qp2 = QPWorkspace(np.eye(self.N2, dtype=bool), A2, settings)
        pos = self._qp2.A._position
        self._i2_J1 = self._qp2.A.index(slice(0, 6), slice(0, 7))
        self._i2_J2 = self._qp2.A.index(slice(6, 12), slice(7, 14))
        self._i2_rel = self._qp2.A.index(slice(12, 18), slice(0, 14))
        self._qp2.A.data[pos[np.arange(12), 14 + np.arange(12)]] = -1.0
        self._qp2.A.data[pos[12 + np.arange(6), 26 + np.arange(6)]] = -1.0
        self._qp2.A.data[pos[18 + np.arange(14), np.arange(14)]] = 1.0
        # slacks are free
        self._qp1.l[:6] = self._qp1.u[:6] = 0.0
        self._write_weights()

    def _workspaces(self):
        return (self._qp1, self._qp2)

    def _write_weights(self) -> None:
        c = self._config
        P1 = np.concatenate((c.base_weight, c.vkc_weight, np.full(6, c.qp1_slack_weight)))
        self._qp1.P.data[:] = 2.0 * P1  # diagonal pattern: data order = diagonal order
        self._qp1.P_changed = True
        P2 = np.concatenate(
            (np.full(14, c.joint_velocity_weight), np.full(12, c.vkc_slack_weight), np.full(6, c.relative_slack_weight))
        )
        self._qp2.P.data[:] = 2.0 * P2
        self._qp2.P_changed = True

    # ------------------------------------------------------------------ the tick
    def step(self, q, task, dt: float) -> ControlCommand:
        """One control tick: kinematics → QP 1 → QP 2 → command (see the module docstring)."""
        t0 = time.perf_counter()
        q, dt = self._check_inputs(q, task, dt)
        c = self._config
        s = self.kin.compute(q)
        T_tv = virtual_end_effector(s.T_te1, s.T_te2)
        st = self.vkc.compute(q[:3], T_tv)
        R_wb = s.T_wb[:3, :3]

        # ---- QP 1 (Table 1)
        J_omega_tv = np.hstack((np.zeros((3, 3)), st.J_tv[3:]))  # the base does not rotate v relative to the torso
        A_task, b_task, err_t, err_o = task_rows(task, c, st.C, J_omega_tv, st.T_wv, st.T_tv, R_wb)
        qp1 = self._qp1
        qp1.A.data[self._i1_task] = A_task.ravel()
        qp1.A_changed = True
        qp1.l[:6] = b_task
        qp1.u[:6] = b_task
        base_max = self.kin.v_max[BASE] * c.velocity_limit_scale
        vkc_max = np.asarray(c.vkc_velocity_limit)
        qp1.l[6:9], qp1.u[6:9] = -base_max, base_max
        qp1.l[9:15], qp1.u[9:15] = -vkc_max, vkc_max
        lo, hi = self._limits(q, dt)
        rel = self._relative
        A_rel, b_rel, err_rp, err_ro = relative_pose_rows(
            s.J_te1,
            s.J_te2,
            s.T_te1,
            s.T_te2,
            rel.p_e1e2,
            rel.R_e1e2,
            c.gain_relative_translation,
            c.gain_relative_orientation,
        )
        errs = (err_t, err_o, err_rp, err_ro)
        x1, ok1, s1 = qp1.solve()
        m = self._measure(s, st.J_tv)
        if not ok1:
            qdot, chi_dot = self._fallback(lo, hi, base_max)
            status = f"qp1 failed ({s1}): last command × {c.fallback_scale:g}"
            return self._command(
                qdot,
                chi_dot,
                False,
                status,
                s1,
                "not run",
                t0,
                s,
                m["gamma_v1"],
                m["gamma_v2"],
                st,
                errs,
                (qp1.iterations, 0),
            )
        qdot_b = np.clip(x1[0:3], -base_max, base_max)
        chi_dot = np.clip(x1[3:9], -vkc_max, vkc_max)

        # ---- QP 2 (Table 2)
        V_tv = st.J_tv @ chi_dot
        V1, V2 = vkc_constraint_targets(V_tv, st.T_tv, s.T_te1, s.T_te2)
        qp2 = self._qp2
        data = qp2.A.data
        data[self._i2_J1] = s.J_te1.ravel()
        data[self._i2_J2] = s.J_te2.ravel()
        data[self._i2_rel] = A_rel.ravel()
        qp2.A_changed = True
        qp2.l[0:6] = qp2.u[0:6] = V1
        qp2.l[6:12] = qp2.u[6:12] = V2
        qp2.l[12:18] = qp2.u[12:18] = b_rel
        qp2.l[18:32], qp2.u[18:32] = lo[3:], hi[3:]
        lam = c.manipulability_gain
        qp2.q[0:7] = lam * m["grad_v1"]
        qp2.q[7:14] = lam * m["grad_v2"]
        x2, ok2, s2 = qp2.solve()
        if not ok2:
            qdot, chi_dot_fb = self._fallback(lo, hi, base_max)
            status = f"qp2 failed ({s2}): last command × {c.fallback_scale:g}"
            return self._command(
                qdot,
                chi_dot_fb,
                False,
                status,
                s1,
                s2,
                t0,
                s,
                m["gamma_v1"],
                m["gamma_v2"],
                st,
                errs,
                (qp1.iterations, qp2.iterations),
            )
        qdot = np.empty(NQ)
        qdot[BASE] = qdot_b
        qdot[3:] = np.clip(x2[:14], lo[3:], hi[3:])
        return self._command(
            qdot,
            chi_dot,
            True,
            "ok",
            s1,
            s2,
            t0,
            s,
            m["gamma_v1"],
            m["gamma_v2"],
            st,
            errs,
            (qp1.iterations, qp2.iterations),
        )
