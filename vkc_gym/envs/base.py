"""The base class of the vkc-gym environments: timing, the controller loop, residual action, observation, reward,
info, termination, rendering. The three tasks (TableCarry, LissajousTrace, VelocityWave) subclass it and write only
their reference, their task per control tick and their task-specific terms.

Timing (constructor arguments, all three configurable):

- physics: ``physics_timestep`` [s] (default: the model's 0.001 s, 1 kHz);
- controller: every ``physics_steps_per_control`` physics steps (default 5 → 200 Hz, as in the paper); each tick
  reads the measured ``q``, runs both QPs and writes the 17 joint velocities to the velocity servos (``ctrl``, as
  :meth:`vkc_gym.scene.TableCarryScene.set_command`), held until the next tick;
- agent: every ``control_ticks_per_action`` controller ticks (default 10 → 20 Hz). One :meth:`step` is
  ``physics_steps_per_control × control_ticks_per_action`` physics steps (default 50 ms of simulated time).
"""

from __future__ import annotations

import inspect
import math
import os
import sys
from dataclasses import dataclass
from typing import ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from controller import ControllerConfig, VKCController
from controller.errors import InputError
from controller.kinematics import ARMS, RobotKinematics
from controller.manipulability import dual_arm_at_point, yoshikawa
from controller.rotations import quat_from_matrix
from controller.tick import half_way_quat, quat_from_elements
from vkc_gym.residual import ResidualMapping
from vkc_gym.scene import TABLE_CARRY_XML, TableCarryScene
from vkc_gym.sensing import WristWrenchSensing

#: Yoshikawa manipulability of each arm at the home posture (sqrt det JJᵀ, controller/kinematics.py): the scale of
#: the manipulability observation and reward.
HOME_MANIPULABILITY = 0.082
#: Observation scales of the orientation error vector [–] and of the torque at ``v`` [N·m] (the translation and the
#: force use ``tracking_scale_m`` and ``interaction_scale_n``).
OBS_ROTATION_SCALE = 0.1
OBS_TORQUE_SCALE_NM = 10.0
CONTROLLERS = ("vkc", "master_slave")
_KINEMATICS: dict[str, RobotKinematics] = {}


def _kinematics() -> RobotKinematics:
    """One Pinocchio model per process, shared by all environments (it is read-only for them)."""
    if "pr2" not in _KINEMATICS:
        _KINEMATICS["pr2"] = RobotKinematics.from_mjcf()
    return _KINEMATICS["pr2"]


# ---------------------------------------------------------------------------------------------------- small math
def orientation_error(R: np.ndarray, R_des: np.ndarray) -> np.ndarray:
    """Vector part of the quaternion of ``R_desᵀ R`` (scalar part ≥ 0), (3,): norm ``sin(θ/2)`` for an error of θ."""
    return quat_from_matrix(R_des.T @ R)[1:]


def quat_error_vector(Q_des, Q) -> tuple[float, float, float]:
    """Vector part of ``Q_des⁻¹ ⊗ Q`` taken with scalar part ≥ 0, for unit (w-first) quaternions given as 4 floats:
    :func:`orientation_error` of their rotations, without the matrices."""
    w0, x0, y0, z0 = Q_des
    w1, x1, y1, z1 = Q
    w = w0 * w1 + x0 * x1 + y0 * y1 + z0 * z1
    x = w0 * x1 - x0 * w1 - y0 * z1 + z0 * y1
    y = w0 * y1 - y0 * w1 - z0 * x1 + x0 * z1
    z = w0 * z1 - z0 * w1 - x0 * y1 + y0 * x1
    return (-x, -y, -z) if w < 0.0 else (x, y, z)


def _norm3(v: np.ndarray) -> float:
    """Euclidean norm of a 3-vector as a float (``np.linalg.norm`` costs several µs of call overhead)."""
    x, y, z = v.tolist()
    return math.sqrt(x * x + y * y + z * z)


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """``idx`` as a slice when it is a contiguous increasing range (indexing by a slice is a cheap view)."""
    idx = np.asarray(idx)
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


