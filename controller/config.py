"""Controller configuration: every weight, gain and limit of both QPs, with units, as one frozen dataclass.

Override with :func:`dataclasses.replace`; :meth:`ControllerConfig.validate` (run on construction) refuses a bad
value by naming the field and the value.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from controller.errors import ConfigError

_VECTOR_LENGTHS = {
    "base_weight": 3,
    "vkc_weight": 6,
    "admittance_damping": 6,
    "admittance_mass": 6,
    "vkc_velocity_limit": 6,
    "reference_twist_limit": 2,
}

#: The choices of ``ControllerConfig.manipulability_gain_scaling``.
MANIPULABILITY_GAIN_SCALINGS = ("reset", "paper")
#: The choices of ``ControllerConfig.backend`` (:mod:`controller.native`).
BACKENDS = ("auto", "compiled", "python")
#: The choices of ``ControllerConfig.qp_solver`` (the compiled core's QP solver).
QP_SOLVERS = ("osqp", "eiquadprog")
# name → the values a ``str`` field may take
_CHOICES = {"manipulability_gain_scaling": MANIPULABILITY_GAIN_SCALINGS, "backend": BACKENDS, "qp_solver": QP_SOLVERS}


def _real(name: str, value) -> float:
    """``value`` as a Python float if it is a real number (Python or numpy, not a bool), else :class:`ConfigError`."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"ControllerConfig.{name} must be a number, got {value!r} ({type(value).__name__})")
    return float(value)


def _coerce(name: str, annotation, value):
    """``value`` normalised to the field's annotated type (numpy scalars become Python ones), or ConfigError."""
    kind = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    if kind == "bool":
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(f"ControllerConfig.{name} must be a bool, got {value!r} ({type(value).__name__})")
        return bool(value)
    if kind == "int":
        v = _real(name, value)
        if not (math.isfinite(v) and v == int(v)):
            raise ConfigError(f"ControllerConfig.{name} must be an integer, got {value!r}")
        return int(v)
    if kind == "float":
        return _real(name, value)
    if kind == "str":
        choices = _CHOICES[name]
        if not isinstance(value, str) or value not in choices:
            raise ConfigError(f"ControllerConfig.{name} must be one of {choices}, got {value!r}")
        return value
    if kind.startswith("tuple"):
        n = _VECTOR_LENGTHS.get(name)
        if isinstance(value, (str, bytes)):
            raise ConfigError(f"ControllerConfig.{name} must be a number or {n} numbers, got {value!r}")
        items = list(value) if isinstance(value, (tuple, list, np.ndarray)) else [value]
        if isinstance(value, np.ndarray) and value.ndim == 0:
            items = [value[()]]
        if n is not None and len(items) == 1:
            items = items * n
        if n is not None and len(items) != n:
            raise ConfigError(f"ControllerConfig.{name} must be a number or {n} numbers, got {value!r}")
        return tuple(_real(f"{name}[{i}]", v) for i, v in enumerate(items))
    return value


_WEIGHT_MAX = 1e12  # beyond this OSQP's double-precision KKT system is meaningless (and 2·P may overflow)
# name → (lower, lower excluded, upper, upper excluded); a float field without an entry only has to be finite
_RANGES = {
    **{
        name: (0.0, True, 1e6, False)
        for name in (
            "gain_translation",
            "gain_orientation",
            "gain_relative_translation",
            "gain_relative_orientation",
            "position_limit_gain",
        )
    },
    **{
        name: (0.0, True, _WEIGHT_MAX, False)
        for name in (
            "base_weight",
            "vkc_weight",
            "qp1_slack_weight",
            "joint_velocity_weight",
            "vkc_slack_weight",
            "relative_slack_weight",
        )
    },
    "vkc_posture_gain": (0.0, False, 1e6, False),
    "manipulability_gain": (0.0, False, _WEIGHT_MAX, False),
    "admittance_damping": (0.0, True, _WEIGHT_MAX, False),
    "admittance_mass": (0.0, False, _WEIGHT_MAX, False),
    "vkc_velocity_limit": (0.0, True, 1e6, False),
    "reference_twist_limit": (0.0, True, 1e6, False),
    "velocity_limit_scale": (0.0, True, 1.0, False),
    "position_limit_margin": (0.0, False, 1.0, False),
    "eps_abs": (0.0, True, 1.0, False),
    "eps_rel": (0.0, True, 1.0, False),
    "max_iter": (1, False, 10**9, False),
    "rho": (0.0, True, 1e6, False),
    "fallback_scale": (0.0, False, 1.0, False),
}


def _describe(name: str) -> str:
    lo, lo_open, hi, hi_open = _RANGES.get(name, (-math.inf, True, math.inf, True))
    if math.isinf(lo) and math.isinf(hi):
        return "finite"
    return f"finite and in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


