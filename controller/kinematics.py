"""Robot kinematics from the MJCF that MuJoCo simulates: one Pinocchio pass per control tick.

Velocity convention used everywhere in :mod:`controller`: a twist ``V = [v; ω]`` stacks the linear
velocity of the frame *origin* and the angular velocity, both expressed in a named frame (Pinocchio's
``LOCAL_WORLD_ALIGNED`` when that frame is the world). Two points of one rigid body therefore have
different linear velocities: ``v_b = v_a + ω × (p_b − p_a)``.

Frames: ``w`` world, ``b`` base, ``t`` torso, ``e1`` left tool frame, ``e2`` right tool frame. Which frames of the
model these are, which joints form the base and the two arms, and how the base drives, the robot's MJCF says in
its ``<custom>`` element (:class:`RobotDescription`); nothing about a particular robot is written here.

Joint order of a configuration ``q`` (``3 + 2 n``,): base x [m], base y [m], base yaw [rad], the ``n`` left-arm
joints, the ``n`` right-arm joints (:attr:`RobotKinematics.joint_names`; 17 for the PR2).
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from controller.errors import InputError, JointMismatchError, ModelError

#: Drives of a planar base whose three joints are world x and y slides followed by a yaw about z: ``holonomic``
#: moves in any direction; ``differential`` only along its own x axis and about z (no sideways velocity).
BASE_TYPES = ("holonomic", "differential")

#: The :class:`RobotDescription` fields (``<numeric name="vkc_...">`` entries) a differential base requires.
WHEEL_ENTRIES = ("base_wheel_radius", "base_wheel_separation", "base_wheel_velocity_limit")
#: Largest angle between the two tool frames at home [deg]. ``v``'s frame is their half-way rotation, which is
#: undefined at a half turn (its axis flips sign under any perturbation, and ``v``'s frame by 180° with it): a model
#: whose home tool frames are closer than 30° to a half turn is refused (TIAGo++'s mirrored URDF grasp frames were
#: 179.998° apart and sent a straight table carry to the force limit in 1.7 s).
MAX_HOME_TOOL_FRAME_ANGLE_DEG = 150.0


@dataclass(frozen=True)
class RobotDescription:
    """What the controller needs to know about a robot, read from ``<text>``/``<numeric>`` entries of the MJCF's
    ``<custom>`` element (MuJoCo keeps them as model metadata, Pinocchio ignores them):

    =================================  ===============================================================================
    ``vkc_base_joints``                the three base joints: world x slide, world y slide, yaw hinge about z
    ``vkc_base_type``                  one of :data:`BASE_TYPES`
    ``vkc_base_frame``                 the base frame (a body or site; the world frame at zero base joints)
    ``vkc_torso_frame``                the torso frame, fixed on the base, where both arms start
    ``vkc_left_arm_joints``            the left arm's joints, shoulder to wrist (space-separated names)
    ``vkc_right_arm_joints``           the right arm's joints, as many as the left arm's
    ``vkc_left_tool_frame``            the left tool frame (``e1``), the right one ``vkc_right_tool_frame`` (``e2``)
    ``vkc_home_arm_configuration``     (numeric) the nominal arm posture [rad], left arm then right arm
    ``vkc_locked_joints``              (optional) other joints of the model (torso lift, head, grippers ...), which the
                                       controller holds fixed, at ``vkc_locked_positions`` (numeric, optional, one
                                       value per locked joint [m or rad]; default 0 each)
    ``vkc_base_wheel_radius``          (numeric; required for a ``differential`` base, ignored otherwise) the drive
                                       wheels' radius ``r`` [m]
    ``vkc_base_wheel_separation``      (numeric, likewise) the distance ``b`` between the two drive wheels [m]
    ``vkc_base_wheel_velocity_limit``  (numeric, likewise) each drive wheel's speed limit ``ω_max`` [rad/s]: the
                                       base command obeys ``|v ± ψ̇ b/2| ≤ r ω_max``
    =================================  ===============================================================================

    The model's joints must be exactly these (one 1-DoF joint per body); a joint the description does not name is
    an error. Velocity limits come from the ``ctrlrange`` of each joint's velocity actuator, position limits from the
    joints' ``range``.
    """

    base_joint_names: tuple[str, ...]
    base_type: str
    base_frame: str
    torso_frame: str
    left_arm_joint_names: tuple[str, ...]
    right_arm_joint_names: tuple[str, ...]
    left_tool_frame: str
    right_tool_frame: str
    home_arm_configuration: tuple[float, ...]
    locked_joint_names: tuple[str, ...] = ()
    locked_positions: tuple[float, ...] = ()
    base_wheel_radius: float | None = None  # [m], differential base only
    base_wheel_separation: float | None = None  # [m], differential base only
    base_wheel_velocity_limit: float | None = None  # [rad/s], differential base only

    @classmethod
    def from_mjcf(cls, root: ET.Element, path: Path) -> RobotDescription:
        """Read the description from a parsed MJCF; :class:`ModelError` names a missing or bad entry."""
        texts, numerics = {}, {}
        for custom in root.iter("custom"):
            texts.update({e.get("name"): e.get("data", "") for e in custom.iter("text")})
            numerics.update({e.get("name"): e.get("data", "") for e in custom.iter("numeric")})

        def text(name: str) -> str:
            value = texts.get(f"vkc_{name}")
            if value is None or not value.split():
                raise ModelError(
                    f'{path}: the robot description entry <text name="vkc_{name}"> is missing from <custom> '
                    "(see controller.kinematics.RobotDescription)"
                )
            return value

        def names(name: str) -> tuple[str, ...]:
            return tuple(text(name).split())

        def single(name: str) -> str:
            value = names(name)
            if len(value) != 1:
                raise ModelError(f"{path}: vkc_{name} must be one name, got {text(name)!r}")
            return value[0]

        home = numerics.get("vkc_home_arm_configuration")
        if home is None:
            raise ModelError(
                f'{path}: the robot description entry <numeric name="vkc_home_arm_configuration"> is missing '
                "from <custom> (see controller.kinematics.RobotDescription)"
            )
        try:
            home_values = tuple(float(x) for x in home.split())
        except ValueError as exc:
            raise ModelError(f"{path}: vkc_home_arm_configuration is not a list of numbers: {home!r}") from exc
        locked = tuple(texts.get("vkc_locked_joints", "").split())
        positions = numerics.get("vkc_locked_positions")
        try:
            locked_positions = (0.0,) * len(locked) if positions is None else tuple(float(x) for x in positions.split())
        except ValueError as exc:
            raise ModelError(f"{path}: vkc_locked_positions is not a list of numbers: {positions!r}") from exc
        wheels = {}
        if texts.get("vkc_base_type", "").strip() == "differential":
            for key in WHEEL_ENTRIES:
                value = numerics.get(f"vkc_{key}")
                if value is None:
                    raise ModelError(
                        f'{path}: the robot description entry <numeric name="vkc_{key}"> is missing from <custom>; '
                        "a differential base needs it (see controller.kinematics.RobotDescription)"
                    )
                try:
                    (wheels[key],) = (float(x) for x in value.split())
                except ValueError as exc:
                    raise ModelError(f"{path}: vkc_{key} must be one number, got {value!r}") from exc
        desc = cls(
            **wheels,
            locked_joint_names=locked,
            locked_positions=locked_positions,
            base_joint_names=names("base_joints"),
            base_type=single("base_type"),
            base_frame=single("base_frame"),
            torso_frame=single("torso_frame"),
            left_arm_joint_names=names("left_arm_joints"),
            right_arm_joint_names=names("right_arm_joints"),
            left_tool_frame=single("left_tool_frame"),
            right_tool_frame=single("right_tool_frame"),
            home_arm_configuration=home_values,
        )
        desc._check(path)
        return desc

    def _check(self, path: Path) -> None:
        if len(self.base_joint_names) != 3:
            raise ModelError(
                f"{path}: vkc_base_joints must name three joints (x slide, y slide, yaw), got {self.base_joint_names}"
            )
        if self.base_type not in BASE_TYPES:
            raise ModelError(f"{path}: vkc_base_type {self.base_type!r} is not one of {', '.join(BASE_TYPES)}")
        if self.base_type == "differential":
            for key in WHEEL_ENTRIES:
                value = getattr(self, key)
                if value is None or not (math.isfinite(value) and value > 0.0):
                    raise ModelError(
                        f"{path}: vkc_{key} must be a positive finite number for a differential base, got {value!r}"
                    )
        n1, n2 = len(self.left_arm_joint_names), len(self.right_arm_joint_names)
        if n1 != n2:
            raise ModelError(f"{path}: the left arm has {n1} joints and the right arm {n2}; both must be equal")
        if len(self.home_arm_configuration) != n1 + n2:
            raise ModelError(
                f"{path}: vkc_home_arm_configuration has {len(self.home_arm_configuration)} values for "
                f"{n1 + n2} arm joints"
            )
        if len(self.locked_positions) != len(self.locked_joint_names):
            raise ModelError(
                f"{path}: vkc_locked_positions has {len(self.locked_positions)} values for "
                f"{len(self.locked_joint_names)} locked joints"
            )
        seen = set()
        for n in self.joint_names + self.locked_joint_names:
            if n in seen:
                raise ModelError(f"{path}: joint {n!r} appears twice in the robot description")
            seen.add(n)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """All joints in controller order: base, left arm, right arm."""
        return self.base_joint_names + self.left_arm_joint_names + self.right_arm_joint_names

    @property
    def n_arm(self) -> int:
        """Joints per arm."""
        return len(self.left_arm_joint_names)


def default_model_path() -> Path:
    """The default robot: the PR2 MJCF shipped in ``vkc_gym/assets`` (found without importing ``vkc_gym``)."""
    return Path(__file__).resolve().parent.parent / "vkc_gym" / "assets" / "pr2.xml"


def _parse_mjcf(path: Path) -> ET.Element:
    if not path.is_file():
        raise ModelError(f"robot model file not found: {path}")
    try:
        return ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f"robot model file {path} is not readable MJCF: {exc}") from exc


def _lock_joints(model: pin.Model, path: Path, description: RobotDescription) -> pin.Model:
    """The model with the description's locked joints fixed at their locked positions (Pinocchio's reduced model)."""
    q_ref = pin.neutral(model)
    ids = []
    for name, value in zip(description.locked_joint_names, description.locked_positions, strict=True):
        if not model.existJointName(name):
            raise JointMismatchError(f"{path}: locked joint {name!r} is missing from the robot model")
        jm = model.joints[model.getJointId(name)]
        if jm.nq != 1:
            raise ModelError(f"{path}: locked joint {name!r} is not a 1-DoF joint (nq={jm.nq})")
        q_ref[jm.idx_q] = value
        ids.append(model.getJointId(name))
    return pin.buildReducedModel(model, ids, q_ref)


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
    """Pinocchio model of the robot MJCF, with joints in controller order, limits and frames from the file.

    What the MJCF's :class:`RobotDescription` says is exposed as properties: ``joint_names``, ``nq``
    (``3 + 2 n_arm``), the index slices ``base_slice``, ``left_arm``, ``right_arm``, ``arms`` into a configuration,
    the frame names and ``base_type``.
    """

    def __init__(
        self, model: pin.Model, path: Path, velocity_limit: np.ndarray, description: RobotDescription | None = None
    ):
        self.model = model
        self.data = model.createData()
        self.path = Path(path)
        if description is None:
            description = RobotDescription.from_mjcf(_parse_mjcf(self.path), self.path)
        self.description = description
        joint_names = description.joint_names
        names = [model.names[i] for i in range(1, model.njoints)]
        for n in joint_names:
            if n not in names:
                raise JointMismatchError(f"{path}: joint {n!r} is missing from the robot model")
        extra = [n for n in names if n not in joint_names]
        if extra:
            raise JointMismatchError(f"{path}: joint {extra[0]!r} is not one of the controller's joints")
        self.joint_names = joint_names
        n = description.n_arm
        self.n_arm = n
        self.nq = 3 + 2 * n
        self.base_slice = slice(0, 3)
        self.left_arm = slice(3, 3 + n)
        self.right_arm = slice(3 + n, 3 + 2 * n)
        self.arms = slice(3, 3 + 2 * n)
        idx_q, idx_v = [], []
        for n in joint_names:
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
        for frame in (self.base_frame, self.torso_frame, self.left_tool_frame, self.right_tool_frame):
            if not model.existFrame(frame):
                raise ModelError(f"{path}: frame {frame!r} is missing from the robot model")
            fid[frame] = model.getFrameId(frame)
        self._fid = fid
        self.home = self.home_configuration()
        angle = self.home_tool_frame_angle_deg()
        if not angle <= MAX_HOME_TOOL_FRAME_ANGLE_DEG:
            raise ModelError(
                f"{path}: the tool frames {self.left_tool_frame!r} and {self.right_tool_frame!r} are "
                f"{angle:.3f}° apart at home, more than {MAX_HOME_TOOL_FRAME_ANGLE_DEG:g}°: the virtual end effector's "
                "half-way rotation is undefined at a half turn; turn one tool frame (e.g. by π about its x axis) so "
                "both point alike"
            )

    def home_tool_frame_angle_deg(self) -> float:
        """Angle of ``R_te1ᵀ R_te2`` at :attr:`home` [deg] (see :data:`MAX_HOME_TOOL_FRAME_ANGLE_DEG`)."""
        s = self.compute(self.home)
        R = s.T_te1[:3, :3].T @ s.T_te2[:3, :3]
        return math.degrees(math.acos(min(1.0, max(-1.0, 0.5 * (float(np.trace(R)) - 1.0)))))

    @classmethod
    def from_mjcf(cls, path: str | Path | None = None) -> RobotKinematics:
        """Load the MJCF at ``path`` (default: the PR2 in ``vkc_gym/assets``) with Pinocchio."""
        path = Path(path) if path is not None else default_model_path()
        root = _parse_mjcf(path)
        description = RobotDescription.from_mjcf(root, path)
        try:
            model = pin.buildModelFromMJCF(str(path))
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError
            raise ModelError(f"robot model file {path} could not be loaded by Pinocchio: {exc}") from exc
        if description.locked_joint_names:
            model = _lock_joints(model, path, description)
        return cls(model, path, _velocity_limits(root, path, description.joint_names), description)

    # ------------------------------------------------------------------ the description
    @property
    def base_type(self) -> str:
        """The base's drive, one of :data:`BASE_TYPES`."""
        return self.description.base_type

    @property
    def base_joint_names(self) -> tuple[str, ...]:
        return self.description.base_joint_names

    @property
    def left_arm_joint_names(self) -> tuple[str, ...]:
        return self.description.left_arm_joint_names

    @property
    def right_arm_joint_names(self) -> tuple[str, ...]:
        return self.description.right_arm_joint_names

    @property
    def base_frame(self) -> str:
        return self.description.base_frame

    @property
    def torso_frame(self) -> str:
        return self.description.torso_frame

    @property
    def left_tool_frame(self) -> str:
        return self.description.left_tool_frame

    @property
    def right_tool_frame(self) -> str:
        return self.description.right_tool_frame

    @property
    def home_arm_configuration(self) -> np.ndarray:
        """The nominal arm posture [rad] (left arm, right arm) from the MJCF (a fresh array)."""
        return np.array(self.description.home_arm_configuration)

    # ------------------------------------------------------------------ helpers
    def home_configuration(self, base=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Base pose ``base`` = (x [m], y [m], yaw [rad]) with the arms in :attr:`home_arm_configuration`."""
        return np.concatenate([np.asarray(base, dtype=float), self.description.home_arm_configuration])

    def check_configuration(self, q) -> np.ndarray:
        """Return ``q`` as a float (nq,) array, or raise :class:`InputError` naming the bad value."""
        if type(q) is not np.ndarray or q.dtype != np.float64:  # (the per-tick caller passes a float array)
            q = as_float_array("configuration q", q)
        if q.shape != (self.nq,):
            raise InputError(f"configuration must have shape ({self.nq},), got {q.shape}")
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
        fid_1, fid_2 = f[self.left_tool_frame], f[self.right_tool_frame]
        T_wb = data.oMf[f[self.base_frame]].homogeneous
        T_wt = data.oMf[f[self.torso_frame]].homogeneous
        T_we1 = data.oMf[fid_1].homogeneous
        T_we2 = data.oMf[fid_2].homogeneous
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J_we1 = pin.getFrameJacobian(model, data, fid_1, lwa)[:, self.idx_v]
        J_we2 = pin.getFrameJacobian(model, data, fid_2, lwa)[:, self.idx_v]
        T_tw = np.linalg.inv(T_wt)
        R_tw = T_tw[:3, :3]
        # Arm columns of a world Jacobian give the tool velocity relative to the (fixed-on-base) torso.
        J_te1 = _rotate_twist_rows(R_tw, J_we1[:, self.left_arm])
        J_te2 = _rotate_twist_rows(R_tw, J_we2[:, self.right_arm])
        H_te1 = H_te2 = None
        if hessians:
            H_te1 = self._arm_jacobian_derivative(q_pin, fid_1, self.left_arm, R_tw)
            H_te2 = self._arm_jacobian_derivative(q_pin, fid_2, self.right_arm, R_tw)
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


# ---------------------------------------------------------------------------------- the default robot's names
@functools.cache
def _default_description() -> RobotDescription:
    path = default_model_path()
    return RobotDescription.from_mjcf(_parse_mjcf(path), path)


#: Module names kept for code written against the PR2-only core (vkc_gym, evaluation, older scripts): the default
#: robot's (the PR2's) description, read from its MJCF on first access. New code asks a :class:`RobotKinematics`.
_DEFAULT_ROBOT_ALIASES = {
    "JOINT_NAMES": lambda d: d.joint_names,
    "BASE_JOINT_NAMES": lambda d: d.base_joint_names,
    "LEFT_ARM_JOINT_NAMES": lambda d: d.left_arm_joint_names,
    "RIGHT_ARM_JOINT_NAMES": lambda d: d.right_arm_joint_names,
    "BASE_FRAME": lambda d: d.base_frame,
    "TORSO_FRAME": lambda d: d.torso_frame,
    "LEFT_TOOL_FRAME": lambda d: d.left_tool_frame,
    "RIGHT_TOOL_FRAME": lambda d: d.right_tool_frame,
    "NQ": lambda d: 3 + 2 * d.n_arm,
    "BASE": lambda d: slice(0, 3),
    "LEFT_ARM": lambda d: slice(3, 3 + d.n_arm),
    "RIGHT_ARM": lambda d: slice(3 + d.n_arm, 3 + 2 * d.n_arm),
    "ARMS": lambda d: slice(3, 3 + 2 * d.n_arm),
    "HOME_ARM_CONFIGURATION": lambda d: np.array(d.home_arm_configuration),
}


def __getattr__(name: str):
    if name in _DEFAULT_ROBOT_ALIASES:
        return _DEFAULT_ROBOT_ALIASES[name](_default_description())
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
