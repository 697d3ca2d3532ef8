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

- :class:`StabilityObserver`: an admittance that watches its own stability, after Dimeas and Aspragathos,
  "Online stability in human-robot cooperation with admittance control", IEEE Trans. Haptics 9(2), 2016: an
  instability index from the high-frequency content of the sensed interaction force raises the virtual damping and
  mass while it is high (:func:`instability_index`). Per agent step, over the last ``N`` = ``window_s / dt``
  samples of the sensed force ``f`` at ``v`` (the observation's ``wrench_v``, three axes) [N]:

      I = √(E_hi / (N · mean(w²))) / F_ref,    E_hi = Σ_n ‖f_n^hi‖²,    f^hi = HP_fc[w · (f − f̄)]

  with ``w`` a Hann window (less leakage of the walk's slow force changes into the high bins), ``f^hi`` the
  window's content at or above the cut-off ``f_c`` (its DFT with the bins below ``f_c`` zeroed): the energy above
  ``f_c`` over the sliding window, normalised by its length and the window's power to an RMS force, in units of
  ``F_ref`` (1 N). A person's intended motion lies below ``f_c`` = 2 Hz; an unstable coupling oscillates above
  it. The activation ``σ* = clip((I − I_on) / (I_full − I_on), 0, 1)`` is followed by
  ``σ`` through a first-order lag, time constant ``τ_rise`` when rising and ``τ_release`` when falling (a step in
  D is a step in ``V = D⁻¹ h``, a force spike: the damping must not jump), and

      D = D_c · ρ_D^σ,    M = M_c · ρ_M^σ

  around the best constant ``(D_c, M_c)``; every gain is a field of :class:`StabilityObserverParams` and was
  tuned on the tuning seeds (``python -m training.search so``);
- :class:`ConditionsAware`: not a controller a robot could run, an upper reference: it reads the episode's true
  drawn conditions (the delay) at its first step and holds the grid cell a lookup chose for that delay on the
  tuning seeds (``python -m training.search conditions``).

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
#: The stability observer's defaults (:class:`StabilityObserverParams`; the shipped search's tuned values are in
#: ``vkc_gym/data/table_carry_search.json``, ``stability_observer``).
SO_CUTOFF_HZ = 2.0
SO_WINDOW_S = 1.2
#: the force that the index counts in [N]: ``I = 1`` is 1 N RMS of force above the cut-off
SO_REFERENCE_FORCE_N = 1.0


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


def instability_index(
    force, dt: float, cutoff_hz: float = SO_CUTOFF_HZ, reference_force_n: float = SO_REFERENCE_FORCE_N
) -> float:
    """The instability index ``I`` of the module docstring for a window of the sensed force ``force`` ((N,) or
    (N, axes) [N], oldest first) sampled every ``dt`` [s]: the RMS of its (Hann-windowed, mean-removed) content at
    or above ``cutoff_hz`` [Hz], the window's energy there normalised by its length and the window's power, in
    units of ``reference_force_n`` [N]. ≥ 0; 0 for a window of fewer than 4 samples. Bad input raises
    :class:`InputError`."""
    f = np.asarray(force, dtype=float)
    if f.ndim == 1:
        f = f[:, None]
    if f.ndim != 2 or not np.all(np.isfinite(f)):
        raise InputError(f"the force window must be a finite (N,) or (N, axes) array, got shape {f.shape}")
    if not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in (dt, cutoff_hz, reference_force_n)):
        raise InputError(
            f"instability_index needs dt > 0 [s], cutoff_hz > 0 [Hz] and reference_force_n > 0 [N], "
            f"got {dt!r}, {cutoff_hz!r}, {reference_force_n!r}"
        )
    n = f.shape[0]
    if n < 4:
        return 0.0
    w = np.hanning(n + 2)[1:-1, None]  # no zero end-points: every sample counts
    spectrum = np.fft.rfft(w * (f - f.mean(axis=0)), axis=0)
    spectrum[np.fft.rfftfreq(n, dt) < cutoff_hz] = 0.0
    energy_hi = float(np.sum(np.fft.irfft(spectrum, n=n, axis=0) ** 2))
    return math.sqrt(energy_hi / (n * float(np.mean(w**2)))) / reference_force_n


@dataclass(frozen=True)
class StabilityObserverParams:
    """The stability observer's gains (module docstring): ``cutoff_hz`` f_c [Hz], ``window_s`` [s],
    ``reference_force_n`` F_ref [N RMS], the index at which the raise starts (``index_on``, I_on) and is full
    (``index_full``, I_full) [–], the full raise factors of the damping ``damping_raise`` ρ_D and of the virtual mass
    ``mass_raise`` ρ_M [×], the activation's time constants ``rise_s`` τ_rise and ``release_s`` τ_release [s],
    and the constant action it raises from (the best constant; None: zero)."""

    cutoff_hz: float = SO_CUTOFF_HZ
    window_s: float = SO_WINDOW_S
    reference_force_n: float = SO_REFERENCE_FORCE_N
    index_on: float = 1.0
    index_full: float = 2.0
    damping_raise: float = 2.0
    mass_raise: float = 1.5
    rise_s: float = 0.2
    release_s: float = 2.0
    base_action: tuple[float, ...] | None = None

    def __post_init__(self):
        from vkc_gym.envs.base import _real_argument  # the environments' one check of numeric arguments

        where = "StabilityObserverParams."
        for name in ("cutoff_hz", "window_s", "reference_force_n", "rise_s", "release_s"):
            _real_argument(where + name, getattr(self, name), 0.0, math.inf, low_open=True)
        _real_argument(where + "index_on", self.index_on, 0.0, math.inf)
        _real_argument(where + "index_full", self.index_full, 0.0, math.inf)
        if not self.index_on < self.index_full:
            raise InputError(
                f"StabilityObserverParams needs index_on < index_full, got {self.index_on!r}, {self.index_full!r}"
            )
        for name in ("damping_raise", "mass_raise"):  # factors ≥ 1 [×]
            _real_argument(where + name, getattr(self, name), 1.0, math.inf)


class StabilityObserver:
    """Dimeas & Aspragathos (IEEE Trans. Haptics 2016) stability-observing admittance over the env's action
    (module docstring): raises ``D`` and ``M`` from the best constant while the force's instability index is high.

    Args:
        env: the (unwrapped) TableCarry env (``admittance_damping`` and ``admittance_mass`` groups in its action,
            absolute actions, ``wrench_v`` in its observation).
        params: :class:`StabilityObserverParams`.
    """

    name = "stability_observer"

    def __init__(self, env, params: StabilityObserverParams | None = None):
        env = getattr(env, "unwrapped", env)
        self.params = p = params if params is not None else StabilityObserverParams()
        groups = env.residual.groups
        if getattr(env, "action_rate_limit", None) is not None:
            raise InputError(
                f"the stability observer sets the residual itself: make the env with action_rate_limit=None "
                f"(it has {env.action_rate_limit})"
            )
        for g in ("admittance_damping", "admittance_mass"):
            if g not in groups:
                raise InputError(f"the stability observer needs the {g} group; the env has {groups}")
        self._iD, self._iM = groups.index("admittance_damping"), groups.index("admittance_mass")
        self._step = np.zeros(len(groups))
        self._step[self._iD] = math.log(p.damping_raise) / float(env.residual.log_ranges[self._iD])
        self._step[self._iM] = math.log(p.mass_raise) / float(env.residual.log_ranges[self._iM])
        self._wrench = env.observation_structure["wrench_v"]
        self._scale_n = float(env.reward_scales.interaction_n)
        self._dt = float(env.dt)
        self._n = max(4, round(p.window_s / self._dt))
        base = p.base_action
        self._base = np.zeros(len(groups)) if base is None else np.asarray(base, dtype=float)
        if self._base.shape != (len(groups),):
            raise InputError(f"base_action must have {len(groups)} components (groups {groups}), got {base!r}")
        if np.any(np.abs(self._base + self._step) > 1 + 1e-9):
            raise InputError(
                f"the full raise (D × {p.damping_raise:g}, M × {p.mass_raise:g}) from the base action leaves the "
                f"action's range (ranges {env.residual.ranges}): widen weight_ranges or lower the raise"
            )
        self.reset()

    def reset(self) -> None:
        self._forces: list[np.ndarray] = []
        self.sigma = 0.0
        self.index = 0.0

    def update(self, force_n: np.ndarray) -> float:
        """Take one sample of the sensed force [N] and return the activation σ (updates the index)."""
        p = self.params
        self._forces.append(np.asarray(force_n, dtype=float))
        if len(self._forces) > self._n:
            del self._forces[0]
        self.index = (
            instability_index(self._forces, self._dt, p.cutoff_hz, p.reference_force_n)
            if len(self._forces) == self._n
            else 0.0
        )
        target = min(max((self.index - p.index_on) / (p.index_full - p.index_on), 0.0), 1.0)
        tau = p.rise_s if target > self.sigma else p.release_s
        self.sigma += min(1.0, self._dt / tau) * (target - self.sigma)
        return self.sigma

    def multipliers(self) -> tuple[float, float]:
        """The current (D, M) multipliers on the best constant."""
        return self.params.damping_raise**self.sigma, self.params.mass_raise**self.sigma

    def __call__(self, obs) -> np.ndarray:
        f = np.asarray(obs[self._wrench][:3], dtype=float) * self._scale_n
        self.update(f)
        return np.clip(self._base + self.sigma * self._step, -1.0, 1.0).astype(np.float32)


class ConditionsAware:
    """The conditions-aware upper reference (module docstring): at the episode's first step it reads the drawn
    delay (``env.episode_conditions.delay_ticks``) and holds the rule's cell for it, as a constant action.

    Args:
        env: the (unwrapped) TableCarry env, with absolute actions over ``admittance_damping`` and
            ``admittance_mass`` whose ranges reach every cell of the rule.
        rule: ``((delay_ticks, damping_multiplier, mass_multiplier), ...)``: multipliers on
            :data:`REFERENCE_DAMPING` and :data:`REFERENCE_MASS` per delay.
    """

    name = "conditions_aware"

    def __init__(self, env, rule):
        self._env = env = getattr(env, "unwrapped", env)
        if getattr(env, "action_rate_limit", None) is not None:
            raise InputError(
                f"the conditions-aware rule needs absolute actions (action_rate_limit={env.action_rate_limit})"
            )
        d_now = float(np.mean(np.asarray(REFERENCE_DAMPING) / np.asarray(env.base_config.admittance_damping)))
        m_now = float(np.mean(np.asarray(REFERENCE_MASS) / np.asarray(env.admittance_mass)))
        self.actions = {}
        for delay, d, m in rule:
            self.actions[int(delay)] = env.residual.action_for(
                {"admittance_damping": float(d) * d_now, "admittance_mass": float(m) * m_now}
            ).astype(np.float32)  # InputError (named) if a cell lies outside the action's range
        if not self.actions:
            raise InputError("the conditions-aware rule is empty")
        self.reset()

    def reset(self) -> None:
        self._action = None

    def __call__(self, obs) -> np.ndarray:
        if self._action is None:
            delay = round(float(self._env.episode_conditions.delay_ticks))
            if delay not in self.actions:
                raise InputError(f"the conditions-aware rule has no cell for a delay of {delay} ticks")
            self._action = self.actions[delay]
        return self._action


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
    """A baseline policy from a picklable description: ``("constant", action)``,
    ``("variable_admittance", gain, base_action)``, ``("stability_observer", {param: value}, base_action)``
    (:class:`StabilityObserverParams` fields) or ``("conditions_aware", rule)``."""
    kind = spec[0]
    if kind == "constant":
        return ConstantWeights(spec[1])
    if kind == "variable_admittance":
        base = None if spec[2] is None else tuple(float(x) for x in spec[2])
        return VariableAdmittance(env, VariableAdmittanceParams(gain=float(spec[1]), base_action=base))
    if kind == "stability_observer":
        base = None if spec[2] is None else tuple(float(x) for x in spec[2])
        try:
            params = StabilityObserverParams(**dict(spec[1]), base_action=base)
        except TypeError as exc:
            raise InputError(f"bad stability_observer parameters {spec[1]!r}: {exc}") from None
        return StabilityObserver(env, params)
    if kind == "conditions_aware":
        return ConditionsAware(env, spec[1])
    raise InputError(
        f"unknown baseline {kind!r}; valid: constant, variable_admittance, stability_observer, conditions_aware"
    )
