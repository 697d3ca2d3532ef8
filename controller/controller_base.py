"""What both controllers share (:class:`ControllerBase`): input guards, the held relative pose, limits, fallback
and the command.

The base's drive comes from the robot model (:attr:`~controller.kinematics.RobotKinematics.base_type`). A holonomic
base's QP variables are the world velocities ``q̇_b = (ẋ, ẏ, ψ̇)``, bounded by the base joints' velocity limits. A
differential base cannot move sideways: its QP variables are ``u_b = (v_forward, v_sideways, ψ̇)`` in base axes,
``q̇_b = T(ψ) u_b`` with ``T(ψ) = blockdiag(R_z(ψ)_{2×2}, 1)``, so the base columns of every task row are multiplied
by ``T(ψ)`` (:meth:`ControllerBase._base_columns_to_base_axes`); ``v_forward`` is bounded by the x joint's
velocity limit, ``ψ̇`` by the yaw joint's, and ``v_sideways`` by zero, and the command is ``T(ψ) u_b``: exactly
no sideways velocity. The wheels bound the command too: each QP has two more inequality rows over the base variables,
``|v_forward ± ψ̇ b/2| ≤ r ω_max`` (``r``, ``b``, ``ω_max`` the model's ``vkc_base_wheel_*`` entries, ``ω_max`` ×
``config.velocity_limit_scale``), present from construction (the fixed sparsity pattern); the solution, and the
fallback, are scaled uniformly into that wheel polygon and clipped into the box (:meth:`ControllerBase._clip_base`).
"""

from __future__ import annotations

import math
import time

import numpy as np

from controller.command import ControlCommand
from controller.config import ControllerConfig
from controller.errors import ConfigError, InputError, TaskError, VKCError
from controller.kinematics import RobotKinematics
from controller.limits import JointVelocityBounds
from controller.qp import QPWorkspace
from controller.rotations import quat_fast
from controller.rows import relative_rows
from controller.tasks import TASK_TYPES, RelativePose, check_task_structure, frozen_task, pack_task, unpack_task
from controller.tick import Tick, TickKinematics
from controller.vkc import VirtualKinematicChain

#: Smallest ``|γ(q_0)|`` the ``"reset"`` gain scaling divides by (``|γ_v(q_0)|``: its square) [measure units].
GAMMA_FLOOR = 1e-6
#: Under the ``"reset"`` gain scaling the VKC term of QP 2 takes ``det(J_tv)² = cos² b`` (b the VKC wrist's pitch)
#: no smaller than this: the term's ``1/det(J_tv)²`` is the Z-Y-X wrist's own singularity at ``b = ±π/2``, not the
#: arms', and unbounded it swamps QP 2 (a sustained torque about v's y then stops v turning). 0.25 = cos² 60°, so
#: the term is exact while ``|b| ≤ 60°`` and at most 4× its value at ``b = 0`` beyond. ``"paper"`` stays literal.
VKC_DET_FLOOR = 0.25
#: The most calls the replay log of a controller keeps since its last reset (copy and pickle: the class docstring):
#: 10 minutes at 200 Hz. Beyond it the log is dropped and the controller cannot be copied until its next reset.
REPLAY_MAX_TICKS = 120_000
#: The replay log's memory per tick [bytes]: a PR2 admittance tick logs a tuple, one array of q and the task and dt,
#: 400 bytes (tests/test_controller_base.py measures it against this bound).
REPLAY_BYTES_PER_TICK = 400


def _rebuild(cls, arguments: dict, backend: str, replay: list):
    """A controller equal to one that :meth:`ControllerBase.__reduce__` described: built from its constructor's
    ``arguments``, then the state-changing calls ``replay`` (since its last reset) made again in order. Refuses, with
    :class:`ConfigError`, to rebuild on another backend than the original's (an ``"auto"`` controller unpickled
    where ``controller._core`` is not built would not step like the original)."""
    ctrl = cls(**arguments)
    if ctrl.backend != backend:
        raise ConfigError(
            f"cannot rebuild a {cls.__name__} that ran the {backend} backend: here it runs the {ctrl.backend} one"
        )
    for call in replay:
        getattr(ctrl, call[0])(*call[1:])
    return ctrl


