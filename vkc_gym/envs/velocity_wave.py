"""``vkc_gym/VelocityWave-v0``: a 6-D sinusoidal desired velocity of ``v``, VKC against master-slave (Sec. 6.1)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
from gymnasium.utils import EzPickle

from controller.errors import InputError
from controller.rotations import exp_map, rotation_z
from controller.tasks import trusted_velocity_task
from vkc_gym.envs.base import Limits, VKCEnv, _is_real_in, orientation_error
from vkc_gym.residual import COMMON_GROUPS

#: The paper's three wave amplitudes ("1N, 2N, 3N" in Sec. 6.1): multiples of :data:`WAVE_UNIT_AMPLITUDE`.
AMPLITUDE_LEVELS = (1, 2, 3)
#: Amplitude of level 1 per component of ``*V_bv`` [m/s ×3, rad/s ×3] (the paper gives no units; chosen so that
#: level 3 stays inside the arms' reach and the joint limits while the base drives the larger motions).
WAVE_UNIT_AMPLITUDE = np.array([0.05, 0.05, 0.02, 0.02, 0.02, 0.02])
#: Angular frequency of each component [rad/s]: distinct, so the wave is not one repeated direction.
WAVE_FREQUENCY = np.array([0.50, 0.42, 0.61, 0.46, 0.55, 0.38])


class VelocityWaveEnv(VKCEnv, EzPickle):
    """
    ## Description
    The paper's Sec. 6.1 comparison: the desired twist of ``v`` is a 6-D sine wave
    ``*V_bv(t) = level · A ⊙ sin(ω t)`` (:data:`WAVE_UNIT_AMPLITUDE`, :data:`WAVE_FREQUENCY`), the world twist of
    ``v`` expressed in base axes, realised by ``C u = *V_bv`` in QP 1 (:class:`controller.tasks.VelocityTask`) with
    the VKC controller, or by ``B_1 [q̇_b; q̇_1] = *V_bv`` with the master-slave baseline
    (``controller="master_slave"``, the left arm the master). The table is held as in LissajousTrace (the person's
    weld off, its weight compensated). What the paper compares is the manipulability of the two arms and the
    dual-arm manipulability over time (``info``).

    ## Action Space
    ``Box(-1, 1, (4,), float32)``: ``base_vs_vkc``, ``qp1_slack``, ``qp2_slack``, ``manipulability``
    (:mod:`vkc_gym.residual`); zero is the analytic controller.

    ## Observation Space
    ``Box(-inf, inf, (54,), float32)``; ``env.observation_structure`` maps names to slices (the slices this table
    does not name are described in :mod:`vkc_gym.envs.observation`):

    | name | size | content |
    |---|---|---|
    | tracking_error | 6 | the pose error against the integral of ``*V_bv`` from v's initial pose: |
    |  |  | base frame / 0.05 m, |
    |  |  | orientation vector / 0.1 |
    | weight_multipliers | 4 | the applied action (log_r of the multipliers; 0 in analytic mode) |
    | reference_phase | 12 | sin and cos of ``ω_k t`` for the six components |

    ## Rewards
    As TableCarry, with ``tracking`` on the integrated-reference pose error, and no interaction term.

    ## Starting State
    The PR2 at home holding the table, with uniform noise of ``reset_noise_scale`` (5e-3 rad or m) on each joint
    drawn from the seed (the wave itself is deterministic), settled; the wave starts at zero velocity (``sin 0``).

    ## Episode End
    Terminated as TableCarry (grasp drift, instability), with the table-tilt limit at 0.6 rad (the wave itself tilts
    the table). Truncated after 1200 steps (60 s).

    ## Arguments
    ``amplitude`` (1, 2 or 3: the paper's levels), ``controller`` ("vkc" | "master_slave"), ``switch_at_s``
    (the paper's Fig. 3 layout: at this time the master-slave baseline takes over from ``controller``, reset
    where it left the robot, and the wave restarts; ``info["master_slave_active"]`` says which one drives), and the
    common
    arguments of :class:`vkc_gym.envs.base.VKCEnv`. Reset options: ``analytic``, ``amplitude``.

    ## Version History
    * v0: initial version; changed in place after 0.1.0 (CHANGELOG.md): the Gymnasium v5 argument names, reset
      noise (5e-3) on by default, 480×480 frames, ``solve_time_s`` in ``info`` only with ``timing_in_info=True``.
    """

    weight_groups = COMMON_GROUPS
    phase_size = 12
    reset_option_names = ("analytic", "amplitude")

    def __init__(self, amplitude: int = 1, limits: Limits | None = None, switch_at_s: float | None = None, **kwargs):
        EzPickle.__init__(self, amplitude=amplitude, limits=limits, switch_at_s=switch_at_s, **kwargs)
        self._check_amplitude(amplitude)
        if switch_at_s is not None and not _is_real_in(switch_at_s, 0.0, math.inf, low_open=True):
            raise InputError(f"switch_at_s must be a positive finite number of seconds or None, got {switch_at_s!r}")
        # the wave rolls and pitches v, and so the held table, by up to ~0.25 rad at level 3: allow 0.6 rad
        limits = limits if limits is not None else Limits(table_tilt_rad=0.6)
        self._wave_t0 = 0.0
        VKCEnv.__init__(self, limits=limits, **kwargs)
        self.amplitude = int(amplitude)
        self.level = self.amplitude
        self._site_vel = np.zeros(6)
        self.switch_at_s = None if switch_at_s is None else float(switch_at_s)
        self._first_controller = self.controller

    def _switch_to_master_slave(self) -> None:
        """Fig. 3's layout: from here on the master-slave baseline drives, reset where the VKC left the robot, and
        the wave starts again from zero velocity (so both halves see the same input)."""
        from controller import MasterSlaveController

        ms = MasterSlaveController(self.kin, self.base_config, master="left")
        ms.reset(self.scene.data.qpos[self._qpos_idx].copy())
        self.controller = ms
        self._wave_t0 = self.time_s

    @staticmethod
    def _check_amplitude(amplitude, where: str = "") -> None:
        if isinstance(amplitude, (bool, np.bool_)) or amplitude not in AMPLITUDE_LEVELS:
            levels = ", ".join(map(str, AMPLITUDE_LEVELS))
            raise InputError(f"unknown amplitude {amplitude!r}{where}; valid choices: {levels}")

    def _check_reset_options(self, options: dict) -> dict:
        if "amplitude" in options:
            self._check_amplitude(options["amplitude"], " (reset option)")
        return options

    # ------------------------------------------------------------------------------------------- the task
    def reset_model(self) -> None:
        self.controller = self._first_controller  # a switched episode starts again with its own controller
        self._wave_t0 = 0.0
        level = self._reset_options.get("amplitude", self.amplitude)
        self.level = int(level)
        self._reset_robot()
        self.p_ref, self.R_ref = self.v_pose()
        self._V_des = np.zeros(6)

    def _before_step(self) -> None:
        if (
            self.switch_at_s is not None
            and self.controller is self._first_controller
            and self.time_s >= self.switch_at_s - 1e-9
        ):
            self._switch_to_master_slave()

    def _get_obs(self, info: dict) -> np.ndarray:
        a = WAVE_FREQUENCY * self.time_s
        phase = np.concatenate([np.sin(a), np.cos(a)]) if math.isfinite(self.time_s) else np.zeros(12)
        return self._build_obs(info, phase)

    def _get_rew(self, info: dict) -> tuple[float, dict]:
        return self._reward_terms(info)

    def desired_twist(self, t: float) -> np.ndarray:
        """``*V_bv(t)`` [m/s ×3, rad/s ×3] (world twist of v in base axes)."""
        return self.level * WAVE_UNIT_AMPLITUDE * np.sin(WAVE_FREQUENCY * (t - self._wave_t0))

    def _task(self):
        self._V_des = self.desired_twist(self.time_s)
        return trusted_velocity_task(self._V_des)  # a fresh finite (6,) array: valid by construction

    def _after_tick(self) -> None:
        """Integrate the pose reference over the tick just simulated, with the twist commanded for it (the base's
        yaw at the end of the tick rotates it from base to world axes)."""
        yaw = float(self.scene.data.qpos[self._qpos_idx[2]])
        c, s = math.cos(yaw), math.sin(yaw)
        V, dt = self._V_des, self.control_dt
        self.p_ref = self.p_ref + dt * np.array([c * V[0] - s * V[1], s * V[0] + c * V[1], V[2]])
        w = dt * np.array([c * V[3] - s * V[4], s * V[3] + c * V[4], V[5]])  # world rotation vector of the tick
        angle = math.sqrt(w @ w)
        if angle > 0:
            self.R_ref = exp_map(w) @ self.R_ref

    def _realised_twist(self) -> np.ndarray:
        """World twist of ``v`` from the two tool sites (mean linear velocity = the midpoint's; mean angular)."""
        m, d = self.scene.model, self.scene.data
        out = np.zeros(6)
        res = np.empty(6)
        for site in self.scene.tool_sites:
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, res, 0)
            out[:3] += 0.5 * res[3:]
            out[3:] += 0.5 * res[:3]
        return out

    def _task_info(self) -> dict:
        p_wv, R_wv = self.v_pose()
        err = self.p_ref - p_wv
        rot_err = orientation_error(R_wv, self.R_ref)
        yaw = float(self.scene.data.qpos[self._qpos_idx[2]])
        R_wb = rotation_z(yaw)
        V = self._realised_twist()
        V_b = np.concatenate([R_wb.T @ V[:3], R_wb.T @ V[3:]])
        V_des = self.desired_twist(self.time_s)
        return {
            "translation_error": float(np.linalg.norm(err)),
            "orientation_error": float(np.linalg.norm(rot_err)),
            "tracking_error_vec": np.concatenate([err, rot_err]),
            "p_wv_ref": self.p_ref.copy(),
            "V_bv_desired": V_des,
            "V_bv": V_b,
            "velocity_error_linear": float(np.linalg.norm(V_b[:3] - V_des[:3])),
            "velocity_error_angular": float(np.linalg.norm(V_b[3:] - V_des[3:])),
            "amplitude_level": self.level,
            "master_slave_active": float(
                self.controller is not self._first_controller or self.controller_name != "vkc"
            ),
        }
