"""The compiled controller tick: which backend runs, and the thin binding of ``controller._core``.

``controller._core`` (C++: the header-only core ``native/core.hpp`` with ``rotations.hpp``, ``kinematics.hpp``,
``manipulability.hpp``, ``rows.hpp`` and ``qp.hpp``, mirroring the Python modules of those names, exposed by
``native/bindings.cpp``; built by setup.py when the package is installed) runs the whole VKC tick of
:class:`~controller.vkc_controller.VKCController` in one call: kinematics, VKC re-anchoring, the rows of both QPs, the
per-arm SVD behind the measures, the gradient (14), both OSQP updates and solves (OSQP's own C code, persistent and
warm-started, :func:`~controller.qp.solver_settings`), the fallback and the command's numbers. It is the compiled twin
of the readable Python path (``controller/tick.py``, ``controller/rows.py``, ``controller/limits.py``,
``controller/vkc_controller.py``, ``controller/master_slave.py``, ``controller/controller_base.py``), which stays the
reference. ``tests/test_native.py`` measures how equal they are on recorded episodes (the benchmark's reference,
velocity and admittance tasks, wheel and joint limits, the fallback and the recovery ladder, TableCarry; PR2 and
TIAGo++, both controllers), replayed open loop to both:

* at a fixed OSQP step size (``ControllerConfig(adaptive_rho=False)``) the commands agree to 1e-12 on every tick
  (measured ≤ 1.5e-14), with the same statuses and iteration counts;
* per part, each QP's data (P, q, A, l, u), QP 1's answer, the measures and the gradient (14) agree to 1e-12
  (relative beyond 1; measured ≤ 2e-14), read through :meth:`CompiledBackend.qp_data`;
* at the default settings (adaptive ρ) the statuses are equal and the commands agree within the bound OSQP's
  tolerances allow (eps_abs, eps_rel and each tick's data; ~1e-4), 99 % of ticks within a tenth of it (measured
  ≤ 1.6e-5). Not closer: there ρ is re-estimated from a residual ratio that on QP 2 is rounding noise, so the
  iteration count, and through the warm start the later ticks, depend on the CPU's BLAS kernel, not on this code.

Backend choice (:attr:`ControllerConfig.backend <controller.config.ControllerConfig>`): ``"auto"`` (default) runs
the compiled tick when the extension is built and the configuration is one it supports, the Python path otherwise;
``"compiled"`` requires it (:class:`~controller.errors.ConfigError` if unavailable); ``"python"`` runs the readable
path. The package says once which backend runs (a log record; a warning when ``"auto"`` falls back).

The binding crosses configuration once (construction, ``set_config``) and per tick passes flat arrays in and one
flat array out; this module checks nothing and computes nothing per tick beyond unpacking that array. What crosses
at construction is the structure of every QP, as :mod:`controller.qp_layout` describes it for the Python path too
(the core builds no pattern of its own), and at ``set_config`` the fields of :data:`CONFIG_FIELDS` with the numbers
derived from them once in Python (:func:`config_dict`). Arms of 6 or 7 joints run compiled (n from the model). The
compiled step releases the GIL for its C++ work, so controllers stepped from several threads run in parallel.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import logging
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from controller.command import ControlCommand
from controller.config import FIELD_USE
from controller.controller_base import GAMMA_FLOOR, VKC_DET_FLOOR
from controller.errors import ConfigError
from controller.qp import RELAXATION
from controller.tasks import PoseTask, RelativePose, VelocityTask
from controller.tick import TickKinematics

#: what setup.py records beside the extension when it builds it or gives up (``{"built", "cause", "fix"}``)
BUILD_RECORD = Path(__file__).with_name("_core_build.json")
#: the command that rebuilds the core, when no build record names a more precise one
REBUILD = (
    "install g++ and cmake (make sysdeps, or apt-get install g++ cmake), then reinstall: make install in a checkout,"
    " or pip install --force-reinstall --no-deps <the vkc-gym source or sdist>"
)


def _load_core():
    """``(controller._core or None, why it is missing, the command that fixes it)``.

    The extension is optional: without a compiler the package installs with the Python backend only. Whether it was
    built is looked up first (``find_spec``), so that a missing extension is reported as not built, with the cause
    setup.py recorded, rather than as the import error of a half-initialised ``controller`` package."""
    if importlib.util.find_spec("controller._core") is None:
        record = read_build_record()
        if record and not record.get("built"):  # a record of a build that succeeded says nothing about its absence
            return None, f"the compiled core was not built: {record.get('cause')}", record.get("fix") or REBUILD
        source = Path(__file__).resolve().parent.parent
        if (source / "setup.py").is_file() and (source / "native").is_dir():
            return (
                None,
                f"the compiled core was not built in the source folder {source} (Python imports controller from"
                " there, e.g. because it is the current folder, which shadows an installed vkc-gym)",
                f"run from another folder, or build it in place: make install (or python setup.py build_ext"
                f" --inplace) in {source}",
            )
        return None, "the compiled core was not built: controller._core is not in this installation", REBUILD
    try:
        return importlib.import_module("controller._core"), "", ""
    except ImportError as exc:  # pragma: no cover - a broken or foreign build
        return None, f"the compiled core was built but does not load: {exc}", REBUILD


def read_build_record() -> dict:
    """setup.py's record of the last build of the core in this installation (``{}`` when there is none)."""
    try:
        record = json.loads(BUILD_RECORD.read_text())
    except (OSError, ValueError):
        return {}
    return record if isinstance(record, dict) else {}


