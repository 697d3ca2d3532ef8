"""``vkc_gym/TableCarry-v0``: the PR2 and a walking person carry a table (the paper's Sec. 6.4 as a task)."""

from __future__ import annotations

import math

import numpy as np
from gymnasium.utils import EzPickle

from controller import ControllerConfig
from controller.admittance import Admittance
from controller.errors import InputError
from controller.tasks import trusted_admittance_task
from vkc_gym.baselines import OSCILLATION_WEIGHT
from vkc_gym.envs.base import (
    VKCEnv,
    _as_slice,
    _bool_argument,
    _check_action_value,
    _hypot3,
    _instance_argument,
    _is_real_in,
    _real_argument,
    _short_repr,
)
from vkc_gym.envs.observation import OBS_TORQUE_SCALE_NM
from vkc_gym.interaction import (
    BaseAccelerationLimit,
    ConditionRanges,
    DelayLine,
    FTSensorNoise,
    HighPassRMS,
    InteractionConditions,
    JerkMeter,
)
from vkc_gym.person import PATH_FAMILIES, PersonPath, check_walking_speed, draw_path
from vkc_gym.person_arm import ArmImpedance, PersonArm
from vkc_gym.residual import COMMON_GROUPS, ResidualMapping, rate_limited_action, target_limited_action

#: The registered ``TableCarry-v0``'s residual parametrisation (``vkc_gym.register_envs``): the groups that move the
#: interaction (the search: docs/table_carry.md) and the rate limit (docs/residual.md: with 0.025
#: random actions keep episodes alive; without it they end within 11–20 steps through the 300 N force limit).
TABLE_CARRY_WEIGHT_GROUPS = ("admittance_damping", "admittance_mass")
TABLE_CARRY_ACTION_RATE_LIMIT = 0.025
#: what the action means under ``action_rate_limit`` (class docstring): a rate on the residual, or its target
ACTION_MODES = ("rate", "target")
#: ticks of commanded base twist in the observation's ``base_command_history`` (covers the 0–3 tick delay)
BASE_COMMAND_HISTORY_TICKS = 4
#: the scale of ``force_oscillation`` in the observation [N]
OBS_OSCILLATION_SCALE_N = 10.0

#: The former workaround (QP 1's ``Q_χ`` = 1000 Q_b on the VKC's x, y, yaw), kept for comparison runs: the default
#: is now the paper's weights with the VKC posture term (:data:`TABLE_CARRY_POSTURE_GAIN`).
TABLE_CARRY_VKC_WEIGHT = (1e3, 1e3, 1.0, 1e3, 1.0, 1.0)
#: ``ControllerConfig.vkc_posture_gain`` in TableCarry [1/s]. Measured (seed 1, 20 s, every family at 0.8 and
#: 1.0 m/s): 20 completes 10/10 (max force 37–103 N, tilt ≤ 0.39°); the 1000× weights 9/10 (s_curve at 1.0 m/s
#: passes 300 N); 10 also 9/10 (the 1.0 m/s turn); 1 fails at once (a steady walk parks the VKC v/k_p = 0.8 m off
#: its nominal pose with equal weights).
TABLE_CARRY_POSTURE_GAIN = 20.0
#: TableCarry's admittance damping ``D`` [N·s/m ×3, N·m·s/rad ×3] and virtual mass ``M`` [kg ×3, kg·m² ×3]: the
#: best constant of the search over D × M (``python -m training.search tune``, tuning seeds, randomised conditions;
#: ``vkc_gym/data/table_carry_search.json``): D = 0.16 × the controller's default (40, 10), M = 1 × (20, 5). The
#: former D (40 N·s/m) scored J 24.7 on the held-out set, the retuned one 8.2 (docs/table_carry.md).
TABLE_CARRY_DAMPING = (6.4, 6.4, 6.4, 1.6, 1.6, 1.6)
#: TableCarry's virtual mass ``M`` [kg ×3, kg·m² ×3] (the comment above: the search's best constant).
TABLE_CARRY_MASS = (20.0, 20.0, 20.0, 5.0, 5.0, 5.0)


