"""``vkc_gym/LissajousTrace-v0``: trace the paper's world-frame Lissajous curve with the table held (Sec. 6.3)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from fractions import Fraction
from typing import ClassVar

import mujoco
import numpy as np
from gymnasium.utils import EzPickle

from controller import ControllerConfig
from controller.errors import InputError
from controller.rotations import rotation_x
from controller.tasks import PoseTask, trusted_pose_task
from vkc_gym.envs.base import VKCEnv, _instance_argument, _real_argument, orientation_error
from vkc_gym.residual import COMMON_GROUPS

#: ``ControllerConfig.vkc_posture_gain`` of LissajousTrace by default [1/s]. Measured over 120 s (seed 0): without
#: it (the paper's QP 1) the arm joints drift to their limits and the error grows to a 22.8 mm mean over the last
#: 20 s (max 30.7 mm after 100 s); with 1/s (or 20/s, the same) 16.7 mm (max 17.8 mm), mean over 120 s 15.3 mm
#: instead of 16.3 mm.
LISSAJOUS_POSTURE_GAIN = 1.0


@dataclass(frozen=True)
class LissajousCurve:
    """``x = a cos(w_x t − δ_x)``, ``y = b cos(w_y t − δ_y)`` about a centre, ``z`` constant; the paper's values.

    Attributes: a, b [m]; w_x, w_y [rad/s]; delta_x, delta_y [rad]; roll_amplitude [rad] and roll_frequency
    [rad/s] of the orientation reference, a rotation of ``v`` about its own x axis by ``0.2 sin(0.1 t)``.
    """

    a: float = 1.0
    b: float = 0.2
    w_x: float = 0.018
    w_y: float = 0.012
    delta_x: float = 0.7853
    delta_y: float = 0.0
    roll_amplitude: float = 0.2
    roll_frequency: float = 0.1

    def __post_init__(self):
        for f in fields(self):  # finite real numbers (a negative amplitude or frequency is the mirrored curve)
            v = _real_argument(f"LissajousCurve.{f.name}", getattr(self, f.name), -math.inf, math.inf, low_open=True)
            object.__setattr__(self, f.name, v)

    def offset(self, t: float) -> np.ndarray:
        """Position relative to the centre [m] (3,)."""
        return np.array(
            [self.a * math.cos(self.w_x * t - self.delta_x), self.b * math.cos(self.w_y * t - self.delta_y), 0.0]
        )

    def velocity(self, t: float) -> np.ndarray:
        """``ṫ*_wv`` [m/s] (3,)."""
        return np.array(
            [
                -self.a * self.w_x * math.sin(self.w_x * t - self.delta_x),
                -self.b * self.w_y * math.sin(self.w_y * t - self.delta_y),
                0.0,
            ]
        )

    def roll(self, t: float) -> tuple[float, float]:
        """(angle [rad], rate [rad/s]) of the rotation about v's x axis."""
        w = self.roll_frequency
        return self.roll_amplitude * math.sin(w * t), self.roll_amplitude * w * math.cos(w * t)


