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

import math

import numpy as np
from scipy import stats

from controller.rotations import quaternion_error_5
from controller.vkc import relative_position_9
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

    The norm of the paper's error (5) (:func:`controller.rotations.quaternion_error_5`, its one implementation, on
    the series' quaternions). Invariant to the quaternion sign, 0 for equal rotations, 1 for a half turn.
    """
    R_ref, R = np.asarray(R_ref, dtype=float), np.asarray(R, dtype=float)
    if R_ref.shape != R.shape:
        raise EvaluationError(f"reference rotations have shape {R_ref.shape}, actual ones {R.shape}")
    Q, Q_ref = rotation_to_quaternion(R), rotation_to_quaternion(R_ref)
    err, _ = quaternion_error_5(np.moveaxis(Q, -1, 0), np.moveaxis(Q_ref, -1, 0))
    return np.linalg.norm(np.stack(err, axis=-1), axis=-1)


def translation_error(p_ref, p) -> np.ndarray:
    """``‖*t − t‖₂`` per sample [m] for positions (N×3)."""
    p_ref, p = _signal("reference positions", p_ref, 1), _signal("positions", p)
    _same_length(("reference positions", p_ref), ("positions", p))
    return np.linalg.norm(p_ref - p, axis=-1)


def relative_pose(T_we1, T_we2) -> tuple[np.ndarray, np.ndarray]:
    """Pose of ``e2`` in ``e1`` from world poses (…×4×4): ``t_e1e2^e1 = R_we1ᵀ(t_we2 − t_we1)``
    (:func:`controller.vkc.relative_position_9`, its one implementation, entry by entry), ``R_e1e2``."""
    T1, T2 = np.asarray(T_we1, dtype=float), np.asarray(T_we2, dtype=float)
    rows = [[T1[..., i, j] for j in range(3)] for i in range(3)]
    p12 = relative_position_9(rows, [T1[..., i, 3] for i in range(3)], [T2[..., i, 3] for i in range(3)])
    return np.stack(p12, axis=-1), np.swapaxes(T1[..., :3, :3], -1, -2) @ T2[..., :3, :3]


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


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a success rate ``successes / n`` (exact at the bounds 0 and n, where the normal
    interval collapses to a point: 50/50 successes give [0.929, 1])."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise EvaluationError(f"a success interval needs n ≥ 1 episodes, got {n!r}")
    if not 0 <= successes <= n:
        raise EvaluationError(f"successes must be in [0, {n}], got {successes!r}")
    if not 0.0 < confidence < 1.0:
        raise EvaluationError(f"confidence must be in (0, 1), got {confidence}")
    z = float(stats.norm.ppf(0.5 + confidence / 2))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    return (0.0 if successes == 0 else lo), (1.0 if successes == n else hi)  # exact at the bounds, no rounding


def ratio(after_value: float, before_value: float) -> float:
    """``after / before`` (e.g. the γ_v improvement factor of Sec. 6.2: −0.0820 / −0.0220 = 3.7)."""
    if before_value == 0.0 or not np.isfinite(before_value) or not np.isfinite(after_value):
        raise EvaluationError(f"cannot form the ratio {after_value} / {before_value}")
    return float(after_value / before_value)


# ---------------------------------------------------------------------------------------------------- base motion
def _rot2(yaw: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (n, 2, 2)


def motion_shares(t, base_pose, p_wv, t0: float = SETTLE_TIME_S) -> dict[str, float]:
    """Where the horizontal motion of ``v`` came from: the base's translation, the base's turning, or the arms.

    With the base at ``p_wb`` (world x, y) and yaw ``ψ``, and ``r = R(ψ)ᵀ (p_wv − p_wb)`` v's offset in the base
    frame, v's world velocity is exactly ``ṗ_wb + ψ̇ ẑ × R r + R ṙ``: translation, turn and arms. Each part's
    share along an axis ``u`` is its projection on v's own velocity, ``Σ (part·u)(ṗ_wv·u) / Σ (ṗ_wv·u)²`` over the
    samples after ``t0``: the three shares sum to 1 (up to the finite differences' error); a negative share is a
    part moving against v. The axes are the base's heading at the first sample (``forward``) and its left
    (``lateral``), so a robot starting at yaw 0 has them along world x and y. Derivatives are central differences
    (:func:`numpy.gradient`) on the samples, yaw unwrapped first.

    Returns ``{axis}_share_{base_translation, base_turn, arms}`` for ``axis`` in ``forward, lateral``, and
    ``{axis}_speed_rms_mps``, v's RMS speed along each.
    """
    t = _signal("time", t)
    pose, p = _signal("base_pose", base_pose, 1), _signal("p_wv", p_wv, 1)
    _same_length(("time", t), ("base_pose", pose), ("p_wv", p))
    if pose.shape[1] != 3 or p.shape[1] < 2 or t.shape[0] < 3:
        raise EvaluationError(
            f"motion_shares needs ≥ 3 samples of base_pose (x, y, yaw) and p_wv (x, y, …), got {pose.shape}, {p.shape}"
        )
    yaw = np.unwrap(pose[:, 2])
    p_wb, offset = pose[:, :2], p[:, :2] - pose[:, :2]
    R = _rot2(yaw)
    r = np.einsum("nji,nj->ni", R, offset)  # R(ψ)ᵀ (p_wv − p_wb)
    d = lambda x: np.gradient(x, t, axis=0)  # noqa: E731
    v_total = d(p[:, :2])
    parts = {
        "base_translation": d(p_wb),
        "base_turn": d(yaw)[:, None] * np.stack([-offset[:, 1], offset[:, 0]], -1),
        "arms": np.einsum("nij,nj->ni", R, d(r)),
    }
    keep = t >= t0 - 1e-9
    if not np.any(keep):
        raise EvaluationError(f"no samples after t0 = {t0} s (the run ends at {t[-1]:.3f} s)")
    c0, s0 = np.cos(yaw[0]), np.sin(yaw[0])
    out: dict[str, float] = {}
    for axis, u in (("forward", np.array([c0, s0])), ("lateral", np.array([-s0, c0]))):
        vt = v_total[keep] @ u
        denom = float(np.sum(vt * vt))
        for name, part in parts.items():
            out[f"{axis}_share_{name}"] = float(np.sum((part[keep] @ u) * vt) / denom) if denom > 0 else float("nan")
        out[f"{axis}_speed_rms_mps"] = float(np.sqrt(np.mean(vt * vt)))
    return out


def axis_errors(t, base_pose, p_ref, p, t0: float = SETTLE_TIME_S) -> dict[str, float]:
    """Mean absolute position error ``*p − p`` along the base's first heading (``forward``), its left
    (``lateral``) and world z (``vertical``) after ``t0`` [m] (the axes of :func:`motion_shares`)."""
    t = _signal("time", t)
    pose, pr, pa = _signal("base_pose", base_pose, 1), _signal("p_ref", p_ref, 1), _signal("p", p, 1)
    _same_length(("time", t), ("base_pose", pose), ("p_ref", pr), ("p", pa))
    e = pr - pa
    c0, s0 = np.cos(pose[0, 2]), np.sin(pose[0, 2])
    along = {"forward": e[:, 0] * c0 + e[:, 1] * s0, "lateral": -e[:, 0] * s0 + e[:, 1] * c0, "vertical": e[:, 2]}
    return {f"{axis}_error_mean_m": float(np.mean(np.abs(after(t, x, t0)))) for axis, x in along.items()}


def base_turning(t, base_pose, t0: float = SETTLE_TIME_S) -> dict[str, float]:
    """How much the base turned after ``t0``: the range of its (unwrapped) yaw ``max ψ − min ψ`` [rad], the
    largest deviation from its first heading ``max|ψ − ψ(0)|`` [rad] and the RMS yaw rate [rad/s] (central
    differences)."""
    t = _signal("time", t)
    pose = _signal("base_pose", base_pose, 1)
    _same_length(("time", t), ("base_pose", pose))
    yaw = np.unwrap(pose[:, 2])
    w = after(t, yaw, t0)
    rate = after(t, np.gradient(yaw, t), t0)
    return {
        "base_yaw_range_rad": float(np.max(w) - np.min(w)),
        "base_yaw_deviation_max_rad": float(np.max(np.abs(w - yaw[0]))),
        "base_yaw_rate_rms_rad_s": float(np.sqrt(np.mean(rate**2))),
    }


def wheel_utilisation(
    base_velocity, wheel_radius: float, wheel_separation: float, wheel_velocity_limit: float, level: float = 0.99
) -> dict[str, float]:
    """A differential drive's wheel use from its base velocity ``(ẋ, ẏ, ψ̇)`` in the base frame: each wheel turns
    at ``(ẋ ∓ ψ̇ b/2)/r``; the utilisation is the faster wheel's ``|ω|/ω_max``. Returns its maximum, mean and the
    fraction of samples at or above ``level`` (saturated), and the largest lateral speed ``|ẏ|`` [m/s] (a
    differential drive's is zero but for slip)."""
    v = _signal("base_velocity", base_velocity, 1)
    for name, x in (
        ("radius", wheel_radius),
        ("separation", wheel_separation),
        ("velocity limit", wheel_velocity_limit),
    ):
        if not (np.isfinite(x) and x > 0):
            raise EvaluationError(f"wheel {name} must be positive and finite, got {x}")
    half = 0.5 * wheel_separation * v[:, 2]
    u = np.maximum(np.abs(v[:, 0] - half), np.abs(v[:, 0] + half)) / (wheel_radius * wheel_velocity_limit)
    return {
        "wheel_utilisation_max": float(np.max(u)),
        "wheel_utilisation_mean": float(np.mean(u)),
        "wheel_saturated_fraction": float(np.mean(u >= level)),
        "base_lateral_speed_max_mps": float(np.max(np.abs(v[:, 1]))),
    }
