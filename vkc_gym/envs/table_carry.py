"""``vkc_gym/TableCarry-v0``: the PR2 and a walking person carry a table (the paper's Sec. 6.4 as a task)."""

from __future__ import annotations

import math

import numpy as np
from gymnasium.utils import EzPickle

from controller import ControllerConfig
from controller.errors import InputError
from controller.tasks import AdmittanceTask, trusted_admittance_task
from vkc_gym.envs.base import VKCEnv, _norm3, quat_error_vector
from vkc_gym.person import PATH_FAMILIES, PersonPath, draw_path
from vkc_gym.residual import COMMON_GROUPS

#: The former workaround (QP 1's ``Q_χ`` = 1000 Q_b on the VKC's x, y, yaw), kept for comparison runs: the default
#: is now the paper's weights with the VKC posture term (:data:`TABLE_CARRY_POSTURE_GAIN`).
TABLE_CARRY_VKC_WEIGHT = (1e3, 1e3, 1.0, 1e3, 1.0, 1.0)
#: ``ControllerConfig.vkc_posture_gain`` in TableCarry [1/s]. Measured (seed 1, 20 s, every family at 0.8 and
#: 1.0 m/s): 20 completes 10/10 (max force 37–103 N, tilt ≤ 0.39°); the 1000× weights 9/10 (s_curve at 1.0 m/s
#: passes 300 N); 10 also 9/10 (the 1.0 m/s turn); 1 fails at once (a steady walk parks the VKC v/k_p = 0.8 m off
#: its nominal pose with equal weights).
TABLE_CARRY_POSTURE_GAIN = 20.0


