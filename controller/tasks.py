"""Whole-body task references for QP 1: each replaces constraints (6-7) of Table 1.

A task is a small frozen value checked on construction (shape, finiteness); the controller picks the rows of QP 1
by the task's type. All three may carry a desired relative pose of the hands for QP 2 (9-10); when they do not, the
controller holds the relative pose it measured at :meth:`reset` (the table is rigid).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.errors import InputError, TaskError
from controller.kinematics import as_float_array

REFERENCE_MAGNITUDE_MAX = 1e6
"""The largest absolute value of any task component: 1000 km, 1e6 m/s, 1e6 N, 1e6 N·m are no robot's reference.
A larger value is refused by the task's constructor; the controller also scales every task twist down to
``ControllerConfig.reference_twist_limit`` (saying so in ``cmd.status``), so a reference below this bound but far out
of reach still reaches OSQP well scaled."""


def _array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    a = np.array(as_float_array(name, value), dtype=float)
    if a.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} has a non-finite value: {a.ravel()[~np.isfinite(a.ravel())][0]}")
    big = np.abs(a) > REFERENCE_MAGNITUDE_MAX
    if np.any(big):
        raise InputError(
            f"{name} has the absurd value {a[big][0]:g} (|value| > {REFERENCE_MAGNITUDE_MAX:g}; units m, m/s, N, N·m)"
        )
    a.setflags(write=False)
    return a


def _rotation(name: str, value) -> np.ndarray:
    R = _array(name, value, (3, 3))
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise InputError(f"{name} is not a rotation matrix (RᵀR ≠ I or det < 0)")
    return R


@dataclass(frozen=True, eq=False)
class RelativePose:
    """Desired pose of the right tool frame ``e2`` in the left tool frame ``e1``: ``t_e1e2^e1`` [m], ``R_e1e2``."""

    p_e1e2: np.ndarray
    R_e1e2: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "p_e1e2", _array("RelativePose.p_e1e2", self.p_e1e2, (3,)))
        object.__setattr__(self, "R_e1e2", _rotation("RelativePose.R_e1e2", self.R_e1e2))


@dataclass(frozen=True, eq=False)
class PoseTask:
    """Track a pose of the virtual end-effector ``v`` (constraints (6-7), Sec. 6.3).

    Attributes:
        p_wv: desired world position of ``v``, ``*t_wv^w`` [m] (3,).
        R_tv: desired orientation of ``v`` relative to the torso, ``*R_tv^t`` (3×3).
        v_wv: feed-forward world velocity of ``v``, ``*ṫ_wv^w`` [m/s] (3,); used only with ``feedforward``.
        omega_tv: feed-forward angular velocity of ``v`` relative to the torso, in the torso frame [rad/s] (3,).
        relative: desired relative pose of the hands (default: hold the one measured at reset).
    """

    p_wv: np.ndarray
    R_tv: np.ndarray
    v_wv: np.ndarray | None = None
    omega_tv: np.ndarray | None = None
    relative: RelativePose | None = None

    def __post_init__(self):
        object.__setattr__(self, "p_wv", _array("PoseTask.p_wv", self.p_wv, (3,)))
        object.__setattr__(self, "R_tv", _rotation("PoseTask.R_tv", self.R_tv))
        for name in ("v_wv", "omega_tv"):
            value = getattr(self, name)
            value = np.zeros(3) if value is None else value
            object.__setattr__(self, name, _array(f"PoseTask.{name}", value, (3,)))
        _check_relative(self.relative)


@dataclass(frozen=True, eq=False)
class VelocityTask:
    """Realise a desired twist of ``v`` relative to the base, ``C [q̇_b; χ̇] = *V_bv`` (Sec. 6.1).

    Attributes:
        V_bv: ``[v; ω]`` of ``v``'s origin relative to the base frame, expressed in the base frame [m/s, rad/s] (6,).
        relative: desired relative pose of the hands (default: hold the one measured at reset).
    """

    V_bv: np.ndarray
    relative: RelativePose | None = None

    def __post_init__(self):
        object.__setattr__(self, "V_bv", _array("VelocityTask.V_bv", self.V_bv, (6,)))
        _check_relative(self.relative)


@dataclass(frozen=True, eq=False)
class AdmittanceTask:
    """Follow a measured wrench through the admittance law (19): ``C [q̇_b; χ̇] = Ad_g_bv D⁻¹ h^v``.

    Attributes:
        h_v: wrench ``[f; τ]`` applied to the robot at ``v``, expressed in ``v``'s frame [N, N·m] (6,),
            static load already removed. The damping ``D`` is ``ControllerConfig.admittance_damping``.
        relative: desired relative pose of the hands (default: hold the one measured at reset).
    """

    h_v: np.ndarray
    relative: RelativePose | None = None

    def __post_init__(self):
        object.__setattr__(self, "h_v", _array("AdmittanceTask.h_v", self.h_v, (6,)))
        _check_relative(self.relative)


def _trusted(cls, **values):
    """An instance of the frozen task ``cls`` from values the caller guarantees valid, without the checks."""
    obj = object.__new__(cls)
    for k, v in values.items():
        object.__setattr__(obj, k, v)
    return obj


def trusted_pose_task(p_wv, R_tv, v_wv, omega_tv, relative=None) -> PoseTask:
    """A :class:`PoseTask` without the constructor's checks (~1 µs instead of ~40): for a caller that builds one
    every tick from values it already knows valid — float arrays of shape (3,), (3, 3) a rotation, (3,), (3,) and
    finite, ``relative`` a :class:`RelativePose` or None. The arrays are used as given (not copied, not frozen)."""
    return _trusted(PoseTask, p_wv=p_wv, R_tv=R_tv, v_wv=v_wv, omega_tv=omega_tv, relative=relative)


def trusted_velocity_task(V_bv, relative=None) -> VelocityTask:
    """A :class:`VelocityTask` without the checks (``V_bv`` a finite float array of shape (6,)); see
    :func:`trusted_pose_task`."""
    return _trusted(VelocityTask, V_bv=V_bv, relative=relative)


def trusted_admittance_task(h_v, relative=None) -> AdmittanceTask:
    """An :class:`AdmittanceTask` without the checks (``h_v`` a finite float array of shape (6,)); see
    :func:`trusted_pose_task`."""
    return _trusted(AdmittanceTask, h_v=h_v, relative=relative)


def frozen_task(task):
    """A copy of ``task`` with copies of its arrays (a ``trusted_*`` task's arrays are the caller's, who may refill
    them): what a controller's replay log keeps (~1 µs)."""
    copy = object.__new__(type(task))
    copy.__dict__.update({k: v.copy() if type(v) is np.ndarray else v for k, v in task.__dict__.items()})
    return copy