_core, _CAUSE, FIX = _load_core()
#: why the compiled core cannot run ("" when it can), with the command that fixes it
UNAVAILABLE_REASON = f"{_CAUSE}. Fix: {FIX}" if _CAUSE else ""

AVAILABLE = _core is not None
#: the backend VKCController runs by default on this installation
BACKEND = "compiled" if AVAILABLE else "python"
BACKENDS = ("auto", "compiled", "python")

_log = logging.getLogger("controller")
_announced = False

# the layout of one tick's output (native/core.hpp: OUT_*): the fixed-size parts, then q̇ (3 + 2n) and J_arms (6 × 2n)
# from _OUT_QDOT on; and of reset's (RESET_SIZE)
RESET_SIZE = 22
_CHI_DOT, _SCALARS, _ERRORS = slice(0, 6), slice(6, 12), slice(12, 24)
_P_WV, _R_WV, _P_TV, _R_TV = slice(24, 27), slice(27, 36), slice(36, 39), slice(39, 48)
_DET, _T1, _T2 = slice(48, 50), slice(50, 53), slice(53, 56)
_OUT_QDOT = 56


def out_size(n_arm: int) -> int:
    """The length of one tick's output for arms of ``n_arm`` joints."""
    return _OUT_QDOT + 3 + 2 * n_arm + 12 * n_arm


#: one tick's output length for the PR2's 7-joint arms
OUT_SIZE = out_size(7)
# the flag of one tick (VKCCore.step_*): 0 is "ok" (both QPs solved at once, no reference clipped)
QP1_FAILED, QP2_FAILED, QP1_RECOVERED, QP2_RECOVERED, TASK_CLIPPED, REL_CLIPPED = 1, 2, 4, 8, 16, 32

# Pinocchio joint models the core builds (its type codes)
_JOINT_TYPES = {
    "JointModelRX": 0,
    "JointModelRY": 1,
    "JointModelRZ": 2,
    "JointModelRevoluteUnaligned": 3,
    "JointModelPX": 4,
    "JointModelPY": 5,
    "JointModelPZ": 6,
    "JointModelPrismaticUnaligned": 7,
}


def _announce(message: str, fallback: bool) -> None:
    global _announced
    if _announced:
        return
    _announced = True
    _log.info(message)
    if fallback:
        warnings.warn(message, UserWarning, stacklevel=4)


