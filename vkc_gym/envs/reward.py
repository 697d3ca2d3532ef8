"""The reward shared by the vkc-gym tasks: weighted named terms, each reported as ``info["reward_<term>"]``.

``reward = Σ reward_<term>``:
``alive = alive_weight``;
``tracking = −tracking_weight · min(translation_error / tracking_scale_m
+ orientation_error / tracking_scale_rot, 1e3)``;
``interaction = −interaction_weight · interaction_force / interaction_scale_n``;
``relative_pose = −relative_pose_weight · (‖Δt_e1e2‖ / relative_scale_m + ‖Δε_e1e2‖ / relative_scale_rot)``;
``manipulability = manipulability_weight · mean(γ_1, γ_2) / HOME_MANIPULABILITY``;
``effort = −effort_weight · mean over the step's ticks of ‖q̇_cmd‖²``;
``oscillation = −oscillation_weight · force_oscillation_n / interaction_scale_n`` (the step's RMS of the interaction
force above 2 Hz, TableCarry's ``info["force_oscillation_n"]``; 0 in tasks without it). TableCarry's default
``oscillation_weight`` is :data:`vkc_gym.baselines.OSCILLATION_WEIGHT` × its ``interaction_weight``, so that
``interaction + oscillation`` is ``−interaction_weight / interaction_scale_n`` × the per-step form of the objective
``J``'s force and oscillation parts; the other tasks default to 0 (their rewards unchanged).
A non-finite term (a blown-up simulation) counts −1000.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Yoshikawa manipulability of each arm at the home posture (sqrt det JJᵀ, controller/kinematics.py): the scale of
#: the manipulability observation and reward.
HOME_MANIPULABILITY = 0.082
TERMS = ("alive", "tracking", "interaction", "relative_pose", "manipulability", "effort", "oscillation")


@dataclass(frozen=True)
class RewardWeights:
    """Weight of each reward term [–] (the constructor's ``<term>_weight`` arguments)."""

    alive: float = 1.0
    tracking: float = 1.0
    interaction: float = 0.0
    relative_pose: float = 0.5
    manipulability: float = 0.1
    effort: float = 0.01
    oscillation: float = 0.0


@dataclass(frozen=True)
class RewardScales:
    """The error that costs one unit of a term: tracking [m] and [–], relative pose [m] and [–], force [N]; and
    ``home_manipulability`` [–], the robot's Yoshikawa measure at home that scales the manipulability term and
    observation (:data:`HOME_MANIPULABILITY` for the PR2; another robot's from its RobotSpec)."""

    tracking_m: float = 0.05
    tracking_rot: float = 0.05
    relative_m: float = 0.01
    relative_rot: float = 0.01
    interaction_n: float = 50.0
    home_manipulability: float = HOME_MANIPULABILITY


def reward_terms(info: dict, w: RewardWeights, s: RewardScales) -> tuple[float, dict[str, float]]:
    """``(reward, {"reward_<term>": value})`` from a step's ``info`` (module docstring)."""
    terms = {
        "alive": w.alive,
        "tracking": -w.tracking
        * min(info["translation_error"] / s.tracking_m + info["orientation_error"] / s.tracking_rot, 1e3),
        "interaction": -w.interaction * info["interaction_force"] / s.interaction_n,
        "relative_pose": -w.relative_pose
        * (info["relative_translation_error"] / s.relative_m + info["relative_orientation_error"] / s.relative_rot),
        "manipulability": w.manipulability
        * 0.5
        * (info["manipulability_left"] + info["manipulability_right"])
        / s.home_manipulability,
        "effort": -w.effort * info["commanded_speed_sq"],
        "oscillation": -w.oscillation * info.get("force_oscillation_n", 0.0) / s.interaction_n,
    }
    terms = {k: float(v) if math.isfinite(v) else -1e3 for k, v in terms.items()}
    return float(sum(terms.values())), {f"reward_{k}": v for k, v in terms.items()}
