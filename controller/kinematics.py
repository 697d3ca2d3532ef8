"""Robot kinematics from the MJCF that MuJoCo simulates: one Pinocchio pass per control tick.

Velocity convention used everywhere in :mod:`controller`: a twist ``V = [v; ω]`` stacks the linear
velocity of the frame *origin* and the angular velocity, both expressed in a named frame (Pinocchio's
``LOCAL_WORLD_ALIGNED`` when that frame is the world). Two points of one rigid body therefore have
different linear velocities: ``v_b = v_a + ω × (p_b − p_a)``.

Frames: ``w`` world, ``b`` base (``base_footprint``), ``t`` torso (``torso_lift_link``), ``e1`` left
tool frame (``l_gripper_tool_frame``), ``e2`` right tool frame (``r_gripper_tool_frame``).

Joint order of a configuration ``q`` (17,): base x [m], base y [m], base yaw [rad], the seven left-arm
joints, the seven right-arm joints (:data:`JOINT_NAMES`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from controller.errors import InputError, JointMismatchError, ModelError

ARM_JOINT_SUFFIXES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upper_arm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
)
BASE_JOINT_NAMES = ("base_x_joint", "base_y_joint", "base_yaw_joint")
LEFT_ARM_JOINT_NAMES = tuple(f"l_{s}" for s in ARM_JOINT_SUFFIXES)
RIGHT_ARM_JOINT_NAMES = tuple(f"r_{s}" for s in ARM_JOINT_SUFFIXES)
JOINT_NAMES = BASE_JOINT_NAMES + LEFT_ARM_JOINT_NAMES + RIGHT_ARM_JOINT_NAMES

BASE_FRAME = "base_footprint"
TORSO_FRAME = "torso_lift_link"
LEFT_TOOL_FRAME = "l_gripper_tool_frame"
RIGHT_TOOL_FRAME = "r_gripper_tool_frame"

NQ = len(JOINT_NAMES)  # 17
BASE = slice(0, 3)
LEFT_ARM = slice(3, 10)
RIGHT_ARM = slice(10, 17)
ARMS = slice(3, 17)

#: Nominal table-carrying posture of the arms [rad], left arm then right arm (a task choice, not a robot
#: fact): tool frames 0.60 m ahead of, 0.25 m below and ±0.20 m beside the torso lift link, grippers level
#: and pointing forward, joints away from their limits. Found once by an offline IK that also maximised
#: Yoshikawa's measure (sqrt det JJᵀ = 0.082 per arm); the right arm is the left arm mirrored in the x-z plane.
HOME_ARM_CONFIGURATION = np.array(
    [0.699, 0.343, 2.132, -1.874, -2.503, -1.392, 1.159, -0.699, 0.343, -2.132, -1.874, 2.503, -1.392, -1.159]
)


def default_model_path() -> Path:
    """The PR2 MJCF shipped in ``vkc_gym/assets`` (found without importing ``vkc_gym``)."""
    return Path(__file__).resolve().parent.parent / "vkc_gym" / "assets" / "pr2.xml"


def _parse_mjcf(path: Path) -> ET.Element:
    if not path.is_file():
        raise ModelError(f"robot model file not found: {path}")
    try:
        return ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f"robot model file {path} is not readable MJCF: {exc}") from exc


def _velocity_limits(root: ET.Element, path: Path, names: tuple[str, ...]) -> np.ndarray:
    """Velocity limits [m/s or rad/s] from the ``ctrlrange`` of each joint's velocity actuator."""
    limits: dict[str, float] = {}
    for act in root.iter("velocity"):
        joint, ctrlrange = act.get("joint"), act.get("ctrlrange")
        if joint is None or ctrlrange is None:
            continue
        lo, hi = (float(x) for x in ctrlrange.split())
        limits[joint] = min(-lo, hi)
    missing = [n for n in names if n not in limits]
    if missing:
        raise JointMismatchError(
            f"{path}: joint {missing[0]!r} has no velocity actuator with a ctrlrange (its velocity limit)"
        )
    return np.array([limits[n] for n in names])


@dataclass(frozen=True)
class KinematicsState:
    """Everything the controllers need from one configuration, computed in one Pinocchio pass.

    Attributes (``J`` are 6×n, rows ``[v; ω]``, linear velocity of the frame origin):
        q: the configuration (17,).
        T_wb, T_wt, T_we1, T_we2: poses in the world of base, torso and both tool frames (4×4).
        T_te1, T_te2: tool frames relative to the torso (4×4).
        J_we1, J_we2: world-frame Jacobians of the tool frames, 6×17 (base columns included).
        J_te1, J_te2: arm Jacobians relative to the torso, expressed in the torso, 6×7 (the paper's J_1, J_2).
        H_te1, H_te2: their derivatives ∂J_tei/∂q_j, 6×7×7 (axis 2 is j), from Pinocchio's kinematic Hessian.
    """

    q: np.ndarray
    T_wb: np.ndarray
    T_wt: np.ndarray
    T_we1: np.ndarray
    T_we2: np.ndarray
    T_te1: np.ndarray
    T_te2: np.ndarray
    J_we1: np.ndarray
    J_we2: np.ndarray
    J_te1: np.ndarray
    J_te2: np.ndarray
    H_te1: np.ndarray | None = None
    H_te2: np.ndarray | None = None


