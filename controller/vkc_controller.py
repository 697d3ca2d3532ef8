"""The two-QP VKC whole-body controller (Tables 1-2, Algorithm 1 of the paper).

Per tick (:meth:`VKCController.step`):

1. one kinematics pass at the measured ``q``: tool frames, their torso-relative Jacobians ``J_te1, J_te2``;
2. re-anchor the VKC to the measured tool frames (``χ`` from the virtual end-effector ``v``), evaluate ``J_tv`` and
   the base-VKC Jacobian ``C`` of the extended chain;
3. **QP 1** over ``[q̇_b (3), χ̇ (6), ν (6)]``: the task rows (pose (6-7), velocity ``C u = V_bv*``, or admittance
   (19)) with slack, base and VKC velocity bounds, objective ``q̇_bᵀQ_b q̇_b + χ̇ᵀQ_χ χ̇ + νᵀQ_ν ν`` (with
   ``vkc_posture_gain`` k_p > 0 the VKC term is ``‖χ̇ − k_p (χ_0 − χ)‖²_{Q_χ}``, χ_0 taken at :meth:`reset`);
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

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from controller.config import ControllerConfig
from controller.errors import ConfigError, InputError, TaskError
from controller.kinematics import BASE, LEFT_ARM, NQ, RIGHT_ARM, RobotKinematics
from controller.qp import QPWorkspace
from controller.tasks import TASK_TYPES, AdmittanceTask, PoseTask, RelativePose, VelocityTask
from controller.tick import Tick, TickKinematics, qerror_fast, qerror_feedforward_times, quat_fast
from controller.vkc import VirtualKinematicChain, relative_pose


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
        p_wv, R_wv, p_tv, R_tv: the measured pose of the virtual end-effector in the world and in the torso
            (``T_wv``, ``T_tv``: the same as 4×4 homogeneous matrices, built on access).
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
    _dual_arm: object = field(default=math.nan, repr=False)  # a float, or the Tick to compute it from on access
    translation_error: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation_error: np.ndarray = field(default_factory=lambda: np.zeros(3))
    relative_translation_error: np.ndarray = field(default_factory=lambda: np.zeros(3))
    relative_orientation_error: np.ndarray = field(default_factory=lambda: np.zeros(3))
    p_wv: np.ndarray = field(default_factory=lambda: np.zeros(3))
    R_wv: np.ndarray = field(default_factory=lambda: np.eye(3))
    p_tv: np.ndarray = field(default_factory=lambda: np.zeros(3))
    R_tv: np.ndarray = field(default_factory=lambda: np.eye(3))
    qp1_iterations: int = 0
    qp2_iterations: int = 0

    @functools.cached_property
    def dual_arm_manipulability(self) -> float:
        """:func:`~controller.manipulability.dual_arm_manipulability` of the two arms at ``q`` (computed on first
        access from this tick's Cholesky factors: most callers read it once per many ticks)."""
        d = self._dual_arm
        return float(d) if isinstance(d, (int, float)) else TickKinematics.dual_arm(d)

    @property
    def T_wv(self) -> np.ndarray:
        """Pose of v in the world (4×4)."""
        return _homogeneous(self.R_wv, self.p_wv)

    @property
    def T_tv(self) -> np.ndarray:
        """Pose of v in the torso (4×4)."""
        return _homogeneous(self.R_tv, self.p_tv)


def _homogeneous(R, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def solver_settings(config: ControllerConfig) -> dict:
    """OSQP settings shared by every QP of both controllers.

    Tolerances and the iteration cap come from the config (1e-6, see :mod:`controller.qp`). Ruiz scaling is off:
    the rows are velocities of order 1, and measured with scaling off OSQP needs fewer iterations both on the
    Sec. 6.3 reference (15/24 vs 18/20 per QP, 87 vs 129 µs of OSQP time per tick) and in the hard cases of the
    random near-limit test (mean 31/132 vs 44/251 iterations, 0 vs 1 failure in 1,500 ticks). Adaptive ρ stays on:
    without it those hard cases hit the iteration cap almost every tick. Termination is checked every 5
    iterations; no polishing (warm-started ADMM at 1e-6 is accurate enough for velocities).
    """
    return {
        "eps_abs": config.eps_abs,
        "eps_rel": config.eps_rel,
        "max_iter": config.max_iter,
        "polishing": False,
        "warm_starting": True,
        "verbose": False,
        "check_termination": 5,
        "scaling": 0,
        "adaptive_rho": True,
    }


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
        return A, task.V_bv, _ZERO3, _ZERO3
    if isinstance(task, AdmittanceTask):
        V_v = task.h_v / np.asarray(config.admittance_damping)
        b = np.empty(6)
        b[:3] = R_wv @ V_v[:3]
        b[3:] = R_wv @ V_v[3:]
        return J_v, b, _ZERO3, _ZERO3
    raise TaskError(
        f"unknown task type {type(task).__name__!r}; valid task types: {', '.join(t.__name__ for t in TASK_TYPES)}"
    )


_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


def relative_rows(t: Tick, p_des: np.ndarray, Q_des, gain_translation: float, gain_orientation: float):
    """The relative-pose rows (9-10) over ``[q̇_1; q̇_2]`` from a :class:`~controller.tick.Tick` (fast path of
    :func:`~controller.vkc.relative_pose_rows`, equal to it): ``(A 6×14, b 6, Δp_12, Δε_12)``."""
    X = t.R_te1.T @ t.J_arms.reshape(2, 3, 14)  # R_1ᵀ [v_1 v_2], R_1ᵀ [ω_1 ω_2]
    err_o, M, _ = qerror_fast(t.Q12, Q_des)
    p12 = t.p12
    x, y, z = p12.tolist()
    S = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    A = np.empty((6, 14))
    A[:3, :7] = S @ X[1, :, :7] - X[0, :, :7]
    A[:3, 7:] = X[0, :, 7:]
    A[3:] = M @ X[1]
    A[3:, :7] *= -1.0
    err_p = p12 - p_des
    b = np.empty(6)
    b[:3] = -gain_translation * err_p
    b[3:] = -gain_orientation * err_o
    return A, b, err_p, err_o


def joint_velocity_bounds(q, q_lower, q_upper, v_max, margin, gain, dt):
    """Joint velocity bounds that also keep the positions inside their limits at the next tick.

    ``q̇ ≤ min(v_max, k (q_max − m − q), (q_max − m − q)/dt)`` (and symmetrically below), so a joint approaches its
    margin exponentially and an integrated step never crosses it. Both bounds are clipped to ``[−v_max, v_max]``;
    a joint already outside its limits gets bounds that move it back; where the bounds would cross (a range
    narrower than the margins) the lower bound collapses onto the upper one, so always ``lower ≤ upper``.
    """
    room_up = q_upper - margin - q
    room_lo = q_lower + margin - q
    hi = np.minimum(gain * room_up, room_up / dt)
    lo = np.maximum(gain * room_lo, room_lo / dt)
    hi = np.minimum(np.maximum(hi, -v_max), v_max)
    lo = np.minimum(np.maximum(lo, -v_max), hi)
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
        self.tick = TickKinematics(kin, self.vkc.T_bt)
        self._config = config
        self._relative: RelativePose | None = None
        self._relative_Q = (1.0, 0.0, 0.0, 0.0)
        self._last_qdot = np.zeros(NQ)
        self._last_chi_dot = np.zeros(6)
        self._chi0: np.ndarray | None = None
        self._q_lo, self._q_hi = kin.q_lower[3:].copy(), kin.q_upper[3:].copy()
        self._scale_limits()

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
        """Restore the initial state: the solvers as freshly set up (OSQP's adapted ρ and warm starts cleared; the
        set-up runs again on the next solve), no last command; measure and hold the hands' relative pose at ``q0``
        and take the VKC's nominal coordinates ``χ_0`` (``vkc_posture_gain``) there. After ``reset`` the same
        inputs give bitwise the same commands as a new controller with the same configuration."""
        q0 = self.kin.check_configuration(q0)
        s = self.kin.compute(q0)
        p12, R12 = relative_pose(s.T_te1, s.T_te2)
        self._set_relative(RelativePose(p12, R12))
        self._chi0 = self.tick.compute(q0).chi.copy()
        self._last_qdot = np.zeros(NQ)
        self._last_chi_dot = np.zeros(6)
        for qp in self._workspaces():
            qp.reset()

    @property
    def nominal_chi(self) -> np.ndarray | None:
        """``χ_0``: the VKC coordinates at the last :meth:`reset` (the target of ``vkc_posture_gain``)."""
        return None if self._chi0 is None else self._chi0.copy()

    def set_config(self, config: ControllerConfig) -> None:
        """Swap weights/gains/limits; updates the QPs' ``P`` values in place (never re-runs OSQP set-up)."""
        self._check_config(config)
        old = self._config
        self._config = config
        self._write_weights()
        self._scale_limits()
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

    def _scale_limits(self) -> None:
        c = self._config
        self._base_max = self.kin.v_max[BASE] * c.velocity_limit_scale
        self._arm_v_max = self.kin.v_max[3:] * c.velocity_limit_scale
        self._vkc_max = np.asarray(c.vkc_velocity_limit, dtype=float)
        self._write_constant_bounds()

    def _write_constant_bounds(self) -> None:
        """Bounds that change only with the configuration (base and VKC velocity limits)."""

    def _set_relative(self, rel: RelativePose) -> None:
        self._relative = rel
        self._relative_Q = quat_fast(rel.R_e1e2.tolist())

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
            if task.relative is not self._relative:
                self._set_relative(task.relative)
        elif self._relative is None:
            self.reset(q)
        if self._chi0 is None:
            self._chi0 = self.tick.compute(q).chi.copy()
        return q, dt

    def _arm_limits(self, q, dt):
        """Velocity bounds of the 14 arm joints (:func:`joint_velocity_bounds`)."""
        c = self._config
        return joint_velocity_bounds(
            q[3:], self._q_lo, self._q_hi, self._arm_v_max, c.position_limit_margin, c.position_limit_gain, dt
        )

    def _relative_rows(self, t: Tick):
        c = self._config
        return relative_rows(
            t, self._relative.p_e1e2, self._relative_Q, c.gain_relative_translation, c.gain_relative_orientation
        )

    def _command(self, qdot, chi_dot, ok, status, s1, s2, t0, t: Tick, gamma_v, errs, its) -> ControlCommand:
        self._last_qdot = qdot
        self._last_chi_dot = chi_dot
        d1, d2 = t.det.tolist()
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
            manipulability_left=math.sqrt(d1),
            manipulability_right=math.sqrt(d2),
            vkc_manipulability_left=-float(gamma_v[0]),
            vkc_manipulability_right=-float(gamma_v[1]),
            _dual_arm=t,
            translation_error=errs[0],
            orientation_error=errs[1],
            relative_translation_error=errs[2],
            relative_orientation_error=errs[3],
            p_wv=t.p_wv,
            R_wv=t.R_wv,
            p_tv=t.p_tv,
            R_tv=t.R_tv,
            qp1_iterations=its[0],
            qp2_iterations=its[1],
        )

    def _fallback(self, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        k = self._config.fallback_scale
        qdot = k * self._last_qdot
        qdot[BASE] = np.minimum(np.maximum(qdot[BASE], -self._base_max), self._base_max)
        qdot[3:] = np.minimum(np.maximum(qdot[3:], lo), hi)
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
        # ---- QP 1: rows 0-5 task (6×9 dense | −I slack), rows 6-14 bounds on q̇_b, χ̇; slacks are free
        A1 = np.zeros((15, self.N1), dtype=bool)
        A1[:6, :9] = True
        A1[:6, 9:] = np.eye(6, dtype=bool)
        A1[6:15, :9] = np.eye(9, dtype=bool)
        self._qp1 = QPWorkspace(np.eye(self.N1, dtype=bool), A1, settings)
        pat1 = self._qp1.A
        self._i1_task = pat1.index(slice(0, 6), slice(0, 9))
        pat1.data[pat1.entries(np.arange(6), 9 + np.arange(6))] = -1.0
        pat1.data[pat1.entries(6 + np.arange(9), np.arange(9))] = 1.0
        # ---- QP 2: rows 0-11 VKC (8), rows 12-17 relative (9-10), rows 18-31 joint bounds; slacks are free
        A2 = np.zeros((32, self.N2), dtype=bool)
        A2[0:6, 0:7] = True
        A2[6:12, 7:14] = True
        A2[0:12, 14:26] = np.eye(12, dtype=bool)
        A2[12:18, 0:14] = True
        A2[12:18, 26:32] = np.eye(6, dtype=bool)
        A2[18:32, 0:14] = np.eye(14, dtype=bool)
        self._qp2 = QPWorkspace(np.eye(self.N2, dtype=bool), A2, settings)
        pat2 = self._qp2.A
        self._i2_J1 = pat2.index(slice(0, 6), slice(0, 7))
        self._i2_J2 = pat2.index(slice(6, 12), slice(7, 14))
        self._i2_rel = pat2.index(slice(12, 18), slice(0, 14))
        pat2.data[pat2.entries(np.arange(12), 14 + np.arange(12))] = -1.0
        pat2.data[pat2.entries(12 + np.arange(6), 26 + np.arange(6))] = -1.0
        pat2.data[pat2.entries(18 + np.arange(14), np.arange(14))] = 1.0
        self._write_weights()
        self._write_constant_bounds()
        self._J_omega_tv = np.zeros((3, 9))  # ω_tv^t over [q̇_b, χ̇]: the base does not turn v relative to the torso

    def _workspaces(self):
        return (self._qp1, self._qp2)

    def _write_constant_bounds(self) -> None:
        if hasattr(self, "_qp1"):
            self._qp1.l[6:9], self._qp1.u[6:9] = -self._base_max, self._base_max
            self._qp1.l[9:15], self._qp1.u[9:15] = -self._vkc_max, self._vkc_max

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
        self._posture_scale = -2.0 * c.vkc_posture_gain * np.asarray(c.vkc_weight)
        self._posture_on = getattr(self, "_posture_on", False)

    # ------------------------------------------------------------------ the tick
    def step(self, q, task, dt: float) -> ControlCommand:
        """One control tick: kinematics → QP 1 → QP 2 → command (see the module docstring)."""
        t0 = time.perf_counter()
        q, dt = self._check_inputs(q, task, dt)
        c = self._config
        t = self.tick.compute(q)

        # ---- QP 1 (Table 1) over [q̇_b, χ̇, ν]; the base does not turn v relative to the torso
        J_omega_tv = self._J_omega_tv
        J_omega_tv[:, 6:] = t.J_tv_ang
        A_task, b_task, err_t, err_o = task_rows(task, c, t.C, J_omega_tv, t.p_wv, t.R_wv, t.Q_tv, t.R_wb)
        qp1 = self._qp1
        qp1.A.data[self._i1_task] = A_task.ravel()
        qp1.A_changed = True
        qp1.l[:6] = b_task
        qp1.u[:6] = b_task
        k_p = c.vkc_posture_gain
        if k_p > 0.0:
            # ‖χ̇ − k_p (χ_0 − χ)‖²_{Q_χ} = χ̇ᵀQ_χ χ̇ − 2 k_p (χ_0 − χ)ᵀQ_χ χ̇ + const (angles wrapped to (−π, π])
            d = self._chi0 - t.chi
            d[3:] = np.mod(d[3:] + np.pi, 2.0 * np.pi) - np.pi
            qp1.q[3:9] = self._posture_scale * d
        elif self._posture_on:
            qp1.q[3:9] = 0.0
        self._posture_on = k_p > 0.0
        lo, hi = self._arm_limits(q, dt)
        A_rel, b_rel, err_rp, err_ro = self._relative_rows(t)
        errs = (err_t, err_o, err_rp, err_ro)
        # manipulability (13) and its gradient (14) for both arms: γ_vi = −det(J_i J_iᵀ)/det(J_tv)²
        gamma_v = -t.det / t.det_tv2
        grad_v = (2.0 * gamma_v)[:, None] * self.tick.trace_contractions(t)
        x1, ok1, s1 = qp1.solve()
        if not ok1:
            qdot, chi_dot = self._fallback(lo, hi)
            status = f"qp1 failed ({s1}): last command × {c.fallback_scale:g}"
            return self._command(qdot, chi_dot, False, status, s1, "not run", t0, t, gamma_v, errs, (qp1.iterations, 0))
        qdot_b = np.minimum(np.maximum(x1[0:3], -self._base_max), self._base_max)
        chi_dot = np.minimum(np.maximum(x1[3:9], -self._vkc_max), self._vkc_max)

        # ---- QP 2 (Table 2) over [q̇_1, q̇_2, ν_vkc, ν_rel]
        # (8): V_tv = J_tv χ̇ moved to each tool origin, V_tei = [v_tv + ω_tv × (t_tei − t_tv); ω_tv]
        w_tv = t.J_tv_ang @ chi_dot[3:]
        wx, wy, wz = w_tv.tolist()
        r = np.array((t.p_te1, t.p_te2)) - t.p_tv  # rows: t_tei − t_tv
        v_tools = r @ np.array([[0.0, wz, -wy], [-wz, 0.0, wx], [wy, -wx, 0.0]]) + chi_dot[:3]  # rows: v + ω × r
        qp2 = self._qp2
        data = qp2.A.data
        data[self._i2_J1] = t.J_te1.ravel()
        data[self._i2_J2] = t.J_te2.ravel()
        data[self._i2_rel] = A_rel.ravel()
        qp2.A_changed = True
        l2, u2 = qp2.l, qp2.u
        l2[0:3] = v_tools[0]
        l2[3:6] = w_tv
        l2[6:9] = v_tools[1]
        l2[9:12] = w_tv
        l2[12:18] = b_rel
        u2[0:18] = l2[0:18]
        l2[18:32] = lo
        u2[18:32] = hi
        qp2.q[0:14] = c.manipulability_gain * grad_v.ravel()
        x2, ok2, s2 = qp2.solve()
        if not ok2:
            qdot, chi_fb = self._fallback(lo, hi)
            status = f"qp2 failed ({s2}): last command × {c.fallback_scale:g}"
            its = (qp1.iterations, qp2.iterations)
            return self._command(qdot, chi_fb, False, status, s1, s2, t0, t, gamma_v, errs, its)
        qdot = np.empty(NQ)
        qdot[BASE] = qdot_b
        qdot[3:] = np.minimum(np.maximum(x2[:14], lo), hi)
        return self._command(qdot, chi_dot, True, "ok", s1, s2, t0, t, gamma_v, errs, (qp1.iterations, qp2.iterations))
