"""Metrics of the paper's experiments, as pure numpy functions of recorded signals.

Every function takes arrays (a time axis ``t`` [s] and one or more signals sampled on it) and returns plain floats
or dicts of floats, so the same code scores a simulation, a log from a real robot, or a synthetic signal in a test.

Paper definitions (Wang et al. 2016, Sec. 6):

- world translation error ``‖Δt_wv^w‖₂ = ‖*t_wv^w − t_wv^w‖₂`` [m] (Fig. 6, first row);
- orientation error ``‖Δε_tv^t‖₂``: the norm of the vector part of the quaternion error
  ``(*Q_tv^t)⁻¹ * Q_tv^t`` (Fig. 6, second row). For a rotation error of angle θ this is ``|sin(θ/2)|``;
- relative translation error ``‖Δt_e1e2^e1‖₂`` [m] with ``t_e1e2^e1 = R_we1ᵀ (t_we2 − t_we1)`` and relative
  orientation error ``‖Δε_e1e2^e1‖₂`` (Fig. 7), the same quaternion vector-part norm on ``R_e1e2 = R_we1ᵀ R_we2``;
- the numbers quoted are means after the first 10 s (:func:`mean_after`), the initial 0.8 m offset excluded.

Sec. 6.1's claim is qualitative; :func:`arm_measure_gap` and :func:`coefficient_of_variation` quantify it.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from evaluation.io import EvaluationError

#: The paper reports means "after the first 10 s" (Figs. 6-7).
SETTLE_TIME_S = 10.0


# ---------------------------------------------------------------------------------------------------- input checks
def _signal(name: str, x, ndim_tail: int = 0) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim < 1 + ndim_tail or a.shape[0] == 0:
        raise EvaluationError(f"{name} must be a non-empty array of samples, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise EvaluationError(f"{name} has a non-finite value ({a.ravel()[~np.isfinite(a.ravel())][0]})")
    return a


def _same_length(*pairs: tuple[str, np.ndarray]) -> None:
    n = pairs[0][1].shape[0]
    for name, a in pairs[1:]:
        if a.shape[0] != n:
            raise EvaluationError(f"{name} has {a.shape[0]} samples, {pairs[0][0]} has {n}")


# ---------------------------------------------------------------------------------------------------- rotations
def rotation_to_quaternion(R) -> np.ndarray:
    """Unit quaternions ``[w, x, y, z]`` (w ≥ 0) of rotation matrices ``R`` (…×3×3), by Shepperd's method.

    Each matrix is divided by the largest of ``4w², 4x², 4y², 4z²``, so the result is accurate at every angle,
    including half turns.
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise EvaluationError(f"rotation matrices must be …×3×3, got shape {R.shape}")
    m = R.reshape(-1, 3, 3)
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    d21, d02, d10 = m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]
    s01, s02, s12 = m[:, 0, 1] + m[:, 1, 0], m[:, 0, 2] + m[:, 2, 0], m[:, 1, 2] + m[:, 2, 1]
    # 4·(w², x², y², z²) for every matrix; pick the largest
    four_sq = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], axis=1)
    k = np.argmax(four_sq, axis=1)
    s = 2.0 * np.sqrt(np.maximum(four_sq[np.arange(k.size), k], 1e-300))  # 4 × the chosen component
    candidates = np.stack(
        [
            np.stack([s / 4, d21 / s, d02 / s, d10 / s], axis=1),
            np.stack([d21 / s, s / 4, s01 / s, s02 / s], axis=1),
            np.stack([d02 / s, s01 / s, s / 4, s12 / s], axis=1),
            np.stack([d10 / s, s02 / s, s12 / s, s / 4], axis=1),
        ]
    )
    q = candidates[k, np.arange(k.size)]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1.0
    return q.reshape((*R.shape[:-2], 4))


def quaternion_vector_error(R_ref, R) -> np.ndarray:
    """``‖vec((*Q)⁻¹ * Q)‖₂`` for reference and actual rotations (…×3×3): ``|sin(θ/2)|``, θ the error angle.

    Invariant to the quaternion sign, 0 for equal rotations, 1 for a half turn.
    """
    R_ref, R = np.asarray(R_ref, dtype=float), np.asarray(R)
    if R_ref.shape != R.shape:
        raise EvaluationError(f"reference rotations have shape {R_ref.shape}, actual ones {R.shape}")
    R_err = np.swapaxes(R_ref, -1, -2) @ R
    return np.linalg.norm(rotation_to_quaternion(R_err)[..., 1:], axis=-1)


def translation_error(p_ref, p) -> np.ndarray:
    """``‖*t − t‖₂`` per sample [m] for positions (N×3)."""
    p_ref, p = _signal("reference positions", p_ref, 1), _signal("positions", p)
    _same_length(("reference positions", p_ref), ("positions", p))
    return np.linalg.norm(p_ref - p, axis=-1)


def relative_pose(T_we1, T_we2) -> tuple[np.ndarray, np.ndarray]:
    """Pose of ``e2`` in ``e1`` from world poses (…×4×4): ``t_e1e2^e1 = R_we1ᵀ(t_we2 − t_we1)``, ``R_e1e2``."""
    T1, T2 = np.asarray(T_we1, dtype=float), np.asarray(T_we2, dtype=float)
    R1t = np.swapaxes(T1[..., :3, :3], -1, -2)
    p12 = np.einsum("...ij,...j->...i", R1t, T2[..., :3, 3] - T1[..., :3, 3])
    return p12, R1t @ T2[..., :3, :3]


