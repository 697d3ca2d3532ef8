"""controller.limits: joint velocity bounds that keep the positions inside their limits at the next tick."""

from __future__ import annotations

import numpy as np

from controller.limits import JointVelocityBounds, joint_velocity_bounds


def test_joint_velocity_bounds_equal_the_readable_formula():
    """The per-tick bounds (both rows at once) equal min(v, k r, r/dt) / max(−v, k r, r/dt) row by row, for joints
    inside, at and outside their limits, with gains above and below 1/dt, and lower ≤ upper always."""
    rng = np.random.default_rng(8)
    n = 14
    lo_q = rng.uniform(-2.0, 0.0, n)
    hi_q = lo_q + rng.uniform(0.01, 3.0, n)  # some ranges narrower than twice the margin
    v = rng.uniform(0.5, 3.0, n)
    for gain, dt, margin in ((5.0, 0.005, 0.02), (500.0, 0.005, 0.02), (5.0, 0.5, 0.1)):
        bounds = JointVelocityBounds(lo_q, hi_q, v, margin, gain)
        for _ in range(50):
            q = rng.uniform(lo_q - 0.2, hi_q + 0.2)
            lo, hi = bounds(q, dt)
            r_up, r_lo = hi_q - margin - q, lo_q + margin - q
            hi_ref = np.clip(np.minimum(gain * r_up, r_up / dt), -v, v)
            lo_ref = np.minimum(np.clip(np.maximum(gain * r_lo, r_lo / dt), -v, v), hi_ref)
            np.testing.assert_allclose(hi, hi_ref, rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(lo, lo_ref, rtol=1e-14, atol=1e-14)
            assert np.all(lo <= hi)
            np.testing.assert_array_equal(joint_velocity_bounds(q, lo_q, hi_q, v, margin, gain, dt)[1], hi)
