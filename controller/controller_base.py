"""What both controllers share (:class:`ControllerBase`): input guards, the held relative pose, limits, fallback
and the command."""

from __future__ import annotations

import math
import time

import numpy as np

from controller.command import ControlCommand
from controller.config import ControllerConfig
from controller.errors import ConfigError, InputError, TaskError
from controller.kinematics import BASE, NQ, RobotKinematics
from controller.limits import JointVelocityBounds
from controller.qp import QPWorkspace
from controller.rows import relative_rows
from controller.tasks import TASK_TYPES, RelativePose
from controller.tick import Tick, TickKinematics, quat_fast
from controller.vkc import VirtualKinematicChain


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
        """Arm joint velocity bounds (:func:`~controller.limits.joint_velocity_bounds`), written into ``out``."""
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
