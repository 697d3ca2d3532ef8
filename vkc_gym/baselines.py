"""TableCarry's non-learned baselines, the objective they are scored on, and the seeds each use may draw.

**Objective** (one score per episode, lower is better; :func:`objective`):

    J = mean ‖f_v‖ + w_osc · oscillation + P · [terminated]

with ``mean ‖f_v‖`` the episode's mean interaction force at ``v`` [N], ``oscillation`` the RMS over the episode of
``info["force_oscillation_n"]`` (the force high-passed at 2 Hz) [N], ``w_osc`` = :data:`OSCILLATION_WEIGHT` (2:
a newton of shaking costs twice a newton of steady pull: vibration is what a person notices first) and the
termination penalty ``P`` = :data:`TERMINATION_PENALTY_N` (100 N, more than any completed episode's score: a
dropped or over-forced table is worse than any carry).

**Baselines** (policies over the env's own action space, ``policy(obs) -> action``, ``policy.reset()`` per
episode):

- :class:`ConstantWeights`: fixed multipliers on the weight groups (the analytic controller is the zero action;
  the best constant is the search's winner, :mod:`training.search`);
- :class:`VariableAdmittance`: the damping scheduled on the person's intended motion as in Lecours, Mayer-St-Onge
  and Gosselin, "Variable admittance control of a four-degree-of-freedom intelligent assist device", ICRA 2012:
  damping falls when the person accelerates along their direction of motion and rises when they decelerate,

      D = D_c · clip(1 − α · a_∥ / a_ref, m_min, m_max),    a_∥ = v̂·â / max(‖v̂‖, v_min)

  with the intended velocity ``v̂`` the robot's sensed base velocity (it follows the person) and ``â`` its
  derivative through a first-order low-pass (time constant :data:`VA_ACCEL_FILTER_S`), ``D_c`` the best constant
  damping (the other groups, the virtual mass included, stay at the best constant), ``a_ref`` = 1 m/s², the bounds
  ``m_min`` = 0.75 and ``m_max`` = 3 (Lecours et al. bound the damping too; below 0.75 D_c lies the grid's region
  where episodes start to fail: the search's table), and the gain α tuned on the tuning seeds
  (``python -m training.search va``).

**Seeds** (disjoint): the search tunes on :data:`TUNING_SEED_BASE` + i; ``training`` trains on seeds ≥ 1 000 000
drawn from its own streams and validates on 500 000 + i (``training.envs``); the held-out evaluation uses
:data:`HELD_OUT_SEED` + i (``vkc-eval table-carry``), which nothing tunes or trains on. Each seed draws its own
path and interaction conditions, so held-out episodes also have conditions never seen in tuning.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controller.errors import InputError

#: The objective J's weight on the oscillation (the episode RMS of ``force_oscillation_n``) [–].
OSCILLATION_WEIGHT = 2.0
#: What J adds for an episode that ends early (a broken grasp, a tipped table, the force limit) [N].
TERMINATION_PENALTY_N = 100.0
#: First seed of the held-out evaluation (``vkc-eval table-carry``; the oracle runs on the same episodes).
HELD_OUT_SEED = 10_000
#: First seed of the constant-weight search and of the variable-admittance gain's tuning.
TUNING_SEED_BASE = 2_000_000
PATH_FAMILIES = ("straight", "turn", "s_curve", "sidestep", "stop_and_go")
#: The reference damping and virtual mass the search's multipliers scale: the controller's default ``D`` and
#: TableCarry's former default ``M`` (the values issue 13 measured) [N·s/m ×3, N·m·s/rad ×3; kg ×3, kg·m² ×3].
REFERENCE_DAMPING = (40.0, 40.0, 40.0, 10.0, 10.0, 10.0)
REFERENCE_MASS = (20.0, 20.0, 20.0, 5.0, 5.0, 5.0)
VA_ACCEL_FILTER_S = 0.5
VA_REFERENCE_ACCEL = 1.0
VA_MIN_SPEED = 0.05


def objective(force_mean_n: float, oscillation_n: float, terminated: bool) -> float:
    """The episode score ``J`` of the module docstring [N]."""
    return float(force_mean_n) + OSCILLATION_WEIGHT * float(oscillation_n) + TERMINATION_PENALTY_N * bool(terminated)


def episodes(first_seed: int, per_family: int, families: Sequence[str] = PATH_FAMILIES) -> list[tuple[str, int]]:
    """The ``(family, seed)`` list of an evaluation or search: ``per_family`` seeds from ``first_seed`` per family."""
    return [(f, int(first_seed) + i) for f in families for i in range(per_family)]


def episode_scores(force, oscillation, jerk, terminated: bool, reason: str = "") -> dict:
    """The per-episode metrics from the per-step ``interaction_force``, ``force_oscillation_n`` and ``base_jerk``
    series: force mean/max [N], oscillation (RMS of the steps' values) [N], RMS base jerk [m/s³], success, J."""
    f = np.nan_to_num(np.asarray(force, dtype=float), nan=0.0)
    osc = np.nan_to_num(np.asarray(oscillation, dtype=float), nan=0.0)
    jerk = np.nan_to_num(np.asarray(jerk, dtype=float), nan=0.0)
    if f.size == 0:
        raise InputError("an episode with no steps has no score")
    oscillation_rms = float(np.sqrt(np.mean(osc**2)))
    out = {
        "success": not terminated,
        "termination_reason": reason,
        "steps": int(f.size),
        "interaction_force_mean_n": float(f.mean()),
        "interaction_force_max_n": float(f.max()),
        "oscillation": oscillation_rms,
        "base_jerk_rms": float(np.sqrt(np.mean(jerk**2))),
    }
    out["objective"] = objective(out["interaction_force_mean_n"], oscillation_rms, terminated)
    return out


class ConstantWeights:
    """The same action every step (zero: the analytic controller)."""

    name = "constant"

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)

    def reset(self) -> None:
        pass

    def __call__(self, obs) -> np.ndarray:
        return self.action


