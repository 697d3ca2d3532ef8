"""Controller configuration: every weight, gain and limit of both QPs, with units, as one frozen dataclass.

Override with :func:`dataclasses.replace`; :meth:`ControllerConfig.validate` (run on construction) refuses a bad
value by naming the field and the value.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from controller.errors import ConfigError


def _vec(values) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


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
        joint_velocity_weight: ``W`` for the 14 arm joints [cost / (rad/s)²].
        vkc_slack_weight: slack of the VKC constraint (8).
        relative_slack_weight: slack of the relative-pose rows (9-10); must dominate vkc_slack_weight because
            drift there becomes internal force in a closed chain.
        manipulability_gain: ``λ`` of the linear term along the VKC manipulability gradient (13-14) [cost / rad];
            the master-slave controller applies the same ``λ`` to the gradient of Yoshikawa's (12) of both arms.

    Admittance (19):
        admittance_damping: ``D`` diagonal, ``V_bv^v = D⁻¹ h^v`` [N·s/m ×3, N·m·s/rad ×3].

    Limits (the base and joint velocity limits and joint position limits come from the robot model):
        vkc_velocity_limit: ``χ̇_max`` [m/s ×3, rad/s ×3].
        velocity_limit_scale: fraction of each model velocity limit the controller may command.
        position_limit_margin: distance kept from joint position limits [rad].
        position_limit_gain: a joint may approach its limit at ``gain × distance`` per second [1/s].

    Solver (OSQP, one persistent workspace per QP):
        eps_abs, eps_rel: tolerances (1e-6: the 1e-3 default is too loose for millimetre tracking).
        max_iter: iteration cap per solve.
        fallback_scale: on a failed solve the controller returns the last good command times this factor (0 = stop).

    Backend (:mod:`controller.native`):
        backend: ``"auto"`` (default: the compiled tick ``controller._core`` when it is built and supports the
            controller and robot, else the readable Python path), ``"compiled"`` (required; ConfigError if not
            available) or ``"python"`` (the readable path, the reference the compiled one is tested against).
            Fixed for a controller's lifetime (``set_config`` refuses a change).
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
    manipulability_gain: float = 1.0

    admittance_damping: tuple[float, ...] = (40.0, 40.0, 40.0, 10.0, 10.0, 10.0)

    vkc_velocity_limit: tuple[float, ...] = (0.5, 0.5, 0.5, 1.0, 1.0, 1.0)
    velocity_limit_scale: float = 1.0
    position_limit_margin: float = 0.02
    position_limit_gain: float = 5.0

    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    max_iter: int = 4000
    fallback_scale: float = 0.5

    backend: str = "auto"

    def __post_init__(self):
        for name, n in (("base_weight", 3), ("vkc_weight", 6), ("admittance_damping", 6), ("vkc_velocity_limit", 6)):
            value = getattr(self, name)
            try:
                vec = _vec(np.broadcast_to(np.asarray(value, dtype=float), (n,)))
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"ControllerConfig.{name} must be a number or {n} numbers, got {value!r}") from exc
            object.__setattr__(self, name, vec)
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first invalid field and its value."""
        positive = (
            "gain_translation",
            "gain_orientation",
            "gain_relative_translation",
            "gain_relative_orientation",
            "qp1_slack_weight",
            "joint_velocity_weight",
            "vkc_slack_weight",
            "relative_slack_weight",
            "position_limit_gain",
            "eps_abs",
            "eps_rel",
            "velocity_limit_scale",
        )
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ConfigError(f"ControllerConfig.{name} must be a positive finite number, got {v!r}")
        for name in ("base_weight", "vkc_weight", "admittance_damping", "vkc_velocity_limit"):
            vec = np.asarray(getattr(self, name))
            if not (np.all(np.isfinite(vec)) and np.all(vec > 0)):
                raise ConfigError(f"ControllerConfig.{name} must be positive and finite, got {tuple(vec)}")
        if not (np.isfinite(self.manipulability_gain) and self.manipulability_gain >= 0):
            raise ConfigError(f"ControllerConfig.manipulability_gain must be ≥ 0, got {self.manipulability_gain!r}")
        if not (
            isinstance(self.vkc_posture_gain, (int, float))
            and np.isfinite(self.vkc_posture_gain)
            and self.vkc_posture_gain >= 0
        ):
            raise ConfigError(f"ControllerConfig.vkc_posture_gain must be ≥ 0, got {self.vkc_posture_gain!r}")
        if not (0 < self.velocity_limit_scale <= 1):
            raise ConfigError(
                f"ControllerConfig.velocity_limit_scale must be in (0, 1], got {self.velocity_limit_scale!r}"
            )
        if not (0 <= self.fallback_scale <= 1):
            raise ConfigError(f"ControllerConfig.fallback_scale must be in [0, 1], got {self.fallback_scale!r}")
        if not (np.isfinite(self.position_limit_margin) and self.position_limit_margin >= 0):
            raise ConfigError(f"ControllerConfig.position_limit_margin must be ≥ 0, got {self.position_limit_margin!r}")
        if not (isinstance(self.max_iter, int) and self.max_iter > 0):
            raise ConfigError(f"ControllerConfig.max_iter must be a positive integer, got {self.max_iter!r}")
        if self.backend not in ("auto", "compiled", "python"):
            raise ConfigError(
                f"ControllerConfig.backend must be one of 'auto', 'compiled', 'python', got {self.backend!r}"
            )
        if not isinstance(self.feedforward, bool):
            raise ConfigError(f"ControllerConfig.feedforward must be a bool, got {self.feedforward!r}")

    def replace(self, **changes) -> ControllerConfig:
        """``dataclasses.replace`` that names an unknown field instead of a bare TypeError."""
        names = {f.name for f in dataclasses.fields(self)}
        for k in changes:
            if k not in names:
                raise ConfigError(f"ControllerConfig has no field {k!r}; fields: {sorted(names)}")
        return dataclasses.replace(self, **changes)