def unsupported_reason(tick) -> str:
    """Why the compiled core cannot run this robot model ("" when it can): it needs two arms of 6 or 7 one-dof
    joints each, of the types in ``_JOINT_TYPES`` (either base type of :data:`~controller.kinematics.BASE_TYPES`; a
    differential one needs an extension built from this source, not an older build left in place)."""
    if (
        tick.kin.base_type == "differential"
        and _core is not None
        and not hasattr(_core.VKCCore, "set_differential_base")
    ):
        return (
            "the built controller._core predates the differential base (rebuild it: pip install -e . or"
            " python setup.py build_ext --inplace)"
        )
    if _core is not None and not hasattr(_core.VKCCore, "set_layout"):
        return (
            "the built controller._core predates the QP layouts of controller.qp_layout (rebuild it: pip install -e ."
            " or python setup.py build_ext --inplace)"
        )
    model = tick.model
    if model.nq != model.nv or model.nq not in (12, 14):
        return f"the arms have {model.nq} joints, the compiled core supports two arms of 6 or 7 joints"
    for i in range(1, model.njoints):
        name = model.joints[i].shortname()
        if name not in _JOINT_TYPES:
            return f"joint {model.names[i]!r} is a {name}, which the compiled core does not build"
    return ""


def use_compiled(backend: str, tick, who: str) -> bool:
    """Resolve ``ControllerConfig.backend`` for a controller (``who`` names it in messages)."""
    if backend == "python":
        _announce(f"controller: {who} runs the Python backend (backend='python')", fallback=False)
        return False
    reason = UNAVAILABLE_REASON or unsupported_reason(tick)
    if reason:
        if backend == "compiled":
            raise ConfigError(f"ControllerConfig.backend='compiled' but {reason}; use backend='auto' or 'python'")
        _announce(f"controller: {who} runs the Python backend: {reason}", fallback=True)
        return False
    _announce(f"controller: {who} runs the compiled backend (controller._core)", fallback=False)
    return True


def _placement(M) -> np.ndarray:
    return np.concatenate((np.asarray(M.rotation).ravel(), np.asarray(M.translation)))


def make_vkc_core(tick, kin, layouts, master: int = 0):
    """A ``_core.VKCCore`` for the arm model of ``tick`` (a :class:`~controller.tick.TickKinematics`), with the
    recovery ladder's :data:`~controller.qp.RELAXATION`, :data:`~controller.controller_base.GAMMA_FLOOR` and
    :data:`~controller.controller_base.VKC_DET_FLOOR`, the model's base (a ``differential`` one with its half track
    b/2, :class:`~controller.kinematics.RobotDescription`) and the QPs' ``layouts``
    (:class:`~controller.qp_layout.QPLayout`, the ones the Python path's workspaces were built from): QP 1 and QP 2
    of the VKC controller (``master`` 0), or the master-slave controller's one QP with master arm ``master`` (1 left,
    2 right)."""
    core = _make_core(tick, kin)
    core.set_constants(np.asarray(RELAXATION, dtype=float), float(GAMMA_FLOOR), float(VKC_DET_FLOOR))
    if kin.base_type == "differential":
        core.set_differential_base(0.5 * float(kin.description.base_wheel_separation))
    if master:
        (layout,) = layouts
        core.set_master(master, layout.core_arrays())
    else:
        for layout in layouts:
            core.set_layout(layout.name, layout.core_arrays())
    return core


def _make_core(tick, kin):
    model = tick.model
    joints = range(1, model.njoints)
    types, axes = [], []
    for i in joints:
        jm = model.joints[i]
        types.append(_JOINT_TYPES[jm.shortname()])
        axis = getattr(jm.extract(), "axis", None) if types[-1] in (3, 7) else None
        axes.append(np.zeros(3) if axis is None else np.asarray(axis, dtype=float))
    frames = [model.frames[f] for f in (tick.fid_1, tick.fid_2)]
    ident = np.arange(2 * kin.n_arm, dtype=np.int32)
    return _core.VKCCore(
        np.array([model.parents[i] for i in joints], dtype=np.int32),
        np.array(types, dtype=np.int32),
        np.array(axes, dtype=float).reshape(-1, 3),
        np.array([_placement(model.jointPlacements[i]) for i in joints]),
        np.array([f.parentJoint for f in frames], dtype=np.int32),
        np.array([_placement(f.placement) for f in frames]),
        ident if tick._arm_q is None else np.asarray(tick._arm_q, dtype=np.int32),
        ident if tick._order is None else np.asarray(tick._order, dtype=np.int32),
        np.concatenate((tick.T_bt[:3, :3].ravel(), tick.T_bt[:3, 3])),
        np.ascontiguousarray(kin.q_lower[3:], dtype=float),
        np.ascontiguousarray(kin.q_upper[3:], dtype=float),
        np.ascontiguousarray(kin.v_max, dtype=float),
    )