@dataclass(frozen=True)
class VariableAdmittanceParams:
    """The law's gain α [s²/m] (``1 − α a_∥ / a_ref``), the constant action it modulates (the best constant) and the
    bounds of the damping multiplier (also kept within the damping group's range)."""

    gain: float = 1.0
    base_action: tuple[float, ...] | None = None
    min_multiplier: float = 0.75
    max_multiplier: float = 3.0


class VariableAdmittance:
    """Lecours et al. (ICRA 2012) variable damping over the env's action (module docstring).

    Args:
        env: the (unwrapped) TableCarry env whose action and observation it uses (``admittance_damping`` must be
            a group of its action, ``base_velocity`` a part of its observation).
        params: :class:`VariableAdmittanceParams`.
    """

    name = "variable_admittance"

    def __init__(self, env, params: VariableAdmittanceParams | None = None):
        env = getattr(env, "unwrapped", env)
        self.params = params if params is not None else VariableAdmittanceParams()
        groups = env.residual.groups
        if getattr(env, "action_rate_limit", None) is not None:
            raise InputError(
                f"the variable admittance sets the residual itself: make the env with action_rate_limit=None "
                f"(it has {env.action_rate_limit})"
            )
        if "admittance_damping" not in groups:
            raise InputError(f"the variable admittance needs the admittance_damping group; the env has {groups}")
        self._i = groups.index("admittance_damping")
        self._log_r = float(env.residual.log_ranges[self._i])
        self._vel = env.observation_structure["base_velocity"]
        self._dt = float(env.dt)
        base = self.params.base_action
        self._base = np.zeros(len(groups)) if base is None else np.asarray(base, dtype=float)
        if self._base.shape != (len(groups),):
            raise InputError(f"base_action must have {len(groups)} components (groups {groups}), got {base!r}")
        self.reset()

    def reset(self) -> None:
        self._v_prev = None
        self._a = np.zeros(2)
        self.last_multiplier = 1.0

    def multiplier(self, v: np.ndarray) -> float:
        """The damping multiplier on ``D_c`` for the sensed planar velocity ``v`` [m/s] (updates the filter)."""
        if self._v_prev is not None:
            raw = (v - self._v_prev) / self._dt
            k = self._dt / (VA_ACCEL_FILTER_S + self._dt)
            self._a = self._a + k * (raw - self._a)
        self._v_prev = v
        speed = float(np.hypot(*v))
        a_par = float(v @ self._a) / max(speed, VA_MIN_SPEED)
        r = math.exp(self._log_r)
        lo, hi = max(self.params.min_multiplier, 1.0 / r), min(self.params.max_multiplier, r)
        m = 1.0 - self.params.gain * a_par / VA_REFERENCE_ACCEL
        return min(max(m, lo), hi)

    def __call__(self, obs) -> np.ndarray:
        v = np.asarray(obs[self._vel][:2], dtype=float)
        m = self.multiplier(v)
        self.last_multiplier = m
        a = self._base.copy()
        a[self._i] = np.clip(a[self._i] + math.log(m) / self._log_r, -1.0, 1.0)
        return a.astype(np.float32)


def run_episode(env, policy, seed: int, duration_s: float, options: dict | None = None, record=()) -> dict:
    """One episode of ``policy`` on ``env`` (reset with ``seed`` and ``options``) for ``duration_s`` simulated
    seconds or until it terminates: :func:`episode_scores`, the conditions, and the ``record`` info keys per step
    (under ``"series"``)."""
    obs, info = env.reset(seed=int(seed), options=dict(options or {}))
    policy.reset()
    steps = max(1, round(duration_s / env.unwrapped.dt))
    infos = []
    terminated = False
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        infos.append(info)
        if terminated or truncated:
            break
    out = episode_scores(
        [i["interaction_force"] for i in infos],
        [i["force_oscillation_n"] for i in infos],
        [i["base_jerk"] for i in infos],
        terminated,
        info.get("termination_reason", ""),
    )
    out["conditions"] = env.unwrapped.episode_conditions.as_dict()
    out["path_speed"] = float(infos[0].get("path_speed", math.nan))
    if record:
        out["series"] = {k: np.array([i[k] for i in infos]) for k in record}
    return out


def make_policy(env, spec):
    """A baseline policy from a picklable description: ``("constant", action)`` or
    ``("variable_admittance", gain, base_action)``."""
    kind = spec[0]
    if kind == "constant":
        return ConstantWeights(spec[1])
    if kind == "variable_admittance":
        base = None if spec[2] is None else tuple(float(x) for x in spec[2])
        return VariableAdmittance(env, VariableAdmittanceParams(gain=float(spec[1]), base_action=base))
    raise InputError(f"unknown baseline {kind!r}; valid: constant, variable_admittance")