def advance_physics(m: mujoco.MjModel, d: mujoco.MjData, nstep: int) -> None:
    """``nstep`` physics steps, the sensors evaluated on the last one only.

    Nothing reads ``sensordata`` between control ticks and sensors do not act on the dynamics, so this is the same
    trajectory as ``mj_step(m, d, nstep)`` (tested bitwise), without 4 of 5 wrist force/torque evaluations (each
    needs ``mj_rnePostConstraint``).
    """
    if nstep > 1:
        opt = m.opt
        flags = opt.disableflags
        opt.disableflags = flags | _SENSOR_OFF
        try:
            mujoco.mj_step(m, d, nstep - 1)
        finally:
            opt.disableflags = flags
        nstep = 1
    mujoco.mj_step(m, d, nstep)


_SENSOR_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def _quat_between(R1_rows, R2_rows) -> tuple[float, float, float, float]:
    """The quaternion of ``R_1ᵀ R_2`` (scalar part ≥ 0) for rotations given as 9 row-major floats each: the ``Q_12``
    of :func:`controller.tick.half_way_quat`."""
    return half_way_quat(quat_from_elements(*R1_rows), quat_from_elements(*R2_rows))[0]


def _display_available() -> bool:
    """Whether an on-screen window can be opened (Linux: an X11 or Wayland display; macOS/Windows: yes)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


@dataclass(frozen=True)
class Limits:
    """Episode-end limits (``terminated``).

    Attributes:
        grasp_drift_m: a handle slipping this far in its gripper counts as a broken grasp [m].
        table_tilt_rad: the table tipping past this angle from level [rad].
        interaction_force_n: the (tared) force at ``v`` passing this safety limit [N] (TableCarry only: it protects
            the person; the other tasks report the force their table's inertia makes but do not end on it).
    """

    grasp_drift_m: float = 0.03
    table_tilt_rad: float = 0.35
    interaction_force_n: float = 300.0


class VKCEnv(gym.Env, EzPickle):
    """Shared machinery; see the subclasses for the documentation of each task.

    Common arguments (keyword-only):
        controller: "vkc" (the paper's two QPs) or "master_slave" (the Table 3 baseline, left arm master).
        controller_config: the analytic :class:`controller.ControllerConfig` (default: the task's).
        analytic: ignore actions (they are still checked); a zero action is the same controller.
        weight_groups: the action's weight groups (:data:`vkc_gym.residual.WEIGHT_GROUPS`; default: the task's).
        physics_timestep [s] (default: the model's 0.001), physics_steps_per_control (5),
            control_ticks_per_action (10): the timing (module docstring).
        settle_time_s: zero-command settling at reset before time 0 [s] (0.2; the wrist sensors are tared over
            its second half).
        episode_duration_s: the nominal episode length [s], the scale of TableCarry's phase observation.
        alive_weight, tracking_weight, interaction_weight, relative_pose_weight, manipulability_weight,
            effort_weight: reward weights; tracking_scale_m, tracking_scale_rot, relative_scale_m,
            relative_scale_rot, interaction_scale_n: the error that costs one unit of each term [m, –, m, –, N].
        limits: :class:`Limits` (episode end).
        render_mode: None, "rgb_array" (offscreen, CPU-friendly, a camera following the robot) or "human"
            (mujoco.viewer; draws nothing, with one warning, where there is no display); width, height [px].
        scene_path: an alternative scene MJCF (the same names as ``assets/table_carry.xml``).
        timing_in_info: report the controller's wall-clock ``solve_time_s`` (False: 0.0, so that identical
            rollouts have identical ``info``, as Gymnasium's determinism check wants).

    Pickling (``EzPickle``) rebuilds the environment from its arguments: reset the copy before use.

    Subclasses define ``weight_groups`` (default action groups), ``phase_size`` and implement
    :meth:`_reset_task`, :meth:`_task`, :meth:`_tracking`, :meth:`_phase` and optionally :meth:`_before_physics`.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array", "human"], "render_fps": 20}
    weight_groups: tuple[str, ...] = ()
    phase_size: int = 0
    reset_option_names: tuple[str, ...] = ("analytic",)
    uses_person: bool = False

    def __init__(
        self,
        *,
        controller: str = "vkc",
        controller_config: ControllerConfig | None = None,
        analytic: bool = False,
        weight_groups: tuple[str, ...] | None = None,
        physics_timestep: float | None = None,
        physics_steps_per_control: int = 5,
        control_ticks_per_action: int = 10,
        settle_time_s: float = 0.2,
        episode_duration_s: float = 60.0,
        alive_weight: float = 1.0,
        tracking_weight: float = 1.0,
        interaction_weight: float = 0.0,
        relative_pose_weight: float = 0.5,
        manipulability_weight: float = 0.1,
        effort_weight: float = 0.01,
        tracking_scale_m: float = 0.05,
        tracking_scale_rot: float = 0.05,
        relative_scale_m: float = 0.01,
        relative_scale_rot: float = 0.01,
        interaction_scale_n: float = 50.0,
        limits: Limits | None = None,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        scene_path=None,
        timing_in_info: bool = True,
        **task_kwargs,
    ):
        EzPickle.__init__(
            self,
            controller=controller,
            controller_config=controller_config,
            analytic=analytic,
            weight_groups=weight_groups,
            physics_timestep=physics_timestep,
            physics_steps_per_control=physics_steps_per_control,
            control_ticks_per_action=control_ticks_per_action,
            settle_time_s=settle_time_s,
            episode_duration_s=episode_duration_s,
            alive_weight=alive_weight,
            tracking_weight=tracking_weight,
            interaction_weight=interaction_weight,
            relative_pose_weight=relative_pose_weight,
            manipulability_weight=manipulability_weight,
            effort_weight=effort_weight,
            tracking_scale_m=tracking_scale_m,
            tracking_scale_rot=tracking_scale_rot,
            relative_scale_m=relative_scale_m,
            relative_scale_rot=relative_scale_rot,
            interaction_scale_n=interaction_scale_n,
            limits=limits,
            render_mode=render_mode,
            width=width,
            height=height,
            scene_path=scene_path,
            timing_in_info=timing_in_info,
            **task_kwargs,
        )
        self._check_task_arguments(task_kwargs)
        if controller not in CONTROLLERS:
            raise InputError(f"unknown controller {controller!r}; valid choices: {', '.join(CONTROLLERS)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(
                f"unknown render_mode {render_mode!r}; valid choices: {', '.join(self.metadata['render_modes'])}"
            )
        for name, v in (
            ("physics_steps_per_control", physics_steps_per_control),
            ("control_ticks_per_action", control_ticks_per_action),
            ("width", width),
            ("height", height),
        ):
            if not (isinstance(v, (int, np.integer)) and v > 0):
                raise InputError(f"{name} must be a positive integer, got {v!r}")
        self.controller_name = controller
        self.timing_in_info = bool(timing_in_info)
        self.base_config = controller_config if controller_config is not None else self.default_config()
        self.analytic = bool(analytic)
        self.limits = limits if limits is not None else Limits()
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.reward_weights = {
            "alive": float(alive_weight),
            "tracking": float(tracking_weight),
            "interaction": float(interaction_weight),
            "relative_pose": float(relative_pose_weight),
            "manipulability": float(manipulability_weight),
            "effort": float(effort_weight),
        }
        self.scales = {
            "tracking_m": tracking_scale_m,
            "tracking_rot": tracking_scale_rot,
            "relative_m": relative_scale_m,
            "relative_rot": relative_scale_rot,
            "interaction_n": interaction_scale_n,
        }

        # ---------------------------------------------------------------- scene and timing
        self.kin = _kinematics()
        self.scene = TableCarryScene(scene_path if scene_path is not None else TABLE_CARRY_XML, self.kin)
        m = self.scene.model
        if physics_timestep is not None:
            if not (physics_timestep > 0 and np.isfinite(physics_timestep)):
                raise InputError(f"physics_timestep must be positive, got {physics_timestep!r}")
            m.opt.timestep = float(physics_timestep)
        self.physics_dt = float(m.opt.timestep)
        self.physics_steps_per_control = int(physics_steps_per_control)
        self.control_ticks_per_action = int(control_ticks_per_action)
        self.control_dt = self.physics_dt * self.physics_steps_per_control
        self.dt = self.control_dt * self.control_ticks_per_action
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dt)}
        self.settle_steps = max(1, round(settle_time_s / self.physics_dt))
        self.episode_duration_s = float(episode_duration_s)
        if not self.uses_person:
            # the table is held without the person: her weld off, the table's weight compensated, her body hidden
            m.body_gravcomp[self.scene.table_body] = 1.0
            for g in range(m.ngeom):
                if m.geom_bodyid[g] == self.scene.person_body:
                    m.geom_rgba[g, 3] = 0.0
        self._qpos_idx = self.scene.joints.qpos
        self._qvel_idx = self.scene.joints.qvel
        self._act_idx = self.scene.joints.actuator
        # per tick: a slice (one memcpy) where the robot's joints / servos are contiguous, as in table_carry.xml
        self._qpos_sel = _as_slice(self._qpos_idx)
        self._act_sel = _as_slice(self._act_idx)
        self._base_qpos_sel = _as_slice(self._qpos_idx[:3])
        self._base_qvel_sel = _as_slice(self._qvel_idx[:3])
        self._arm_qpos_sel = _as_slice(self._qpos_idx[ARMS])
        lo, hi = m.jnt_range[[m.dof_jntid[i] for i in self._qvel_idx[ARMS]]].T
        limited = m.jnt_limited[[m.dof_jntid[i] for i in self._qvel_idx[ARMS]]].astype(bool)
        self._arm_mid = np.where(limited, 0.5 * (lo + hi), 0.0)
        self._arm_half = np.where(limited, 0.5 * (hi - lo), np.pi)
        self._arm_wrap = ~limited
        self._torso_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso_lift_link")
        self.sensing = WristWrenchSensing(self.scene)

        # ---------------------------------------------------------------- controller and residual
        groups = tuple(weight_groups) if weight_groups is not None else self.weight_groups
        self.residual = ResidualMapping(groups, self.base_config)
        self.controller = self._make_controller()
        self._config = self.base_config

        # ---------------------------------------------------------------- spaces
        n = self.residual.size
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        sizes = [
            ("tracking_error", 6),
            ("relative_pose_error", 6),
            ("wrench_v", 6),
            ("manipulability", 3),
            ("base_velocity", 3),
            ("arm_joint_positions", 14),
            ("weight_multipliers", n),
            ("reference_phase", self.phase_size),
        ]
        self.observation_structure: dict[str, slice] = {}
        k = 0
        for name, size in sizes:
            self.observation_structure[name] = slice(k, k + size)
            k += size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(k,), dtype=np.float32)
        self._obs = np.zeros(k, dtype=np.float32)

        self._renderer = None
        self._camera = None
        self._viewer = None
        self._warned_no_display = False
        self._log_action = np.zeros(n)
        self._episode_analytic = self.analytic
        self.time_s = 0.0
        self._physics_step = 0
        self._h_v = None
        #: ‖f_v‖ [N] read by the last tick's :meth:`_task` (TableCarry sets it), the source of interaction_force_max
        self._last_force = 0.0

    def _check_task_arguments(self, task_kwargs: dict) -> None:
        """Refuse a constructor argument no class in this env's hierarchy declares (a typo must not pass silently).

        The task's own arguments reach this base class through ``**task_kwargs``; the valid ones are the named
        parameters of the subclasses' ``__init__``.
        """
        declared: set[str] = set()
        for cls in type(self).__mro__:
            init = cls.__dict__.get("__init__")
            if init is None or cls is VKCEnv:
                continue
            declared |= {
                name
                for name, p in inspect.signature(init).parameters.items()
                if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and name != "self"
            }
        unknown = sorted(set(task_kwargs) - declared)
        if unknown:
            valid = sorted(declared | set(inspect.signature(VKCEnv.__init__).parameters) - {"self", "task_kwargs"})
            raise InputError(
                f"unknown argument {unknown[0]!r} for {type(self).__name__}; valid arguments: {', '.join(valid)}"
            )

    def _make_controller(self):
        if self.controller_name == "vkc":
            return VKCController(self.kin, self.base_config)
        from controller import MasterSlaveController  # the baseline, imported only when asked for

        return MasterSlaveController(self.kin, self.base_config, master="left")

    # ------------------------------------------------------------------------------------------- hooks
    def default_config(self) -> ControllerConfig:
        return ControllerConfig()

    def _reset_task(self, options: dict) -> None:
        raise NotImplementedError

    def _task(self):
        """The controller task for this tick (time ``self.time_s``)."""
        raise NotImplementedError

    def _before_physics(self) -> None:
        """Called once per control tick, before its physics steps (TableCarry moves the person's hands here)."""

    def _after_tick(self) -> None:
        """Called after each control tick's physics steps."""

    def _tracking(self) -> dict:
        """Task metrics: at least ``translation_error``, ``orientation_error`` and the tracking error vector
        ``tracking_error_vec`` (6,) for the observation."""
        raise NotImplementedError

    def _phase(self) -> np.ndarray:
        return np.zeros(self.phase_size)

    # ------------------------------------------------------------------------------------------- reset
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        for k in options:
            if k not in self.reset_option_names:
                raise InputError(
                    f"unknown reset option {k!r} for {type(self).__name__}; valid options: "
                    f"{', '.join(self.reset_option_names)}"
                )
        self._episode_analytic = bool(options.pop("analytic", self.analytic))
        sc = self.scene
        m, d = sc.model, sc.data
        sc.reset()
        if not self.uses_person:
            d.eq_active[sc.person_eq] = 0
        self.time_s = 0.0
        self._physics_step = 0
        self._reset_task(options)  # draws the reference / the person's path from self.np_random
        # settle with zero commands: the welds take up the table's load; TableCarry tares the wrist sensors
        d.ctrl[:] = 0.0
        self.sensing.reset_tare()
        tare_from = self.settle_steps // 2
        if tare_from > 0:
            advance_physics(m, d, tare_from)
        for _ in range(tare_from, self.settle_steps):
            mujoco.mj_step(m, d)
            self.sensing.tare_sample()
        self.sensing.tare()
        self._h_v = None
        self._warnings0 = int(d.warning.number.sum())
        q0 = d.qpos[self._qpos_idx].copy()
        # one controller for all episodes: reset() restores the solvers' initial state (OSQP set up anew on the
        # first tick), so two episodes from one seed are bitwise identical
        if self.controller.config is not self.base_config:
            self.controller.set_config(self.base_config)
        self._config = self.base_config
        self.controller.reset(q0)
        self._log_action[:] = 0.0
        self._action_clipped = False
        self._cmd = None
        self._qdot_cmd_sq = 0.0
        self._force_max = 0.0
        self._last_force = 0.0
        self._solve_time = 0.0
        self._ticks_not_ok = 0
        # reference relative pose of the hands, the one the grasp has after settling: p_e1e2 = R_w1ᵀ (p_w2 − p_w1)
        # and the quaternion of R_e1e2 = R_w1ᵀ R_w2 (controller.vkc.relative_pose)
        a, b = sc.tool_sites
        self._p_e1e2_0 = (d.site_xmat[a].reshape(3, 3).T @ (d.site_xpos[b] - d.site_xpos[a])).tolist()
        self._Q_e1e2_0 = _quat_between(d.site_xmat[a].tolist(), d.site_xmat[b].tolist())
        self._after_reset()
        info = self._info(self._tracking())
        # the same keys as a step's info (no reward yet), so recorders can stack reset and step infos
        info.update({f"reward_{k}": 0.0 for k in self.reward_weights})
        info["termination_reason"] = ""
        return self._observation(info), info

    def _after_reset(self) -> None:
        """Called at the end of reset, after settling (the references anchored to the settled pose go here)."""

    # ------------------------------------------------------------------------------------------- step
    def step(self, action):
        a, clipped = self.residual.check(action)
        if not self._episode_analytic:
            self._action_clipped = clipped
            self._log_action[:] = a
            config = self.residual.config(a)
            if config is not self._config:
                self.controller.set_config(config)
                self._config = config
        sc = self.scene
        m, d = sc.model, sc.data
        n_phys = self.physics_steps_per_control
        qdot_sq = 0.0
        solve_time = 0.0
        not_ok = 0
        force_max = 0.0
        qpos_sel, act_sel = self._qpos_sel, self._act_sel
        controller, dt_control = self.controller, self.control_dt
        for _ in range(self.control_ticks_per_action):
            q = d.qpos[qpos_sel].copy()  # the controller may keep it
            task = self._task()
            cmd = controller.step(q, task, dt_control)
            qdot = cmd.qdot
            d.ctrl[act_sel] = qdot
            qdot_sq += float(qdot @ qdot)
            solve_time += cmd.solve_time_s
            not_ok += not cmd.ok
            force_max = max(force_max, self._last_force)
            self._before_physics()
            advance_physics(m, d, n_phys)
            self._h_v = None
            self._physics_step += n_phys
            self.time_s = self._physics_step * self.physics_dt
            self._cmd = cmd
            self._after_tick()
        ticks = self.control_ticks_per_action
        self._qdot_cmd_sq = qdot_sq / ticks
        self._solve_time = solve_time / ticks
        self._ticks_not_ok = not_ok
        self._force_max = force_max

        # a sum is finite exactly when every term is (short of overflow, which MuJoCo's 1e10 limits rule out)
        unstable = not (math.isfinite(d.qpos.sum()) and math.isfinite(d.qvel.sum())) or (
            int(d.warning.number.sum()) > self._warnings0
        )
        tracking = self._tracking() if not unstable else None
        info = self._info(tracking, unstable=unstable)
        reward, terms = self._reward(info)
        info.update({f"reward_{k}": v for k, v in terms.items()})
        terminated, reason = self._termination(info, unstable)
        info["termination_reason"] = reason
        obs = self._observation(info)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    # ------------------------------------------------------------------------------------------- metrics
    def _torso_pose(self):
        d = self.scene.data
        return d.xpos[self._torso_body].copy(), d.xmat[self._torso_body].reshape(3, 3).copy()

    def v_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World pose ``(p_wv, R_wv)`` of the virtual end-effector, from the simulated tool frames."""
        return self.sensing.v_pose()

    def _wrench_v(self) -> list[float]:
        """The tared wrench at ``v`` in ``v``'s frame (6 floats, :meth:`WristWrenchSensing.wrench_v`) of the current
        physics state, read once per state: the reading at the end of a step serves the next step's first tick
        (the environment steps the physics only through :func:`advance_physics` and reset, which clear it)."""
        h = self._h_v
        if h is None:
            h = self._h_v = self.sensing.wrench_v()
        return h

    def _info(self, tracking: dict | None, unstable: bool = False) -> dict:
        sc = self.scene
        d = sc.data
        if tracking is None:  # the simulation blew up: report what can be reported, finite
            tracking = {"translation_error": np.inf, "orientation_error": np.inf, "tracking_error_vec": np.zeros(6)}
        # the hands' relative pose (translation, quaternion error) against the one at reset, in Python floats
        a, b = sc.tool_sites
        p1, p2 = d.site_xpos[a].tolist(), d.site_xpos[b].tolist()
        R1 = d.site_xmat[a].tolist()
        dx, dy, dz = p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]
        t0, t1, t2 = self._p_e1e2_0
        rel_t = np.array(  # R_w1ᵀ (p_w2 − p_w1) − p_e1e2_0, in e1
            [
                R1[0] * dx + R1[3] * dy + R1[6] * dz - t0,
                R1[1] * dx + R1[4] * dy + R1[7] * dz - t1,
                R1[2] * dx + R1[5] * dy + R1[8] * dz - t2,
            ]
        )
        rel_o = np.array(quat_error_vector(self._Q_e1e2_0, _quat_between(R1, d.site_xmat[b].tolist())))
        tilt_cos = float(d.xmat[sc.table_body, 8])  # (R_table)_zz
        x, y, yaw = d.qpos[self._base_qpos_sel].tolist()
        vx, vy, wz = d.qvel[self._base_qvel_sel].tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        base_velocity = np.array([c * vx + s * vy, -s * vx + c * vy, wz])  # R_wbᵀ v, in the base frame
        cmd = self._cmd
        manip0 = self._home_manip if cmd is None else None
        info = {
            "time_s": self.time_s,
            "translation_error": float(tracking["translation_error"]),
            "orientation_error": float(tracking["orientation_error"]),
            "relative_translation_error": _norm3(rel_t),
            "relative_orientation_error": _norm3(rel_o),
            "manipulability_left": float(cmd.manipulability_left) if cmd else manip0[0],
            "manipulability_right": float(cmd.manipulability_right) if cmd else manip0[1],
            "vkc_manipulability_left": float(cmd.vkc_manipulability_left) if cmd else np.nan,
            "vkc_manipulability_right": float(cmd.vkc_manipulability_right) if cmd else np.nan,
            "dual_arm_manipulability": float(cmd.dual_arm_manipulability) if cmd else manip0[2],
            "interaction_force_max": self._force_max,
            "qp1_status": str(cmd.qp1_status) if cmd else "not_run",
            "qp2_status": str(cmd.qp2_status) if cmd else "not_run",
            "controller_status": str(cmd.status) if cmd else "not_run",
            "controller_ok": bool(cmd.ok) if cmd else True,
            "controller_ticks_not_ok": self._ticks_not_ok,
            "solve_time_s": self._solve_time if self.timing_in_info else 0.0,
            "table_tilt_rad": math.acos(min(max(tilt_cos, -1.0), 1.0)) if tilt_cos == tilt_cos else math.nan,
            "grasp_drift_m": sc.grasp_drift_max(),
            "base_pose": np.array([x, y, yaw]),
            "base_velocity": base_velocity,
            # v's position is the tools' midpoint (v_pose()[0], without the rotation)
            "p_wv": np.array([0.5 * (p1[0] + p2[0]), 0.5 * (p1[1] + p2[1]), 0.5 * (p1[2] + p2[2])]),
            "relative_translation_error_vec": rel_t,
            "relative_orientation_error_vec": rel_o,
            "tracking_error_vec": np.asarray(tracking["tracking_error_vec"], dtype=float),
            "weight_multipliers": self.residual.multipliers(self._log_action),
            "action_clipped": self._action_clipped,
            "analytic": self._episode_analytic,
            "commanded_speed_sq": self._qdot_cmd_sq,
            "unstable": unstable,
        }
        for k, v in tracking.items():
            if k not in info:
                info[k] = v
        if "wrench_v" not in info:
            info["wrench_v"] = np.array(self._wrench_v())
        force = tracking.get("interaction_force")
        if force is None:  # the tasks without a person: the force the table's inertia pushes with
            force = np.linalg.norm(info["wrench_v"][:3])
        info["interaction_force"] = float(force)
        return info

    @property
    def _home_manip(self) -> tuple[float, float, float]:
        """Yoshikawa left, right and the dual-arm measure (both arms referred to v) at the measured ``q`` (before the
        first control tick)."""
        s = self.kin.compute(self.scene.data.qpos[self._qpos_idx])
        dual = dual_arm_at_point(s.J_te1, s.T_te1[:3, 3], s.J_te2, s.T_te2[:3, 3])
        return (-yoshikawa(s.J_te1), -yoshikawa(s.J_te2), dual)

    def _reward(self, info: dict) -> tuple[float, dict]:
        """Weighted named terms; ``reward_<term>`` in info. See the subclass docstrings ("Rewards")."""
        w, s = self.reward_weights, self.scales
        terms = {
            "alive": w["alive"],
            "tracking": -w["tracking"]
            * min(info["translation_error"] / s["tracking_m"] + info["orientation_error"] / s["tracking_rot"], 1e3),
            "interaction": -w["interaction"] * info["interaction_force"] / s["interaction_n"],
            "relative_pose": -w["relative_pose"]
            * (
                info["relative_translation_error"] / s["relative_m"]
                + info["relative_orientation_error"] / s["relative_rot"]
            ),
            "manipulability": w["manipulability"]
            * 0.5
            * (info["manipulability_left"] + info["manipulability_right"])
            / HOME_MANIPULABILITY,
            "effort": -w["effort"] * info["commanded_speed_sq"],
        }
        terms = {k: float(v) if math.isfinite(v) else -1e3 for k, v in terms.items()}
        return float(sum(terms.values())), terms

    def _termination(self, info: dict, unstable: bool) -> tuple[bool, str]:
        lim = self.limits
        if unstable:
            return True, "unstable"
        if info["grasp_drift_m"] > lim.grasp_drift_m:
            return True, "grasp_broken"
        if info["table_tilt_rad"] > lim.table_tilt_rad:
            return True, "table_tipped"
        if self.uses_person and max(info["interaction_force"], info["interaction_force_max"]) > lim.interaction_force_n:
            return True, "force_limit"
        return False, ""

    def _observation(self, info: dict) -> np.ndarray:
        o, st = self._obs, self.observation_structure
        d = self.scene.data
        qb_yaw = info["base_pose"][2]
        c, s = math.cos(qb_yaw), math.sin(qb_yaw)
        sc = self.scales
        e0, e1, e2, e3, e4, e5 = info["tracking_error_vec"].tolist()
        # R_wbᵀ e[:3] / tracking_m, e[3:] / OBS_ROTATION_SCALE; then the relative errors, wrench, manipulabilities
        tm, rot = sc["tracking_m"], OBS_ROTATION_SCALE
        o[st["tracking_error"]] = (c * e0 + s * e1) / tm, (-s * e0 + c * e1) / tm, e2 / tm, e3 / rot, e4 / rot, e5 / rot
        rm, rr = sc["relative_m"], sc["relative_rot"]
        t0, t1, t2 = info["relative_translation_error_vec"].tolist()
        r0, r1, r2 = info["relative_orientation_error_vec"].tolist()
        o[st["relative_pose_error"]] = (t0 / rm, t1 / rm, t2 / rm, r0 / rr, r1 / rr, r2 / rr)
        h = info["wrench_v"].tolist()
        fn, tn = sc["interaction_n"], OBS_TORQUE_SCALE_NM
        o[st["wrench_v"]] = (h[0] / fn, h[1] / fn, h[2] / fn, h[3] / tn, h[4] / tn, h[5] / tn)
        o[st["manipulability"]] = (
            info["manipulability_left"] / HOME_MANIPULABILITY,
            info["manipulability_right"] / HOME_MANIPULABILITY,
            info["dual_arm_manipulability"] / HOME_MANIPULABILITY,
        )
        o[st["base_velocity"]] = info["base_velocity"]
        q_arm = d.qpos[self._arm_qpos_sel]
        q_arm = np.where(self._arm_wrap, np.mod(q_arm + np.pi, 2 * np.pi) - np.pi, q_arm)
        o[st["arm_joint_positions"]] = (q_arm - self._arm_mid) / self._arm_half
        o[st["weight_multipliers"]] = self._log_action
        o[st["reference_phase"]] = self._phase()
        if not math.isfinite(o.sum()):  # NaN → 0 (±inf is clipped below); nan_to_num only when needed
            np.nan_to_num(o, copy=False, nan=0.0, posinf=1e6, neginf=-1e6)
        np.maximum(o, -1e6, out=o)
        np.minimum(o, 1e6, out=o)
        return o.copy()

    # ------------------------------------------------------------------------------------------- render
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = self.scene.make_renderer(self.width, self.height)
                self._camera = self.scene.follow_camera()
            return self.scene.render(self._renderer, self._camera)
        if self._viewer is None:
            if not _display_available():
                # mujoco.viewer would abort the whole process (GLFW init failure), so say so once and draw nothing
                if not self._warned_no_display:
                    gym.logger.warn("render_mode='human' needs a display (no DISPLAY/WAYLAND_DISPLAY); not drawing")
                    self._warned_no_display = True
                return None
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(self.scene.model, self.scene.data)
        self._viewer.sync()
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