class TableCarryEnv(VKCEnv, EzPickle):
    """
    ## Description
    The PR2 holds one end of a 10 kg table with both grippers (stiff welds); a simulated person holds the other end
    and walks a path drawn from the seed (or given: the reset option ``path``). The person holds the far bar with
    their arms: an impedance on the relative motion of their intended hands (on the path) and the bar, stiffness
    ``K`` and damping ``C`` of a human arm, plus their share of the table's weight (:mod:`vkc_gym.person_arm`), set
    once per control tick. Their walk changes speed and heading within the episode (:mod:`vkc_gym.person`).
    The robot senses the wrench at its two wrist
    force/torque sensors, moves both to the virtual end-effector ``v`` and sums them (:mod:`vkc_gym.sensing`), with
    the table's static load removed by a tare (the mean load over the second half of the settling window at reset,
    in a gravity-aligned frame at ``v``). It follows through the admittance law (19), ``V_bv^v = D⁻¹ h^v``
    (:class:`controller.tasks.AdmittanceTask`), in QP 1, while QP 2 keeps both hands on the handles.

    The wrench given to (19) is first filtered per axis with time constant ``M_k / D_k`` (``admittance_mass`` M:
    20 kg, 5 kg·m², ``ControllerConfig.admittance_mass``): this makes the law the mass-damper admittance
    ``M V̇ + D V = h^v``, run by :class:`controller.admittance.Admittance` (``env.unwrapped.admittance``, the
    object a robot runs without the simulator) on the M and D of the configuration in use. The paper's pure damper
    is unstable here: the table's inertia feeds back through the wrist sensors (``h ≈ −m_table a``), a loop gain of
    ``m/(D·dt) = 50`` per 5 ms tick at D = 40 N·s/m. Measured: M = 4 kg (0.1 s) diverges within 0.25 s; 10 kg
    follows 0.8 m/s on every path family but chatters at 200 Hz when the base saturates at 1 m/s (the arms, faster
    than the base, then carry the loop); 20 kg (0.5 s) also completes the 1 m/s turn. (These figures are from the
    earlier rigid person.) The residual group ``admittance_mass`` scales ``M`` (range 4) through the
    configuration, as ``admittance_damping`` scales ``D``.

    **Interaction conditions** (:mod:`vkc_gym.interaction`): a sensing-to-command delay of 0–3 control ticks on the
    wrench the admittance receives, F/T white noise and a bias random walk at each wrist, the person's arm
    impedance, the table's mass and inertia, and the base's acceleration limits (applied to the base's velocity
    command every tick). With ``randomize_conditions`` (default) each reset draws them from ``condition_ranges``;
    otherwise ``conditions`` holds (default: :class:`~vkc_gym.interaction.InteractionConditions`, realistic values);
    the reset option ``conditions`` fixes one episode's. ``info`` reports them (``delay_ticks``,
    ``arm_stiffness_n_per_m``, …) and what makes low damping or low mass costly: ``force_oscillation_n`` (RMS over
    the step of the true interaction force high-passed at 2 Hz), ``base_jerk`` (RMS base jerk over the step
    [m/s³]) and ``person_force_n`` (the force the person's arms feel, without the weight they carry).

    Analytic weights: the admittance ``D`` and ``M`` are the best constant of a search on tuning seeds
    (:data:`TABLE_CARRY_DAMPING`, :data:`TABLE_CARRY_MASS`; ``python -m training.search``); the rest the paper's,
    plus the VKC posture term ``vkc_posture_gain = 20/s``
    (:data:`TABLE_CARRY_POSTURE_GAIN`): the paper's QP 1 has no term returning the VKC to its nominal pose, and with
    equal weights half of a sustained walk goes into the arms, which run out of reach within 2 s; the pull keeps
    the VKC within ``v / (2 k_p)`` ≈ 2.5 cm of its pose at reset at 1 m/s. (Before the posture term existed,
    ``Q_χ = 1000 Q_b`` on the VKC's x, y and yaw, :data:`TABLE_CARRY_VKC_WEIGHT`, did this job; it measured
    slightly worse.) ``controller_config`` is put over these (:meth:`default_config`): only the fields it was
    given change, so ``controller_config=ControllerConfig(backend="python")`` is this controller on the Python
    backend, and ``ControllerConfig(admittance_damping=40.0)`` changes the damping alone; a config derived with
    ``.replace`` (``env.unwrapped.default_config().replace(...)``) is taken whole (its ``admittance_mass`` too: one
    derived from ``ControllerConfig()`` has the paper's M = 0). The ``admittance_mass`` argument, when given, sets
    the mass whatever ``controller_config`` says. ``env.unwrapped.base_config`` is what runs.

    Path families (``family``): ``straight``, ``turn``, ``s_curve``, ``sidestep``, ``stop_and_go``
    (:mod:`vkc_gym.person`); walking speed 0.2–1.0 m/s from the seed unless ``speed`` is given (in that range,
    :data:`vkc_gym.person.SPEED_RANGE`); the person's speed ramps up from rest over ``ramp_time_s`` (quintic
    smoothstep).

    ## Action Space
    ``Box(-1, 1, (n,), float32)``: log-scale multipliers ``m = r**a`` on the weight groups ``weight_groups``
    (:mod:`vkc_gym.residual`; ranges ``weight_ranges`` or each group's own). The class default is all six:
    ``base_vs_vkc`` (r = 10), ``qp1_slack`` (10), ``qp2_slack`` (10), ``manipulability`` (10),
    ``admittance_damping`` (3) and the virtual mass ``admittance_mass`` (4); the registered ``TableCarry-v0``
    has the two that move the interaction, ``admittance_damping`` and ``admittance_mass``. Zero is the analytic
    controller.

    With ``action_rate_limit = d`` (registered default 0.025; class default ``None``) the action ``u`` is a rate:
    the applied residual is ``a_t = clip(a_{t−1} + d · clip(u, −1, 1), −1, 1)`` (observed as
    ``weight_multipliers``), ``a = 0`` at reset, so ``u = 0`` holds the residual and random actions move the
    weights by at most ``d`` per step. Why: ``V = D⁻¹ h`` is memoryless, so a jump in ``D`` is a jump in the
    commanded velocity, and against the stiff grasp a force spike (a 5 % step in D gives ~80 N).
    With ``action_mode="target"`` (default ``"rate"``) the action is instead the residual wanted, approached by at
    most ``d`` per step through a first-order low-pass of time constant ``action_filter_s`` (default 0: none),
    ``a_t = a_{t−1} + clip(g · (clip(u, −1, 1) − a_{t−1}), −d, d)`` with ``g = dt / (action_filter_s + dt)``; a
    constant action is then a constant residual (the best constant is one action, as for the absolute actions),
    with the same per-step bound. The filter matters because ``V = D⁻¹ h`` passes every step of ``D`` to the
    velocity: a policy whose output jitters by 1 % from step to step (it reads the noisy wrench) shakes the table
    at the 20 Hz agent rate. ``"target"`` needs an ``action_rate_limit`` and ``action_filter_s > 0`` needs
    ``"target"``: either other combination would be silently not applied, so it raises ``InputError``.
    Components outside [−1, 1] are clipped (``info["action_clipped"]``); NaN/inf or a wrong shape raises
    ``InputError``. With ``analytic=True`` (or the reset option ``analytic``) actions are
    checked but ignored.

    ## Observation Space
    ``Box(-inf, inf, (69,), float32)`` at the registered defaults (two weight groups; 73 with the class's six);
    ``env.observation_structure`` maps names to slices:

    | name | size | content |
    |---|---|---|
    | tracking_error | 6 | stretch of the arms (intended hands − bar), base frame / 0.05 m; rotation / 0.1 (*) |
    | relative_pose_error | 6 | ``t_e1e2^e1`` drift / 0.01 m; relative orientation error / 0.01 |
    | wrench_v | 6 | tared wrench at ``v`` in ``v``'s frame: force / interaction_scale_n, torque / 10 N·m |
    | manipulability | 3 | Yoshikawa left, right, dual-arm, / 0.082 (the home value) |
    | base_velocity | 3 | base ``ẋ, ẏ`` in the base frame [m/s], yaw rate [rad/s] |
    | arm_joint_positions | 14 | arm joints mapped to [−1, 1] over their limits (continuous joints: wrapped / π) |
    | weight_multipliers | n | the applied ``a`` (log_r of the multipliers; 0 in analytic mode) |
    | reference_phase | 1 | elapsed time / ``episode_duration_s`` |
    | wrench_v_filtered | 6 | the wrench the admittance acts on (delayed, noisy, mass-filtered), as wrench_v |
    | wrench_rate | 6 | its rate over the agent step [per s], scaled as wrench_v |
    | v_velocity | 3 | velocity of ``v`` (the grasp: the table's near end), base frame [m/s], from its pose |
    | base_command_history | 12 | the last 4 ticks' base twist command ``ẋ, ẏ, ω`` after the acceleration limits, |
    |  |  | newest first (what the delayed wrench still answers: the delay is 0–3 ticks) |
    | force_oscillation | 1 | ``force_oscillation_n`` (RMS of the 2 Hz high-passed force, the step) / 10 N (*) |

    The person's motion reaches the robot as it can sense it: through the wrench and its rate (their arm's
    impedance on the stretch and its rate) and through ``v``'s velocity.

    (*) privileged: a simulation-only signal (a real robot does not see the person's hands; the oscillation is of the
    true force, which the wrist sensors measure up to their noise); drop it with ``observation_structure`` if the
    policy must be deployable.

    ## Rewards
    ``reward = Σ reward_<term>`` (each in ``info``), weights as constructor arguments:
    ``alive = alive_weight``; ``interaction = −interaction_weight · ‖f_v‖ / interaction_scale_n``;
    ``tracking = −tracking_weight · (stretch / tracking_scale_m + orientation error / tracking_scale_rot)``;
    ``relative_pose = −relative_pose_weight · (‖Δt_e1e2‖ / relative_scale_m + ‖Δε_e1e2‖ / relative_scale_rot)``;
    ``manipulability = manipulability_weight · mean(γ_1, γ_2) / 0.082``;
    ``effort = −effort_weight · mean over ticks of ‖q̇_cmd‖²``;
    ``oscillation = −oscillation_weight · force_oscillation_n / interaction_scale_n``.
    Defaults (TableCarry): alive 1, interaction 1 per 100 N, tracking 0.25 per 5 cm of stretch, relative pose 0.5
    per 1 cm, manipulability 0.1, effort 0.01, oscillation ``None``: 2 per 100 N
    (:data:`vkc_gym.baselines.OSCILLATION_WEIGHT` × ``interaction_weight``), so the interaction and oscillation
    terms are −1/100 N × the per-step form of the objective ``J``'s ``‖f_v‖ + 2 · oscillation``
    (:mod:`vkc_gym.baselines`). Following a 0.8 m/s walk (32 N, 8 cm) earns about +0.4 per step, so ending an
    episode early never pays. J's 100 N termination penalty has no term of its own: an early end forgoes the
    remaining steps' reward (about +0.6 each at the best constant), worth ~30 in a γ = 0.98 return, against
    per-step differences between admittances of ~0.02 (a 2 N difference in J).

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
    ``action_rate_limit``, ``action_mode`` ("rate" | "target") and ``action_filter_s`` [s] (Action Space),
    ``oscillation_weight`` (Rewards),
    ``admittance_mass`` (6 numbers or one [kg ×3, kg·m² ×3]; None, the default: the robot's own, for the PR2
    :data:`TABLE_CARRY_MASS` = 20 kg ×3, 5 kg·m² ×3; 0 gives the pure damper of the paper; read back as
    ``env.unwrapped.admittance_mass``, ``base_config.admittance_mass``),
    ``path_duration_s`` (the person walks this long, then stops), ``variation`` (the walk's speed and heading
    changes, True), ``conditions``, ``randomize_conditions`` (True), ``condition_ranges``,
    plus the common ones of :class:`vkc_gym.envs.base.VKCEnv`: ``xml_file``, ``frame_skip``,
    ``physics_steps_per_control``, ``physics_timestep``, ``reset_noise_scale``, ``controller``
    ("vkc" | "master_slave"), ``controller_config``, ``analytic``, ``weight_groups``, reward weights and scales,
    ``limits``, ``render_mode``, ``width``, ``height``, ``camera_id``, ``camera_name``, ``default_camera_config``,
    ``timing_in_info``. Reset options: ``family``, ``speed``, ``analytic``, ``path`` (a
    :class:`~vkc_gym.person.PersonPath`, an ``(N, 4)`` array of ``(t, x, y, yaw)`` samples or a CSV file of them,
    placed at the person's hands; it replaces the drawn path), ``conditions`` (an
    :class:`~vkc_gym.interaction.InteractionConditions` for this episode).

    ## Version History
    * v0: initial version; changed in place after 0.1.0 (CHANGELOG.md): the Gymnasium v5 argument names, reset
      noise (5e-3) on by default, 480×480 frames, ``solve_time_s`` in ``info`` only with ``timing_in_info=True``;
      the person's arm impedance (no weld), the interaction conditions, the virtual mass in the action, varying
      walks and custom paths.
    """

    weight_groups = (*COMMON_GROUPS, "admittance_damping", "admittance_mass")
    phase_size = 1
    observation_extra = (
        ("wrench_v_filtered", 6),
        ("wrench_rate", 6),
        ("v_velocity", 3),
        ("base_command_history", 3 * BASE_COMMAND_HISTORY_TICKS),
        ("force_oscillation", 1),
    )
    reset_option_names = ("analytic", "family", "speed", "path", "conditions")
    uses_person = True

    def __init__(
        self,
        family: str | None = None,
        speed: float | None = None,
        ramp_time_s: float = 2.0,
        admittance_mass: tuple[float, ...] | float | None = None,
        path_duration_s: float = 70.0,
        variation: bool = True,
        conditions: InteractionConditions | None = None,
        randomize_conditions: bool = True,
        condition_ranges: ConditionRanges | None = None,
        tracking_weight: float = 0.25,
        interaction_weight: float = 1.0,
        interaction_scale_n: float = 100.0,
        oscillation_weight: float | None = None,
        action_rate_limit: float | None = None,
        action_mode: str = "rate",
        action_filter_s: float = 0.0,
        weight_ranges: dict[str, float] | None = None,
        **kwargs,
    ):
        EzPickle.__init__(
            self,
            family=family,
            speed=speed,
            ramp_time_s=ramp_time_s,
            admittance_mass=admittance_mass,
            path_duration_s=path_duration_s,
            variation=variation,
            conditions=conditions,
            randomize_conditions=randomize_conditions,
            condition_ranges=condition_ranges,
            tracking_weight=tracking_weight,
            interaction_weight=interaction_weight,
            interaction_scale_n=interaction_scale_n,
            oscillation_weight=oscillation_weight,
            action_rate_limit=action_rate_limit,
            action_mode=action_mode,
            action_filter_s=action_filter_s,
            weight_ranges=weight_ranges,
            **kwargs,
        )
        if action_rate_limit is not None and not _is_real_in(action_rate_limit, 0.0, 2.0, low_open=True):
            raise InputError(f"action_rate_limit must be None or a number in (0, 2], got {action_rate_limit!r}")
        if action_mode not in ACTION_MODES:
            raise InputError(f"unknown action_mode {action_mode!r}; valid: {', '.join(ACTION_MODES)}")
        if not _is_real_in(action_filter_s, 0.0, math.inf):
            raise InputError(f"action_filter_s must be a number ≥ 0 [s], got {action_filter_s!r}")
        if action_mode == "target" and action_rate_limit is None:
            raise InputError(
                "action_mode='target' needs an action_rate_limit (the per-step bound on the approach to the target), "
                "got action_rate_limit=None"
            )
        if action_mode == "rate" and action_filter_s > 0:
            raise InputError(
                f"action_filter_s={action_filter_s!r} filters the target of action_mode='target'; "
                f"it would be ignored with action_mode='rate'"
            )
        if oscillation_weight is not None and not _is_real_in(oscillation_weight, 0.0, math.inf):
            raise InputError(f"oscillation_weight must be None or a finite number ≥ 0, got {oscillation_weight!r}")
        if family is not None and (not isinstance(family, str) or family not in PATH_FAMILIES):
            raise InputError(f"unknown path family {family!r}; valid families: {', '.join(PATH_FAMILIES)}")
        speed = None if speed is None else check_walking_speed(speed)
        ramp_time_s = _real_argument("ramp_time_s", ramp_time_s, low_open=True)
        path_duration_s = _real_argument("path_duration_s", path_duration_s, low_open=True)
        interaction_weight = _real_argument("interaction_weight", interaction_weight)
        _instance_argument("weight_ranges", weight_ranges, dict)
        for name, v, kind in (
            ("conditions", conditions, InteractionConditions),
            ("condition_ranges", condition_ranges, ConditionRanges),
        ):
            if v is not None and not isinstance(v, kind):
                raise InputError(f"{name} must be a {kind.__name__} or None, got {v!r}")
        if admittance_mass is not None:
            items = admittance_mass if isinstance(admittance_mass, (tuple, list, np.ndarray)) else [admittance_mass]
            items = list(np.ravel(items)) if isinstance(items, np.ndarray) else list(items)
            if len(items) not in (1, 6) or not all(_is_real_in(m, 0.0, math.inf) for m in items):
                raise InputError(f"admittance_mass must be 6 (or 1) finite numbers ≥ 0, got {admittance_mass!r}")
            admittance_mass = tuple(float(m) for m in np.broadcast_to(np.array(items, dtype=float), (6,)))
        self._admittance_mass_argument = admittance_mass  # default_config and _merge_config read it
        VKCEnv.__init__(
            self,
            tracking_weight=tracking_weight,
            interaction_weight=interaction_weight,
            interaction_scale_n=interaction_scale_n,
            oscillation_weight=(
                OSCILLATION_WEIGHT * float(interaction_weight)
                if oscillation_weight is None
                else float(oscillation_weight)
            ),
            **kwargs,
        )
        self.family, self.speed, self.ramp_time_s = family, speed, ramp_time_s
        self.action_rate_limit = None if action_rate_limit is None else float(action_rate_limit)
        self.action_mode = action_mode
        self.action_filter_s = float(action_filter_s)
        if weight_ranges is not None:  # same groups and size: the spaces built by VKCEnv stay valid
            self.residual = ResidualMapping(self.residual.groups, self.base_config, ranges=weight_ranges)
        self._command_history = [0.0] * (3 * BASE_COMMAND_HISTORY_TICKS)
        self._obs_prev = None
        #: the admittance M V̇ + D V = h^v (controller.admittance): M and D of the running configuration
        self.admittance = Admittance.from_config(self.base_config, self.control_dt)
        self._admittance_config = self.base_config  # the configuration self.admittance has
        self.path_duration_s = path_duration_s
        self.variation = _bool_argument("variation", variation)
        self.conditions = conditions if conditions is not None else InteractionConditions()
        self.randomize_conditions = _bool_argument("randomize_conditions", randomize_conditions)
        self.condition_ranges = condition_ranges if condition_ranges is not None else ConditionRanges()
        self.episode_conditions = self.conditions
        self.path: PersonPath | None = None
        self._custom_path: PersonPath | None = None
        self._path_spec = None
        # the person's arms replace the weld to a (zero-velocity) mocap body; the mocap body only shows the hands
        sc = self.scene
        sc.person_weld = False
        self.arm = PersonArm(sc)
        m = sc.model
        self._table_mass0 = float(m.body_mass[sc.table_body])
        self._table_inertia0 = m.body_inertia[sc.table_body].copy()
        self._base_act = [int(a) for a in self._act_idx[:3]]
        self._base_qvel = [int(i) for i in self._qvel_idx[:2]]
        self._base_qvel_sel2 = _as_slice(self._qvel_idx[:2])
        self._qvel_of = self._base_ctrl_of = None  # the MjData of the views _after_tick / _before_physics hold
        self._differential = self.kin.base_type == "differential"
        self._conditions_info = (None, {})  # (conditions, their as_dict()) for _task_info

    # ------------------------------------------------------------------------------------------- the task
    def _check_reset_options(self, options: dict) -> dict:
        family = options.get("family")
        if family is not None and (not isinstance(family, str) or family not in PATH_FAMILIES):
            raise InputError(
                f"unknown path family {family!r} (reset option 'family'); valid families: {', '.join(PATH_FAMILIES)}"
            )
        if options.get("speed") is not None:
            options["speed"] = check_walking_speed(options["speed"], "reset option 'speed'")
        if options.get("path") is not None:
            try:
                options["path"] = PersonPath.coerce(options["path"], self.physics_dt)
            except InputError as exc:
                raise InputError(f"reset option 'path' {_short_repr(options['path'])}: {exc}") from None
        c = options.get("conditions")
        if c is not None and not isinstance(c, InteractionConditions):
            raise InputError(f"reset option 'conditions' must be an InteractionConditions, got {_short_repr(c)}")
        return options

    def reset_model(self) -> None:
        options = self._reset_options
        self._custom_path = options.get("path")  # (a PersonPath: _check_reset_options)
        spec = None
        if self._custom_path is None:
            spec = draw_path(
                self.np_random,
                family=options.get("family", self.family),
                speed=options.get("speed", self.speed),
                ramp_time_s=self.ramp_time_s,
                variation=self.variation,
            )
        self._path_spec = spec
        # the conditions: a stream of their own (drawn whether used or not, so the rest of the episode's draws do not
        # depend on the option), then the table's mass and inertia before the scene settles under them
        rng = np.random.default_rng(int(self.np_random.integers(2**63)))
        c = options.get("conditions")
        drawn = self.condition_ranges.draw(rng)
        c = c if c is not None else (drawn if self.randomize_conditions else self.conditions)
        self.episode_conditions = c
        sc = self.scene
        m = sc.model
        m.body_mass[sc.table_body] = self._table_mass0 * c.table_mass_scale
        m.body_inertia[sc.table_body] = self._table_inertia0 * (c.table_mass_scale * c.table_inertia_scale)
        self._noise = FTSensorNoise(c, self.control_dt, rng)
        self._delay = DelayLine(c.delay_ticks)
        self._base_limit = BaseAccelerationLimit(
            c.base_accel_limit_mps2, c.base_yaw_accel_limit_radps2, self.control_dt
        )
        # the scene's reset calls _attach_person, then the scene settles with the arm holding the table (set here, not
        # in __init__: EzPickle's unpickling builds another instance and takes over its attributes)
        sc.after_reset = self._attach_person
        self._reset_robot()
        self._base_limit.reset()
        self._oscillation = HighPassRMS(self.control_dt)
        self._jerk = JerkMeter(self.control_dt)
        self._oscillation_rms = 0.0
        self._jerk_rms = 0.0
        self.admittance.reset()
        self._admittance_config = None  # set from the episode's configuration at its first tick
        self._command_history = [0.0] * (3 * BASE_COMMAND_HISTORY_TICKS)
        self._obs_prev = None

    @property
    def admittance_mass(self) -> np.ndarray:
        """The analytic virtual mass ``M`` [kg ×3, kg·m² ×3]: ``base_config.admittance_mass`` (the residual's
        ``admittance_mass`` group scales it per step; :attr:`admittance` holds the one that runs)."""
        return np.array(self.base_config.admittance_mass)

    @property
    def _h_filtered(self) -> tuple[float, ...]:
        """The wrench the admittance last gave the controller, ``h_f = D V`` (the law's state, 6 floats)."""
        return self.admittance.wrench

    def _attach_person(self) -> None:
        """At the scene's reset (the table placed, before settling): place the person's path at their hands and
        let their arms hold the table (:meth:`PersonArm.reset`)."""
        d = self.scene.data
        mid = self.scene.person_mocap
        p0 = d.mocap_pos[mid].copy()
        q0 = d.mocap_quat[mid]
        yaw0 = 2.0 * np.arctan2(q0[3], q0[0])
        if self._custom_path is not None:
            self.path = self._custom_path.placed(p0[:2], yaw0)
        elif self._path_spec is None:  # a scene reset outside reset_model: the person stands
            self.path = PersonPath.from_samples([[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]], self.physics_dt)
            self.path = self.path.placed(p0[:2], yaw0)
        else:
            self.path = PersonPath.sample(self._path_spec, p0[:2], yaw0, self.path_duration_s, self.physics_dt)
        c = self.episode_conditions
        self.arm.reset(self.path, ArmImpedance(c.arm_stiffness_n_per_m, c.arm_damping_ns_per_m))
        self._mocap_views = (d.mocap_pos[mid], d.mocap_quat[mid])  # row views, written every tick

    def __setstate__(self, state: dict) -> None:
        super().__setstate__(state)
        if "_mocap_views" in state:  # row views into the copied MjData, not arrays of their own
            d, mid = self.scene.data, self.scene.person_mocap
            self._mocap_views = (d.mocap_pos[mid], d.mocap_quat[mid])
        self._qvel_of = self._base_ctrl_of = None  # the views into qvel, ctrl are fetched again from the copy

    def _apply_action(self, action) -> None:
        """With ``action_rate_limit``: the action is a rate on the applied residual (class docstring)."""
        if self.action_rate_limit is not None and not self._episode_analytic:
            _check_action_value(action)  # SB3's (action, state) tuple first: it is named, not a shape error
            u, clipped = self.residual.check(action)  # NaN/inf or a wrong shape raises, naming it
            if self.action_mode == "rate":
                a = rate_limited_action(self._log_action, u, self.action_rate_limit)
            else:
                gain = self.dt / (self.action_filter_s + self.dt)
                a = target_limited_action(self._log_action, u, self.action_rate_limit, gain)
            # a is float64, finite; the check clips what rounding may have put a hair outside [−1, 1]
            self._apply_residual(self.residual.check(a)[0], clipped)
            return
        super()._apply_action(action)

    def _get_obs(self, info: dict) -> np.ndarray:
        hf = list(self._h_filtered)
        p_wv = info["p_wv"]
        prev, self._obs_prev = self._obs_prev, (hf, p_wv)
        fn, tn = self.reward_scales.interaction_n, OBS_TORQUE_SCALE_NM
        scale = (fn, fn, fn, tn, tn, tn)
        if prev is None:  # reset: no previous step
            rate = [0.0] * 6
            v_vel = (0.0, 0.0, 0.0)
        else:
            rate = [(h - h0) / (self.dt * s) for h, h0, s in zip(hf, prev[0], scale)]
            dx, dy, dz = ((p_wv - prev[1]) / self.dt).tolist()
            yaw = float(info["base_pose"][2])
            c, s_ = math.cos(yaw), math.sin(yaw)
            v_vel = (c * dx + s_ * dy, -s_ * dx + c * dy, dz)
        extra = {
            "wrench_v_filtered": [h / s for h, s in zip(hf, scale)],
            "wrench_rate": rate,
            "v_velocity": v_vel,
            "base_command_history": self._command_history,
            "force_oscillation": (info.get("force_oscillation_n", 0.0) / OBS_OSCILLATION_SCALE_N,),
        }
        return self._build_obs(info, (self.time_s / self.episode_duration_s,), extra)

    def _get_rew(self, info: dict) -> tuple[float, dict]:
        return self._reward_terms(info)

    def _before_physics(self) -> None:
        """Every tick, after the controller's command is written: the base's acceleration limits on its velocity
        command, and the person's arms' wrench on the table from their intended pose at this tick."""
        d = self.scene.data
        base_ctrl = self._base_ctrl_view if d is self._base_ctrl_of else self._bind_base_ctrl(d)
        if base_ctrl is not None:
            vx, vy, wz = base_ctrl.tolist()
        else:
            bx, by, bw = self._base_act
            vx, vy, wz = float(d.ctrl[bx]), float(d.ctrl[by]), float(d.ctrl[bw])
        vx, vy, wz = self._base_limit.limit(vx, vy, wz)
        if self._differential:
            # the limit moves the planar velocity towards the command along their difference, which leaves the
            # heading: keep its forward part only (a differential base has no sideways velocity)
            yaw = float(d.qpos[self._qpos_idx[2]])
            c, s_ = math.cos(yaw), math.sin(yaw)
            forward = c * vx + s_ * vy
            vx, vy = forward * c, forward * s_
            self._base_limit.last = (vx, vy, wz)
        if base_ctrl is not None:
            base_ctrl[:] = (vx, vy, wz)
        else:
            d.ctrl[bx], d.ctrl[by], d.ctrl[bw] = vx, vy, wz
        hist = self._command_history  # the limited command, newest first (the observation's base_command_history)
        hist[3:] = hist[:-3]
        hist[0], hist[1], hist[2] = vx, vy, wz
        arm = self.arm
        arm.apply(self._physics_step)
        (x, y, z), yaw = arm.intended
        pos, quat = self._mocap_views
        pos[:] = (x, y, z)
        quat[:] = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))

    def _bind_base_ctrl(self, d):
        """The view of ``d.ctrl`` at the base's three actuators when they are contiguous (else None), kept per
        MjData: what :meth:`_before_physics` limits and writes."""
        bx, by, bw = self._base_act
        self._base_ctrl_of = d
        self._base_ctrl_view = d.ctrl[bx : bw + 1] if (by, bw) == (bx + 1, bx + 2) else None
        return self._base_ctrl_view

    def _after_tick(self) -> None:
        """The oscillation and jerk meters (true force of this tick, measured base velocity after it)."""
        self._oscillation.push(self._last_force)
        d = self.scene.data
        if d is not self._qvel_of:  # the base's x, y velocity: a view into qvel, fetched once per MjData
            self._qvel_of, self._base_qvel_view = d, d.qvel[self._base_qvel_sel2]
        vx, vy = self._base_qvel_view.tolist()
        self._jerk.push(vx, vy)

    def default_config(self) -> ControllerConfig:
        """The paper's weights plus the VKC posture term (:data:`TABLE_CARRY_POSTURE_GAIN`): without it a
        sustained walk extends the arms by half the distance walked (out of reach within 2 s at 0.4 m/s); the
        admittance damping and mass are the search's best constant (:data:`TABLE_CARRY_DAMPING`,
        :data:`TABLE_CARRY_MASS`). Another robot than the PR2 has its own numbers (:mod:`vkc_gym.robots`). The
        ``admittance_mass`` argument, when given, is the mass."""
        if self.robot_spec is not None:
            config = self.robot_spec.controller_config("table_carry")
        else:
            config = ControllerConfig(
                vkc_posture_gain=TABLE_CARRY_POSTURE_GAIN,
                admittance_damping=TABLE_CARRY_DAMPING,
                admittance_mass=TABLE_CARRY_MASS,
            )
        return self._with_mass_argument(config)

    def _merge_config(self, controller_config) -> ControllerConfig:
        # the admittance_mass argument, when given, decides the mass, whatever controller_config says
        return self._with_mass_argument(super()._merge_config(controller_config))

    def _with_mass_argument(self, config: ControllerConfig) -> ControllerConfig:
        mass = self._admittance_mass_argument
        return config if mass is None or config.admittance_mass == mass else config.replace(admittance_mass=mass)

    def _task(self):
        if self._noise.enabled:  # the sensors' reading: the true wrench plus this tick's noise and bias
            # the true wrench's force is what this tick needs of it (its torque is read at the step's end)
            true, measured = self.sensing.wrench_v_pair(self._noise.sample(), force_only=True)
        else:
            true = measured = self._wrench_v()
        h_v = self._delay.push(measured)  # what the admittance receives: the reading of delay_ticks ticks ago
        adm = self.admittance
        if self._admittance_config is not self._config:  # M and D of the weights the controller runs
            adm.set_config(self._config)
            self._admittance_config = self._config
        hf = adm.step(h_v)  # M V̇ + D V = h^v: the filtered wrench h_f = D V (a non-finite h_v raises, naming it)
        fx, fy, fz = true[0], true[1], true[2]
        self._last_force = math.sqrt(fx * fx + fy * fy + fz * fz)
        return trusted_admittance_task(np.array(hf))  # finite by the step: the checked task costs ~20 µs per tick

    def _task_info(self) -> dict:
        sc = self.scene
        d = sc.data
        arm = self.arm
        sx, sy, sz = arm.stretch  # intended hands − bar
        ex, ey, ez = arm.rotation_error
        h_v = self._wrench_v()
        fx, fy, fz, tx, ty, tz = h_v
        _, _, yaw, vx, vy, _ = self.path.state(self._physics_step)
        (hx, hy, hz), _ = arm.intended_pose(self._physics_step)
        pf = arm.force
        c = self.episode_conditions
        info = {
            "translation_error": _hypot3(sx, sy, sz),
            "orientation_error": _hypot3(ex, ey, ez),
            "tracking_error_vec": np.array((sx, sy, sz, ex, ey, ez)),
            "interaction_force": math.sqrt(fx * fx + fy * fy + fz * fz),
            "interaction_torque": math.sqrt(tx * tx + ty * ty + tz * tz),
            "wrench_v": np.array(h_v),
            "wrench_v_filtered": np.array(self._h_filtered),
            "force_oscillation_n": self._oscillation.rms_since() if self._cmd is not None else 0.0,
            "base_jerk": self._jerk.rms_since() if self._cmd is not None else 0.0,
            "person_force_n": math.sqrt(pf[0] * pf[0] + pf[1] * pf[1] + pf[2] * pf[2]),
            "p_person": np.array([hx, hy, hz]),
            "person_yaw": yaw,
            "person_velocity": np.array([vx, vy]),
            "person_speed": math.hypot(vx, vy),
            "path_family": self.path.spec.family,
            "path_speed": self.path.spec.speed,
            "table_position": d.xpos[sc.table_body].copy(),
            "admittance_mass_multiplier": self.residual.group_multiplier("admittance_mass", self._log_action),
        }
        if self._conditions_info[0] is not c:  # the conditions' fields, once per episode
            self._conditions_info = (c, c.as_dict())
        info.update(self._conditions_info[1])
        return info
