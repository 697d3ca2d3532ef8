"""The residual action: each action component is a log-scale multiplier on one group of controller weights.

For an action ``a ∈ [−1, 1]ⁿ`` the multiplier of group ``k`` is ``m_k = r_k ** a_k`` (``r_k`` the group's range), so
``a = 0`` gives ``m = 1``: the unmodified analytic :class:`controller.ControllerConfig`. Out-of-range components are
clipped to ``[−1, 1]`` (reported in ``info["action_clipped"]``); NaN/inf or a wrong shape raises
:class:`controller.errors.InputError`.

| group | effect on the base configuration | range |
|---|---|---|
| base_vs_vkc | ``Q_b ← √m Q_b``, ``Q_χ ← Q_χ / √m``: ratio ``Q_b : Q_χ`` × m (m > 1 → reach | 10 |
|  | with the arms rather than drive) |  |
| qp1_slack | ``Q_1 = Q_2`` (``qp1_slack_weight``) × m | 10 |
| qp2_slack | ``vkc_slack_weight`` and ``relative_slack_weight`` × m | 10 |
| manipulability | ``λ`` (``manipulability_gain``) × m | 10 |
| admittance_damping | ``D`` (``admittance_damping``, all six) × m | 3 |
| admittance_mass | the virtual mass ``M`` of the admittance ``M V̇ + D V = h`` (``admittance_mass``, | 4 |
|  | all six; :mod:`controller.admittance`) × m |  |
| tracking_gain | ``gain_translation`` and ``gain_orientation`` × m | 3 |

Why these ranges: the four QP weight groups span two decades (they shift the QP's balance, and a factor of 10
either way covers the settings that still solve); ``D`` and the tracking gains one factor of 3 either way around
the analytic value (TableCarry's defaults are the best constant of the search, so the range brackets the
per-condition optima; :mod:`training.search`); ``M`` a factor of 4, which reaches the mass floor a 3-tick delay sets
(issue 13: ×4) and a quarter of the default for no delay.

Controller groups change the :class:`~controller.ControllerConfig` (:meth:`ResidualMapping.config`), the admittance's
``D`` and ``M`` included (TableCarry's :class:`controller.admittance.Admittance` reads both from it); a group with
``target="env"`` would scale a parameter the environment owns instead (none does today).
:meth:`ResidualMapping.group_multiplier` reads one group's multiplier.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.config import ControllerConfig
from controller.errors import InputError


@dataclass(frozen=True)
class WeightGroup:
    """One action component: the ControllerConfig fields it scales (``fields`` × m^power) and its range r."""

    name: str
    fields: tuple[tuple[str, float], ...]  # (field, power): field ← field · m**power
    range: float
    description: str
    target: str = "controller"  # "controller": ControllerConfig fields; "env": a parameter of the environment


#: Every weight group an action component can be, by name (the module docstring's table).
WEIGHT_GROUPS: dict[str, WeightGroup] = {
    g.name: g
    for g in (
        WeightGroup("base_vs_vkc", (("base_weight", 0.5), ("vkc_weight", -0.5)), 10.0, "Q_b : Q_χ ratio"),
        WeightGroup("qp1_slack", (("qp1_slack_weight", 1.0),), 10.0, "QP 1 slack weight"),
        WeightGroup(
            "qp2_slack", (("vkc_slack_weight", 1.0), ("relative_slack_weight", 1.0)), 10.0, "QP 2 slack weights"
        ),
        WeightGroup("manipulability", (("manipulability_gain", 1.0),), 10.0, "manipulability gradient gain λ"),
        WeightGroup("admittance_damping", (("admittance_damping", 1.0),), 3.0, "admittance damping D"),
        WeightGroup("admittance_mass", (("admittance_mass", 1.0),), 4.0, "admittance virtual mass M"),
        WeightGroup(
            "tracking_gain", (("gain_translation", 1.0), ("gain_orientation", 1.0)), 3.0, "pose tracking gains k"
        ),
    )
}
#: The four QP weight groups, in every task class's default action (the registered TableCarry-v0 has its two
#: admittance groups instead).
COMMON_GROUPS = ("base_vs_vkc", "qp1_slack", "qp2_slack", "manipulability")


def rate_limited_action(a_prev: np.ndarray, u: np.ndarray, max_delta: float) -> np.ndarray:
    """``a_t = clip(a_{t-1} + max_delta · clip(u, -1, 1), -1, 1)``: the agent's ``u`` is a rate that moves the applied
    residual by at most ``max_delta`` per step (TableCarry's ``action_rate_limit``)."""
    u = _clip(np.asarray(u, dtype=np.float64), -1.0, 1.0)
    return _clip(np.asarray(a_prev, dtype=np.float64) + max_delta * u, -1.0, 1.0)


def target_limited_action(a_prev: np.ndarray, u: np.ndarray, max_delta: float, gain: float = 1.0) -> np.ndarray:
    """``a_t = a_{t-1} + clip(gain · (clip(u, -1, 1) − a_{t-1}), −max_delta, max_delta)``: the agent's ``u`` is the
    residual it wants, approached through a first-order low-pass of ``gain`` (1: none) and at most ``max_delta`` per
    step (TableCarry's ``action_mode="target"``): a constant ``u`` is a constant residual, and the same per-step bound
    as :func:`rate_limited_action` keeps random actions safe."""
    u = _clip(np.asarray(u, dtype=np.float64), -1.0, 1.0)
    a_prev = np.asarray(a_prev, dtype=np.float64)
    return a_prev + _clip(gain * (u - a_prev), -max_delta, max_delta)


def _clip(x: np.ndarray, low: float, high: float) -> np.ndarray:
    """``np.clip(x, low, high)`` for a float array, as numpy's own clip computes it (``min(max(x, low), high)``,
    NaN kept), without its Python-level dispatch (several µs, per agent step)."""
    return np.minimum(np.maximum(x, low), high)


class ResidualMapping:
    """Maps an action to multipliers and a :class:`ControllerConfig` derived from ``base_config``.

    Args:
        groups: names from :data:`WEIGHT_GROUPS`, one per action component, in action order.
        base_config: the analytic configuration (the action ``0``).
        ranges: {group: r} overriding a group's range :attr:`WeightGroup.range` (r > 1).
    """

    def __init__(self, groups, base_config: ControllerConfig, ranges: dict[str, float] | None = None):
        groups = tuple(groups)
        for g in groups:
            if g not in WEIGHT_GROUPS:
                raise InputError(f"unknown weight group {g!r}; valid groups: {', '.join(WEIGHT_GROUPS)}")
        if len(set(groups)) != len(groups):
            raise InputError(f"weight groups repeat: {groups}")
        ranges = dict(ranges or {})
        for g, r in ranges.items():
            if g not in groups:
                raise InputError(f"weight range given for {g!r}, which is not in the action (groups {groups})")
            if isinstance(r, bool) or not (isinstance(r, (int, float)) and math.isfinite(r) and r > 1):
                raise InputError(f"the range of weight group {g!r} must be a number > 1, got {r!r}")
        self.groups = groups
        self.base_config = base_config
        self.ranges = tuple(float(ranges.get(g, WEIGHT_GROUPS[g].range)) for g in groups)
        self.log_ranges = np.log(np.array(self.ranges))
        self._controller_groups = [i for i, g in enumerate(groups) if WEIGHT_GROUPS[g].target == "controller"]
        self._index = {g: i for i, g in enumerate(groups)}

    @property
    def size(self) -> int:
        return len(self.groups)

    def check(self, action) -> tuple[np.ndarray, bool]:
        """The action as float64 clipped to [−1, 1] and whether it was clipped; NaN/inf or a wrong shape → error."""
        a = np.array(action, dtype=np.float64)
        if a.shape != (self.size,):
            raise InputError(f"action must have shape ({self.size},) (groups {self.groups}), got {a.shape}")
        lo, hi = (a.min(), a.max()) if a.size else (0.0, 0.0)
        if -1.0 <= lo and hi <= 1.0:  # the common case (False for NaN): two cheap calls per step, no clipping
            return a, False
        if not math.isfinite(a.sum()) and not np.all(np.isfinite(a)):
            bad = int(np.flatnonzero(~np.isfinite(a))[0])
            raise InputError(f"action[{bad}] ({self.groups[bad]}) is not finite: {a[bad]}")
        clipped = np.minimum(np.maximum(a, -1.0), 1.0)
        return clipped, bool((clipped != a).any())

    def multipliers(self, action_clipped: np.ndarray) -> np.ndarray:
        """``m_k = r_k ** a_k`` (n,)."""
        return np.exp(self.log_ranges * action_clipped)

    def config(self, action_clipped: np.ndarray) -> ControllerConfig:
        """The controller configuration for a (checked) action; ``base_config`` itself for the zero action."""
        idx = self._controller_groups
        if not np.any(action_clipped[idx]):
            return self.base_config
        m = self.multipliers(action_clipped)
        changes: dict[str, object] = {}
        for i in idx:
            g, mk = self.groups[i], m[i]
            for field, power in WEIGHT_GROUPS[g].fields:
                value = changes.get(field, getattr(self.base_config, field))
                scale = float(mk) ** power
                if isinstance(value, tuple):
                    changes[field] = tuple(v * scale for v in value)
                else:
                    changes[field] = value * scale
        return self.base_config.replace(**changes)

    def group_multiplier(self, group: str, action_clipped: np.ndarray) -> float:
        """The multiplier ``m = r ** a`` of the group ``group`` for a (checked) action, the one :meth:`config`
        applies (1.0 if the group is not in the action)."""
        i = self._index.get(group)
        if i is None:
            return 1.0
        return float(self.multipliers(action_clipped)[i])

    def env_multiplier(self, group: str, action_clipped: np.ndarray) -> float:
        """:meth:`group_multiplier` (the name from when ``admittance_mass`` was an environment group; kept)."""
        return self.group_multiplier(group, action_clipped)

    def action_for(self, multipliers: dict[str, float]) -> np.ndarray:
        """The action (log_r of the multipliers) that gives ``multipliers`` {group: m} (groups not named: 0); raises
        :class:`InputError` for a group not in this action or a multiplier outside its range."""
        a = np.zeros(self.size)
        for g, m in multipliers.items():
            if g not in self.groups:
                raise InputError(f"weight group {g!r} is not in this action (groups {self.groups})")
            i = self.groups.index(g)
            if not (math.isfinite(m) and m > 0):
                raise InputError(f"the multiplier of {g!r} must be positive, got {m!r}")
            a[i] = math.log(m) / self.log_ranges[i]
            if abs(a[i]) > 1 + 1e-9:
                r = self.ranges[i]
                raise InputError(f"the multiplier {m:g} of {g!r} is outside its range [1/{r:g}, {r:g}]")
        return np.clip(a, -1.0, 1.0)
