"""The base of the vkc-gym environments, in the manner of Gymnasium's ``MujocoEnv``: it owns the MuJoCo model
(``xml_file``; ``env.model``, ``env.data``), ``reset(seed=)`` with ``reset_noise_scale``, the simulation and its
timing (the controller loop), and rendering. Each task (TableCarry, LissajousTrace, VelocityWave) is a thin class
that writes ``step``, ``reset_model``, ``_get_obs`` and ``_get_rew`` (→ ``reward, reward_info``) from the parts:

- :mod:`vkc_gym.envs.timing`: physics, controller and agent clocks (``frame_skip``);
- :mod:`vkc_gym.residual`: the action → controller weights;
- :mod:`vkc_gym.envs.observation`: the observation's slices and scales;
- :mod:`vkc_gym.envs.reward`: the reward terms;
- :meth:`VKCEnv._get_info`: the metrics every task reports;
- :mod:`vkc_gym.envs.rendering`: cameras and render modes.
"""

from __future__ import annotations

import inspect
import math
import numbers
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from controller import ControllerConfig, VKCController
from controller.errors import InputError
from controller.kinematics import RobotKinematics
from controller.manipulability import dual_arm_at_point, yoshikawa
from controller.rotations import half_way_quat, quat_from_elements, quat_from_matrix, quaternion_error_5
from controller.vkc import relative_position_9
from vkc_gym.envs.observation import ObservationLayout
from vkc_gym.envs.rendering import (
    DEFAULT_CAMERA_CONFIG,
    RENDER_MODES,
    VKCRenderer,
    check_render_mode,
    display_available,
    resolve_camera_config,
    warn_no_display_once,
)
from vkc_gym.envs.reward import HOME_MANIPULABILITY, TERMS, RewardScales, RewardWeights, reward_terms
from vkc_gym.envs.timing import Timing
from vkc_gym.residual import ResidualMapping
from vkc_gym.robots import ROBOTS, RobotSpec
from vkc_gym.scene import TABLE_CARRY_XML, TableCarryScene
from vkc_gym.sensing import WristWrenchSensing

__all__ = [
    "CONTROLLERS", "HOME_MANIPULABILITY", "ROBOT_NAMES", "Limits", "VKCEnv", "advance_physics", "orientation_error",
    "robot_spec_of",
]  # fmt: skip

CONTROLLERS = ("vkc", "master_slave")
#: The ``robot`` argument's choices: the PR2 (the default; its numbers are in vkc_gym.scene, the task modules and
#: assets/table_carry.xml) and every robot with a :class:`vkc_gym.robots.RobotSpec` (its numbers beside its MJCF).
ROBOT_NAMES = ("pr2", *ROBOTS)
#: ``reset_noise_scale`` by default: the half-width of the uniform noise on each robot joint at reset [rad or m]
#: (Gymnasium's v5 value): enough that seeds give different starts, far below any joint's margin.
DEFAULT_RESET_NOISE_SCALE = 5e-3
_KINEMATICS: dict[str, RobotKinematics] = {}


def _kinematics(robot: str = "pr2") -> RobotKinematics:
    """One Pinocchio model per robot and process, shared by all environments (it is read-only for them)."""
    if robot not in _KINEMATICS:
        spec = robot_spec_of(robot)
        _KINEMATICS[robot] = RobotKinematics.from_mjcf() if spec is None else spec.kinematics()
    return _KINEMATICS[robot]


def robot_spec_of(robot) -> RobotSpec | None:
    """The :class:`~vkc_gym.robots.RobotSpec` of the env argument ``robot`` (None for the PR2); an unknown robot
    raises :class:`InputError` listing :data:`ROBOT_NAMES`."""
    if robot == "pr2":
        return None
    if isinstance(robot, str) and robot in ROBOTS:
        return ROBOTS[robot]
    raise InputError(f"unknown robot {robot!r}; valid choices: {', '.join(ROBOT_NAMES)}")


# ---------------------------------------------------------------------------------------------------- small math
def orientation_error(R: np.ndarray, R_des: np.ndarray) -> np.ndarray:
    """Vector part of the quaternion of ``R_desᵀ R`` (scalar part ≥ 0), (3,): norm ``sin(θ/2)`` for an error of θ.
    That is minus the paper's error (5) of ``R`` against ``R_des`` (:func:`quat_error_vector`)."""
    return np.array(quat_error_vector(quat_from_matrix(R_des).tolist(), quat_from_matrix(R).tolist()))


def quat_error_vector(Q_des, Q) -> tuple[float, float, float]:
    """Vector part of ``Q_des⁻¹ ⊗ Q`` taken with scalar part ≥ 0, for unit (w-first) quaternions given as 4 floats:
    :func:`orientation_error` of their rotations, without the matrices. ``Q_des⁻¹ ⊗ Q`` is the inverse of the paper's
    ``Q⁻¹ ⊗ Q_des``, so this is ``−Δε`` of (5) (:func:`controller.rotations.quaternion_error_5`, the one
    implementation)."""
    (x, y, z), _ = quaternion_error_5(Q, Q_des)
    return (-x, -y, -z)


