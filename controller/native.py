"""The compiled controller tick: which backend runs, and the thin binding of ``controller._core``.

``controller._core`` (C++: the header-only core ``native/core.hpp`` with ``rotations.hpp``, ``kinematics.hpp``,
``manipulability.hpp``, ``rows.hpp`` and ``qp.hpp``, mirroring the Python modules of those names, exposed by
``native/bindings.cpp``; built by setup.py when the package is installed) runs the whole VKC tick of
:class:`~controller.vkc_controller.VKCController` in one call: kinematics, VKC re-anchoring, the rows of both QPs, the
per-arm SVD behind the measures, the gradient (14), both OSQP updates and solves (OSQP's own C code, persistent and
warm-started, :func:`~controller.qp.solver_settings`), the fallback and the command's numbers. It is the compiled twin
of the readable Python path (``controller/tick.py``, ``controller/rows.py``, ``controller/limits.py``,
``controller/vkc_controller.py``, ``controller/master_slave.py``, ``controller/backend.py``), which stays the
reference. Both are a controller's backend object with the same verbs (:class:`CompiledBackend` here;
:mod:`controller.controller_base` lists them), so a tick's status and command are built once, by
:meth:`ControllerBase.step <controller.controller_base.ControllerBase.step>`. ``tests/test_native.py`` measures how
equal they are on recorded episodes (the benchmark's reference, velocity and admittance tasks, wheel and joint
limits, the fallback and the recovery ladder, TableCarry; PR2 and TIAGo++, both controllers), replayed open loop to
both:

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
import warnings
from pathlib import Path

import numpy as np

from controller import qp_layout
from controller.backend import posture_scale, scaled_limits
from controller.config import FIELD_USE
from controller.controller_base import (  # noqa: F401  (the flags: re-exported, the names the core's are read by)
    GAMMA_FLOOR,
    QP1_FAILED,
    QP1_RECOVERED,
    QP2_FAILED,
    QP2_RECOVERED,
    REL_CLIPPED,
    TASK_CLIPPED,
    VKC_DET_FLOOR,
    Solved,
)
from controller.errors import ConfigError
from controller.manipulability import vkc_manipulability_13
from controller.qp import RELAXATION, attempt_status, solver_settings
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


def config_dict(config, kin, layouts, master: int = 0) -> dict:
    """What ``VKCCore.set_config`` takes for ``config`` on the model ``kin`` with the QPs ``layouts``
    (:class:`~controller.qp_layout.QPLayout`): the fields it reads as they are, and the numbers derived from the
    others once, by the Python path's own functions: each QP's P diagonal (``"P <layout name>"``,
    :meth:`QPLayout.P_diagonal <controller.qp_layout.QPLayout.P_diagonal>`), the scaled base, arm and wheel velocity
    limits and the position limits less their margin (:func:`~controller.backend.scaled_limits`) and the VKC
    controller's posture term ``−2 k_p Q_χ`` (:func:`~controller.backend.posture_scale`; none for the master-slave
    controller, ``master`` 1 or 2)."""
    # the fields it reads as they are: those of the keys it reads (_core.CONFIG_KEYS) that are ControllerConfig fields
    d = {name: getattr(config, name) for name in _core.CONFIG_KEYS if name in FIELD_USE}
    for layout in layouts:
        d[f"P {layout.name}"] = layout.P_diagonal(config)
    lim = scaled_limits(kin, config)
    upper, lower = lim.joint_bounds._limits
    d.update(
        base_max=np.asarray(lim.base_max, dtype=float),
        arm_v_max=np.asarray(lim.arm_v_max, dtype=float),
        joint_upper=upper,
        joint_lower=lower,
        rim_max=float(lim.rim_max) if lim.rim_max is not None else 0.0,
        posture_scale=np.zeros(6) if master else np.asarray(posture_scale(config), dtype=float),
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
    """``(qdot, chi_dot, (|γ_1|, |γ_2|, |γ_v1|, |γ_v2|, iterations 1, iterations 2), errors)`` of one tick: ``qdot``
    and ``chi_dot`` views of ``out``, which becomes read-only (so are they: a command's arrays, and what its
    :class:`NativeTick` reads); the numbers and the twelve error components Python floats, from one ``tolist``."""
    out.setflags(write=False)
    n = (out.size - _OUT_QDOT - 3) // 14  # joints per arm (out_size)
    numbers = out[_SCALARS.start : _ERRORS.stop].tolist()  # _SCALARS, then _ERRORS
    return out[_OUT_QDOT : _OUT_QDOT + 3 + 2 * n], out[_CHI_DOT], numbers[:6], tuple(numbers[6:])


def qp_solvers() -> tuple[str, ...]:
    """The QP solvers the built core has (``ControllerConfig.qp_solver``): ``("osqp", "eiquadprog")``, or ``("osqp",)``
    for a core built without the eiquadprog wheel's headers (or before the choice existed); ``()`` without a core."""
    if _core is None:
        return ()
    return tuple(getattr(_core, "QP_SOLVERS", ("osqp",)))