@dataclass(frozen=True)
class ControllerConfig:
    """Weights, gains and limits of the two-QP VKC controller (Tables 1-2) and of the master-slave baseline (Table 3).

    Gains (the ``k`` of ``ė = −k e``):
        gain_translation: world translation of ``v`` (7) [1/s].
        gain_orientation: orientation of ``v`` relative to the torso (6) [1/s].
        gain_relative_translation, gain_relative_orientation: relative pose of the hands (9-10) [1/s].
        feedforward: add the reference's velocity ``ṗ*``, ``ω*`` to (6-7). Off reproduces the paper.

    QP 1 (Table 1) weights, ``q̇_bᵀQ_b q̇_b + χ̇ᵀQ_χ χ̇ + νᵀQ_ν ν``:
        base_weight: ``Q_b`` diagonal for (ẋ, ẏ, ψ̇) [cost / (m/s)², cost / (rad/s)²].
        vkc_weight: ``Q_χ`` diagonal for the 3 prismatic then 3 revolute VKC joints [cost / (m/s)², (rad/s)²].
            The ratio base_weight : vkc_weight decides how motion is split between driving and reaching.
        qp1_slack_weight: ``Q_1 = Q_2`` weight of the task-row slacks [cost / (m/s)², (rad/s)²].
        vkc_posture_gain: ``k_p`` of a pull of the VKC towards its nominal coordinates ``χ_0`` (the VKC of the
            posture given to ``reset``) [1/s]: the VKC term of QP 1 becomes ``‖χ̇ − k_p (χ_0 − χ)‖²_{Q_χ}``
            (angles wrapped), a linear term only. With the task satisfied by the base alone it returns ``χ`` to
            ``χ_0`` at rate ``k_p``; otherwise it shifts the split between base and VKC towards the base. 0 (the
            default) is off: the paper's QP 1 exactly (the paper has no such term, so a sustained walk drifts the
            arms towards their reach; the environments set their own value).

    QP 2 (Table 2) weights, ``q̇ᵀW q̇ + ν_vkcᵀQ ν_vkc + ν_relᵀQ_r ν_rel + λ ∇γ_v·q̇`` (``γ_v`` is the paper's
    negative measure (13), so the linear term moves along ``−∇γ_v`` and enlarges the ellipsoids):
        joint_velocity_weight: ``W`` for the arm joints [cost / (rad/s)²].
        vkc_slack_weight: slack of the VKC constraint (8).
        relative_slack_weight: slack of the relative-pose rows (9-10); must dominate vkc_slack_weight because
            drift there becomes internal force in a closed chain.
        manipulability_gain: ``λ`` of the linear term along the VKC manipulability gradient (13-14); the
            master-slave controller applies the same ``λ`` to the gradient of Yoshikawa's (12) of both arms. What
            ``λ`` multiplies is chosen by ``manipulability_gain_scaling``.
        manipulability_gain_scaling: ``"reset"`` (default) or ``"paper"``.
            ``"paper"`` is the paper's literal term: ``λ ∇γ_v · q̇`` in QP 2 and ``λ ∇γ · q̇`` in master-slave
            [λ: cost / (measure · s/rad)]. The two measures are scaled very differently (at home ``|γ_v| ≈ 0.0067``,
            ``|γ| ≈ 0.082``, and ``γ_v ∝ γ²``), so the same ``λ`` pushes master-slave's arms ~20× harder than the
            VKC's (issue 12, finding 2: 0.033 against 0.0017 rad/s from the gradient alone at home).
            ``"reset"`` divides each arm's gradient by that arm's measure at :meth:`reset`, taking (13) as the
            squared volume it is: ``λ ∇γ_vi / (2|γ_vi(q_0)|)`` and ``λ ∇γ_i / |γ_i(q_0)|``. Both are then
            ``−λ (V_i/V_i0) ∇log V_i`` with ``V_i`` the arm's ellipsoid volume (``|γ_i|``, or ``|γ_vi|^½`` relative
            to the VKC's): at reset exactly ``−λ ∇log V_i`` for both controllers [λ: cost / (rad/s)].
            Default ``"reset"`` with ``λ = 0.1``, by measurement (``scripts/manipulability_term_speed.py``: at home,
            a zero velocity task, the largest arm joint speed the term alone commands): with ``"paper"`` and λ = 1 the
            VKC's arms move at 0.0007 rad/s and master-slave's at 0.0145 rad/s (20×); with ``"reset"`` and λ = 0.1
            at 0.0049 and 0.0178 rad/s (3.6×, the rest is the two QPs' structure, not the gain), so the baseline
            keeps about the paper's strength (``λ/|γ(q_0)|`` = 0.1/0.082 ≈ 1.2) and the VKC's term gets the same
            meaning. The Sec. 6.1 verdict under each setting is in the sensitivity table (``results/report.md``).

    Admittance (19) and its virtual mass (:mod:`controller.admittance`):
        admittance_damping: ``D`` diagonal, ``V_bv^v = D⁻¹ h^v`` [N·s/m ×3, N·m·s/rad ×3].
        admittance_mass: ``M`` diagonal of the mass-damper ``M V̇ + D V = h^v`` [kg ×3, kg·m² ×3], ≥ 0: the
            wrench is low-passed with time constant ``M/D`` before (19) by :class:`controller.admittance.Admittance`,
            which a caller runs on the raw wrench to build the :class:`~controller.tasks.AdmittanceTask` (the
            controllers' tick reads ``D`` only). 0 (the default) is the paper's pure damper; with a sensing delay
            and a grasped load the damper alone is unstable (TableCarry sets 20 kg, 5 kg·m²).

    Limits (the base and joint velocity limits and joint position limits come from the robot model):
        vkc_velocity_limit: ``χ̇_max`` [m/s ×3, rad/s ×3].
        velocity_limit_scale: fraction of each model velocity limit the controller may command.
        position_limit_margin: distance kept from joint position limits [rad].
        position_limit_gain: a joint may approach its limit at ``gain × distance`` per second [1/s].
        reference_twist_limit: the largest twist a task may ask for, ``(linear [m/s], angular [rad/s])``: the
            right-hand side of the task rows (6-7)/(18)/(19) and of the relative-pose rows (9-10) is scaled down,
            direction kept, so that its linear and its angular part each stay within this norm (far out of reach
            or huge-wrench references; ``cmd.status`` then says ``reference clipped``). The defaults are ten times
            anything the PR2 can do, so normal operation never meets them; they keep OSQP's data well scaled.

    Solver (OSQP, one persistent workspace per QP):
        eps_abs, eps_rel: tolerances (1e-6: the 1e-3 default is too loose for millimetre tracking).
        max_iter: iteration cap per solve.
        rho: OSQP's ADMM step size ρ [dimensionless, OSQP's units of the constraint rows]: the initial ρ
            (0.01, :func:`~controller.qp.solver_settings`) when ``adaptive_rho`` is on, the ρ of every
            iteration when it is off. Fixed for a controller's lifetime (``set_config`` refuses a change).
        adaptive_rho: let OSQP re-estimate ρ from its residuals every 50 iterations (the default, True).
            False runs every solve at ``rho``: the iterates are then a fixed function of the data, so the two
            backends agree to rounding (``tests/test_native.py``); with it on, ρ is set by the residuals'
            ratio, which on QP 2 can be rounding noise. Fixed for a controller's lifetime.
        fallback_scale: when every attempt of a QP's recovery ladder fails (:mod:`controller.qp`) the controller
            returns the last good command times this factor (0 = stop).

    Backend (:mod:`controller.native`):
        backend: ``"auto"`` (default: the compiled tick ``controller._core`` when it is built and supports the
            controller, robot and configuration, else the readable Python path), ``"compiled"`` (required;
            ConfigError if not available) or ``"python"`` (the readable path, the reference the compiled one is
            tested against). Fixed for a controller's lifetime (``set_config`` refuses a change).
        qp_solver: the compiled core's QP solver. ``"osqp"`` (default): OSQP with the settings above, the
            paper-faithful reference and the Python path's solver. ``"eiquadprog"``: eiquadprog's dense active-set
            solver (Goldfarb-Idnani, fixed-size ``eiquadprog-rt``) on each QP's slack-condensed form
            (``native/dense_qp.hpp``: every slack eliminated through its own equality row, only the bounds left),
            equal to OSQP's answer within OSQP's tolerances (``tests/test_native.py``) and faster
            (``python -m controller.bench``); ``max_iter`` caps its active-set iterations, a failed solve takes the
            same recovery ladder and fallback with OSQP's status words. Compiled backend only: the Python backend
            refuses it (:class:`~controller.errors.ConfigError`). May change on a running controller.
    """

    gain_translation: float = 1.0
    gain_orientation: float = 1.0
    gain_relative_translation: float = 10.0
    gain_relative_orientation: float = 10.0
    feedforward: bool = False

    base_weight: tuple[float, ...] = (1.0, 1.0, 1.0)
    vkc_weight: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    qp1_slack_weight: float = 1e4
    vkc_posture_gain: float = 0.0

    joint_velocity_weight: float = 1.0
    vkc_slack_weight: float = 1e4
    relative_slack_weight: float = 1e6
    manipulability_gain: float = 0.1
    manipulability_gain_scaling: str = "reset"

    admittance_damping: tuple[float, ...] = (40.0, 40.0, 40.0, 10.0, 10.0, 10.0)
    admittance_mass: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    vkc_velocity_limit: tuple[float, ...] = (0.5, 0.5, 0.5, 1.0, 1.0, 1.0)
    velocity_limit_scale: float = 1.0
    position_limit_margin: float = 0.02
    position_limit_gain: float = 5.0
    reference_twist_limit: tuple[float, ...] = (10.0, 10.0)

    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    max_iter: int = 4000
    rho: float = 0.01
    adaptive_rho: bool = True
    fallback_scale: float = 0.5

    backend: str = "auto"
    qp_solver: str = "osqp"

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _coerce(f.name, f.type, getattr(self, f.name)))
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first invalid field and its value.

        Every field is checked by its annotated type (:func:`_coerce`: a ``float`` field takes a Python or numpy
        real number, never a bool or a string; an ``int`` field an integral number; a ``bool`` field a bool; a
        ``tuple[float, ...]`` field one number or its length of numbers), then by its range in :data:`_RANGES`
        (a field without an entry must be finite)."""
        for f in dataclasses.fields(self):
            value = _coerce(f.name, f.type, getattr(self, f.name))
            lo, lo_open, hi, hi_open = _RANGES.get(f.name, (-math.inf, True, math.inf, True))
            for v in value if isinstance(value, tuple) else (value,):
                if isinstance(v, (bool, str)):  # (a str field's choice is checked by _coerce)
                    continue
                inside = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
                if not inside:
                    shown = value if isinstance(value, tuple) else v
                    raise ConfigError(f"ControllerConfig.{f.name} must be {_describe(f.name)}, got {shown!r}")

    def replace(self, **changes) -> ControllerConfig:
        """``dataclasses.replace`` that names an unknown field instead of a bare TypeError."""
        names = {f.name for f in dataclasses.fields(self)}
        for k in changes:
            if k not in names:
                raise ConfigError(f"ControllerConfig has no field {k!r}; fields: {sorted(names)}")
        return dataclasses.replace(self, **changes)

    def given_fields(self) -> frozenset[str]:
        """The fields given when this configuration was made: those passed to the constructor (by name or by
        position); every field for one derived from another (:meth:`replace`, ``dataclasses.replace``, a copy). Not
        part of equality. What an environment's ``controller_config=`` puts over the task's own configuration
        (:class:`vkc_gym.envs.base.VKCEnv`): ``ControllerConfig(backend="python")`` changes the backend only."""
        return self.__dict__.get("_given", FIELD_NAMES)


#: Which part of the controller consumes each :class:`ControllerConfig` field, the one list of them:
#:
#: * ``"core"``: the QPs' rows, weights, limits and the command, which the compiled core reads too
#:   (``controller.native.config_dict``: directly, or through the derived arrays computed once in Python, the P
#:   diagonals of :mod:`controller.qp_layout` and the scaled limits; ``VKCCore.set_config`` takes exactly those keys);
#: * ``"solver"``: OSQP's settings, for both backends through :func:`controller.qp.solver_settings`;
#: * ``"python"``: read by the Python side only, whichever backend runs.
#:
#: ``tests/test_config.py`` fails for a field in none of them, and ``tests/test_native.py`` for a ``"core"`` field
#: that does not reach the compiled core.
FIELD_USE = {
    **dict.fromkeys(
        (
            "gain_translation",
            "gain_orientation",
            "gain_relative_translation",
            "gain_relative_orientation",
            "feedforward",
            "base_weight",
            "vkc_weight",
            "qp1_slack_weight",
            "vkc_posture_gain",
            "joint_velocity_weight",
            "vkc_slack_weight",
            "relative_slack_weight",
            "manipulability_gain",
            "manipulability_gain_scaling",
            "admittance_damping",
            "vkc_velocity_limit",
            "velocity_limit_scale",
            "position_limit_margin",
            "position_limit_gain",
            "reference_twist_limit",
            "fallback_scale",
            "qp_solver",
        ),
        "core",
    ),
    **dict.fromkeys(("eps_abs", "eps_rel", "max_iter", "rho", "adaptive_rho"), "solver"),
    "backend": "python",
    # controller.admittance filters the wrench before the tick: both backends get only the AdmittanceTask's h_v
    "admittance_mass": "python",
}

#: The names of the :class:`ControllerConfig` fields, in order.
FIELD_NAMES = frozenset(f.name for f in dataclasses.fields(ControllerConfig))
_FIELD_ORDER = tuple(f.name for f in dataclasses.fields(ControllerConfig))
_dataclass_init = ControllerConfig.__init__


@functools.wraps(_dataclass_init)
def _init_recording_given_fields(self, *args, **kwargs) -> None:
    _dataclass_init(self, *args, **kwargs)
    object.__setattr__(self, "_given", frozenset(_FIELD_ORDER[: len(args)]).union(kwargs))


ControllerConfig.__init__ = _init_recording_given_fields