Task = PoseTask | VelocityTask | AdmittanceTask
TASK_TYPES = (PoseTask, VelocityTask, AdmittanceTask)
_FLOAT64 = np.dtype(np.float64)
#: Per task type, its array fields and their shapes: what every task holds, a ``trusted_*`` one included.
TASK_ARRAYS = {
    PoseTask: (("p_wv", (3,)), ("R_tv", (3, 3)), ("v_wv", (3,)), ("omega_tv", (3,))),
    VelocityTask: (("V_bv", (6,)),),
    AdmittanceTask: (("h_v", (6,)),),
}


def pack_task(task) -> tuple[np.ndarray, ...] | None:
    """The arrays of ``task``, flattened, in :data:`TASK_ARRAYS` order, when it is exactly one of
    :data:`TASK_TYPES` with float64 arrays (a checked task's, or a trusted one's as the environments build them);
    None otherwise. :func:`unpack_task` is the inverse: a controller's replay log keeps them in one array."""
    arrays = TASK_ARRAYS.get(type(task))
    if arrays is None:
        return None
    d = task.__dict__
    parts = tuple(d[name] for name, _ in arrays)
    for a in parts:
        if a.dtype is not _FLOAT64:
            return None
    return parts if len(parts) == 1 else tuple(a.ravel() for a in parts)


def task_arrays(task) -> tuple[np.ndarray, ...] | None:
    """The arrays of ``task`` in :data:`TASK_ARRAYS` order, as they are, when it is exactly one of :data:`TASK_TYPES`
    with float64 arrays of its shapes and a :class:`RelativePose` or None (a checked task, or a trusted one as the
    environments build them); None otherwise. One pass (~0.3 µs) for what a controller's tick needs of a task: a
    task it returns passes :func:`check_task_structure`, and its arrays are those :func:`pack_task` flattens (the
    replay log keeps their bytes, :meth:`~controller.controller_base.ControllerBase.step`). For None, call
    :func:`check_task_structure`: it names what is wrong, or passes a subclass or another real dtype."""
    arrays = TASK_ARRAYS.get(type(task))
    if arrays is None:
        return None
    d = task.__dict__
    parts = []
    for name, shape in arrays:
        v = d.get(name)
        if type(v) is not np.ndarray or v.dtype is not _FLOAT64 or v.shape != shape:
            return None
        parts.append(v)
    relative = d.get("relative")
    if relative is not None and type(relative) is not RelativePose:
        return None
    return tuple(parts)


def unpack_task(kind, values: np.ndarray, relative: RelativePose | None):
    """The ``kind`` task (a :data:`TASK_TYPES` class) whose arrays are the views of ``values`` that
    :func:`pack_task` flattened, with ``relative``."""
    fields, k = {}, 0
    for name, shape in TASK_ARRAYS[kind]:
        n = int(np.prod(shape))
        fields[name] = values[k : k + n].reshape(shape)
        k += n
    return _trusted(kind, relative=relative, **fields)


def check_task_structure(task) -> None:
    """Raise :class:`TaskError` naming the field and the value when a task (of :data:`TASK_TYPES`) does not hold
    real arrays of its shapes (:data:`TASK_ARRAYS`) and a :class:`RelativePose` or None: the checks a ``trusted_*``
    task skips that both backends need to run the same way (~0.3 µs; values are not checked, a non-finite one
    fails the tick's QP on either backend)."""
    arrays = TASK_ARRAYS.get(type(task))
    if arrays is None:  # a subclass
        arrays = next(v for k, v in TASK_ARRAYS.items() if isinstance(task, k))
    d = task.__dict__
    for name, shape in arrays:
        v = d.get(name)
        if type(v) is not np.ndarray or v.shape != shape or (v.dtype is not _FLOAT64 and v.dtype.kind not in "iuf"):
            raise TaskError(
                f"{type(task).__name__}.{name} must be a real array of shape {shape} (a trusted_* task's too), "
                f"got {_describe_value(v)}"
            )
    relative = getattr(task, "relative", None)
    if relative is not None and not isinstance(relative, RelativePose):
        raise TaskError(
            f"{type(task).__name__}.relative must be a RelativePose or None, got {_describe_value(relative)}"
        )


def _describe_value(v) -> str:
    if isinstance(v, np.ndarray):
        return f"an array of shape {v.shape}, dtype {v.dtype}"
    text = repr(v)
    return (text if len(text) <= 80 else text[:77] + "...") + f" ({type(v).__name__})"


def _check_relative(relative) -> None:
    if relative is not None and not isinstance(relative, RelativePose):
        raise InputError(f"relative must be a RelativePose or None, got {type(relative).__name__}")
