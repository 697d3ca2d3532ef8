"""The readable Python path's backend: what both controllers' Python backends share (:class:`PythonBackend`).

A controller's backend owns the solvers and runs one tick (:mod:`controller.controller_base`: ``solve(q, task, dt)``
→ :class:`~controller.controller_base.Solved`). The Python backends are :class:`PythonBackend` subclasses, one per
controller (:class:`~controller.vkc_controller.PythonVKCBackend`, Tables 1-2;
:class:`~controller.master_slave.PythonMasterSlaveBackend`, Table 3): their OSQP workspaces
(:class:`~controller.qp.QPWorkspace`) and rows. This base holds what the two share: the held relative pose as the
rows read it, ``χ_0`` and the measures at reset, the scaled limits, the base drive's helpers, the manipulability
gradient's coefficients, the fallback (the last command) and the test entry point (:meth:`qp_data`). The compiled
twin of all of it is :class:`~controller.native.CompiledBackend`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controller.config import ControllerConfig
from controller.controller_base import GAMMA_FLOOR, VKC_DET_FLOOR, Solved
from controller.errors import ConfigError
from controller.kinematics import RobotKinematics
from controller.limits import JointVelocityBounds
from controller.manipulability import vkc_gradient_factor_14, vkc_manipulability_13
from controller.qp import QPWorkspace
from controller.rotations import quat_fast
from controller.rows import relative_rows
from controller.tasks import RelativePose
from controller.tick import Tick, TickKinematics


class ScaledLimits(NamedTuple):
    """The limits a configuration derives from the model's (:func:`scaled_limits`), in the QPs' units."""

    #: base velocity bounds in its QP axes (3,) [m/s, m/s, rad/s] (a differential base: none sideways)
    base_max: np.ndarray
    arm_v_max: np.ndarray  #: joint velocity limits of both arms (2n,) [rad/s]
    vkc_max: np.ndarray  #: VKC joint velocity bounds (6,) [m/s ×3, rad/s ×3]
    joint_bounds: JointVelocityBounds  #: the arms' position limits, less their margin, as velocity bounds
    half_track: float | None  #: a differential base's b/2 [m] (None: holonomic)
    rim_max: float | None  #: a differential base's wheel rim speed bound r ω_max [m/s] (None: holonomic)


def scaled_limits(kin: RobotKinematics, config: ControllerConfig) -> ScaledLimits:
    """The velocity and position limits of ``kin`` as ``config`` scales them (``velocity_limit_scale``,
    ``vkc_velocity_limit``, ``position_limit_margin``, ``position_limit_gain``): computed once per configuration, for
    both backends (the compiled core takes them as arrays, :func:`controller.native.config_dict`)."""
    c = config
    base_max = kin.v_max[:3] * c.velocity_limit_scale
    half_track = rim_max = None
    if kin.base_type == "differential":
        base_max[1] = 0.0  # bounds in base axes: forward, sideways (none), yaw
        d = kin.description
        half_track = 0.5 * d.base_wheel_separation  # b/2 [m]
        rim_max = d.base_wheel_radius * d.base_wheel_velocity_limit * c.velocity_limit_scale  # r ω_max [m/s]
    arm_v_max = kin.v_max[3:] * c.velocity_limit_scale
    joint_bounds = JointVelocityBounds(
        kin.q_lower[3:].copy(), kin.q_upper[3:].copy(), arm_v_max, c.position_limit_margin, c.position_limit_gain
    )
    vkc_max = np.asarray(c.vkc_velocity_limit, dtype=float)
    return ScaledLimits(base_max, arm_v_max, vkc_max, joint_bounds, half_track, rim_max)


def posture_scale(config: ControllerConfig) -> list[float]:
    """The VKC posture term's linear-cost factor ``−2 k_p Q_χ`` (6,): QP 1's objective ``‖χ̇ − k_p (χ_0 − χ)‖²_{Q_χ}``
    gives ``q_χ = −2 k_p Q_χ (χ_0 − χ)`` per tick (``vkc_posture_gain`` k_p, ``vkc_weight`` Q_χ)."""
    return [-2.0 * config.vkc_posture_gain * w for w in config.vkc_weight]


def _check_qp_solver(config: ControllerConfig) -> None:
    """The Python path runs OSQP only (the reference): ``ControllerConfig.qp_solver`` other than ``"osqp"`` is the
    compiled core's, refused here by name."""
    if config.qp_solver != "osqp":
        raise ConfigError(
            f"ControllerConfig.qp_solver={config.qp_solver!r} runs on the compiled backend only (the Python backend"
            " solves with OSQP, the reference); use backend='compiled' or qp_solver='osqp'"
        )


