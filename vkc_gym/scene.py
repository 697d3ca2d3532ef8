"""The table-carrying scene in MuJoCo: loading, the robot's joint map, reset to a grasp, sensing, rendering.

The robot part of the scene is ``assets/pr2.xml``, the same file :class:`controller.RobotKinematics` loads
with Pinocchio; joints are matched by name, so both sides agree on what ``q`` means.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from controller.errors import JointMismatchError, ModelError
from controller.kinematics import JOINT_NAMES, RobotKinematics

ASSETS = Path(__file__).resolve().parent / "assets"
ROBOT_XML = ASSETS / "pr2.xml"
TABLE_CARRY_XML = ASSETS / "table_carry.xml"

GRASP_WELDS = ("grasp_left", "grasp_right")
PERSON_WELD = "person_grip"
TOOL_SITES = ("l_gripper_tool_frame", "r_gripper_tool_frame")
HANDLE_SITES = ("table_handle_left", "table_handle_right")
FT_SENSORS = (("l_wrist_force", "l_wrist_torque"), ("r_wrist_force", "r_wrist_torque"))
FT_SITES = ("l_wrist_ft_site", "r_wrist_ft_site")


def load_model(path: str | Path) -> mujoco.MjModel:
    """Load an MJCF file, raising :class:`ModelError` naming the file when it is missing or malformed."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"MuJoCo model file not found: {path}")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise ModelError(f"MuJoCo could not load {path}: {exc}") from exc


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
        raise ModelError(f"the MuJoCo model has no {kind.name[6:].lower()} named {name!r}")
    return i