class TableCarryEnv(VKCEnv, EzPickle):
    """
    ## Description
    The PR2 holds one end of a 10 kg table with both grippers (stiff welds); a simulated person holds the other end
    and walks a path drawn from the seed. The person's hands are a mocap body attached to the table's far bar by a
    compliant weld (50 ms time constant), so walking pulls the table; the hands' pose is set once per control tick
    (200 Hz, the pose at the tick's midpoint). The robot senses the wrench at its two wrist
    force/torque sensors, moves both to the virtual end-effector ``v`` and sums them (:mod:`vkc_gym.sensing`), with
    the table's static load removed by a tare (the mean load over the second half of the settling window at reset,
    in a gravity-aligned frame at ``v``). It follows through the admittance law (19), ``V_bv^v = D⁻¹ h^v``
    (:class:`controller.tasks.AdmittanceTask`), in QP 1, while QP 2 keeps both hands on the handles.

    The wrench given to (19) is first filtered per axis with time constant ``M_k / D_k`` (``admittance_mass`` M:
    20 kg, 5 kg·m²): this makes the law the mass-damper admittance ``M V̇ + D V = h^v``. The paper's pure damper
    is unstable here: the table's inertia feeds back through the wrist sensors (``h ≈ −m_table a``), a loop gain of
    ``m/(D·dt) = 50`` per 5 ms tick at D = 40 N·s/m. Measured: M = 4 kg (0.1 s) diverges within 0.25 s; 10 kg
    follows 0.8 m/s on every path family but chatters at 200 Hz when the base saturates at 1 m/s (the arms, faster
    than the base, then carry the loop); 20 kg (0.5 s) also completes the 1 m/s turn. ``M`` stays fixed when the
    residual changes ``D``.

    Analytic weights: the paper's, plus the VKC posture term ``vkc_posture_gain = 20/s``
    (:data:`TABLE_CARRY_POSTURE_GAIN`): the paper's QP 1 has no term returning the VKC to its nominal pose, and with
    equal weights half of a sustained walk goes into the arms, which run out of reach within 2 s; the pull keeps
    the VKC within ``v / (2 k_p)`` ≈ 2.5 cm of its pose at reset at 1 m/s. (Before the posture term existed,
    ``Q_χ = 1000 Q_b`` on the VKC's x, y and yaw, :data:`TABLE_CARRY_VKC_WEIGHT`, did this job; it measured
    slightly worse.)

    Path families (``family``): ``straight``, ``turn``, ``s_curve``, ``sidestep``, ``stop_and_go``
    (:mod:`vkc_gym.person`); walking speed 0.2–1.0 m/s from the seed unless ``speed`` is given; the person's speed
    ramps up from rest over ``ramp_time_s`` (quintic smoothstep).

    ## Action Space
    ``Box(-1, 1, (5,), float32)``: log-scale multipliers ``m = r**a`` on the controller weight groups
    ``base_vs_vkc`` (r = 10), ``qp1_slack`` (10), ``qp2_slack`` (10), ``manipulability`` (10),
    ``admittance_damping`` (3) (:mod:`vkc_gym.residual`). Zero is the analytic controller. Components outside
    [−1, 1] are clipped (``info["action_clipped"]``); NaN/inf or a wrong shape raises ``InputError``. With
    ``analytic=True`` (or the reset option ``analytic``) actions are checked but ignored.

    ## Observation Space
    ``Box(-inf, inf, (44,), float32)``; ``env.observation_structure`` maps names to slices:

    | name | size | content |
    |---|---|---|
    | tracking_error | 6 | stretch of the person's weld (hands − bar), base frame / 0.05 m; its rotation / 0.1 (*) |
    | relative_pose_error | 6 | ``t_e1e2^e1`` drift / 0.01 m; relative orientation error / 0.01 |
    | wrench_v | 6 | tared wrench at ``v`` in ``v``'s frame: force / interaction_scale_n, torque / 10 N·m |
    | manipulability | 3 | Yoshikawa left, right, dual-arm, / 0.082 (the home value) |
    | base_velocity | 3 | base ``ẋ, ẏ`` in the base frame [m/s], yaw rate [rad/s] |
    | arm_joint_positions | 14 | arm joints mapped to [−1, 1] over their limits (continuous joints: wrapped / π) |
    | weight_multipliers | 5 | the applied ``a`` (log_r of the multipliers; 0 in analytic mode) |
    | reference_phase | 1 | elapsed time / ``episode_duration_s`` |

    (*) privileged: a simulation-only signal (a real robot does not see the person's hands); drop it with
    ``observation_structure`` if the policy must be deployable.

    ## Rewards
    ``reward = Σ reward_<term>`` (each in ``info``), weights as constructor arguments:
    ``alive = alive_weight``; ``interaction = −interaction_weight · ‖f_v‖ / interaction_scale_n``;
    ``tracking = −tracking_weight · (stretch / tracking_scale_m + orientation error / tracking_scale_rot)``;
    ``relative_pose = −relative_pose_weight · (‖Δt_e1e2‖ / relative_scale_m + ‖Δε_e1e2‖ / relative_scale_rot)``;
    ``manipulability = manipulability_weight · mean(γ_1, γ_2) / 0.082``;
    ``effort = −effort_weight · mean over ticks of ‖q̇_cmd‖²``.
    Defaults (TableCarry): alive 1, interaction 1 per 100 N, tracking 0.25 per 5 cm of stretch, relative pose 0.5
    per 1 cm, manipulability 0.1, effort 0.01: following a 0.8 m/s walk (32 N, 8 cm) earns about +0.4 per step,
    so ending an episode early never pays.

    ## Starting State
    The PR2 at home (base at the origin) with uniform noise of ``reset_noise_scale`` (5e-3 rad or m) on each joint,
    the table in its grippers, level; the person at the far bar. The scene settles for ``settle_time_s`` with zero
    commands (the tare is taken there); then time starts at 0 with the person at rest. Deterministic given the
    seed (the seed draws the path family, speed and shape, then the joint noise).

    ## Episode End
    Terminated when a handle slips more than ``limits.grasp_drift_m`` (3 cm) in its gripper, the table tilts past
    ``limits.table_tilt_rad`` (0.35 rad), the force at ``v`` passes ``limits.interaction_force_n`` (300 N), or the
    simulation goes unstable (NaN or a MuJoCo warning); ``info["termination_reason"]`` says which. Truncated after
    1200 steps (60 s at the default timing) by the registration's ``max_episode_steps``.

    ## Arguments
    ``family`` (None: drawn from the seed), ``speed`` [m/s] (None: drawn), ``ramp_time_s`` (2 s),
    ``admittance_mass`` (20 kg ×3, 5 kg·m² ×3; 0 gives the pure damper of the paper),
    ``path_duration_s`` (the person walks this long, then stops),
    plus the common ones of :class:`vkc_gym.envs.base.VKCEnv`: ``xml_file``, ``frame_skip``,
    ``physics_steps_per_control``, ``physics_timestep``, ``reset_noise_scale``, ``controller``
    ("vkc" | "master_slave"), ``controller_config``, ``analytic``, ``weight_groups``, reward weights and scales,
    ``limits``, ``render_mode``, ``width``, ``height``, ``camera_id``, ``camera_name``, ``default_camera_config``,
    ``timing_in_info``. Reset options: ``family``, ``speed``, ``analytic``.

    ## Version History
    * v0: initial version; changed in place after 0.1.0 (CHANGELOG.md): the Gymnasium v5 argument names, reset
      noise (5e-3) on by default, 480×480 frames, ``solve_time_s`` in ``info`` only with ``timing_in_info=True``.
    """

    weight_groups = (*COMMON_GROUPS, "admittance_damping")
    phase_size = 1
    reset_option_names = ("analytic", "family", "speed")
    uses_person = True

    def __init__(
        self,
        family: str | None = None,
        speed: float | None = None,
        ramp_time_s: float = 2.0,
        admittance_mass: tuple[float, ...] = (20.0, 20.0, 20.0, 5.0, 5.0, 5.0),
        path_duration_s: float = 70.0,
        tracking_weight: float = 0.25,
        interaction_weight: float = 1.0,
        interaction_scale_n: float = 100.0,
        **kwargs,
    ):
        EzPickle.__init__(
            self,
            family=family,
            speed=speed,
            ramp_time_s=ramp_time_s,
            admittance_mass=admittance_mass,
            path_duration_s=path_duration_s,
            tracking_weight=tracking_weight,
            interaction_weight=interaction_weight,
            interaction_scale_n=interaction_scale_n,
            **kwargs,
        )
        if family is not None and family not in PATH_FAMILIES:
            raise InputError(f"unknown path family {family!r}; valid families: {', '.join(PATH_FAMILIES)}")
        VKCEnv.__init__(
            self,
            tracking_weight=tracking_weight,
            interaction_weight=interaction_weight,
            interaction_scale_n=interaction_scale_n,
            **kwargs,
        )
        self.family, self.speed, self.ramp_time_s = family, speed, ramp_time_s
        mass = np.broadcast_to(np.asarray(admittance_mass, dtype=float), (6,)).copy()
        if not (np.all(np.isfinite(mass)) and np.all(mass >= 0)):
            raise InputError(f"admittance_mass must be 6 non-negative numbers, got {admittance_mass!r}")
        self.admittance_mass = mass
        self.path_duration_s = float(path_duration_s)
        self._h_filtered = [0.0] * 6  # the virtual-mass filter's state, 6 floats
        self._alpha_for = None
        self.path: PersonPath | None = None

    # ------------------------------------------------------------------------------------------- the task
    def reset_model(self) -> None:
        options = self._reset_options
        spec = draw_path(
            self.np_random,
            family=options.get("family", self.family),
            speed=options.get("speed", self.speed),
            ramp_time_s=self.ramp_time_s,
        )
        self._reset_robot()
        sc = self.scene
        d = sc.data
        mid = sc.person_mocap
        p0 = d.mocap_pos[mid].copy()
        q0 = d.mocap_quat[mid]
        yaw0 = 2.0 * np.arctan2(q0[3], q0[0])
        self.path = PersonPath.sample(spec, p0[:2], yaw0, self.path_duration_s, self.physics_dt)
        half = 0.5 * self.path.yaw
        self._path_quat = np.stack([np.cos(half), np.zeros_like(half), np.zeros_like(half), np.sin(half)], axis=1)
        self._mocap_views = (d.mocap_pos[mid], d.mocap_quat[mid])  # row views, written every tick
        self._h_filtered = [0.0] * 6

    def step(self, action):
        self._apply_action(action)
        unstable = self._simulate()
        info = self._get_info(None if unstable else self._task_info(), unstable=unstable)
        reward, reward_info = self._get_rew(info)
        terminated, info = self._finish_step(info, reward_info)
        return self._get_obs(info), reward, terminated, False, info

    def _get_obs(self, info: dict) -> np.ndarray:
        return self._build_obs(info, (self.time_s / self.episode_duration_s,))

    def _get_rew(self, info: dict) -> tuple[float, dict]:
        return self._reward_terms(info)

    def _before_physics(self) -> None:
        """The person's hands, held for the tick at their pose at its midpoint (a 200 Hz zero-order hold, smoothed
        by the compliant weld's 50 ms time constant)."""
        k = min(self._physics_step + self.physics_steps_per_control // 2, len(self._path_quat) - 1)
        pos, quat = self._mocap_views
        pos[:2] = self.path.xy[k]
        quat[:] = self._path_quat[k]

    def default_config(self) -> ControllerConfig:
        """The paper's weights plus the VKC posture term (:data:`TABLE_CARRY_POSTURE_GAIN`): without it a
        sustained walk extends the arms by half the distance walked (out of reach within 2 s at 0.4 m/s)."""
        return ControllerConfig(vkc_posture_gain=TABLE_CARRY_POSTURE_GAIN)

    def _filter_gain(self) -> list[float]:
        """Per-axis gain of the virtual-mass filter, ``α = dt / (M/D + dt)`` with the current damping ``D``
        (6 floats, recomputed only when the configuration changes)."""
        if self._alpha_for is not self._config:
            tau = self.admittance_mass / np.asarray(self._config.admittance_damping)
            self._alpha = (self.control_dt / (tau + self.control_dt)).tolist()
            self._alpha_for = self._config
        return self._alpha

    def _task(self):
        h_v = self._wrench_v()
        # h_f ← h_f + α (h − h_f) per axis, in Python floats (a 6-vector: numpy's call overhead would dominate)
        hf = [f + a * (h - f) for f, a, h in zip(self._h_filtered, self._filter_gain(), h_v)]
        self._h_filtered = hf
        fx, fy, fz = h_v[0], h_v[1], h_v[2]
        self._last_force = math.sqrt(fx * fx + fy * fy + fz * fz)
        h = np.array(hf)
        if not math.isfinite(sum(hf)):
            return AdmittanceTask(h)  # the checked constructor names the non-finite value
        return trusted_admittance_task(h)  # valid by construction: the checked one costs ~20 µs per tick

    def _task_info(self) -> dict:
        sc = self.scene
        d = sc.data
        mid = sc.person_mocap
        p_hands = d.mocap_pos[mid].copy()
        stretch = p_hands - d.site_xpos[sc.person_site]
        # the table's rotation error from the hands': the vector part of q_hands⁻¹ ⊗ q_table (scalar part ≥ 0)
        rot_err = np.array(quat_error_vector(d.mocap_quat[mid].tolist(), d.xquat[sc.table_body].tolist()))
        h_v = self._wrench_v()
        fx, fy, fz, tx, ty, tz = h_v
        k = min(self._physics_step, len(self.path) - 1)
        vx, vy = self.path.velocity[k].tolist()
        return {
            "translation_error": _norm3(stretch),
            "orientation_error": _norm3(rot_err),
            "tracking_error_vec": np.concatenate([stretch, rot_err]),
            "interaction_force": math.sqrt(fx * fx + fy * fy + fz * fz),
            "interaction_torque": math.sqrt(tx * tx + ty * ty + tz * tz),
            "wrench_v": np.array(h_v),
            "wrench_v_filtered": np.array(self._h_filtered),
            "p_person": p_hands,
            "person_yaw": float(self.path.yaw[k]),
            "person_velocity": np.asarray(self.path.velocity[k], dtype=float).copy(),
            "person_speed": math.hypot(vx, vy),
            "path_family": self.path.spec.family,
            "path_speed": self.path.spec.speed,
            "table_position": d.xpos[sc.table_body].copy(),
        }
