"""Joint velocity bounds that also keep the joint positions inside their limits at the next tick."""

from __future__ import annotations

import numpy as np


def joint_velocity_bounds(q, q_lower, q_upper, v_max, margin, gain, dt):
    """Joint velocity bounds that also keep the positions inside their limits at the next tick.

    ``q̇ ≤ min(v_max, k (q_max − m − q), (q_max − m − q)/dt)`` (and symmetrically below), so a joint approaches its
    margin exponentially and an integrated step never crosses it. Both bounds are clipped to ``[−v_max, v_max]``;
    a joint already outside its limits gets bounds that move it back; where the bounds would cross (a range
    narrower than the margins) the lower bound collapses onto the upper one, so always ``lower ≤ upper``.
    """
    return JointVelocityBounds(q_lower, q_upper, v_max, margin, gain)(q, dt)


class JointVelocityBounds:
    """:func:`joint_velocity_bounds` with the limits, margin, gain and velocity limits fixed (the per-tick path).

    With ``r = q_max − m − q`` (upper) and ``r = q_min + m − q`` (lower), both rows at once:
    ``min(k r, r/dt) = r · (min(k, 1/dt) if r ≥ 0 else max(k, 1/dt))`` and
    ``max(k r, r/dt) = r · (min(k, 1/dt) if r ≤ 0 else max(k, 1/dt))``.
    """

    _SIGN = np.array([[1.0], [-1.0]])

    def __init__(self, q_lower, q_upper, v_max, margin: float, gain: float):
        self._limits = np.array((np.asarray(q_upper) - margin, np.asarray(q_lower) + margin))  # (2, n)
        self._v_max = np.asarray(v_max, dtype=float)
        self._neg_v_max = -self._v_max
        self._gain = float(gain)

    def __call__(self, q, dt: float, out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` at ``q``; with ``out`` (2×n, e.g. a QP's ``lu`` columns) written there as its rows."""
        room = self._limits - q  # [room up; room down]
        inv_dt = 1.0 / dt
        slow, fast = min(self._gain, inv_dt), max(self._gain, inv_dt)
        X = room * np.where(room * self._SIGN >= 0.0, slow, fast)  # [upper; lower] before the velocity limits
        if out is None:
            out = np.empty_like(X)
        np.minimum(np.maximum(X, self._neg_v_max), self._v_max, out=out[::-1])
        lo, hi = out[0], out[1]
        np.minimum(lo, hi, out=lo)
        return lo, hi