#: the ControllerConfig fields the compiled path consumes (``config.FIELD_USE``: ``"core"``), directly or through
#: the numbers :func:`config_dict` derives from them
CONFIG_FIELDS = tuple(name for name, use in FIELD_USE.items() if use == "core")
def config_dict(config, ctrl) -> dict:
    """What ``VKCCore.set_config`` takes for ``config`` on the controller ``ctrl`` (whose Python side has already
    taken ``config``): the fields it reads as they are, and the numbers derived from the others once, by the Python
    path's own code: each QP's P diagonal (``"P <layout name>"``, :meth:`QPLayout.P_diagonal
    <controller.qp_layout.QPLayout.P_diagonal>`), the scaled base, arm and wheel velocity limits, the position limits
    less their margin (``ControllerBase._scale_limits``) and the posture term's ``−2 k_p Q_χ``."""
    # the fields it reads as they are: those of the keys it reads (_core.CONFIG_KEYS) that are ControllerConfig fields
    d = {name: getattr(config, name) for name in _core.CONFIG_KEYS if name in FIELD_USE}
    for qp in ctrl._workspaces():
        d[f"P {qp.layout.name}"] = qp.layout.P_diagonal(config)
    upper, lower = ctrl._joint_bounds._limits
    d.update(
        base_max=np.asarray(ctrl._base_max, dtype=float),
        arm_v_max=np.asarray(ctrl._arm_v_max, dtype=float),
        joint_upper=upper,
        joint_lower=lower,
        rim_max=float(ctrl._rim_max) if ctrl._differential else 0.0,
        posture_scale=np.asarray(getattr(ctrl, "_posture_scale", np.zeros(6)), dtype=float),
    )
    return d