class LissajousTraceEnv(VKCEnv, EzPickle):
    """
    ## Description
    The paper's Sec. 6.3: with the table held in both grippers (the person's weld off, the table's weight
    compensated, so the hands' relative pose is the only thing holding it), the virtual end-effector ``v`` traces a
    world-frame Lissajous curve ``x = a cos(w_x t − δ_x)``, ``y = b cos(w_y t − δ_y)``, ``z`` = v's height at reset,
    with ``a = 1, b = 0.2, w_x = 0.018, w_y = 0.012, δ_x = 0.7853, δ_y = 0`` (:class:`LissajousCurve`), an area of
    2 × 0.4 m², far beyond the arms' reach, so the base must drive. The orientation reference rotates ``v`` about
    its own x axis by ``0.2 sin(0.1 t)`` relative to its orientation in the torso frame at reset:
    ``*R_tv(t) = R_tv(0) R_x(0.2 sin 0.1t)``. The controller tracks it with (6-7) of Table 1 at the paper's gains
    (``k = 1``; ``controller_config``), without feed-forward unless ``feedforward=True``, and with the VKC posture
    term at ``vkc_posture_gain = 1/s`` (:data:`LISSAJOUS_POSTURE_GAIN`; pass
    ``controller_config=ControllerConfig(vkc_posture_gain=0.0)`` for the paper's QP 1 exactly: the fields given
    replace the task's, :class:`~vkc_gym.envs.base.VKCEnv`). The curve starts
    ``start_offset_m`` (0.8 m) from ``v``, in a horizontal direction drawn from the seed (or ``offset_angle_rad``).

    ## Action Space
    ``Box(-1, 1, (5,), float32)``: multipliers on ``base_vs_vkc``, ``qp1_slack``, ``qp2_slack``, ``manipulability``
    (r = 10) and ``tracking_gain`` (r = 3) (:mod:`vkc_gym.residual`); zero is the analytic controller; clipping and
    errors as in TableCarry.

    ## Observation Space
    ``Box(-inf, inf, (49,), float32)``; ``env.observation_structure`` maps names to slices (the slices this table
    does not name are described in :mod:`vkc_gym.envs.observation`):

    | name | size | content |
    |---|---|---|
    | tracking_error | 6 | the position error ``*t_wv − t_wv`` in the base frame / 0.05 m, |
    |  |  | the orientation error vector / 0.1 |
    | weight_multipliers | 5 | the applied action (log_r of the multipliers; 0 in analytic mode) |
    | reference_phase | 6 | sin and cos of ``w_x t − δ_x``, ``w_y t − δ_y`` and ``0.1 t`` |

    ## Rewards
    As TableCarry with ``tracking = −tracking_weight · (‖Δt_wv‖ / tracking_scale_m + ‖Δε_tv‖ / tracking_scale_rot)``
    and no interaction term (``interaction_weight = 0``).

    ## Starting State
    The PR2 at home holding the table, with uniform noise of ``reset_noise_scale`` (5e-3 rad or m) on each joint,
    settled for ``settle_time_s``; the reference starts 0.8 m away (the seed draws the direction, then the noise).

    ## Episode End
    Terminated as TableCarry (grasp drift, table tilt, instability). Truncated after 2400 steps (120 s at the
    default timing; the curve's x period is 349 s — pass ``max_episode_steps`` to ``gym.make`` for longer runs).

    ## Arguments
    ``feedforward`` (False: the paper), ``start_offset_m`` (0.8), ``offset_angle_rad`` (None: from the seed),
    ``curve`` (:class:`LissajousCurve`), and the common arguments of :class:`vkc_gym.envs.base.VKCEnv`.
    Reset options: ``analytic``, ``offset_angle_rad``. Rendered frames show the reference curve (one period).

    ## Version History
    * v0: initial version; changed in place after 0.1.0 (CHANGELOG.md): the Gymnasium v5 argument names, reset
      noise (5e-3) on by default, 480×480 frames, ``solve_time_s`` in ``info`` only with ``timing_in_info=True``.
    """

    weight_groups = (*COMMON_GROUPS, "tracking_gain")
    phase_size = 6
    reset_option_names = ("analytic", "offset_angle_rad")
    #: from higher up than the other tasks, so the whole reference curve (2 × 0.4 m) is in the frame
    default_camera: ClassVar[dict] = {
        "trackbodyid": "base_footprint",
        "lookat": np.array([0.0, 0.0, 0.6]),
        "distance": 6.5,
        "azimuth": 90.0,
        "elevation": -60.0,
    }

    def __init__(
        self,
        feedforward: bool = False,
        start_offset_m: float = 0.8,
        offset_angle_rad: float | None = None,
        curve: LissajousCurve | None = None,
        controller_config: ControllerConfig | None = None,
        episode_duration_s: float = 120.0,
        **kwargs,
    ):
        EzPickle.__init__(
            self,
            feedforward=feedforward,
            start_offset_m=start_offset_m,
            offset_angle_rad=offset_angle_rad,
            curve=curve,
            controller_config=controller_config,
            episode_duration_s=episode_duration_s,
            **kwargs,
        )
        if not isinstance(feedforward, (bool, np.bool_)):
            raise InputError(f"feedforward must be a bool, got {feedforward!r}")
        self.feedforward = bool(feedforward)
        start_offset_m = _real_argument("start_offset_m", start_offset_m)
        offset_angle_rad = self._check_angle("offset_angle_rad", offset_angle_rad)
        self.curve = _instance_argument("curve", curve, LissajousCurve) or LissajousCurve()
        VKCEnv.__init__(self, controller_config=controller_config, episode_duration_s=episode_duration_s, **kwargs)
        self.start_offset_m = start_offset_m
        self.offset_angle_rad = offset_angle_rad
        self.curve_center = None

    def default_config(self) -> ControllerConfig:
        """The paper's gains with the VKC posture term (:data:`LISSAJOUS_POSTURE_GAIN`, or the robot's own) and
        ``feedforward`` as the argument says."""
        spec = self.robot_spec
        if spec is None:
            return ControllerConfig(vkc_posture_gain=LISSAJOUS_POSTURE_GAIN, feedforward=self.feedforward)
        return spec.controller_config("lissajous").replace(feedforward=self.feedforward)

    def _merge_config(self, controller_config) -> ControllerConfig:
        # the feedforward argument decides, whatever controller_config says
        return super()._merge_config(controller_config).replace(feedforward=self.feedforward)

    # ------------------------------------------------------------------------------------------- the task
    def reset_model(self) -> None:
        angle = self._reset_options.get("offset_angle_rad", self.offset_angle_rad)
        if angle is None:
            angle = float(self.np_random.uniform(0.0, 2.0 * np.pi))
        self.offset_angle = angle
        self._reset_robot()
        p_wv, R_wv = self.v_pose()
        _, R_wt = self._torso_pose()
        self.R_tv0 = R_wt.T @ R_wv
        start = p_wv + self.start_offset_m * np.array([math.cos(angle), math.sin(angle), 0.0])
        self.curve_center = start - self.curve.offset(0.0)
        self.curve_center[2] = p_wv[2]

    def _check_reset_options(self, options: dict) -> dict:
        if "offset_angle_rad" in options:
            options["offset_angle_rad"] = self._check_angle(
                "reset option 'offset_angle_rad'", options["offset_angle_rad"]
            )
        return options

    @staticmethod
    def _check_angle(name: str, angle) -> float | None:
        """``angle`` [rad] as a float, or None; anything but a finite real number raises, naming ``name``."""
        return None if angle is None else _real_argument(name, angle, -math.inf, math.inf, low_open=True)

    def reference(self, t: float):
        """``(*t_wv [m], *ṫ_wv [m/s], *R_tv, *ω_tv [rad/s] in the torso frame)`` at time ``t`` [s]."""
        c = self.curve
        roll, roll_rate = c.roll(t)
        R_tv = self.R_tv0 @ rotation_x(roll)
        omega_tv = R_tv[:, 0] * roll_rate  # about v's own x axis, expressed in the torso frame
        return self.curve_center + c.offset(t), c.velocity(t), R_tv, omega_tv

    def _task(self):
        p, v, R, w = self.reference(self.time_s)
        if not math.isfinite(p.sum() + v.sum() + R.sum() + w.sum()):
            return PoseTask(p_wv=p, R_tv=R, v_wv=v, omega_tv=w)  # the checked constructor names the bad value
        return trusted_pose_task(p, R, v, w)  # fresh arrays, R a product of rotations: valid by construction

    def _task_info(self) -> dict:
        p_ref, _, R_ref, _ = self.reference(self.time_s)
        p_wv, R_wv = self.v_pose()
        _, R_wt = self._torso_pose()
        R_tv = R_wt.T @ R_wv
        rot_err = orientation_error(R_tv, R_ref)
        err = p_ref - p_wv
        return {
            "translation_error": float(np.linalg.norm(err)),
            "orientation_error": float(np.linalg.norm(rot_err)),
            "tracking_error_vec": np.concatenate([err, rot_err]),
            "p_wv_ref": p_ref,
            "R_tv_ref": R_ref,
            "R_tv": R_tv,
        }

    def _get_obs(self, info: dict) -> np.ndarray:
        c, t = self.curve, self.time_s
        a1, a2, a3 = c.w_x * t - c.delta_x, c.w_y * t - c.delta_y, c.roll_frequency * t
        phase = (math.sin(a1), math.cos(a1), math.sin(a2), math.cos(a2), math.sin(a3), math.cos(a3))
        return self._build_obs(info, phase)

    def _get_rew(self, info: dict) -> tuple[float, dict]:
        return self._reward_terms(info)

    def _markers(self) -> list[dict]:
        """The whole closed reference curve, as small dots (its period: 2π q / w_y for w_x / w_y = p / q)."""
        if self.curve_center is None:
            return []
        c = self.curve
        q = Fraction(c.w_x / c.w_y).limit_denominator(20).denominator
        period = 2.0 * math.pi * q / c.w_y
        return [
            {
                "type": mujoco.mjtGeom.mjGEOM_SPHERE,
                "size": np.full(3, 0.012),
                "pos": self.curve_center + c.offset(t),
                "rgba": np.array([0.95, 0.35, 0.1, 0.9]),
                "label": "",
            }
            for t in np.linspace(0.0, period, 360, endpoint=False)
        ]
