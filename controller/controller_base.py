"""What both controllers share (:class:`ControllerBase`): input guards, the held relative pose, the replay log, and
the one way a tick becomes a :class:`~controller.command.ControlCommand` with its status text.

A controller holds a **backend** object (:attr:`ControllerBase.backend` names it) that owns the solvers and runs
one tick: the readable Python path (:class:`~controller.backend.PythonBackend`, one subclass per controller) or the
compiled core (:class:`~controller.native.CompiledBackend`). Both answer ``solve(q, task, dt)`` with a
:class:`Solved`: flat results (joint and VKC velocities, the four measures, iterations, the twelve error
components) and a flag (:data:`QP1_FAILED` …, 0 when every QP solved at its nominal attempt and no reference was
clipped). :meth:`ControllerBase.step` checks the inputs, calls the backend, and builds the status
(:func:`tick_status`, the one place its text is written) and the command, the same for both.

The base's drive comes from the robot model (:attr:`~controller.kinematics.RobotKinematics.base_type`). A holonomic
base's QP variables are the world velocities ``q̇_b = (ẋ, ẏ, ψ̇)``, bounded by the base joints' velocity limits. A
differential base cannot move sideways: its QP variables are ``u_b = (v_forward, v_sideways, ψ̇)`` in base axes,
``q̇_b = T(ψ) u_b`` with ``T(ψ) = blockdiag(R_z(ψ)_{2×2}, 1)``, so the base columns of every task row are multiplied
by ``T(ψ)`` (:meth:`~controller.backend.PythonBackend._base_columns_to_base_axes`); ``v_forward`` is bounded by the
x joint's velocity limit, ``ψ̇`` by the yaw joint's, and ``v_sideways`` by zero, and the command is ``T(ψ) u_b``:
exactly no sideways velocity. The wheels bound the command too: each QP has two more inequality rows over the base
variables, ``|v_forward ± ψ̇ b/2| ≤ r ω_max`` (``r``, ``b``, ``ω_max`` the model's ``vkc_base_wheel_*`` entries,
``ω_max`` × ``config.velocity_limit_scale``), present from construction (the fixed sparsity pattern); the solution,
and the fallback, are scaled uniformly into that wheel polygon and clipped into the box
(:meth:`~controller.backend.PythonBackend._clip_base`).
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

from controller.command import ControlCommand, make_command
from controller.config import ControllerConfig
from controller.errors import ConfigError, InputError, TaskError, VKCError
from controller.kinematics import RobotKinematics
from controller.tasks import (
    TASK_TYPES,
    RelativePose,
    check_task_structure,
    frozen_task,
    pack_task,
    task_arrays,
    unpack_task,
)
from controller.tick import TickKinematics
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
#: The replay log's memory per tick [bytes]: a PR2 admittance tick logs a tuple, the bytes of q and the task, and dt,
#: ~320 bytes (tests/test_controller_base.py measures it against this bound). A ``set_config`` call adds its
#: :class:`~controller.config.ControllerConfig` (a few kB) on top: one per agent step under a residual policy
#: (~10 ticks), one per tick under :class:`vkc_gym.wrappers.ResidualRamp`.
REPLAY_BYTES_PER_TICK = 400

# the flag of one tick (a backend's Solved.flag; the compiled core's VKCCore.step_* return the same bits)
QP1_FAILED, QP2_FAILED, QP1_RECOVERED, QP2_RECOVERED, TASK_CLIPPED, REL_CLIPPED = 1, 2, 4, 8, 16, 32

_FLOAT64 = np.dtype(np.float64)
_perf_counter = time.perf_counter


class Solved(NamedTuple):
    """What a backend's ``solve(q, task, dt)`` returns for one tick: flat results and a flag.

    Its fields (in order):

    * ``qdot``: the joint velocities (nq,), read-only; ``chi_dot``: ``χ̇`` (6,), read-only (zeros for master-slave).
    * ``flag``: the bits :data:`QP1_FAILED`, :data:`QP2_FAILED`, :data:`QP1_RECOVERED`, :data:`QP2_RECOVERED`,
      :data:`TASK_CLIPPED`, :data:`REL_CLIPPED` (0: every QP solved at its nominal attempt, nothing clipped).
    * ``qp_statuses``: each QP that ran, its ladder's status text (:func:`~controller.qp.attempt_status`), in order;
      None when ``flag`` is 0 (every one is then ``"ok"``).
    * ``measures``: ``(|γ_1|, |γ_2|, |γ_v1|, |γ_v2|)`` of (12) and (13).
    * ``iterations``: OSQP iterations of QP 1 (the master-slave QP) and QP 2 (0 when it did not run).
    * ``errors``: the twelve components of the task and relative-pose errors (translation, orientation, relative
      translation, relative orientation).
    * ``tick``: what the command's lazy poses and dual-arm measure are read from (a :class:`~controller.tick.Tick`
      or a :class:`~controller.native.NativeTick`).
    """

    qdot: np.ndarray
    chi_dot: np.ndarray
    flag: int
    qp_statuses: tuple | None
    measures: tuple
    iterations: tuple
    errors: tuple
    tick: object


def tick_status(flag: int, qp_statuses, two_qps: bool, config: ControllerConfig) -> tuple[bool, str, str, str]:
    """``(ok, status, qp1_status, qp2_status)`` of one tick from its :class:`Solved` flag and its QPs' status texts:
    the one place the status text is written, for both backends and both controllers (``two_qps``: the VKC
    controller's QP 1 and QP 2, named ``"qp1"``, ``"qp2"``; else the master-slave controller's one QP, ``"qp"``,
    whose second status is ``"not used"``; a QP 2 that did not run because QP 1 failed is ``"not run"``)."""
    if flag == 0:
        return True, "ok", "ok", "ok" if two_qps else "not used"
    s1 = qp_statuses[0]
    if two_qps:
        names = ("qp1", "qp2")
        s2 = qp_statuses[1] if len(qp_statuses) > 1 else "not run"
    else:
        names = ("qp", "qp2")
        s2 = "not used"
    for bit, name, text in ((QP1_FAILED, names[0], s1), (QP2_FAILED, names[1], s2)):
        if flag & bit:
            why = f"{name} failed ({text}; relaxed attempts failed too): last command × {config.fallback_scale:g}"
            return False, why, s1, s2
    notes = [
        f"{name} recovered ({text})"
        for bit, name, text in ((QP1_RECOVERED, names[0], s1), (QP2_RECOVERED, names[1], s2))
        if flag & bit
    ]
    if flag & (TASK_CLIPPED | REL_CLIPPED):
        lin, ang = config.reference_twist_limit
        which = " and ".join(n for n, f in (("task", TASK_CLIPPED), ("relative-pose", REL_CLIPPED)) if flag & f)
        notes.append(f"{which} reference clipped to {lin:g} m/s, {ang:g} rad/s")
    return True, "ok: " + "; ".join(notes) if notes else "ok", s1, s2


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
    """What both controllers share: input guards, the held relative pose, the backend, the status and the command.

    A subclass sets ``self._backend`` in its constructor (a :class:`~controller.backend.PythonBackend` or a
    :class:`~controller.native.CompiledBackend`, as ``config.backend`` resolves) and ``_TWO_QPS`` (the VKC
    controller's two QPs, or the master-slave controller's one: :func:`tick_status`).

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

    _TWO_QPS = True
    _backend = None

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
        self._q_shape = (kin.nq,)
        self._relative: RelativePose | None = None
        self._chi0: np.ndarray | None = None

    # ------------------------------------------------------------------ public
    @property
    def config(self) -> ControllerConfig:
        """The current :class:`ControllerConfig`."""
        return self._config

    @property
    def backend(self) -> str:
        """``"compiled"`` or ``"python"``: the backend this controller runs (``ControllerConfig.backend``)."""
        return self._backend.name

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
        self._relative, self._chi0 = self._backend.reset(q0)
        self._log_reset(q0)

    @property
    def nominal_chi(self) -> np.ndarray | None:
        """``χ_0``: the VKC coordinates at the last :meth:`reset` (the target of ``vkc_posture_gain``)."""
        return None if self._chi0 is None else self._chi0.copy()

    def set_config(self, config: ControllerConfig) -> None:
        """Swap weights/gains/limits; updates the QPs' ``P`` values in place (never re-runs OSQP set-up)."""
        self._check_config(config)
        old = self._config
        for k in ("backend", "rho", "adaptive_rho"):  # OSQP reads ρ at set-up (adaptive ρ cannot change after it)
            if getattr(old, k) != getattr(config, k):
                raise ConfigError(
                    f"ControllerConfig.{k} cannot change on a running controller ({getattr(old, k)!r} → "
                    f"{getattr(config, k)!r}); build a new controller"
                )
        self._backend.set_config(config)  # first: a backend that refuses it (ConfigError) leaves everything as it was
        self._config = config
        self._log("set_config", config)

    def step(self, q, task, dt: float) -> ControlCommand:
        """One control tick: the inputs checked, the backend's solve, the status and the command (both backends)."""
        t0 = _perf_counter()
        q, dt = self._check_inputs(q, task, dt)
        qdot, chi_dot, flag, qp_statuses, measures, iterations, errors, tick = self._backend.solve(q, task, dt)
        if flag == 0:
            ok, status, s1, s2 = True, "ok", "ok", "ok" if self._TWO_QPS else "not used"
        else:
            ok, status, s1, s2 = tick_status(flag, qp_statuses, self._TWO_QPS, self._config)
        m1, m2, vm1, vm2 = measures
        it1, it2 = iterations
        return make_command(  # ControlCommand(...) without the frozen dataclass's per-field __init__
            qdot, chi_dot, ok, status, s1, s2, _perf_counter() - t0, m1, m2, vm1, vm2, it1, it2, errors, tick
        )

    # ---------------------------------------------------------------- test entry point: one tick's QP data
    def capture_qp_data(self, on: bool = True) -> None:
        """From the next :meth:`step` on, keep a copy of each QP's data as it goes to the solver (for
        :meth:`qp_data`, ``tests/test_native.py``); off by default, when a tick copies nothing."""
        self._backend.capture(bool(on))

    def qp_data(self, cmd: ControlCommand) -> dict:
        """What this controller's backend computed for the tick that returned ``cmd`` (its last step, with
        :meth:`capture_qp_data` on), each read from that backend, never recomputed here:

        * ``"qp1"``, ``"qp2"``: per QP that ran in that tick (else None; the master-slave controller's one QP is
          ``"qp1"``, its ``"qp2"`` None), the data of the ladder's nominal attempt: ``P`` (its diagonal = the
          CSC data), ``q``, ``A`` (CSC data in the fixed pattern ``A_indices``, ``A_indptr``), ``l``, ``u``,
          and OSQP's answer ``x``, ``y`` of the attempt that solved (None if none did);
        * ``"gradient"``: ``|γ_i| g_i`` of both arms (2n,), the stable contraction of
          :meth:`~controller.tick.TickKinematics.scaled_trace_contractions` behind (12) and (14);
        * ``"gradient_coefficients"``: the VKC controller's ``(c_1, c_2)`` of (14)
          (:meth:`~controller.backend.PythonBackend._gradient_coefficients`; None for the master-slave controller).

        The captures are consumed: a second call without a step gives None for the QPs."""
        return self._backend.qp_data(cmd)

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

    # ------------------------------------------------------------------ input checks
    @staticmethod
    def _check_config(config) -> None:
        if not isinstance(config, ControllerConfig):
            raise ConfigError(f"config must be a ControllerConfig, got {type(config).__name__}")

    def _check_inputs(self, q, task, dt) -> tuple[np.ndarray, float]:
        """``(q, dt)`` checked, the held relative pose and ``χ_0`` brought up to date, the tick logged for replay.

        The common inputs take a short path with the same outcome, cheap right after a compiled tick has left the
        caches cold (measured there: CHANGELOG.md). A float64 ``q`` of the model's shape whose sum is finite
        (Python's ``sum`` over its buffer, ~1 µs, where a numpy reduction took ~5) is what
        :meth:`RobotKinematics.check_configuration` returns as it is; anything else, an overflowing sum included,
        goes through it, which names the bad value. A task that :func:`~controller.tasks.task_arrays` accepts
        needs no :func:`check_task_structure`, and its arrays' bytes with ``q``'s are the log's entry (one
        ``bytes.join``, ~1 µs, where ``np.concatenate`` of the flattened arrays took ~7)."""
        if not (
            type(q) is np.ndarray
            and q.dtype is _FLOAT64
            and q.shape == self._q_shape
            and math.isfinite(sum(memoryview(q)))
        ):
            q = self.kin.check_configuration(q)
        arrays = task_arrays(task)
        if arrays is None:
            if not isinstance(task, TASK_TYPES):
                raise TaskError(
                    f"unknown task type {type(task).__name__!r}; valid task types: "
                    f"{', '.join(t.__name__ for t in TASK_TYPES)}"
                )
            check_task_structure(task)  # a trusted task's arrays, so that both backends refuse the same way
        if type(dt) is not float:
            try:
                dt = float(dt)
            except (TypeError, ValueError) as exc:
                raise InputError(f"dt must be a positive number of seconds, got {dt!r}") from exc
        if not (math.isfinite(dt) and dt > 0):
            raise InputError(f"dt must be a positive finite number of seconds, got {dt!r}")
        relative = task.relative
        if relative is not None:
            if relative is not self._relative:
                self._relative = relative
                self._backend.set_relative(relative)
        elif self._relative is None:
            self.reset(q)
        if self._chi0 is None:
            self._chi0 = self._backend.set_chi0(self.tick.compute(q))
        replay = self._replay
        if replay is not None:
            values = None
            if arrays is not None:
                try:  # q and the task's arrays as one bytes string (~0.3 kB a tick)
                    values = b"".join((q, *arrays))
                except TypeError:  # one is not C-contiguous (a strided view)
                    pass
            if values is None:
                self._log_step(q, task, dt)
            else:  # (self._log, inline)
                replay.append(("_replay_step", values, type(task), relative, dt))
                if len(replay) > REPLAY_MAX_TICKS:
                    self._replay = None
        return q, dt

    def _log_step(self, q: np.ndarray, task, dt: float) -> None:
        """A step's log entry when :meth:`_check_inputs` cannot join its arrays' bytes as they are."""
        parts = pack_task(task)
        if parts is None:  # another dtype or a subclass: a copy of the task itself
            self._log("step", q.copy(), frozen_task(task), dt)
        else:  # strided arrays: flattened and joined, the same entry
            self._log("_replay_step", np.concatenate((q, *parts)).tobytes(), type(task), task.relative, dt)

    def _replay_step(self, values: bytes, kind, relative, dt: float) -> None:
        """One logged ``step`` again: ``q`` and the task's arrays are views of the float64 ``values``
        (:func:`pack_task`'s order)."""
        values = np.frombuffer(values)
        nq = self.kin.nq
        self.step(values[:nq], unpack_task(kind, values[nq:], relative), dt)
