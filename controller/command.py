"""The controllers' per-tick output: :class:`ControlCommand` (joint velocities, statuses, measures, errors)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from controller.tick import Tick


@dataclass(frozen=True, eq=False)
class ControlCommand:
    """One tick's output. Velocities are joint velocities [m/s, rad/s]; manipulabilities are positive magnitudes.

    Attributes:
        qdot: all joint velocities in joint order (``3 + 2 n``,: the robot's ``nq``), read-only; ``base_velocity``
            (3,: base x, y along the world axes [m/s], yaw [rad/s]), ``left_arm_velocity`` and
            ``right_arm_velocity`` (n, [rad/s]) are views.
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
    _tick: Tick | None = field(default=None, repr=False)  # or a controller.native.NativeTick

    @property
    def base_velocity(self) -> np.ndarray:
        return self.qdot[:3]

    @property
    def left_arm_velocity(self) -> np.ndarray:
        return self.qdot[3 : 3 + (self.qdot.shape[0] - 3) // 2]

    @property
    def right_arm_velocity(self) -> np.ndarray:
        return self.qdot[3 + (self.qdot.shape[0] - 3) // 2 :]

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
        return math.nan if self._tick is None else self._tick.dual_arm()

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


def make_command(
    qdot,
    vkc_velocity,
    ok,
    status,
    qp1_status,
    qp2_status,
    solve_time_s,
    manipulability_left,
    manipulability_right,
    vkc_manipulability_left,
    vkc_manipulability_right,
    qp1_iterations,
    qp2_iterations,
    errors,
    tick,
) -> ControlCommand:
    """``ControlCommand(qdot, …, errors, tick)``, the same object, built without the frozen dataclass's
    ``__init__`` (one ``object.__setattr__`` per field, ~3 µs, a tenth of a compiled tick): the fields go into the
    instance's dictionary at once. What a controller's ``step`` returns every tick; ``tests/test_command.py`` checks
    that it fills every field as the constructor does."""
    cmd = _new(ControlCommand)
    cmd.__dict__.update(
        {
            "qdot": qdot,
            "vkc_velocity": vkc_velocity,
            "ok": ok,
            "status": status,
            "qp1_status": qp1_status,
            "qp2_status": qp2_status,
            "solve_time_s": solve_time_s,
            "manipulability_left": manipulability_left,
            "manipulability_right": manipulability_right,
            "vkc_manipulability_left": vkc_manipulability_left,
            "vkc_manipulability_right": vkc_manipulability_right,
            "qp1_iterations": qp1_iterations,
            "qp2_iterations": qp2_iterations,
            "_errors": errors,
            "_tick": tick,
        }
    )
    return cmd


_new = object.__new__
