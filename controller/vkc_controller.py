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
from controller.tick import (
    Tick,
    TickKinematics,
    matmul3,
    matvec3,
    qerror_fast,
    qerror_feedforward_times,
    qerror_rows,
    quat_fast,
    trace_contraction,
)
from controller.vkc import VirtualKinematicChain


@dataclass(frozen=True, eq=False)
class ControlCommand:
    """One tick's output. Velocities are joint velocities [m/s, rad/s]; manipulabilities are positive magnitudes.

    Attributes:
        qdot: all joint velocities in joint order (17,), read-only; ``base_velocity`` (3,: base x, y along the
            world axes [m/s], yaw [rad/s]), ``left_arm_velocity`` and ``right_arm_velocity`` (7, [rad/s]) are views.
        vkc_velocity: ``χ̇`` from QP 1 (6,) [m/s ×3, rad/s ×3] (zeros for the master-slave controller).
        ok: both QPs solved; status: ``"ok"`` or what failed and which fallback was used.
        qp1_status, qp2_status: OSQP status of each QP (``"ok"``, ``"not run"``, or OSQP's status text).
        solve_time_s: wall time of the whole step [s].
        manipulability_left/right: Yoshikawa ``|γ| = det(J_tei J_teiᵀ)^½`` of each arm at ``q``.
        vkc_manipulability_left/right: ``|γ_v1|, |γ_v2|`` of (13).
        qp1_iterations, qp2_iterations: OSQP iterations of each solve.

    Built on access (most callers read them once per many ticks):
        dual_arm_manipulability: :func:`~controller.manipulability.dual_arm_manipulability` of the two arms.
        translation_error: ``t_wv − *t_wv`` [m] (PoseTask; zeros for other tasks).
        orientation_error: ``Δε_tv`` of (5) (PoseTask; zeros otherwise).
        relative_translation_error: ``p_e1e2 − *p_e1e2`` [m]; relative_orientation_error: ``Δε_e1e2``.
        p_wv, R_wv, p_tv, R_tv: the measured pose of the virtual end-effector in the world and in the torso
            (``T_wv``, ``T_tv``: the same as 4×4 homogeneous matrices).
    """

    qdot: np.ndarray
    vkc_velocity: np.ndarray
    ok: bool
    status: str
    qp1_status: str
    qp2_status: str
    solve_time_s: float
    manipulability_left: float
    manipulability_right: float
    vkc_manipulability_left: float
    vkc_manipulability_right: float
    qp1_iterations: int = 0
    qp2_iterations: int = 0
    _errors: tuple = field(default=(0.0,) * 12, repr=False)  # the four error vectors' components, Python floats
    _tick: Tick | None = field(default=None, repr=False)

    @property
    def base_velocity(self) -> np.ndarray:
        return self.qdot[BASE]

    @property
    def left_arm_velocity(self) -> np.ndarray:
        return self.qdot[LEFT_ARM]

    @property
    def right_arm_velocity(self) -> np.ndarray:
        return self.qdot[RIGHT_ARM]

    @functools.cached_property
    def translation_error(self) -> np.ndarray:
        return self._vector(0)

    @functools.cached_property
    def orientation_error(self) -> np.ndarray:
        return self._vector(3)

    @functools.cached_property
    def relative_translation_error(self) -> np.ndarray:
        return self._vector(6)

    @functools.cached_property
    def relative_orientation_error(self) -> np.ndarray:
        return self._vector(9)

    def _vector(self, start: int) -> np.ndarray:
        v = np.array(self._errors[start : start + 3])
        v.setflags(write=False)
        return v

    @functools.cached_property
    def dual_arm_manipulability(self) -> float:
        return math.nan if self._tick is None else TickKinematics.dual_arm(self._tick)

    @functools.cached_property
    def p_wv(self) -> np.ndarray:
        return self._pose("p_wv", np.zeros(3))

    @functools.cached_property
    def R_wv(self) -> np.ndarray:
        return self._pose("R_wv", np.eye(3))

    @functools.cached_property
    def p_tv(self) -> np.ndarray:
        return self._pose("p_tv", np.zeros(3))

    @functools.cached_property
    def R_tv(self) -> np.ndarray:
        return self._pose("R_tv", np.eye(3))

    def _pose(self, name: str, default: np.ndarray) -> np.ndarray:
        value = default if self._tick is None else getattr(self._tick, name)  # a fresh array per tick
        value.setflags(write=False)
        return value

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
    random near-limit test (mean 31/132 vs 44/251 iterations, 0 vs 1 failure in 1,500 ticks).

    Initial ρ = 0.01 and relaxation α = 1.2 (OSQP's defaults: 0.1 and 1.6), measured over 3,000 ticks each of the
    Sec. 6.3 reference (kinematic loop), of a TableCarry episode (its recorded (q, task) sequence replayed) and of
    the random near-limit stress test (mean iterations QP 1 / QP 2, failures):

    ============  ==============  ==============  ====================
    ρ, α          Sec. 6.3        TableCarry      near-limit stress
    ============  ==============  ==============  ====================
    0.1, 1.6      15.1 / 15.4     17.7 / 26.7     28 / 221, 2 failed
    0.01, 1.6     10.3 / 10.5     12.9 / 26.5     27 / 232, 0 failed
    0.01, 1.2     5.0 / 6.2       7.4 / 11.6      19 / 300, 2 failed
    0.01, 1.0     5.0 / 6.6       5.0 / 8.5       19 / 596, 199 failed
    ============  ==============  ==============  ====================

    so α = 1.2 halves the iterations of normal operation (commands within 4e-6 of the defaults') at the price of
    2 in 3,000 stress-test ticks ending in the documented fallback (random configurations at the joint limits with
    nearly singular arms, where even the defaults need hundreds of iterations). Adaptive ρ stays on (every 50
    iterations, OSQP 1.x's iteration-based default, so solves are deterministic): without it the hard cases hit
    the iteration cap almost every tick. Termination is checked every 5
    iterations; no polishing (warm-started ADMM at 1e-6 is accurate enough for velocities).
    """
    return {
        "eps_abs": config.eps_abs,
        "eps_rel": config.eps_rel,
        "max_iter": config.max_iter,
        "rho": 0.01,
        "alpha": 1.2,
        "polishing": False,
        "warm_starting": True,
        "verbose": False,
        "check_termination": 5,
        "scaling": 0,
        "adaptive_rho": True,
        "adaptive_rho_interval": 50,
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


def joint_velocity_bounds(q, q_lower, q_upper, v_max, margin, gain, dt):
    """Joint velocity bounds that also keep the positions inside their limits at the next tick.

    ``q̇ ≤ min(v_max, k (q_max − m − q), (q_max − m − q)/dt)`` (and symmetrically below), so a joint approaches its
    margin exponentially and an integrated step never crosses it. Both bounds are clipped to ``[−v_max, v_max]``;
    a joint already outside its limits gets bounds that move it back; where the bounds would cross (a range
    narrower than the margins) the lower bound collapses onto the upper one, so always ``lower ≤ upper``.
    """
    return JointVelocityBounds(q_lower, q_upper, v_max, margin, gain)(q, dt)


class JointVelocityBounds:
    """:func:`joint_velocity_bounds` with the limits, margin, gain and velocity limits fixed (the per-tick path).

    With ``r = q_max − m − q`` (upper) and ``r = q_min + m − q`` (lower), both rows at once:
    ``min(k r, r/dt) = r · (min(k, 1/dt) if r ≥ 0 else max(k, 1/dt))`` and
    ``max(k r, r/dt) = r · (min(k, 1/dt) if r ≤ 0 else max(k, 1/dt))``.
    """

    _SIGN = np.array([[1.0], [-1.0]])

    def __init__(self, q_lower, q_upper, v_max, margin: float, gain: float):
        self._limits = np.array((np.asarray(q_upper) - margin, np.asarray(q_lower) + margin))  # (2, n)
        self._v_max = np.asarray(v_max, dtype=float)
        self._neg_v_max = -self._v_max
        self._gain = float(gain)

    def __call__(self, q, dt: float, out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` at ``q``; with ``out`` (2×n, e.g. a QP's ``lu`` columns) written there as its rows."""
        room = self._limits - q  # [room up; room down]
        inv_dt = 1.0 / dt
        slow, fast = min(self._gain, inv_dt), max(self._gain, inv_dt)
        X = room * np.where(room * self._SIGN >= 0.0, slow, fast)  # [upper; lower] before the velocity limits
        if out is None:
            out = np.empty_like(X)
        np.minimum(np.maximum(X, self._neg_v_max), self._v_max, out=out[::-1])
        lo, hi = out[0], out[1]
        np.minimum(lo, hi, out=lo)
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
        t = self.tick.compute(q0)
        self._set_relative(RelativePose(t.p12, t.R_te1.T @ t.R_te2))
        self._set_chi0(t)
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
        self._base_max_list = self._base_max.tolist()
        self._joint_bounds = JointVelocityBounds(
            self._q_lo, self._q_hi, self._arm_v_max, c.position_limit_margin, c.position_limit_gain
        )
        self._vkc_max_list = self._vkc_max.tolist()
        self._write_constant_bounds()

    def _write_constant_bounds(self) -> None:
        """Bounds that change only with the configuration (base and VKC velocity limits)."""

    def _set_chi0(self, t: Tick) -> None:
        self._chi0 = t.chi.copy()
        self._chi0_list = t.chi_list

    def _set_relative(self, rel: RelativePose) -> None:
        self._relative = rel
        self._relative_Q = quat_fast(rel.R_e1e2.tolist())
        self._relative_p = rel.p_e1e2.tolist()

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
            self._set_chi0(self.tick.compute(q))
        return q, dt

    def _arm_limits(self, q, dt, out=None):
        """Velocity bounds of the 14 arm joints (:func:`joint_velocity_bounds`), written into ``out`` if given."""
        return self._joint_bounds(q[3:], dt, out)

    def _relative_rows(self, t: Tick):
        c = self._config
        return relative_rows(
            t, self._relative_p, self._relative_Q, c.gain_relative_translation, c.gain_relative_orientation
        )

    def _command(self, qdot, chi_dot, ok, status, s1, s2, t0, t: Tick, gamma_v, errs, its) -> ControlCommand:
        """The command of this tick (``qdot`` and ``chi_dot`` become read-only; ``gamma_v`` = (γ_v1, γ_v2) negative
        as in (13); ``errs`` the twelve error components)."""
        qdot.setflags(write=False)
        chi_dot.setflags(write=False)
        self._last_qdot = qdot
        self._last_chi_dot = chi_dot
        d1, d2 = t.det_list
        return ControlCommand(
            qdot,
            chi_dot,
            ok,
            status,
            s1,
            s2,
            time.perf_counter() - t0,
            math.sqrt(d1),
            math.sqrt(d2),
            -gamma_v[0],
            -gamma_v[1],
            its[0],
            its[1],
            errs,
            t,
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
        pat2.data[pat2.entries(np.arange(12), 14 + np.arange(12))] = -1.0
        pat2.data[pat2.entries(12 + np.arange(6), 26 + np.arange(6))] = -1.0
        pat2.data[pat2.entries(18 + np.arange(14), np.arange(14))] = 1.0
        self._write_weights()
        self._write_constant_bounds()
        # CSC data is column-major: column j of QP 1 holds rows (0-5 task, 6+j bound), column j of QP 2 holds
        # rows (its arm's six VKC rows, 12-17 relative, 18+j bound). So the first 63 (182) data entries, read as
        # 7×9 (13×14) column-major views, are the task block (the VKC + relative blocks) in place: a tick writes
        # its rows straight into OSQP's data vector.
        self._D1 = _column_major_view(pat1, rows_per_column=7, columns=9)
        self._D2 = _column_major_view(pat2, rows_per_column=13, columns=14)
        expect1 = [[*range(6), 6 + j] for j in range(9)]
        expect2 = [[*(range(6) if j < 7 else range(6, 12)), *range(12, 18), 18 + j] for j in range(14)]
        _check_column_rows(pat1, expect1)
        _check_column_rows(pat2, expect2)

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
        self._posture_scale = [-2.0 * c.vkc_posture_gain * w for w in c.vkc_weight]
        if c.vkc_posture_gain == 0.0:
            self._qp1.q[3:9] = 0.0  # no posture term: the linear cost on χ̇ stays zero (written per tick otherwise)

    # ------------------------------------------------------------------ the tick
    def step(self, q, task, dt: float) -> ControlCommand:
        """One control tick: kinematics → QP 1 → QP 2 → command (see the module docstring)."""
        t0 = time.perf_counter()
        q, dt = self._check_inputs(q, task, dt)
        c = self._config
        t = self.tick.compute(q)

        # ---- QP 1 (Table 1) over [q̇_b, χ̇, ν]; the base does not turn v relative to the torso
        A_task, b_task, err_t, err_o = vkc_task_rows(task, c, t)
        qp1 = self._qp1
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
        lo, hi = self._arm_limits(q, dt, qp2.lu[:, 18:32])
        A_rel, b_rel, err_rp, err_ro = self._relative_rows(t)
        errs = (*err_t, *err_o, *err_rp, *err_ro)
        # manipulability (13) of both arms: γ_vi = −det(J_i J_iᵀ)/det(J_tv)² (its gradient (14) below)
        d1, d2 = t.det_list
        gamma_v = (-d1 / t.det_tv2, -d2 / t.det_tv2)
        x1, ok1, s1 = qp1.solve()
        if not ok1:
            qdot, chi_dot = self._fallback(lo, hi)
            status = f"qp1 failed ({s1}): last command × {c.fallback_scale:g}"
            return self._command(qdot, chi_dot, False, status, s1, "not run", t0, t, gamma_v, errs, (qp1.iterations, 0))
        u = x1[:9].tolist()
        bm, vm = self._base_max_list, self._vkc_max_list
        qdot_b = [min(max(u[i], -bm[i]), bm[i]) for i in range(3)]
        chi_dot = [min(max(u[3 + i], -vm[i]), vm[i]) for i in range(6)]

        # ---- QP 2 (Table 2) over [q̇_1, q̇_2, ν_vkc, ν_rel]
        # (8): V_tv = J_tv χ̇ moved to each tool origin, V_tei = [v_tv + ω_tv × (t_tei − t_tv); ω_tv]
        wx, wy, wz = matvec3(t.J_ang, chi_dot[3:])
        vx, vy, vz = chi_dot[:3]
        cx, cy, cz = t.tv
        rows = []
        for px, py, pz in (t.t1, t.t2):
            rx, ry, rz = px - cx, py - cy, pz - cz
            rows += (vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx, wx, wy, wz)
        rows += b_rel
        D2 = self._D2
        D2[0:6] = t.J_arms
        D2[6:12] = A_rel
        qp2.A_changed = True
        qp2.lu[:, 0:18] = rows
        # (14): ∂γ_vi/∂q = 2 γ_vi g_i, in the objective with weight λ
        q2 = qp2.q
        q2[0:14] = trace_contraction(t.Z)
        q2[0:7] *= 2.0 * c.manipulability_gain * gamma_v[0]
        q2[7:14] *= 2.0 * c.manipulability_gain * gamma_v[1]
        x2, ok2, s2 = qp2.solve()
        if not ok2:
            qdot, chi_fb = self._fallback(lo, hi)
            status = f"qp2 failed ({s2}): last command × {c.fallback_scale:g}"
            its = (qp1.iterations, qp2.iterations)
            return self._command(qdot, chi_fb, False, status, s1, s2, t0, t, gamma_v, errs, its)
        qdot = np.empty(NQ)
        qdot[0:3] = qdot_b
        np.minimum(np.maximum(x2[:14], lo), hi, out=qdot[3:])
        its = (qp1.iterations, qp2.iterations)
        return self._command(qdot, np.array(chi_dot), True, "ok", s1, s2, t0, t, gamma_v, errs, its)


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