# ---------------------------------------------------------------------------------------------------- time windows
def after(t, x, t0: float = SETTLE_TIME_S) -> np.ndarray:
    """The samples of ``x`` with ``t ≥ t0`` (raises when there are none: the run is shorter than ``t0``)."""
    t, x = _signal("time", t), _signal("signal", x)
    _same_length(("time", t), ("signal", x))
    keep = t >= t0 - 1e-9
    if not np.any(keep):
        raise EvaluationError(f"no samples after t0 = {t0} s (the run ends at {t[-1]:.3f} s)")
    return x[keep]


def mean_after(t, x, t0: float = SETTLE_TIME_S) -> float:
    """Mean of ``x`` over the samples at ``t ≥ t0`` — the paper's "mean after the first 10 s"."""
    return float(np.mean(after(t, x, t0)))


def summarize_after(t, x, t0: float = SETTLE_TIME_S) -> dict[str, float]:
    """Mean, RMS, max and final value of ``x`` after ``t0``."""
    w = after(t, x, t0)
    return {
        "mean": float(np.mean(w)),
        "rms": float(np.sqrt(np.mean(w**2))),
        "max": float(np.max(w)),
        "final": float(w[-1]),
    }


# ---------------------------------------------------------------------------------------------------- Sec. 6.1
def arm_measure_gap(gamma_1, gamma_2) -> float:
    """How far apart the two arms' manipulability measures are: ``mean|γ₁ − γ₂| / mean((|γ₁| + |γ₂|)/2)``.

    0 when the curves coincide ("overlap" in Fig. 3), 2 when one arm's measure is zero throughout. Dimensionless
    and independent of the sign convention of γ (the paper's (12) is negative).
    """
    g1, g2 = _signal("gamma_1", gamma_1), _signal("gamma_2", gamma_2)
    _same_length(("gamma_1", g1), ("gamma_2", g2))
    scale = float(np.mean(0.5 * (np.abs(g1) + np.abs(g2))))
    if scale == 0.0:
        raise EvaluationError("both manipulability measures are zero throughout: the gap is undefined")
    return float(np.mean(np.abs(g1 - g2)) / scale)


def _mean_magnitude(x: np.ndarray, what: str) -> float:
    """``|mean(x)|``, the denominator of a relative measure ``what``; a zero mean leaves it undefined."""
    m = float(np.mean(x))
    if m == 0.0:
        raise EvaluationError(f"the signal's mean is zero: its {what} is undefined")
    return abs(m)


def coefficient_of_variation(x) -> float:
    """``std(x) / |mean(x)|`` (population std): how much a measure varies over time relative to its size."""
    x = _signal("signal", x)
    return float(np.std(x) / _mean_magnitude(x, "coefficient of variation"))


def relative_range(x) -> float:
    """``(max(x) − min(x)) / |mean(x)|``: the peak-to-peak variation relative to the mean."""
    x = _signal("signal", x)
    return float((np.max(x) - np.min(x)) / _mean_magnitude(x, "relative range"))


# ---------------------------------------------------------------------------------------------------- statistics
def paired_difference(
    treatment, baseline, confidence: float = 0.95, method: str = "bootstrap", n_boot: int = 10_000, seed: int = 0
) -> dict[str, float | int | str]:
    """Mean of ``treatment − baseline`` over paired episodes (same seed) with a confidence interval.

    ``method="bootstrap"``: percentile interval of the mean difference over ``n_boot`` resamples of the pairs
    (a fixed ``seed`` makes it reproducible). ``method="t"``: Student-t interval ``d̄ ± t_{n−1} s_d/√n``.
    Returns ``mean_diff, ci_low, ci_high, n, confidence, method``; with one pair the interval is the point.
    """
    a, b = _signal("treatment", treatment), _signal("baseline", baseline)
    _same_length(("treatment", a), ("baseline", b))
    if not 0.0 < confidence < 1.0:
        raise EvaluationError(f"confidence must be in (0, 1), got {confidence}")
    d = a - b
    n = d.shape[0]
    mean = float(np.mean(d))
    if n == 1 or np.all(d == d[0]):
        lo = hi = mean
    elif method == "bootstrap":
        rng = np.random.default_rng(seed)
        means = d[rng.integers(0, n, size=(n_boot, n))].mean(axis=1)
        alpha = 1.0 - confidence
        lo, hi = (float(v) for v in np.quantile(means, [alpha / 2, 1 - alpha / 2]))
    elif method == "t":
        half = float(stats.t.ppf(0.5 + confidence / 2, n - 1) * np.std(d, ddof=1) / np.sqrt(n))
        lo, hi = mean - half, mean + half
    else:
        raise EvaluationError(f"unknown confidence-interval method {method!r}; choose 'bootstrap' or 't'")
    return {"mean_diff": mean, "ci_low": lo, "ci_high": hi, "n": int(n), "confidence": confidence, "method": method}


def ratio(after_value: float, before_value: float) -> float:
    """``after / before`` (e.g. the γ_v improvement factor of Sec. 6.2: −0.0820 / −0.0220 = 3.7)."""
    if before_value == 0.0 or not np.isfinite(before_value) or not np.isfinite(after_value):
        raise EvaluationError(f"cannot form the ratio {after_value} / {before_value}")
    return float(after_value / before_value)