def _norm3(v: np.ndarray) -> float:
    """Euclidean norm of a 3-vector as a float (``np.linalg.norm`` costs several µs of call overhead)."""
    x, y, z = v.tolist()
    return _hypot3(x, y, z)


def _hypot3(x: float, y: float, z: float) -> float:
    """:func:`_norm3` of three floats."""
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
    of :func:`controller.rotations.half_way_quat`."""
    return half_way_quat(quat_from_elements(*R1_rows), quat_from_elements(*R2_rows))[0]


def _is_number(x) -> bool:
    """A real number (numpy scalars included), not a bool."""
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _is_real_in(value, low: float, high: float, *, low_open: bool = False) -> bool:
    """Whether ``value`` is a real number (numpy's included, bools not) with ``low ≤ value`` (``<`` if
    ``low_open``) and ``value ≤ high``, finite if ``high`` is ``inf``: the check of the environments' numeric
    arguments."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return False
    above = value > low if low_open else value >= low
    return bool(above and (value < high if math.isinf(high) else value <= high))


def _real_argument(name: str, value, low: float = 0.0, high: float = math.inf, *, low_open: bool = False) -> float:
    """``value`` as a float when :func:`_is_real_in` accepts it, else :class:`InputError` naming ``name`` and the
    value."""
    if not _is_real_in(value, low, high, low_open=low_open):
        if math.isinf(low) and math.isinf(high):
            where = "(not NaN or inf)"
        elif math.isinf(high):
            where = f"{'>' if low_open else '≥'} {low:g}"
        else:
            where = f"in {'(' if low_open else '['}{low:g}, {high:g}]"
        raise InputError(f"{name} must be a finite number {where}, got {_short_repr(value)}")
    return float(value)


def _bool_argument(name: str, value) -> bool:
    """``value`` as a bool when it is one (numpy's included), else :class:`InputError` naming ``name`` and it."""
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be True or False, got {_short_repr(value)}")
    return bool(value)


def _instance_argument(name: str, value, kind: type):
    """``value`` when it is None or a ``kind``, else :class:`InputError` naming ``name`` and the value."""
    if value is not None and not isinstance(value, kind):
        raise InputError(f"{name} must be a {kind.__name__} or None, got {_short_repr(value)}")
    return value


#: The constructor's reward weights (each a finite number ≥ 0) and error scales (> 0), in RewardWeights' and
#: RewardScales' order.
_REWARD_WEIGHTS = (
    "alive_weight", "tracking_weight", "interaction_weight", "relative_pose_weight", "manipulability_weight",
    "effort_weight", "oscillation_weight",
)  # fmt: skip
_REWARD_SCALES = (
    "tracking_scale_m", "tracking_scale_rot", "relative_scale_m", "relative_scale_rot", "interaction_scale_n",
)  # fmt: skip


def _check_action_value(action) -> None:
    """Refuse, naming it, an action that is no array of numbers: above all SB3's ``model.predict`` tuple
    ``(action, state)`` passed whole."""
    if isinstance(action, tuple) and len(action) == 2 and (action[1] is None or isinstance(action[1], tuple)):
        raise InputError(
            f"action is a 2-tuple {_short_repr(action)}: SB3's model.predict returns (action, state); "
            "pass its first element, action, _ = model.predict(obs)"
        )
    try:
        np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"action {_short_repr(action)} is not an array of numbers ({exc})") from None


def _short_repr(x, n: int = 120) -> str:
    r = repr(x)
    return r if len(r) <= n else r[: n - 3] + "..."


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

    def __post_init__(self):
        for f in fields(self):  # each a number > 0; inf is no limit
            v = getattr(self, f.name)
            if not (_is_number(v) and v > 0):
                raise InputError(f"Limits.{f.name} must be a number > 0 (inf: no limit), got {_short_repr(v)}")
            object.__setattr__(self, f.name, float(v))