def _check_qp_solver(config) -> None:
    if config.qp_solver not in qp_solvers():
        raise ConfigError(
            f"ControllerConfig.qp_solver={config.qp_solver!r} but the built controller._core has {qp_solvers()} only"
            " (built without the eiquadprog wheel's headers: pip install eiquadprog, then rebuild: pip install -e ."
            " or python setup.py build_ext --inplace); use qp_solver='osqp'"
        )


class CompiledBackend:
    """A controller's compiled backend: ``controller._core.VKCCore``, the compiled twin of the readable Python
    backends (:class:`~controller.backend.PythonBackend`), behind the same verbs. The tick is one call
    (:meth:`solve`); the held relative pose, ``χ_0`` and the configuration cross into the core when they change,
    never per tick. ``master``: 0 for the VKC controller, 1/2 for the master-slave controller's master arm."""

    name = "compiled"

    def __init__(self, tick: TickKinematics, kin, config, master: int):
        _check_qp_solver(config)
        #: the QPs' layouts, as the Python backend builds its workspaces from them (controller.qp_layout)
        self.layouts = qp_layout.controller_layouts(kin, master)
        core = make_vkc_core(tick, kin, self.layouts, master)
        core.set_settings(solver_settings(config))
        core.set_config(config_dict(config, kin, self.layouts, master))
        self._core = core
        self._master = master
        self._config = config
        self.kin = kin

    def reset(self, q0: np.ndarray) -> tuple[RelativePose, np.ndarray]:
        """Solvers and last command cleared; ``(the relative pose of the hands, χ_0)`` at ``q0``, as the core measured
        them."""
        buf = np.empty(RESET_SIZE)
        self._core.reset(q0, buf)  # p_12, R_12, χ_0, |γ_i(q_0)|, |γ_vi(q_0)| at q0
        return RelativePose(buf[0:3], buf[3:12].reshape(3, 3)), buf[12:18].copy()

    def set_relative(self, rel: RelativePose) -> None:
        self._core.set_relative(rel.p_e1e2, rel.R_e1e2.ravel())

    def set_chi0(self, t) -> np.ndarray:
        """``χ_0`` and each arm's ``|γ_i(q_0)|``, ``|γ_vi(q_0)|`` from the tick ``t`` (a first step without reset)."""
        chi0 = t.chi.copy()
        gamma_v0 = -vkc_manipulability_13(np.array(t.det_list), t.det_tv2)
        self._core.set_chi0(chi0, np.array(t.gamma_list), gamma_v0)
        return chi0

    def set_config(self, config) -> None:
        _check_qp_solver(config)
        old = self._config
        core = self._core
        core.set_config(config_dict(config, self.kin, self.layouts, self._master))
        self._config = config  # (after the core took it)
        changed = {
            k: getattr(config, k) for k in ("eps_abs", "eps_rel", "max_iter") if getattr(old, k) != getattr(config, k)
        }
        if changed:
            core.set_settings(changed)

    def solve(self, q, task, dt: float) -> Solved:
        """One tick through ``controller._core`` on checked inputs."""
        core = self._core
        out = np.empty(core.out_size)  # a new one per tick: the command's arrays and its NativeTick are views of it
        if isinstance(task, PoseTask):  # (isinstance, as the Python path's rows: a subclass is its base's kind)
            flag = core.step_pose(q, task.p_wv, task.R_tv, task.v_wv, task.omega_tv, dt, out)
        elif isinstance(task, VelocityTask):
            flag = core.step_twist(q, 1, task.V_bv, dt, out)
        else:
            flag = core.step_twist(q, 2, task.h_v, dt, out)
        qdot, chi_dot, (m1, m2, vm1, vm2, it1, it2), errs = unpack(out)
        texts = None
        if flag:  # each ladder that ran: its status text, in the Python path's words (controller.qp.attempt_status)
            ran = (1,) if self._master or flag & QP1_FAILED else (1, 2)
            texts = tuple(attempt_status(core.attempt(i), core.status(i)) for i in ran)
        # Solved(...) without the named tuple's Python-level __new__ (the same object)
        return tuple.__new__(
            Solved, (qdot, chi_dot, flag, texts, (m1, m2, vm1, vm2), (int(it1), int(it2)), errs, NativeTick(out))
        )

    def capture(self, on: bool) -> None:
        self._core.set_capture(on)

    def qp_data(self, cmd) -> dict:
        """:meth:`~controller.controller_base.ControllerBase.qp_data`, read from the core."""
        raw = self._core.qp_data()
        d = {k: raw[k] for k in ("qp1", "qp2")}
        for k, v in d.items():
            if v is not None:
                d[k] = {name: None if a is None else np.array(a) for name, a in v.items()}
        d["gradient"] = np.array(raw["gradient"])
        k = raw["gradient_coefficients"]
        d["gradient_coefficients"] = None if k is None else np.array(k)
        return d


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
