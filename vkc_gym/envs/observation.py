"""The observation shared by the vkc-gym tasks: named slices of one float32 vector (``env.observation_structure``).

| name | size | content |
|---|---|---|
| tracking_error | 6 | the task's tracking error: translation in the base frame / ``tracking_scale_m``, rotation / 0.1 |
| relative_pose_error | 6 | hands' relative pose drift / ``relative_scale_m``, rotation / ``relative_scale_rot`` |
| wrench_v | 6 | tared wrench at ``v`` in ``v``'s frame: force / ``interaction_scale_n``, torque / 10 N·m |
| manipulability | 3 | Yoshikawa left, right, dual-arm, / ``HOME_MANIPULABILITY`` (0.082) |
| base_velocity | 3 | base ``ẋ, ẏ`` in the base frame [m/s], yaw rate [rad/s] |
| arm_joint_positions | 2 n_arm | arm joints (14: PR2) mapped to [−1, 1] over their limits (continuous: wrapped / π) |
| weight_multipliers | n | the applied action (log_r of the multipliers; 0 in analytic mode) |
| reference_phase | task | the task's phase features |
| (task extras) | task | named slices a task adds after these (``extra``; TableCarry: its docstring) |

NaN becomes 0 and every entry is clipped to ±1e6, so the observation is always finite.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from vkc_gym.envs.reward import RewardScales

#: Observation scales of the orientation error vector [–] and of the torque at ``v`` [N·m] (the translation and the
#: force use ``tracking_scale_m`` and ``interaction_scale_n``).
OBS_ROTATION_SCALE = 0.1
OBS_TORQUE_SCALE_NM = 10.0
OBS_LIMIT = 1e6


class ObservationLayout:
    """The observation's slices and the normalisation of its entries.

    Args:
        action_size: the number of weight groups (the ``weight_multipliers`` slice).
        phase_size: the task's ``reference_phase`` size.
        scales: the reward scales (they also scale the tracking, relative-pose and force entries).
        arm_lower, arm_upper: the arm joints' limits [rad] (both arms); ``arm_limited`` whether each has them.
        extra: the task's own ``(name, size)`` slices after ``reference_phase``, filled from :meth:`build`'s ``extra``.
    """

    def __init__(
        self,
        action_size: int,
        phase_size: int,
        scales: RewardScales,
        arm_lower: np.ndarray,
        arm_upper: np.ndarray,
        arm_limited: np.ndarray,
        extra: tuple[tuple[str, int], ...] = (),
    ):
        limited = np.asarray(arm_limited, dtype=bool)
        self.arm_mid = np.where(limited, 0.5 * (arm_lower + arm_upper), 0.0)
        self.arm_half = np.where(limited, 0.5 * (arm_upper - arm_lower), np.pi)
        self.arm_wrap = ~limited
        sizes = [
            ("tracking_error", 6),
            ("relative_pose_error", 6),
            ("wrench_v", 6),
            ("manipulability", 3),
            ("base_velocity", 3),
            ("arm_joint_positions", len(self.arm_mid)),
            ("weight_multipliers", action_size),
            ("reference_phase", phase_size),
            *extra,
        ]
        self.structure: dict[str, slice] = {}
        k = 0
        for name, size in sizes:
            self.structure[name] = slice(k, k + size)
            k += size
        self.size = k
        self.space = spaces.Box(-np.inf, np.inf, shape=(k,), dtype=np.float32)
        self.scales = scales
        self.buffer = np.zeros(k, dtype=np.float32)
        self.extra_names = tuple(name for name, _ in extra)

    def build(self, info: dict, q_arm: np.ndarray, action: np.ndarray, phase, extra=None) -> np.ndarray:
        """The observation (a fresh float32 array) from a step's ``info``, the arm joints, the applied action, the
        task's phase and its extra slices (``{name: values}``, already scaled)."""
        o, sc = self.buffer, self.scales
        qb_yaw = info["base_pose"][2]
        c, s = math.cos(qb_yaw), math.sin(qb_yaw)
        e0, e1, e2, e3, e4, e5 = info["tracking_error_vec"].tolist()
        # R_wbᵀ e[:3] / tracking_m, e[3:] / OBS_ROTATION_SCALE; then the relative errors, wrench, manipulabilities
        tm, rot = sc.tracking_m, OBS_ROTATION_SCALE
        rm, rr = sc.relative_m, sc.relative_rot
        t0, t1, t2 = info["relative_translation_error_vec"].tolist()
        r0, r1, r2 = info["relative_orientation_error_vec"].tolist()
        h = info["wrench_v"].tolist()
        fn, tn = sc.interaction_n, OBS_TORQUE_SCALE_NM
        hm = sc.home_manipulability
        q_arm = np.where(self.arm_wrap, np.mod(q_arm + np.pi, 2 * np.pi) - np.pi, q_arm)
        # the slices in structure order (__init__), as one list: one conversion to float32 instead of one per slice
        values = [
            (c * e0 + s * e1) / tm, (-s * e0 + c * e1) / tm, e2 / tm, e3 / rot, e4 / rot, e5 / rot,
            t0 / rm, t1 / rm, t2 / rm, r0 / rr, r1 / rr, r2 / rr,
            h[0] / fn, h[1] / fn, h[2] / fn, h[3] / tn, h[4] / tn, h[5] / tn,
            info["manipulability_left"] / hm, info["manipulability_right"] / hm, info["dual_arm_manipulability"] / hm,
        ]  # fmt: skip
        values += np.asarray(info["base_velocity"], dtype=np.float64).tolist()
        values += ((q_arm - self.arm_mid) / self.arm_half).tolist()
        values += np.asarray(action, dtype=np.float64).tolist()
        values.extend(phase)
        for name in self.extra_names:
            values.extend(extra[name])
        if len(values) != len(o):
            raise ValueError(f"observation: {len(values)} values for {len(o)} entries")
        o[:] = values
        if not math.isfinite(o.sum()):  # NaN → 0 (±inf is clipped below); nan_to_num only when needed
            np.nan_to_num(o, copy=False, nan=0.0, posinf=OBS_LIMIT, neginf=-OBS_LIMIT)
        np.maximum(o, -OBS_LIMIT, out=o)
        np.minimum(o, OBS_LIMIT, out=o)
        return o.copy()