class PythonBackend:
    """The Python path's shared state and helpers (module docstring). A subclass builds its workspaces, then calls
    :meth:`_write_weights` and :meth:`_write_constant_bounds`, and implements ``solve(q, task, dt)``."""

    name = "python"
    #: whether the manipulability term is the VKC controller's (13)-(14) (else Yoshikawa's (12), master-slave)
    _vkc = True

    def __init__(self, kin: RobotKinematics, tick: TickKinematics, config: ControllerConfig):
        _check_qp_solver(config)
        self.kin = kin
        self.tick = tick
        self._config = config
        self._relative_Q = (1.0, 0.0, 0.0, 0.0)
        self._last_qdot = np.zeros(kin.nq)
        self._last_chi_dot = np.zeros(6)
        self._differential = kin.base_type == "differential"
        self._yaw_cs = (1.0, 0.0)  # (cos ψ, sin ψ) of this tick's base yaw (a differential base's axes)
        self._scale_limits()

    # ------------------------------------------------------------------ the backend's verbs
    def reset(self, q0: np.ndarray) -> tuple[RelativePose, np.ndarray]:
        """Solvers as freshly set up, no last command; ``(the relative pose of the hands, χ_0)`` measured at ``q0``."""
        t = self.tick.compute(q0)
        rel = RelativePose(t.p12, t.R_te1.T @ t.R_te2)
        self.set_relative(rel)
        chi0 = self.set_chi0(t)
        self._last_qdot = np.zeros(self.kin.nq)
        self._last_chi_dot = np.zeros(6)
        for qp in self._workspaces():
            qp.reset()
        return rel, chi0

    def set_relative(self, rel: RelativePose) -> None:
        """Hold the relative pose ``rel`` of the hands (rows (9-10))."""
        self._relative_Q = quat_fast(rel.R_e1e2.tolist())
        self._relative_p = rel.p_e1e2.tolist()

    def set_chi0(self, t: Tick) -> np.ndarray:
        """The nominal values taken at reset: ``χ_0`` (returned) and each arm's ``|γ_i(q_0)|``, ``|γ_vi(q_0)|``."""
        chi0 = t.chi.copy()
        self._chi0_list = t.chi_list
        self._gamma0 = t.gamma_list
        self._gamma_v0 = tuple(-vkc_manipulability_13(d, t.det_tv2) for d in t.det_list)
        return chi0

    def set_config(self, config: ControllerConfig) -> None:
        """Swap weights/gains/limits: the QPs' ``P`` values in place, the settings OSQP lets change after set-up."""
        _check_qp_solver(config)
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

    def capture(self, on: bool) -> None:
        """Keep a copy of each QP's data from the next tick on (:meth:`qp_data`)."""
        for qp in self._workspaces():
            qp.capture = on

    def qp_data(self, cmd) -> dict:
        """:meth:`~controller.controller_base.ControllerBase.qp_data` of the tick that returned ``cmd``."""
        qps = self._workspaces()
        t = cmd._tick
        return {
            "qp1": qps[0].take_captured(),
            "qp2": qps[1].take_captured() if len(qps) > 1 else None,
            "gradient": TickKinematics.scaled_trace_contractions(t).ravel(),
            "gradient_coefficients": np.array(self._gradient_coefficients(t, True)) if self._vkc else None,
        }

    # ------------------------------------------------------------------ for the subclasses
    def _workspaces(self) -> tuple[QPWorkspace, ...]:
        raise NotImplementedError

    def _write_weights(self) -> None:
        raise NotImplementedError

    def _set_yaw(self, q: np.ndarray) -> None:
        """A differential base's axes at this tick's yaw ``q[2]``."""
        if self._differential:
            yaw = float(q[2])
            self._yaw_cs = (math.cos(yaw), math.sin(yaw))

    def _done(self, qdot, chi_dot, flag, qp_statuses, measures, its, errs, t) -> Solved:
        """This tick's :class:`~controller.controller_base.Solved`; ``qdot`` and ``chi_dot`` become read-only and the
        last command (the fallback's base)."""
        qdot.setflags(write=False)
        chi_dot.setflags(write=False)
        self._last_qdot = qdot
        self._last_chi_dot = chi_dot
        return Solved(qdot, chi_dot, flag, qp_statuses, measures, its, errs, t)

    def _scale_limits(self) -> None:
        lim = scaled_limits(self.kin, self._config)
        self._base_max = lim.base_max
        if self._differential:
            self._half_track, self._rim_max = lim.half_track, lim.rim_max
        self._arm_v_max = lim.arm_v_max
        self._vkc_max = lim.vkc_max
        self._base_max_list = self._base_max.tolist()
        self._joint_bounds = lim.joint_bounds
        self._vkc_max_list = self._vkc_max.tolist()
        self._write_constant_bounds()

    def _write_constant_bounds(self) -> None:
        """Bounds that change only with the configuration (base and VKC velocity limits)."""

    def _gradient_coefficients(self, t: Tick, vkc: bool) -> tuple[float, float]:
        """``(c_1, c_2)`` with the objective's manipulability term ``Σ_i c_i (|γ_i| g_i) · q̇_i``, ``|γ_i| g_i`` the
        stable contraction :meth:`~controller.tick.TickKinematics.scaled_trace_contractions` (``∂γ_i/∂q = −|γ_i| g_i``,
        ``∂γ_vi/∂q = −2|γ_i|/det(J_tv)² · |γ_i| g_i``), for ``config.manipulability_gain_scaling``:

        * ``"paper"``: ``λ ∇γ_vi`` (VKC, (13)) or ``λ ∇γ_i`` (master-slave, (12));
        * ``"reset"``: ``λ ∇γ_vi / (2|γ_vi(q_0)|)`` or ``λ ∇γ_i / |γ_i(q_0)|`` (each arm's value at reset, floored
          at :data:`GAMMA_FLOOR` so that a reset at a singular arm gives a large but finite gain), with
          ``det(J_tv)²`` in ``∇γ_vi`` floored at :data:`VKC_DET_FLOOR` (the VKC wrist's own singularity).
        """
        c = self._config
        lam = c.manipulability_gain
        paper = c.manipulability_gain_scaling == "paper"
        if vkc:
            if paper:  # ∂γ_vi/∂q per unit of |γ_i| g_i, times λ
                return tuple(lam * vkc_gradient_factor_14(g, t.det_tv2) for g in t.gamma_list)
            det = max(t.det_tv2, VKC_DET_FLOOR)
            base = [lam * vkc_gradient_factor_14(g, det) for g in t.gamma_list]
            return tuple(b / (2.0 * max(g0, GAMMA_FLOOR**2)) for b, g0 in zip(base, self._gamma_v0, strict=True))
        if paper:
            return -lam, -lam
        return tuple(-lam / max(g0, GAMMA_FLOOR) for g0 in self._gamma0)

    def _base_columns_to_base_axes(self, A: np.ndarray) -> None:
        """Differential base: ``A[:, :2] ← A[:, :2] R_z(ψ)`` in place (task rows over ``u_b`` instead of ``q̇_b``)."""
        c, s = self._yaw_cs
        a0 = A[:, 0].copy()
        A[:, 0] = c * a0 + s * A[:, 1]
        A[:, 1] = c * A[:, 1] - s * a0

    def _wheel_rows(self) -> tuple[np.ndarray, float]:
        """Differential base: the wheel rows over ``(v_forward, ψ̇)``, ``[[1, b/2], [1, −b/2]]``, and their bound
        ``r ω_max`` (rows ``|·| ≤ r ω_max``)."""
        h = self._half_track
        return np.array([[1.0, h], [1.0, -h]]), self._rim_max

    def _clip_base(self, u) -> list[float]:
        """A base velocity ``u`` (3,) clipped into its box bounds; for a differential base (``u`` in base axes)
        ``(v_forward, ψ̇)`` is first scaled uniformly into the wheel polygon ``|v_forward| + |ψ̇| b/2 ≤ r ω_max``
        (the box clip after it, which only shrinks components, keeps it there; when the box contains the polygon,
        as TIAGo++'s ctrlrange does, the box clip changes nothing and the command keeps its direction)."""
        bm = self._base_max_list
        u = [float(x) for x in u]
        if self._differential:
            rim = abs(u[0]) + abs(u[2]) * self._half_track  # the faster wheel's rim speed
            if rim > self._rim_max:
                k = self._rim_max / rim
                u[0] *= k
                u[2] *= k
        return [min(max(u[i], -bm[i]), bm[i]) for i in range(3)]

    def _base_velocity_to_world(self, u) -> list[float]:
        """Differential base: ``q̇_b = T(ψ) u_b`` from the base-axes velocity ``u`` (3,)."""
        c, s = self._yaw_cs
        return [c * u[0] - s * u[1], s * u[0] + c * u[1], u[2]]

    def _arm_limits(self, q, dt, out=None):
        """Arm joint velocity bounds (:func:`~controller.limits.joint_velocity_bounds`), written into ``out``."""
        return self._joint_bounds(q[3:], dt, out)

    def _relative_rows(self, t: Tick):
        c = self._config
        return relative_rows(
            t, self._relative_p, self._relative_Q, c.gain_relative_translation, c.gain_relative_orientation
        )

    def _fallback(self, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        k = self._config.fallback_scale
        qdot = k * self._last_qdot
        if self._differential:  # clip in base axes at this tick's yaw (no sideways velocity), then back
            c, s = self._yaw_cs
            u = np.array([c * qdot[0] + s * qdot[1], c * qdot[1] - s * qdot[0], qdot[2]])
            qdot[:3] = self._base_velocity_to_world(self._clip_base(u))
        else:
            qdot[:3] = np.minimum(np.maximum(qdot[:3], -self._base_max), self._base_max)
        qdot[3:] = np.minimum(np.maximum(qdot[3:], lo), hi)
        return qdot, k * self._last_chi_dot