class NativeTick:
    """What a :class:`~controller.command.ControlCommand` reads lazily from a compiled tick, under the names of
    :class:`~controller.tick.Tick`: the poses of ``v``, and what the dual-arm measure is computed from, which
    :meth:`dual_arm` hands to the one implementation of it (:meth:`controller.tick.TickKinematics.dual_arm`)."""

    __slots__ = ("_out",)

    def __init__(self, out: np.ndarray):
        self._out = out

    @property
    def p_wv(self) -> np.ndarray:
        return self._out[_P_WV].copy()

    @property
    def R_wv(self) -> np.ndarray:
        return self._out[_R_WV].reshape(3, 3).copy()

    @property
    def p_tv(self) -> np.ndarray:
        return self._out[_P_TV].copy()

    @property
    def R_tv(self) -> np.ndarray:
        return self._out[_R_TV].reshape(3, 3).copy()

    @property
    def J_arms(self) -> np.ndarray:
        n = (self._out.size - _OUT_QDOT - 3) // 14  # joints per arm (out_size)
        return self._out[_OUT_QDOT + 3 + 2 * n :].reshape(6, 2 * n)

    @property
    def J_te1(self) -> np.ndarray:
        J = self.J_arms
        return J[:, : J.shape[1] // 2]

    @property
    def J_te2(self) -> np.ndarray:
        J = self.J_arms
        return J[:, J.shape[1] // 2 :]

    @property
    def t1(self) -> tuple[float, ...]:
        return tuple(self._out[_T1].tolist())

    @property
    def t2(self) -> tuple[float, ...]:
        return tuple(self._out[_T2].tolist())

    @property
    def tv(self) -> tuple[float, ...]:
        return tuple(self._out[_P_TV].tolist())

    @property
    def det_list(self) -> tuple[float, float]:
        return tuple(self._out[_DET].tolist())

    def dual_arm(self) -> float:
        return TickKinematics.dual_arm(self)


def unpack(out: np.ndarray):
    """``(qdot, chi_dot, (|γ_1|, |γ_2|, |γ_v1|, |γ_v2|, iterations 1, iterations 2), errors)`` of one tick."""
    n = (out.size - _OUT_QDOT - 3) // 14  # joints per arm (out_size)
    qdot, chi_dot = out[_OUT_QDOT : _OUT_QDOT + 3 + 2 * n], out[_CHI_DOT]
    qdot.setflags(write=False)
    chi_dot.setflags(write=False)
    return qdot, chi_dot, out[_SCALARS].tolist(), out[_ERRORS]


class _Attempt:
    """What ``ControllerBase._ok_status`` reads of a QP workspace: the successful attempt of its ladder."""

    __slots__ = ("attempt",)

    def __init__(self, attempt: int):
        self.attempt = attempt


def statuses(ctrl, flag: int) -> tuple[bool, str, str, str]:
    """``(ok, status, qp1_status, qp2_status)`` of a compiled tick whose flag is not 0, in the words of the Python
    path (:meth:`~controller.qp.QPWorkspace.solve_with_recovery`, ``ControllerBase._failed_status``/``_ok_status``;
    the master-slave controller's one QP is ``"qp"``, its second status ``"not used"``)."""
    core = ctrl._core

    def qp_status(i: int, failed: int, recovered: int) -> str:
        if flag & recovered:
            return f"relaxed slack ×{RELAXATION[core.attempt(i) - 1]:g} after {core.status(i)}"
        return core.status(i) if flag & failed else "ok"

    clipped = (bool(flag & TASK_CLIPPED), bool(flag & REL_CLIPPED))
    s1 = qp_status(1, QP1_FAILED, QP1_RECOVERED)
    if ctrl._core_master:
        if flag & QP1_FAILED:
            return False, ctrl._failed_status("qp", s1), s1, "not used"
        return True, ctrl._ok_status(*clipped, (("qp", _Attempt(core.attempt(1)), s1),)), s1, "not used"
    if flag & QP1_FAILED:
        return False, ctrl._failed_status("qp1", s1), s1, "not run"
    s2 = qp_status(2, QP2_FAILED, QP2_RECOVERED)
    if flag & QP2_FAILED:
        return False, ctrl._failed_status("qp2", s2), s1, s2
    solves = (("qp1", _Attempt(core.attempt(1)), s1), ("qp2", _Attempt(core.attempt(2)), s2))
    return True, ctrl._ok_status(*clipped, solves), s1, s2


class CompiledBackend:
    """The compiled-backend side of a controller (mixed into :class:`~controller.vkc_controller.VKCController`
    and :class:`~controller.master_slave.MasterSlaveController` before ``ControllerBase``): it keeps the Python
    state the readable path keeps (held relative pose, ``χ_0``, the measures at reset, the last command) and
    mirrors every change of it into the core; the tick is one call."""

    _core = None
    _core_master = 0

    def _init_backend(self, settings: dict, master: int) -> None:
        """Build the core when ``config.backend`` resolves to it (``master``: 0 for the VKC controller, 1/2 for
        the master-slave controller's master arm)."""
        self._core = None
        self._core_master = master
        who = "MasterSlaveController" if master else "VKCController"
        if use_compiled(self._config.backend, self.tick, who):
            core = make_vkc_core(self.tick, self.kin, [qp.layout for qp in self._workspaces()], master)
            core.set_settings(settings)
            core.set_config(config_dict(self._config, self))
            self._core = core

    @property
    def backend(self) -> str:
        """``"compiled"`` or ``"python"``: the backend this controller runs (``ControllerConfig.backend``)."""
        return "python" if self._core is None else "compiled"

    def reset(self, q0) -> None:
        core = self._core
        if core is None:
            return super().reset(q0)
        q0 = self.kin.check_configuration(q0)
        buf = np.empty(RESET_SIZE)
        core.reset(q0, buf)  # p_12, R_12, χ_0, |γ_i(q_0)|, |γ_vi(q_0)| at q0; solvers and last command cleared
        self._set_relative(RelativePose(buf[0:3], buf[3:12].reshape(3, 3)))
        self._chi0 = buf[12:18].copy()
        self._chi0_list = self._chi0.tolist()
        self._gamma0 = tuple(buf[18:20].tolist())
        self._gamma_v0 = tuple(buf[20:22].tolist())
        self._last_qdot = np.zeros(self.kin.nq)
        self._last_chi_dot = np.zeros(6)
        self._log_reset(q0)

    def set_config(self, config) -> None:
        self._check_config(config)
        if config.backend != self._config.backend:
            raise ConfigError(
                f"ControllerConfig.backend cannot change on a running controller ({self._config.backend!r} → "
                f"{config.backend!r}); build a new controller"
            )
        old = self._config
        super().set_config(config)
        core = self._core
        if core is not None:
            core.set_config(config_dict(config, self))
            changed = {
                k: getattr(config, k)
                for k in ("eps_abs", "eps_rel", "max_iter")
                if getattr(old, k) != getattr(config, k)
            }
            if changed:
                core.set_settings(changed)

    def _set_relative(self, rel) -> None:
        super()._set_relative(rel)
        if self._core is not None:
            self._core.set_relative(rel.p_e1e2, rel.R_e1e2.ravel())

    def _set_chi0(self, t) -> None:
        super()._set_chi0(t)
        if self._core is not None:
            self._core.set_chi0(self._chi0, np.array(self._gamma0), np.array(self._gamma_v0))

    # ---------------------------------------------------------------- test entry point: one tick's QP data
    def capture_qp_data(self, on: bool = True) -> None:
        """From the next :meth:`step` on, keep a copy of each QP's data as it goes to OSQP (for
        :meth:`qp_data`, ``tests/test_native.py``); off by default, when a tick copies nothing."""
        if self._core is not None:
            self._core.set_capture(bool(on))
        else:
            for qp in self._workspaces():
                qp.capture = bool(on)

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
          (``ControllerBase._gradient_coefficients``; None for the master-slave controller).

        The captures are consumed: a second call without a step gives None for the QPs."""
        if self._core is not None:
            raw = self._core.qp_data()
            d = {k: raw[k] for k in ("qp1", "qp2")}
            for k, v in d.items():
                if v is not None:
                    d[k] = {name: None if a is None else np.array(a) for name, a in v.items()}
            d["gradient"] = np.array(raw["gradient"])
            k = raw["gradient_coefficients"]
            d["gradient_coefficients"] = None if k is None else np.array(k)
            return d
        qps = self._workspaces()
        t = cmd._tick
        return {
            "qp1": qps[0].take_captured(),
            "qp2": qps[1].take_captured() if len(qps) > 1 else None,
            "gradient": TickKinematics.scaled_trace_contractions(t).ravel(),
            "gradient_coefficients": None if self._core_master else np.array(self._gradient_coefficients(t, True)),
        }

    def _step_compiled(self, q, task, dt: float) -> ControlCommand:
        """``step`` through ``controller._core``: the same checks, one call, the same command."""
        t0 = time.perf_counter()
        q, dt = self._check_inputs(q, task, dt)
        core = self._core
        out = np.empty(core.out_size)
        if isinstance(task, PoseTask):  # (isinstance, as the Python path's rows: a subclass is its base's kind)
            flag = core.step_pose(q, task.p_wv, task.R_tv, task.v_wv, task.omega_tv, dt, out)
        elif isinstance(task, VelocityTask):
            flag = core.step_twist(q, 1, task.V_bv, dt, out)
        else:
            flag = core.step_twist(q, 2, task.h_v, dt, out)
        qdot, chi_dot, (m1, m2, vm1, vm2, it1, it2), errs = unpack(out)
        if flag == 0:
            ok, status = True, "ok"
            s1, s2 = ("ok", "not used") if self._core_master else ("ok", "ok")
        else:
            ok, status, s1, s2 = statuses(self, flag)
        its = (int(it1), int(it2))
        return self._emit(qdot, chi_dot, ok, status, s1, s2, t0, (m1, m2, vm1, vm2), its, errs, NativeTick(out))


def describe() -> str:
    """One line: which backend runs on this installation and, when it is the Python one, why and how to fix it."""
    if AVAILABLE:
        return f"controller backend: compiled ({Path(_core.__file__).name})"
    return f"controller backend: python ({UNAVAILABLE_REASON})"


def main() -> int:
    """``python -m controller.native``: print :func:`describe`; exit 0 when the compiled core runs, 1 otherwise."""
    print(describe())
    return 0 if AVAILABLE else 1


if __name__ == "__main__":
    sys.exit(main())