class ControllerBase:
    """What both controllers share: input guards, the held relative pose, limits, fallback and the command.

    **Copy and pickle** (``copy.deepcopy``, ``pickle``, SB3's and Gymnasium's subprocess wrappers): by deterministic
    replay. A controller logs its state-changing calls since its last :meth:`reset` (that reset, its
    ``set_config`` calls and its ``step`` inputs, copied); a copy is a new controller with the same constructor
    arguments that makes those calls again. Its next commands then equal the original's bitwise, on either backend:
    the solvers' warm-start state (OSQP's x, z, y and adapted ρ), which the ``osqp`` package does not expose, is
    recomputed, not transferred. The cost is the replay, one tick per tick logged (measured on a 60 s TableCarry
    episode, 12 000 ticks: CHANGELOG.md), and the log's memory, about :data:`REPLAY_BYTES_PER_TICK` per tick;
    :meth:`reset` empties it. Past :data:`REPLAY_MAX_TICKS` ticks without a reset the log is dropped and copying
    raises :class:`~controller.errors.VKCError` until the next reset (a controller driven for hours without reset
    keeps bounded memory)."""

    def __init__(self, kin: RobotKinematics, config: ControllerConfig | None = None):
        if not isinstance(kin, RobotKinematics):
            raise InputError(f"kin must be a RobotKinematics, got {type(kin).__name__}")
        config = ControllerConfig() if config is None else config
        self._check_config(config)
        self._arguments = {"kin": kin, "config": config}
        self._replay: list | None = []
        self.kin = kin
        self.vkc = VirtualKinematicChain.from_kinematics(kin)
        self.tick = TickKinematics(kin, self.vkc.T_bt)
        self._config = config
        self._relative: RelativePose | None = None
        self._relative_Q = (1.0, 0.0, 0.0, 0.0)
        self._last_qdot = np.zeros(kin.nq)
        self._last_chi_dot = np.zeros(6)
        self._chi0: np.ndarray | None = None
        self._q_lo, self._q_hi = kin.q_lower[3:].copy(), kin.q_upper[3:].copy()
        self._differential = kin.base_type == "differential"
        self._yaw_cs = (1.0, 0.0)  # (cos ψ, sin ψ) of this tick's base yaw (a differential base's axes)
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
        self._last_qdot = np.zeros(self.kin.nq)
        self._last_chi_dot = np.zeros(6)
        for qp in self._workspaces():
            qp.reset()
        self._log_reset(q0)

    @property
    def nominal_chi(self) -> np.ndarray | None:
        """``χ_0``: the VKC coordinates at the last :meth:`reset` (the target of ``vkc_posture_gain``)."""
        return None if self._chi0 is None else self._chi0.copy()

    def set_config(self, config: ControllerConfig) -> None:
        """Swap weights/gains/limits; updates the QPs' ``P`` values in place (never re-runs OSQP set-up)."""
        self._check_config(config)
        old = self._config
        for k in ("rho", "adaptive_rho"):  # OSQP reads them at set-up (adaptive ρ cannot change after it)
            if getattr(old, k) != getattr(config, k):
                raise ConfigError(
                    f"ControllerConfig.{k} cannot change on a running controller ({getattr(old, k)!r} → "
                    f"{getattr(config, k)!r}); build a new controller"
                )
        self._config = config
        self._write_weights()
        self._scale_limits()
        changed = {
            k: getattr(config, k) for k in ("eps_abs", "eps_rel", "max_iter") if getattr(old, k) != getattr(config, k)
        }
        if changed:
            for qp in self._workspaces():
                qp.update_settings(**changed)
        self._log("set_config", config)

    # ------------------------------------------------------------------ copy and pickle (class docstring)
    def __reduce__(self):
        if self._replay is None:
            raise VKCError(
                f"cannot copy or pickle this {type(self).__name__}: it ran more than {REPLAY_MAX_TICKS} ticks since "
                "its last reset, beyond the replay log that a copy is made from; reset() it first"
            )
        return (_rebuild, (type(self), dict(self._arguments), self.backend, list(self._replay)))

    def _log(self, *call) -> None:
        """Append one state-changing call to the replay log (dropped past :data:`REPLAY_MAX_TICKS` ticks)."""
        replay = self._replay
        if replay is not None:
            replay.append(call)
            if len(replay) > REPLAY_MAX_TICKS:
                self._replay = None

    def _log_reset(self, q0: np.ndarray) -> None:
        """A reset starts the log afresh: the configuration it ran under (when not the constructor's), the reset."""
        c = self._config
        self._replay = [] if c is self._arguments["config"] else [("set_config", c)]
        self._replay.append(("reset", q0.copy()))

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
        self._base_max = self.kin.v_max[:3] * c.velocity_limit_scale
        if self._differential:
            self._base_max[1] = 0.0  # bounds in base axes: forward, sideways (none), yaw
            d = self.kin.description
            self._half_track = 0.5 * d.base_wheel_separation  # b/2 [m]
            self._rim_max = d.base_wheel_radius * d.base_wheel_velocity_limit * c.velocity_limit_scale  # r ω_max [m/s]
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
        """The nominal values taken at reset: ``χ_0`` and each arm's ``|γ_i(q_0)|``, ``|γ_vi(q_0)|``."""
        self._chi0 = t.chi.copy()
        self._chi0_list = t.chi_list
        self._gamma0 = t.gamma_list
        self._gamma_v0 = tuple(d / t.det_tv2 for d in t.det_list)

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
                return tuple(-2.0 * lam * g / t.det_tv2 for g in t.gamma_list)
            det = max(t.det_tv2, VKC_DET_FLOOR)
            base = [-2.0 * lam * g / det for g in t.gamma_list]
            return tuple(b / (2.0 * max(g0, GAMMA_FLOOR**2)) for b, g0 in zip(base, self._gamma_v0, strict=True))
        if paper:
            return -lam, -lam
        return tuple(-lam / max(g0, GAMMA_FLOOR) for g0 in self._gamma0)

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
        check_task_structure(task)  # a trusted task's arrays, so that both backends refuse the same way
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
        if self._differential:
            yaw = float(q[2])
            self._yaw_cs = (math.cos(yaw), math.sin(yaw))
        if self._replay is not None:
            parts = pack_task(task)
            if parts is None:  # another dtype or a subclass: a copy of the task itself
                self._log("step", q.copy(), frozen_task(task), dt)
            else:  # one array for q and the task (~1 µs, ~0.3 kB a tick)
                self._log("_replay_step", np.concatenate((q, *parts)), type(task), task.relative, dt)
        return q, dt

    def _replay_step(self, values: np.ndarray, kind, relative, dt: float) -> None:
        """One logged ``step`` again: ``q`` and the task's arrays are views of ``values`` (:func:`pack_task`)."""
        nq = self.kin.nq
        self.step(values[:nq], unpack_task(kind, values[nq:], relative), dt)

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

    def _command(self, qdot, chi_dot, ok, status, s1, s2, t0, t: Tick, gamma_v, errs, its) -> ControlCommand:
        """The command of this tick (``gamma_v`` = (γ_v1, γ_v2) negative as in (13); ``errs`` the twelve error
        components), through :meth:`_emit`."""
        d1, d2 = t.det_list
        measures = (math.sqrt(d1), math.sqrt(d2), -gamma_v[0], -gamma_v[1])
        return self._emit(qdot, chi_dot, ok, status, s1, s2, t0, measures, its, errs, t)

    def _emit(self, qdot, chi_dot, ok, status, s1, s2, t0, measures, its, errs, tick) -> ControlCommand:
        """Both backends' one way out: ``qdot`` and ``chi_dot`` become read-only and the last command (the
        fallback's base); ``measures`` = (|γ_1|, |γ_2|, |γ_v1|, |γ_v2|), ``its`` the two QPs' iterations, ``tick``
        what the command's lazy poses and dual-arm measure are read from."""
        qdot.setflags(write=False)
        chi_dot.setflags(write=False)
        self._last_qdot = qdot
        self._last_chi_dot = chi_dot
        m1, m2, vm1, vm2 = measures
        return ControlCommand(
            qdot, chi_dot, ok, status, s1, s2, time.perf_counter() - t0, m1, m2, vm1, vm2, its[0], its[1], errs, tick
        )

    def _failed_status(self, name: str, status: str) -> str:
        return f"{name} failed ({status}; relaxed attempts failed too): last command × {self._config.fallback_scale:g}"

    def _ok_status(self, clipped_task: bool, clipped_rel: bool, solves) -> str:
        """``"ok"``, or ``"ok: "`` + what was recovered or clipped this tick (``solves``: (name, workspace,
        status) of each QP)."""
        notes = [f"{name} recovered ({status})" for name, qp, status in solves if qp.attempt > 0]
        if clipped_task or clipped_rel:
            lin, ang = self._config.reference_twist_limit
            which = " and ".join(n for n, f in (("task", clipped_task), ("relative-pose", clipped_rel)) if f)
            notes.append(f"{which} reference clipped to {lin:g} m/s, {ang:g} rad/s")
        return "ok: " + "; ".join(notes) if notes else "ok"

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