class VKCEnv(gym.Env):
    """The base: see the task classes for each task's documentation.

    Common arguments (keyword-only; the Gymnasium MuJoCo v5 names where they exist):
        robot: "pr2" (default) or "tiago_dual" (PAL's TIAGo++, differential drive): the robot MJCF, its scene and
            its task numbers (:mod:`vkc_gym.robots`; :data:`ROBOT_NAMES`).
        xml_file: the scene MJCF (default ``vkc_gym/assets/table_carry.xml``; another file needs the same names).
            ``scene_path``: its former name, accepted with a ``DeprecationWarning``.
        frame_skip: physics steps per agent step (50 → 20 Hz; ``env.dt = timestep × frame_skip``);
            physics_steps_per_control: physics steps per controller tick (5 → 200 Hz); physics_timestep [s]
            (the model's 0.001); ``control_ticks_per_action``: the former way to give ``frame_skip``
            (:mod:`vkc_gym.envs.timing`).
        reset_noise_scale: the half-width of the uniform noise added to each robot joint of the home configuration
            at reset [rad or m] (5e-3; 0 starts every episode from home exactly); drawn after the task's own draws.
        settle_time_s: zero-command settling at reset before time 0 [s] (0.2; the wrist sensors are tared over
            its second half).
        controller: "vkc" (the paper's two QPs) or "master_slave" (the Table 3 baseline, left arm master).
        controller_config: the analytic :class:`controller.ControllerConfig`, put over the task's own
            (:meth:`default_config`): the fields it was given (:meth:`ControllerConfig.given_fields`) replace the
            task's, the others stay the task's. ``ControllerConfig(backend="python")`` runs the task's controller on
            the Python backend; a config derived from another (``env.unwrapped.default_config().replace(...)``,
            any ``.replace``) gives every field and is taken as it is. ``env.unwrapped.base_config`` is the result.
        analytic: ignore actions (they are still checked); a zero action is the same controller.
        weight_groups: the action's weight groups (:data:`vkc_gym.residual.WEIGHT_GROUPS`; default: the task's).
        episode_duration_s: the nominal episode length [s], the scale of TableCarry's phase observation.
        alive_weight, tracking_weight, interaction_weight, relative_pose_weight, manipulability_weight,
            effort_weight, oscillation_weight: reward weights; tracking_scale_m, tracking_scale_rot, relative_scale_m,
            relative_scale_rot, interaction_scale_n: the error that costs one unit of each term [m, –, m, –, N]
            (:mod:`vkc_gym.envs.reward`).
        limits: :class:`vkc_gym.envs.base.Limits` (episode end).
        render_mode: None, "rgb_array", "depth_array" or "human"; width, height [px] (480 × 480); camera_id or
            camera_name (a camera of the MJCF) or default_camera_config (:mod:`vkc_gym.envs.rendering`).
        timing_in_info: add the controller's wall-clock ``solve_time_s`` (mean per tick [s]) to ``info``. Off by
            default: a wall-clock time differs between identical rollouts, which Gymnasium's determinism check
            (and any same-seed comparison of infos) rejects.

    Attributes: ``model``, ``data`` (MuJoCo), ``scene`` (:class:`vkc_gym.scene.TableCarryScene`), ``timing``,
    ``dt``, ``control_dt``, ``physics_dt``, ``controller``, ``residual``, ``observation_structure``.

    Every argument and reset option is checked on construction (a reset option before the seed is applied), and a
    bad one raises :class:`controller.errors.InputError` naming it and its value. ``copy.deepcopy`` and ``pickle``
    of an env mid-episode give one whose next steps equal this one's bitwise (:meth:`__getstate__`).

    A task class sets ``weight_groups``, ``phase_size``, ``reset_option_names``, ``uses_person`` and writes
    ``step``, ``reset_model``, ``_get_obs``, ``_get_rew``, ``_task`` (the controller task of a tick) and
    ``_task_info`` (its metrics); optionally ``_before_physics``, ``_after_tick``, ``_markers``.
    """

    metadata: ClassVar[dict] = {"render_modes": list(RENDER_MODES), "render_fps": 20}
    weight_groups: tuple[str, ...] = ()
    phase_size: int = 0
    #: the task's own observation slices after ``reference_phase``: ``(name, size)`` pairs (:class:`ObservationLayout`)
    observation_extra: tuple[tuple[str, int], ...] = ()
    reset_option_names: tuple[str, ...] = ("analytic",)
    uses_person: bool = False
    #: the task's default ``default_camera_config`` (:data:`vkc_gym.envs.rendering.DEFAULT_CAMERA_CONFIG`)
    default_camera: ClassVar[dict] = DEFAULT_CAMERA_CONFIG

    def __init__(
        self,
        *,
        robot: str = "pr2",
        xml_file=None,
        frame_skip: int | None = None,
        physics_steps_per_control: int = 5,
        physics_timestep: float | None = None,
        control_ticks_per_action: int | None = None,
        reset_noise_scale: float = DEFAULT_RESET_NOISE_SCALE,
        settle_time_s: float = 0.2,
        controller: str = "vkc",
        controller_config: ControllerConfig | None = None,
        analytic: bool = False,
        weight_groups: tuple[str, ...] | None = None,
        episode_duration_s: float = 60.0,
        alive_weight: float = 1.0,
        tracking_weight: float = 1.0,
        interaction_weight: float = 0.0,
        relative_pose_weight: float = 0.5,
        manipulability_weight: float = 0.1,
        effort_weight: float = 0.01,
        oscillation_weight: float = 0.0,
        tracking_scale_m: float = 0.05,
        tracking_scale_rot: float = 0.05,
        relative_scale_m: float = 0.01,
        relative_scale_rot: float = 0.01,
        interaction_scale_n: float = 50.0,
        limits: Limits | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_id: int | None = None,
        camera_name: str | None = None,
        default_camera_config: dict | None = None,
        timing_in_info: bool = False,
        **unknown,
    ):
        xml_file = self._check_arguments(xml_file, unknown)
        self.robot = robot
        self.robot_spec = robot_spec_of(robot)
        if not isinstance(controller, str) or controller not in CONTROLLERS:
            raise InputError(f"unknown controller {controller!r}; valid choices: {', '.join(CONTROLLERS)}")
        if not (_is_number(reset_noise_scale) and 0 <= reset_noise_scale < math.inf):
            raise InputError(f"reset_noise_scale must be a non-negative number, got {reset_noise_scale!r}")
        if xml_file is not None and not isinstance(xml_file, (str, os.PathLike)):
            raise InputError(f"xml_file must be a path (str or os.PathLike) or None, got {_short_repr(xml_file)}")
        if xml_file is not None and not Path(xml_file).is_file():
            raise InputError(f"xml_file {str(xml_file)!r} is not a file")
        if weight_groups is not None and (
            isinstance(weight_groups, str)
            or not isinstance(weight_groups, (tuple, list))
            or not all(isinstance(g, str) for g in weight_groups)
        ):
            raise InputError(f"weight_groups must be a tuple of group names or None, got {_short_repr(weight_groups)}")
        if default_camera_config is not None and not isinstance(default_camera_config, dict):
            raise InputError(f"default_camera_config must be a dict or None, got {_short_repr(default_camera_config)}")
        weights = [
            _real_argument(k, v)
            for k, v in zip(_REWARD_WEIGHTS, (alive_weight, tracking_weight, interaction_weight, relative_pose_weight,
                                              manipulability_weight, effort_weight, oscillation_weight), strict=True)
        ]  # fmt: skip
        scales = [
            _real_argument(k, v, low_open=True)
            for k, v in zip(_REWARD_SCALES, (tracking_scale_m, tracking_scale_rot, relative_scale_m, relative_scale_rot,
                                             interaction_scale_n), strict=True)
        ]  # fmt: skip
        self.reset_noise_scale = float(reset_noise_scale)
        self.timing_in_info = _bool_argument("timing_in_info", timing_in_info)
        self.controller_name = controller
        self.analytic = _bool_argument("analytic", analytic)
        self.limits = _instance_argument("limits", limits, Limits) or Limits()
        self.episode_duration_s = _real_argument("episode_duration_s", episode_duration_s, low_open=True)
        self._init_model(xml_file)
        self._init_timing(
            physics_timestep, frame_skip, physics_steps_per_control, control_ticks_per_action, settle_time_s
        )
        self._init_controller(controller_config, weight_groups)
        self.reward_weights = RewardWeights(*weights)
        self.reward_scales = RewardScales(
            *scales, **({} if self.robot_spec is None else {"home_manipulability": self.robot_spec.home_manipulability})
        )
        self._init_spaces()
        self._init_rendering(render_mode, width, height, camera_id, camera_name, default_camera_config)
        self._init_episode_state()

    # ------------------------------------------------------------------------------------------- construction
    def _check_arguments(self, xml_file, unknown: dict):
        """Map the deprecated ``scene_path`` to ``xml_file``; refuse any other argument no class in this env's
        hierarchy declares (a typo must not pass silently)."""
        if "scene_path" in unknown:
            import warnings

            warnings.warn("scene_path is deprecated: use xml_file", DeprecationWarning, stacklevel=3)
            path = unknown.pop("scene_path")
            if xml_file is not None and path is not None:
                raise InputError("give xml_file or its deprecated name scene_path, not both")
            xml_file = path if xml_file is None else xml_file
        if unknown:
            declared: set[str] = set()
            for cls in type(self).__mro__:
                init = cls.__dict__.get("__init__")
                if init is not None and issubclass(cls, VKCEnv):
                    declared |= {
                        name
                        for name, p in inspect.signature(init).parameters.items()
                        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and name != "self"
                    }
            raise InputError(
                f"unknown argument {sorted(unknown)[0]!r} for {type(self).__name__}; valid arguments: "
                f"{', '.join(sorted(declared))}"
            )
        return xml_file

    def _init_model(self, xml_file) -> None:
        """Load the scene (model, data, the robot's joint map, the wrist sensing)."""
        spec = self.robot_spec
        self.kin = _kinematics(self.robot)
        if spec is None:
            xml_file = xml_file if xml_file is not None else TABLE_CARRY_XML
            self.scene = TableCarryScene(xml_file, self.kin)
        else:
            if xml_file is None and spec.scene_path is None:
                raise InputError(f"robot {self.robot!r} has no scene (RobotSpec.scene_path); pass xml_file")
            xml_file = xml_file if xml_file is not None else spec.scene_path
            self.scene = TableCarryScene(
                xml_file, self.kin, tool_sites=spec.tool_sites, ft_sites=spec.ft_sites, ft_sensors=spec.ft_sensors
            )
        self.fullpath = str(xml_file)
        m = self.scene.model
        if not self.uses_person:
            # the table is held without the person: her weld off, the table's weight compensated, her body hidden
            m.body_gravcomp[self.scene.table_body] = 1.0
            for g in range(m.ngeom):
                if m.geom_bodyid[g] == self.scene.person_body:
                    m.geom_rgba[g, 3] = 0.0
        joints = self.scene.joints
        self._qpos_idx, self._qvel_idx, self._act_idx = joints.qpos, joints.qvel, joints.actuator
        # per tick: a slice (one memcpy) where the robot's joints / servos are contiguous, as in table_carry.xml
        self._qpos_sel = _as_slice(self._qpos_idx)
        self._act_sel = _as_slice(self._act_idx)
        self._base_qpos_sel = _as_slice(self._qpos_idx[:3])
        self._base_qvel_sel = _as_slice(self._qvel_idx[:3])
        self._arm_qpos_sel = _as_slice(self._qpos_idx[self.kin.arms])
        jnt = [m.jnt_qposadr.tolist().index(a) for a in self._qpos_idx]  # the robot joints' ids, controller order
        self._joint_limited = m.jnt_limited[jnt].astype(bool)
        self._joint_range = m.jnt_range[jnt].copy()
        self._torso_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, self.kin.description.torso_frame)
        self.sensing = WristWrenchSensing(self.scene)

    @property
    def model(self) -> mujoco.MjModel:
        return self.scene.model

    @property
    def data(self) -> mujoco.MjData:
        return self.scene.data

    def _init_timing(self, physics_timestep, frame_skip, physics_steps_per_control, control_ticks_per_action,
                     settle_time_s) -> None:  # fmt: skip
        m = self.scene.model
        self.timing = Timing.from_arguments(
            m.opt.timestep, physics_timestep, frame_skip, physics_steps_per_control, control_ticks_per_action,
            settle_time_s,
        )  # fmt: skip
        m.opt.timestep = self.timing.physics_dt
        self.frame_skip = self.timing.frame_skip
        self.physics_dt = self.timing.physics_dt
        self.physics_steps_per_control = self.timing.physics_steps_per_control
        self.control_ticks_per_action = self.timing.control_ticks_per_action
        self.control_dt = self.timing.control_dt
        self.settle_steps = self.timing.settle_steps
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dt)}

    @property
    def dt(self) -> float:
        """The agent step [s] (``physics_dt × frame_skip``)."""
        return self.timing.dt

    def _init_controller(self, controller_config, weight_groups) -> None:
        """The analytic configuration, the residual mapping and one controller for all episodes."""
        self.base_config = self._merge_config(controller_config)
        groups = tuple(weight_groups) if weight_groups is not None else self.weight_groups
        self.residual = ResidualMapping(groups, self.base_config)
        if self.controller_name == "vkc":
            self.controller = VKCController(self.kin, self.base_config)
        else:
            from controller import MasterSlaveController  # the baseline, imported only when asked for

            self.controller = MasterSlaveController(self.kin, self.base_config, master="left")
        self._config = self.base_config

    def _init_spaces(self) -> None:
        n = self.residual.size
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self.observation = ObservationLayout(
            n,
            self.phase_size,
            self.reward_scales,
            *self._joint_range[self.kin.arms].T,
            self._joint_limited[self.kin.arms],
            self.observation_extra,
        )
        self.observation_structure = self.observation.structure
        self.observation_space = self.observation.space
        self._obs = self.observation.buffer

    def _init_rendering(self, render_mode, width, height, camera_id, camera_name, default_camera_config) -> None:
        check_render_mode(render_mode)
        for name, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or not (isinstance(v, (int, np.integer)) and v > 0):
                raise InputError(f"{name} must be a positive integer, got {v!r}")
        if camera_id is not None and camera_name is not None:
            raise InputError("give camera_id or camera_name, not both")
        if camera_id is not None and (
            isinstance(camera_id, (bool, np.bool_)) or not isinstance(camera_id, (int, np.integer))
        ):
            raise InputError(
                f"camera_id must be an integer (−1: the free camera) or None, got {_short_repr(camera_id)}"
            )
        if camera_name is not None and not isinstance(camera_name, str):
            raise InputError(f"camera_name must be a str or None, got {_short_repr(camera_name)}")
        m = self.scene.model
        if camera_name is not None:
            camera_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera_name)
            if camera_id < 0:
                names = [m.camera(i).name for i in range(m.ncam)]
                raise InputError(f"unknown camera_name {camera_name!r}; the model's cameras: {names}")
        if camera_id is not None and not (-1 <= camera_id < m.ncam):
            raise InputError(f"camera_id {camera_id!r} out of range: the model has {m.ncam} cameras")
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.camera_id, self.camera_name = camera_id, camera_name
        self._camera_config = resolve_camera_config(
            m, default_camera_config if default_camera_config is not None else self.default_camera
        )
        self.mujoco_renderer = self._make_renderer()

    def _make_renderer(self) -> VKCRenderer:
        """The renderer of this env's model and data (no viewer opened until the first ``render()``)."""
        return VKCRenderer(
            self.scene.model,
            self.scene.data,
            default_cam_config=self._camera_config,
            width=self.width,
            height=self.height,
            camera_id=self.camera_id if self.camera_id is not None else -1,
            markers=self._markers,
        )

    # ------------------------------------------------------------------------------------------- copy and pickle
    def __getstate__(self) -> dict:
        """``copy.deepcopy`` and ``pickle`` of an env at any point of an episode: every attribute (MuJoCo's
        ``MjModel``/``MjData`` copy exactly; the controller by replay, :class:`~controller.controller_base.
        ControllerBase`) except the renderer, which holds an OpenGL context: the copy gets a fresh one (no viewer
        open yet). The copy's next steps equal the original's bitwise (tests/test_envs.py). Replaces ``EzPickle``'s,
        which rebuilt the env from its arguments and lost the episode."""
        state = self.__dict__.copy()
        state["mujoco_renderer"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.mujoco_renderer = self._make_renderer()

    def _init_episode_state(self) -> None:
        self._log_action = np.zeros(self.residual.size)
        self._episode_analytic = self.analytic
        self._reset_options: dict = {}
        self.time_s = 0.0
        self._physics_step = 0
        self._h_v = None
        self._cmd = None
        #: ‖f_v‖ [N] read by the last tick's :meth:`_task` (TableCarry sets it), the source of interaction_force_max
        self._last_force = 0.0
        self._warned_no_display = False
        #: called as ``tick_hook(tick)`` before each controller tick of a step (``tick`` in
        #: ``[0, control_ticks_per_action)``), or ``None``: the seam for :class:`vkc_gym.wrappers.ResidualRamp`,
        #: which sets it for the length of its ``step`` only (so a copied or pickled env never holds it)
        self.tick_hook = None

    def _merge_config(self, controller_config) -> ControllerConfig:
        """The analytic configuration: :meth:`default_config` with the fields ``controller_config`` was given."""
        task = self.default_config()
        if controller_config is None:
            return task
        if not isinstance(controller_config, ControllerConfig):
            raise InputError(
                f"controller_config must be a ControllerConfig or None, got {_short_repr(controller_config)}"
            )
        return task.replace(**{k: getattr(controller_config, k) for k in controller_config.given_fields()})

    # ------------------------------------------------------------------------------------------- task hooks
    def default_config(self) -> ControllerConfig:
        """The task's own analytic configuration (``controller_config=`` is put over it)."""
        return ControllerConfig()

    def _check_reset_options(self, options: dict) -> dict:
        """The task's reset options (all but ``analytic``) checked, each bad one refused by name; returns them as
        :meth:`reset_model` reads them."""
        return options

    def reset_model(self) -> None:
        """Put the task at its start: the task's own draws from ``self.np_random``, then
        :meth:`_reset_robot`, then what is anchored to the settled pose. (Gymnasium's ``reset_model`` also returns
        the observation; here :meth:`reset` builds it, from the reset ``info``.)"""
        raise NotImplementedError

    def _task(self):
        """The controller task for this tick (time ``self.time_s``)."""
        raise NotImplementedError

    def _task_info(self) -> dict:
        """Task metrics: at least ``translation_error``, ``orientation_error`` and the tracking error vector
        ``tracking_error_vec`` (6,) for the observation."""
        raise NotImplementedError

    def _before_physics(self) -> None:
        """Called once per control tick, before its physics steps (TableCarry moves the person's hands here)."""

    def _after_tick(self) -> None:
        """Called after each control tick's physics steps."""

    def _markers(self) -> list[dict]:
        """Markers drawn into each rendered frame (``add_marker`` keyword dicts)."""
        return []

    # ------------------------------------------------------------------------------------------- reset
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if options is not None and not isinstance(options, dict):
            raise InputError(f"reset options must be a dict or None, got {_short_repr(options)}")
        options = dict(options or {})
        for k in options:
            if k not in self.reset_option_names:
                raise InputError(
                    f"unknown reset option {k!r} for {type(self).__name__}; valid options: "
                    f"{', '.join(self.reset_option_names)}"
                )
        analytic = _bool_argument("reset option 'analytic'", options.pop("analytic", self.analytic))
        options = self._check_reset_options(options)  # all before the seed: a refused reset changes nothing
        super().reset(seed=seed)
        self._episode_analytic = analytic
        self._reset_options = options
        self.reset_model()
        info = self._get_reset_info()
        if self.render_mode == "human":
            self.render()
        return self._get_obs(info), info

    def _reset_configuration(self) -> np.ndarray:
        """Home plus uniform noise of half-width ``reset_noise_scale`` on each joint, within its limits."""
        q = self.kin.home.copy()
        if self.reset_noise_scale > 0:
            s = self.reset_noise_scale
            q += self.np_random.uniform(-s, s, size=q.shape)
            lo, hi = self._joint_range.T
            q = np.where(self._joint_limited, np.clip(q, lo, hi), q)
        return q

    def _reset_robot(self) -> None:
        """The robot at :meth:`_reset_configuration` holding the table, settled with zero commands (the welds take
        up the table's load; the wrist sensors are tared), the controller reset to the settled ``q``."""
        sc = self.scene
        m, d = sc.model, sc.data
        sc.reset(self._reset_configuration())
        if not self.uses_person:
            d.eq_active[sc.person_eq] = 0
        self.time_s = 0.0
        self._physics_step = 0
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
        self._p_e1e2_0 = relative_position_9(d.site_xmat[a].reshape(3, 3).tolist(), d.site_xpos[a], d.site_xpos[b])
        self._Q_e1e2_0 = _quat_between(d.site_xmat[a].tolist(), d.site_xmat[b].tolist())

    def _get_reset_info(self) -> dict:
        """The reset's ``info``: the same keys as a step's (no reward yet), so recorders can stack them."""
        info = self._get_info(self._task_info())
        info.update({f"reward_{k}": 0.0 for k in TERMS})
        info["termination_reason"] = ""
        return info

    # ------------------------------------------------------------------------------------------- step parts
    def step(self, action):
        """One agent step: the task's :meth:`_before_step`, the action, ``frame_skip`` physics steps under the
        controller, then the task's info, reward (``_get_rew``), termination and observation."""
        self._before_step()
        self._apply_action(action)
        unstable = self._simulate()
        info = self._get_info(None if unstable else self._task_info(), unstable=unstable)
        reward, reward_info = self._get_rew(info)
        terminated, info = self._finish_step(info, reward_info)
        return self._get_obs(info), reward, terminated, False, info

    def _before_step(self) -> None:
        """A task's hook before the action is applied (VelocityWave hands over to master-slave here)."""

    def _apply_action(self, action) -> None:
        """Check the action (:meth:`ResidualMapping.check`) and, outside analytic mode, set the controller's
        weights from it."""
        _check_action_value(action)
        self._apply_residual(*self.residual.check(action))

    def _apply_residual(self, a: np.ndarray, clipped: bool) -> None:
        """Outside analytic mode, set the controller's weights from a checked action ``a`` (float64, within
        [−1, 1]: :meth:`ResidualMapping.check`'s) and record it."""
        if not self._episode_analytic:
            self._action_clipped = clipped
            self.set_applied_residual(a)

    @property
    def applied_residual(self) -> np.ndarray:
        """The residual ``a`` in force (log-scale multipliers, the observation's ``weight_multipliers``; a copy)."""
        return self._log_action.copy()

    def set_applied_residual(self, a) -> None:
        """Put the residual ``a`` (``[−1, 1]ⁿ``, already through the task's action rules) in force from the next
        controller tick: the controller's weights (TableCarry's admittance D and M among them), any env-side group."""
        self._log_action[:] = a
        config = self.residual.config(self._log_action)
        if config is not self._config:
            self.controller.set_config(config)
            self._config = config

    def _simulate(self) -> bool:
        """One agent step: ``control_ticks_per_action`` controller ticks, each ``physics_steps_per_control``
        physics steps with the tick's joint velocities held. Returns whether the simulation went unstable."""
        d, m = self.scene.data, self.scene.model
        n_phys = self.physics_steps_per_control
        qdot_sq = 0.0
        solve_time = 0.0
        not_ok = 0
        force_max = 0.0
        qpos_sel, act_sel = self._qpos_sel, self._act_sel
        # the robot's qpos and actuators as views when they are contiguous (a fancy index would copy)
        qpos = d.qpos[qpos_sel] if type(qpos_sel) is slice else None
        ctrl = d.ctrl[act_sel] if type(act_sel) is slice else None
        controller, dt_control, physics_dt = self.controller, self.control_dt, self.physics_dt
        task_of_tick, before_physics, after_tick = self._task, self._before_physics, self._after_tick
        opt = m.opt
        flags = opt.disableflags
        physics_step = self._physics_step
        hook = self.tick_hook
        for tick in range(self.control_ticks_per_action):
            if hook is not None:
                hook(tick)
            q = qpos.copy() if qpos is not None else d.qpos[qpos_sel].copy()  # the controller may keep it
            task = task_of_tick()
            cmd = controller.step(q, task, dt_control)
            qdot = cmd.qdot
            if ctrl is not None:
                ctrl[:] = qdot
            else:
                d.ctrl[act_sel] = qdot
            qdot_sq += float(qdot @ qdot)
            solve_time += cmd.solve_time_s
            not_ok += not cmd.ok
            force_max = max(force_max, self._last_force)
            before_physics()
            # advance_physics(m, d, n_phys), its flags read once per agent step
            if n_phys > 1:
                opt.disableflags = flags | _SENSOR_OFF
                try:
                    mujoco.mj_step(m, d, n_phys - 1)
                finally:
                    opt.disableflags = flags
            mujoco.mj_step(m, d, 1)
            self._h_v = None
            physics_step += n_phys
            self._physics_step = physics_step
            self.time_s = physics_step * physics_dt
            self._cmd = cmd
            after_tick()
        ticks = self.control_ticks_per_action
        self._qdot_cmd_sq = qdot_sq / ticks
        self._solve_time = solve_time / ticks
        self._ticks_not_ok = not_ok
        self._force_max = force_max
        # a sum is finite exactly when every term is (short of overflow, which MuJoCo's 1e10 limits rule out)
        return not (math.isfinite(d.qpos.sum()) and math.isfinite(d.qvel.sum())) or (
            int(d.warning.number.sum()) > self._warnings0
        )

    def _reward_terms(self, info: dict) -> tuple[float, dict]:
        """The shared reward (:func:`vkc_gym.envs.reward.reward_terms`): ``(reward, reward_info)``."""
        return reward_terms(info, self.reward_weights, self.reward_scales)

    def _build_obs(self, info: dict, phase, extra=None) -> np.ndarray:
        """The shared observation (:class:`ObservationLayout`) with the task's phase features and extra slices."""
        return self.observation.build(info, self.scene.data.qpos[self._arm_qpos_sel], self._log_action, phase, extra)

    def _terminated(self, info: dict) -> tuple[bool, str]:
        lim = self.limits
        if info["unstable"]:
            return True, "unstable"
        if info["grasp_drift_m"] > lim.grasp_drift_m:
            return True, "grasp_broken"
        if info["table_tilt_rad"] > lim.table_tilt_rad:
            return True, "table_tipped"
        if self.uses_person and max(info["interaction_force"], info["interaction_force_max"]) > lim.interaction_force_n:
            return True, "force_limit"
        return False, ""

    def _finish_step(self, info: dict, reward_info: dict) -> tuple[bool, dict]:
        """Add the reward terms and the termination to ``info``; render in human mode. Returns ``terminated``."""
        info.update(reward_info)
        terminated, reason = self._terminated(info)
        info["termination_reason"] = reason
        if self.render_mode == "human":
            self.render()
        return terminated, info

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

    def _get_info(self, tracking: dict | None, unstable: bool = False) -> dict:
        """The metrics every task reports, then the task's own (``tracking``: :meth:`_task_info`, None when the
        simulation blew up)."""
        sc = self.scene
        d = sc.data
        if tracking is None:  # the simulation blew up: report what can be reported, finite
            tracking = {"translation_error": np.inf, "orientation_error": np.inf, "tracking_error_vec": np.zeros(6)}
        # the hands' relative pose (translation, quaternion error) against the one at reset, in Python floats
        a, b = sc.tool_sites
        p1, p2 = d.site_xpos[a].tolist(), d.site_xpos[b].tolist()
        R1 = d.site_xmat[a].tolist()
        t0, t1, t2 = self._p_e1e2_0
        r0, r1, r2 = relative_position_9((R1[0:3], R1[3:6], R1[6:9]), p1, p2)
        rt0, rt1, rt2 = r0 - t0, r1 - t1, r2 - t2  # R_w1ᵀ (p_w2 − p_w1) − p_e1e2_0, in e1
        ro0, ro1, ro2 = quat_error_vector(self._Q_e1e2_0, _quat_between(R1, d.site_xmat[b].tolist()))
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
            "relative_translation_error": _hypot3(rt0, rt1, rt2),
            "relative_orientation_error": _hypot3(ro0, ro1, ro2),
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
            "table_tilt_rad": math.acos(min(max(tilt_cos, -1.0), 1.0)) if tilt_cos == tilt_cos else math.nan,
            "grasp_drift_m": sc.grasp_drift_max(),
            "base_pose": np.array([x, y, yaw]),
            "base_velocity": base_velocity,
            # v's position is the tools' midpoint (v_pose()[0], without the rotation)
            "p_wv": np.array([0.5 * (p1[0] + p2[0]), 0.5 * (p1[1] + p2[1]), 0.5 * (p1[2] + p2[2])]),
            "relative_translation_error_vec": np.array((rt0, rt1, rt2)),
            "relative_orientation_error_vec": np.array((ro0, ro1, ro2)),
            "tracking_error_vec": np.asarray(tracking["tracking_error_vec"], dtype=float),
            "weight_multipliers": self.residual.multipliers(self._log_action),
            "action_clipped": self._action_clipped,
            "analytic": self._episode_analytic,
            "commanded_speed_sq": self._qdot_cmd_sq,
            "unstable": unstable,
        }
        if self.timing_in_info:
            info["solve_time_s"] = self._solve_time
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

    # ------------------------------------------------------------------------------------------- render
    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array', 'depth_array' or 'human'"
            )
            return None
        if self.render_mode == "human" and not display_available():
            # GLFW would abort the whole process without a display: say so once and draw nothing
            warn_no_display_once(self)
            return None
        return self.mujoco_renderer.render(self.render_mode)

    def close(self):
        if self.mujoco_renderer is not None:
            self.mujoco_renderer.close()