def as_float_array(name: str, value) -> np.ndarray:
    """``value`` as a float array; strings, bools, objects or ragged input raise :class:`InputError` naming it."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be an array of real numbers, got {_short(value)}") from exc
    if a.dtype.kind not in "iuf":
        raise InputError(f"{name} must be real numbers, got {_short(value)} (dtype {a.dtype})")
    return a.astype(float, copy=False)


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 120 else text[:117] + "..."


class RobotKinematics:
    """Pinocchio model of the robot MJCF, with joints in controller order and limits from the file."""

    def __init__(self, model: pin.Model, path: Path, velocity_limit: np.ndarray):
        self.model = model
        self.data = model.createData()
        self.path = Path(path)
        names = [model.names[i] for i in range(1, model.njoints)]
        for n in JOINT_NAMES:
            if n not in names:
                raise JointMismatchError(f"{path}: joint {n!r} is missing from the robot model")
        extra = [n for n in names if n not in JOINT_NAMES]
        if extra:
            raise JointMismatchError(f"{path}: joint {extra[0]!r} is not one of the controller's joints")
        self.joint_names = JOINT_NAMES
        idx_q, idx_v = [], []
        for n in JOINT_NAMES:
            jm = model.joints[model.getJointId(n)]
            if jm.nq != 1 or jm.nv != 1:
                raise ModelError(f"{path}: joint {n!r} is not a 1-DoF joint (nq={jm.nq}); one joint per body")
            idx_q.append(jm.idx_q)
            idx_v.append(jm.idx_v)
        self.idx_q = np.array(idx_q)
        self.idx_v = np.array(idx_v)
        self.q_lower = model.lowerPositionLimit[self.idx_q].copy()
        self.q_upper = model.upperPositionLimit[self.idx_q].copy()
        self.v_max = np.asarray(velocity_limit, dtype=float)
        fid = {}
        for frame in (BASE_FRAME, TORSO_FRAME, LEFT_TOOL_FRAME, RIGHT_TOOL_FRAME):
            if not model.existFrame(frame):
                raise ModelError(f"{path}: frame {frame!r} is missing from the robot model")
            fid[frame] = model.getFrameId(frame)
        self._fid = fid
        self.home = self.home_configuration()

    @classmethod
    def from_mjcf(cls, path: str | Path | None = None) -> RobotKinematics:
        """Load the MJCF at ``path`` (default: the PR2 in ``vkc_gym/assets``) with Pinocchio."""
        path = Path(path) if path is not None else default_model_path()
        root = _parse_mjcf(path)
        try:
            model = pin.buildModelFromMJCF(str(path))
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError
            raise ModelError(f"robot model file {path} could not be loaded by Pinocchio: {exc}") from exc
        return cls(model, path, _velocity_limits(root, path, JOINT_NAMES))

    # ------------------------------------------------------------------ helpers
    def home_configuration(self, base=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Base pose ``base`` = (x [m], y [m], yaw [rad]) with the arms in :data:`HOME_ARM_CONFIGURATION`."""
        return np.concatenate([np.asarray(base, dtype=float), HOME_ARM_CONFIGURATION])

    def check_configuration(self, q) -> np.ndarray:
        """Return ``q`` as a float (17,) array, or raise :class:`InputError` naming the bad value."""
        if type(q) is not np.ndarray or q.dtype != np.float64:  # (the per-tick caller passes a float array)
            q = as_float_array("configuration q", q)
        if q.shape != (NQ,):
            raise InputError(f"configuration must have shape ({NQ},), got {q.shape}")
        if not math.isfinite(q.sum()) and not np.all(np.isfinite(q)):  # one cheap call on the per-tick path
            bad = int(np.flatnonzero(~np.isfinite(q))[0])
            raise InputError(f"configuration has a non-finite value {q[bad]} at {self.joint_names[bad]!r}")
        return q

    def _to_pin(self, q: np.ndarray) -> np.ndarray:
        q_pin = np.zeros(self.model.nq)
        q_pin[self.idx_q] = q
        return q_pin

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.05) -> np.ndarray:
        """A uniformly random in-limit configuration (continuous joints in [−π, π], base within ±2 m)."""
        lo = np.where(np.isfinite(self.q_lower), self.q_lower + margin, -np.pi)
        hi = np.where(np.isfinite(self.q_upper), self.q_upper - margin, np.pi)
        lo[:2], hi[:2] = -2.0, 2.0
        return rng.uniform(lo, hi)

    # ------------------------------------------------------------------ the per-tick pass
    def compute(self, q, hessians: bool = False) -> KinematicsState:
        """Forward kinematics and Jacobians of base, torso and both tool frames at ``q``.

        With ``hessians=True`` also the torso-relative arm Jacobian derivatives ``H_tei[:, :, j] = ∂J_tei/∂q_j``
        (needed by the manipulability gradient (14)).
        """
        q = self.check_configuration(q)
        model, data = self.model, self.data
        q_pin = self._to_pin(q)
        pin.computeJointJacobians(model, data, q_pin)  # also runs forward kinematics
        pin.updateFramePlacements(model, data)
        f = self._fid
        T_wb = data.oMf[f[BASE_FRAME]].homogeneous
        T_wt = data.oMf[f[TORSO_FRAME]].homogeneous
        T_we1 = data.oMf[f[LEFT_TOOL_FRAME]].homogeneous
        T_we2 = data.oMf[f[RIGHT_TOOL_FRAME]].homogeneous
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J_we1 = pin.getFrameJacobian(model, data, f[LEFT_TOOL_FRAME], lwa)[:, self.idx_v]
        J_we2 = pin.getFrameJacobian(model, data, f[RIGHT_TOOL_FRAME], lwa)[:, self.idx_v]
        T_tw = np.linalg.inv(T_wt)
        R_tw = T_tw[:3, :3]
        # Arm columns of a world Jacobian give the tool velocity relative to the (fixed-on-base) torso.
        J_te1 = _rotate_twist_rows(R_tw, J_we1[:, LEFT_ARM])
        J_te2 = _rotate_twist_rows(R_tw, J_we2[:, RIGHT_ARM])
        H_te1 = H_te2 = None
        if hessians:
            H_te1 = self._arm_jacobian_derivative(q_pin, f[LEFT_TOOL_FRAME], LEFT_ARM, R_tw)
            H_te2 = self._arm_jacobian_derivative(q_pin, f[RIGHT_TOOL_FRAME], RIGHT_ARM, R_tw)
        return KinematicsState(
            q=q,
            T_wb=T_wb,
            T_wt=T_wt,
            T_we1=T_we1,
            T_we2=T_we2,
            T_te1=T_tw @ T_we1,
            T_te2=T_tw @ T_we2,
            J_we1=J_we1,
            J_we2=J_we2,
            J_te1=J_te1,
            J_te2=J_te2,
            H_te1=H_te1,
            H_te2=H_te2,
        )

    def _arm_jacobian_derivative(self, q_pin, frame_id, arm: slice, R_tw) -> np.ndarray:
        """∂J_te/∂q_j (6×7×7) for one arm, in the velocity convention of :class:`KinematicsState`.

        Pinocchio's kinematic Hessian ``getJointKinematicHessian`` is the derivative of the *spatial* (WORLD)
        joint Jacobian. With ``J^W = [v_O; ω]`` (velocity of the body point at the world origin) the
        tool-origin Jacobian is ``J^LWA = [v_O − p × ω; ω]``, so
        ``∂J^LWA_k/∂q_j = ∂J^W_k/∂q_j − [ p × ∂ω_k/∂q_j + ∂p/∂q_j × ω_k ; 0 ]`` with ``∂p/∂q_j`` the linear part
        of column j of ``J^LWA``. The torso is fixed on the base, so the arm columns are torso-relative; the
        result is rotated into the torso frame (``R_tw``, constant with respect to arm joints).
        """
        model, data = self.model, self.data
        frame = model.frames[frame_id]
        joint_id = frame.parentJoint
        pin.computeJointKinematicHessians(model, data, q_pin)
        nv = model.nv
        # pin 4's binding hands the Eigen tensor's column-major buffer over as a C-ordered array: re-read it
        # in Fortran order, giving H_w[:, k, j] = ∂J^W_k/∂q_j (checked against finite differences in tests).
        H_raw = np.asarray(pin.getJointKinematicHessian(model, data, joint_id, pin.ReferenceFrame.WORLD))
        H_w = H_raw.ravel(order="C").reshape((6, nv, nv), order="F")
        cols = self.idx_v[arm]
        H_w = H_w[:, cols, :][:, :, cols]
        J_lwa = pin.getFrameJacobian(model, data, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, cols]
        p = data.oMf[frame_id].translation
        omega = J_lwa[3:]  # 3×7, ω_k
        dp = J_lwa[:3]  # 3×7, ∂p/∂q_j
        H = H_w.copy()
        dw = H_w[3:]  # 3×7×7: ∂ω_k/∂q_j
        H[:3] -= np.cross(p, dw, axisa=0, axisb=0, axisc=0) + np.cross(
            dp[:, None, :], omega[:, :, None], axisa=0, axisb=0, axisc=0
        )
        out = np.empty_like(H)
        out[:3] = np.einsum("ab,bkj->akj", R_tw, H[:3])
        out[3:] = np.einsum("ab,bkj->akj", R_tw, H[3:])
        return out


def _rotate_twist_rows(R: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Re-express the rows of a 6×n twist Jacobian ``[v; ω]`` in another frame: ``[R v; R ω]``."""
    return np.vstack((R @ J[:3], R @ J[3:]))