@dataclass(frozen=True)
class JointMap:
    """Where each controller joint (:data:`controller.kinematics.JOINT_NAMES` order) lives in MuJoCo."""

    qpos: np.ndarray  # (17,) indices into data.qpos
    qvel: np.ndarray  # (17,) indices into data.qvel
    actuator: np.ndarray  # (17,) indices into data.ctrl

    @classmethod
    def build(cls, model: mujoco.MjModel, names=JOINT_NAMES) -> JointMap:
        mj_joints = {model.joint(i).name for i in range(model.njnt) if model.jnt_type[i] != mujoco.mjtJoint.mjJNT_FREE}
        for n in names:
            if n not in mj_joints:
                raise JointMismatchError(f"joint {n!r} of the controller model is missing from the MuJoCo model")
        for n in sorted(mj_joints - set(names)):
            raise JointMismatchError(f"joint {n!r} of the MuJoCo model is missing from the controller model")
        jid = [_id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        act_of_joint = {int(model.actuator_trnid[a, 0]): a for a in range(model.nu)}
        missing = [names[k] for k, j in enumerate(jid) if j not in act_of_joint]
        if missing:
            raise JointMismatchError(f"joint {missing[0]!r} has no actuator in the MuJoCo model")
        return cls(
            qpos=np.array([model.jnt_qposadr[j] for j in jid]),
            qvel=np.array([model.jnt_dofadr[j] for j in jid]),
            actuator=np.array([act_of_joint[j] for j in jid]),
        )


class TableCarryScene:
    """MuJoCo model and data of the PR2 holding the table, with helpers the environments share."""

    def __init__(
        self,
        path: str | Path = TABLE_CARRY_XML,
        kinematics: RobotKinematics | None = None,
        *,
        tool_sites: tuple[str, str] = TOOL_SITES,
        ft_sites: tuple[str, str] = FT_SITES,
        ft_sensors: tuple[tuple[str, str], tuple[str, str]] = FT_SENSORS,
    ):
        """``tool_sites``, ``ft_sites``, ``ft_sensors``: the robot's left and right tool frames, wrist F/T sites and
        (force, torque) sensors (default the PR2's; another robot's from its :class:`vkc_gym.robots.RobotSpec`)."""
        self.model = load_model(path)
        self.data = mujoco.MjData(self.model)
        self.kin = kinematics if kinematics is not None else RobotKinematics.from_mjcf(ROBOT_XML)
        self.joints = JointMap.build(self.model, self.kin.joint_names)
        m = self.model
        self.table_body = _id(m, mujoco.mjtObj.mjOBJ_BODY, "table")
        self.table_joint = _id(m, mujoco.mjtObj.mjOBJ_JOINT, "table_joint")
        self.person_body = _id(m, mujoco.mjtObj.mjOBJ_BODY, "person_hands")
        self.person_mocap = int(m.body_mocapid[self.person_body])
        self.grasp_eq = [_id(m, mujoco.mjtObj.mjOBJ_EQUALITY, n) for n in GRASP_WELDS]
        self.person_eq = _id(m, mujoco.mjtObj.mjOBJ_EQUALITY, PERSON_WELD)
        self.tool_sites = [_id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in tool_sites]
        self.handle_sites = [_id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in HANDLE_SITES]
        self.person_site = _id(m, mujoco.mjtObj.mjOBJ_SITE, "table_handle_person")
        #: whether :meth:`reset` activates the person's weld (TableCarry's arm model replaces it: False)
        self.person_weld = True
        #: called at the end of :meth:`reset`, the scene placed (TableCarry attaches the person's arm there)
        self.after_reset = None
        self.ft_sites = [_id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in ft_sites]
        self.ft_adr = [
            (m.sensor_adr[_id(m, mujoco.mjtObj.mjOBJ_SENSOR, f)], m.sensor_adr[_id(m, mujoco.mjtObj.mjOBJ_SENSOR, t)])
            for f, t in ft_sensors
        ]
        self._table_qpos = m.jnt_qposadr[self.table_joint]
        self._table_qvel = m.jnt_dofadr[self.table_joint]

    # ------------------------------------------------------------------ state access
    @property
    def q(self) -> np.ndarray:
        """Robot configuration in controller order (17,)."""
        return self.data.qpos[self.joints.qpos].copy()

    @property
    def qdot(self) -> np.ndarray:
        return self.data.qvel[self.joints.qvel].copy()

    def set_command(self, qdot_cmd: np.ndarray) -> None:
        """Velocity command for the 17 servos (controller order), clipped to the actuators' ctrlrange."""
        self.data.ctrl[self.joints.actuator] = qdot_cmd

    def table_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation 3×3) of the table frame in the world."""
        return self.data.xpos[self.table_body].copy(), self.data.xmat[self.table_body].reshape(3, 3).copy()

    def _grasp_offsets(self) -> np.ndarray:
        """Each handle's position in its tool frame [m] (2×3)."""
        d = self.data
        return np.array(
            [
                d.site_xmat[t].reshape(3, 3).T @ (d.site_xpos[h] - d.site_xpos[t])
                for t, h in zip(self.tool_sites, self.handle_sites)
            ]
        )

    def grasp_drift(self) -> np.ndarray:
        """How far [m] each handle has slipped in its gripper since reset (2,): 0 for a rigid grasp."""
        return np.linalg.norm(self._grasp_offsets() - self._grasp_offsets0, axis=1)

    def grasp_drift_max(self) -> float:
        """``grasp_drift().max()`` in Python floats (read once per agent step); NaN if the state is not finite."""
        d = self.data
        xm, xp = d.site_xmat.tolist(), d.site_xpos.tolist()
        drifts = []
        for t, h, (o0, o1, o2) in zip(self.tool_sites, self.handle_sites, self._grasp_offsets0.tolist()):
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = xm[t]
            (tx, ty, tz), (hx, hy, hz) = xp[t], xp[h]
            dx, dy, dz = hx - tx, hy - ty, hz - tz
            e0 = r00 * dx + r10 * dy + r20 * dz - o0  # R_wtᵀ (p_h − p_t) − offset at reset
            e1 = r01 * dx + r11 * dy + r21 * dz - o1
            e2 = r02 * dx + r12 * dy + r22 * dz - o2
            drifts.append(math.sqrt(e0 * e0 + e1 * e1 + e2 * e2))
        a, b = drifts
        return a if a >= b else (b if b >= a else math.nan)

    def wrist_wrenches(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each wrist sensor's (force [N], torque [N m]) in its site frame, as MuJoCo's force/torque sensors give it."""
        s = self.data.sensordata
        return [(s[f : f + 3].copy(), s[t : t + 3].copy()) for f, t in self.ft_adr]

    # ------------------------------------------------------------------ reset
    def reset(self, q_robot: np.ndarray | None = None) -> None:
        """Put the robot at ``q_robot`` (default: home), the table in its grippers, the person at the far handle.

        The table is placed so the handles' midpoint is at the tool frames' midpoint, level and yawed with the
        base; each weld's relative pose is then set to the pose it finds, so the grasp holds from the first step.
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        q_robot = self.kin.home if q_robot is None else self.kin.check_configuration(q_robot)
        d.qpos[self.joints.qpos] = q_robot
        mujoco.mj_kinematics(m, d)
        tools_mid = 0.5 * (d.site_xpos[self.tool_sites[0]] + d.site_xpos[self.tool_sites[1]])
        handles_mid_local = 0.5 * (m.site_pos[self.handle_sites[0]] + m.site_pos[self.handle_sites[1]])
        yaw = q_robot[2]
        R_wtable = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
        p_table = tools_mid - R_wtable @ handles_mid_local
        quat_table = np.empty(4)
        mujoco.mju_mat2Quat(quat_table, R_wtable.ravel())
        a = self._table_qpos
        d.qpos[a : a + 3] = p_table
        d.qpos[a + 3 : a + 7] = quat_table
        mujoco.mj_kinematics(m, d)
        person_pos = d.site_xpos[self.person_site].copy()
        d.mocap_pos[self.person_mocap] = person_pos
        d.mocap_quat[self.person_mocap] = quat_table
        mujoco.mj_kinematics(m, d)
        for eq, handle in zip(self.grasp_eq, self.handle_sites):
            self._set_weld_from_current(eq, anchor_local=m.site_pos[handle])
        self._set_weld_from_current(self.person_eq, anchor_local=m.site_pos[self.person_site])
        d.eq_active[:] = 1
        d.eq_active[self.person_eq] = int(self.person_weld)
        if self.after_reset is not None:
            self.after_reset()
        mujoco.mj_forward(m, d)
        self._grasp_offsets0 = self._grasp_offsets()

    def _set_weld_from_current(self, eq: int, anchor_local: np.ndarray) -> None:
        """Make a weld hold the current relative pose of its two bodies.

        MuJoCo's weld joins the point ``anchor`` of body2 (``eq_data[0:3]``, body2's frame) with the point
        ``eq_data[3:6]`` of body1 (body1's frame), and the orientations through ``eq_data[6:10] = q1⁻¹ q2``.
        """
        m, d = self.model, self.data
        b1, b2 = m.eq_obj1id[eq], m.eq_obj2id[eq]
        R1 = d.xmat[b1].reshape(3, 3)
        anchor_world = d.xpos[b2] + d.xmat[b2].reshape(3, 3) @ anchor_local
        relpos = R1.T @ (anchor_world - d.xpos[b1])
        q1_inv = np.empty(4)
        mujoco.mju_negQuat(q1_inv, d.xquat[b1])
        relquat = np.empty(4)
        mujoco.mju_mulQuat(relquat, q1_inv, d.xquat[b2])
        m.eq_data[eq, 0:3] = anchor_local
        m.eq_data[eq, 3:6] = relpos
        m.eq_data[eq, 6:10] = relquat

    # ------------------------------------------------------------------ rendering
    def make_renderer(self, width: int = 320, height: int = 240) -> mujoco.Renderer:
        """An offscreen renderer with CPU-friendly settings (no shadows, reflections or multisampling)."""
        renderer = mujoco.Renderer(self.model, height=height, width=width)
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return renderer

    def follow_camera(
        self, distance: float = 4.0, azimuth: float = 120.0, elevation: float = -25.0
    ) -> mujoco.MjvCamera:
        """A free camera looking at the robot-table pair, to be re-aimed every frame (it follows the base)."""
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
        self.aim_camera(cam)
        return cam

    def aim_camera(self, cam: mujoco.MjvCamera) -> None:
        """Look at the middle of the robot base and the table (call each frame to follow them)."""
        base = self.data.qpos[self.joints.qpos[:2]]
        table = self.data.xpos[self.table_body]
        cam.lookat[:] = [0.5 * (base[0] + table[0]), 0.5 * (base[1] + table[1]), 0.6]

    def render(self, renderer: mujoco.Renderer, cam: mujoco.MjvCamera | None = None) -> np.ndarray:
        """One RGB frame (H×W×3 uint8) from ``cam`` (default: the follow camera)."""
        cam = cam if cam is not None else self.follow_camera()
        self.aim_camera(cam)
        renderer.update_scene(self.data, cam)
        return renderer.render()
