"""vkc_gym/assets/tiago_dual.xml against example-robot-data's tiago_dual.urdf, and Pinocchio against MuJoCo on it."""

from __future__ import annotations

import importlib.metadata as md
import importlib.util
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

ROOT = Path(__file__).resolve().parent.parent
MJCF = ROOT / "vkc_gym" / "assets" / "tiago_dual.xml"
SIDES = ("left", "right")
ARM_JOINTS = tuple(f"arm_{s}_{k}_joint" for s in SIDES for k in range(1, 8))
BASE_JOINTS = ("base_x_joint", "base_y_joint", "base_yaw_joint")
#: Every frame of an arm, from the first arm link to the grasp frame, by its URDF name.
ARM_FRAMES = tuple(
    name
    for s in SIDES
    for name in (
        *(f"arm_{s}_{k}_link" for k in range(1, 8)),
        f"arm_{s}_tool_link",
        f"wrist_{s}_ft_link",
        f"hand_{s}_palm_link",
        f"hand_{s}_grasping_frame",
    )
)
GRASP_SITES = ("hand_left_grasping_frame", "hand_right_grasping_frame")
TOOL_SITES = ("hand_left_tool_frame", "hand_right_tool_frame")
FT_SITES = ("wrist_left_ft_site", "wrist_right_ft_site")


def _urdf_path() -> Path:
    dist = md.distribution("example-robot-data")  # a test extra: `make test` installs it
    for f in dist.files or []:
        if str(f).endswith("tiago_description/robots/tiago_dual.urdf"):
            return Path(dist.locate_file(f))
    pytest.fail("example-robot-data is installed but ships no tiago_description/robots/tiago_dual.urdf")


@pytest.fixture(scope="module")
def urdf_xml() -> ET.Element:
    return ET.parse(_urdf_path()).getroot()


@pytest.fixture(scope="module")
def mjcf_xml() -> ET.Element:
    return ET.parse(MJCF).getroot()


@pytest.fixture(scope="module")
def ref() -> pin.Model:
    return pin.buildModelFromUrdf(str(_urdf_path()))


@pytest.fixture(scope="module")
def model() -> pin.Model:
    return pin.buildModelFromMJCF(str(MJCF))


@pytest.fixture(scope="module")
def mj() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MJCF))


def _lift_height(mjcf_xml) -> float:
    return float(mjcf_xml.find("custom/numeric[@name='torso_lift_height']").get("data"))


def _random_configuration(model: pin.Model, rng, base_range: float = 2.0) -> np.ndarray:
    """Uniform within the joint limits (base x, y in ±base_range m, yaw in ±π)."""
    q = np.empty(model.nq)
    for name in BASE_JOINTS[:2]:
        q[model.joints[model.getJointId(name)].idx_q] = rng.uniform(-base_range, base_range)
    q[model.joints[model.getJointId("base_yaw_joint")].idx_q] = rng.uniform(-np.pi, np.pi)
    for name in ARM_JOINTS:
        i = model.joints[model.getJointId(name)].idx_q
        q[i] = rng.uniform(model.lowerPositionLimit[i], model.upperPositionLimit[i])
    return q


def _urdf_configuration(ref: pin.Model, model: pin.Model, q: np.ndarray, lift: float) -> np.ndarray:
    q_ref = pin.neutral(ref)
    q_ref[ref.joints[ref.getJointId("torso_lift_joint")].idx_q] = lift
    for name in ARM_JOINTS:
        q_ref[ref.joints[ref.getJointId(name)].idx_q] = q[model.joints[model.getJointId(name)].idx_q]
    return q_ref


# ------------------------------------------------------------------------------------------- against the URDF
def test_model_has_the_planar_base_and_two_7dof_arms_only(model, mj):
    names = tuple(model.names[i] for i in range(1, model.njoints))
    assert names == BASE_JOINTS + ARM_JOINTS
    assert model.nq == model.nv == 17 and mj.nq == mj.nv == mj.nu == 17
    for name in names:
        assert model.joints[model.getJointId(name)].nq == 1, name  # one 1-DoF joint per MJCF body


def test_arm_links_match_the_urdf_relative_to_the_torso(model, ref, mjcf_xml, rng):
    """Position and orientation of every arm frame relative to torso_lift_link, at random configurations."""
    data, ref_data = model.createData(), ref.createData()
    lift = _lift_height(mjcf_xml)
    torso, torso_ref = model.getFrameId("torso_lift_link"), ref.getFrameId("torso_lift_link")
    for _ in range(25):
        q = _random_configuration(model, rng)
        pin.framesForwardKinematics(model, data, q)
        pin.framesForwardKinematics(ref, ref_data, _urdf_configuration(ref, model, q, lift))
        for name in ARM_FRAMES:
            assert model.existFrame(name) and ref.existFrame(name), name
            T = data.oMf[torso].actInv(data.oMf[model.getFrameId(name)]).homogeneous
            T_ref = ref_data.oMf[torso_ref].actInv(ref_data.oMf[ref.getFrameId(name)]).homogeneous
            np.testing.assert_allclose(T, T_ref, atol=1e-6, err_msg=name)


def _urdf_joint(urdf_xml, name: str) -> ET.Element:
    joint = urdf_xml.find(f"joint[@name='{name}']")
    assert joint is not None, name
    return joint


def test_torso_sits_at_the_documented_lift_height(model, ref, urdf_xml, mjcf_xml):
    lift = _lift_height(mjcf_xml)
    limit = _urdf_joint(urdf_xml, "torso_lift_joint").find("limit")
    assert float(limit.get("lower")) <= lift <= float(limit.get("upper"))
    data, ref_data = model.createData(), ref.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    pin.framesForwardKinematics(ref, ref_data, _urdf_configuration(ref, model, q, lift))
    for frame in ("torso_lift_link", "base_link"):
        T = data.oMf[model.getFrameId("base_footprint")].actInv(data.oMf[model.getFrameId(frame)])
        T_ref = ref_data.oMf[ref.getFrameId("base_footprint")].actInv(ref_data.oMf[ref.getFrameId(frame)])
        np.testing.assert_allclose(T.homogeneous, T_ref.homogeneous, atol=1e-12, err_msg=frame)


def _subtree_inertia(model: pin.Model, data: pin.Data, root_joint: str) -> pin.Inertia:
    """Composite inertia (world frame) of every body at or below ``root_joint`` (fixed links included)."""
    root = model.getJointId(root_joint)
    total = pin.Inertia.Zero()
    for j in range(1, model.njoints):
        k = j
        while k > root:
            k = model.parents[k]
        if k == root:
            total += data.oMi[j].act(model.inertias[j])
    return total


def test_masses_and_inertias_match_the_urdf(model, ref, mjcf_xml, urdf_xml, mj, rng):
    """Whole robot and each arm with its hand: mass, centre of mass and inertia tensor equal the URDF's (whose
    wheels, casters, head and fingers are held at 0), at random arm configurations."""
    lift = _lift_height(mjcf_xml)
    data, ref_data = model.createData(), ref.createData()
    urdf_mass = sum(float(m.get("value")) for m in urdf_xml.iter("mass"))
    planar_dummies = 3 * 0.001  # the base_x / base_y / base_footprint bodies of the planar joints
    assert pin.computeTotalMass(model) == pytest.approx(urdf_mass + planar_dummies, abs=1e-9)
    assert mj.body_mass.sum() == pytest.approx(urdf_mass + planar_dummies, abs=1e-9)
    for _ in range(5):
        q = _random_configuration(model, rng, base_range=0.0)
        q[model.joints[model.getJointId("base_yaw_joint")].idx_q] = 0.0
        pin.forwardKinematics(model, data, q)
        pin.forwardKinematics(ref, ref_data, _urdf_configuration(ref, model, q, lift))
        for s in SIDES:
            ours = _subtree_inertia(model, data, f"arm_{s}_1_joint")
            theirs = _subtree_inertia(ref, ref_data, f"arm_{s}_1_joint")
            np.testing.assert_allclose(ours.mass, theirs.mass, atol=1e-12)
            np.testing.assert_allclose(ours.lever, theirs.lever, atol=1e-9)
            np.testing.assert_allclose(ours.inertia, theirs.inertia, atol=1e-9)
        # the whole robot: the lumped base, torso and hands included (the dummies sit at the origin at q_base = 0)
        ours = sum((data.oMi[j].act(model.inertias[j]) for j in range(model.njoints)), pin.Inertia.Zero())
        ours -= pin.Inertia(planar_dummies, np.zeros(3), 3 * 1e-6 * np.eye(3))
        theirs = sum((ref_data.oMi[j].act(ref.inertias[j]) for j in range(ref.njoints)), pin.Inertia.Zero())
        np.testing.assert_allclose(ours.mass, theirs.mass, atol=1e-9)
        np.testing.assert_allclose(ours.lever, theirs.lever, atol=1e-9)
        np.testing.assert_allclose(ours.inertia, theirs.inertia, atol=1e-9)


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("k", range(1, 8))
def test_arm_link_inertial_is_the_urdf_link(mj, urdf_xml, side, k):
    link = f"arm_{side}_{k}_link"
    inertial = urdf_xml.find(f"link[@name='{link}']/inertial")
    a = {n: float(v) for n, v in inertial.find("inertia").attrib.items()}
    I_urdf = np.array([[a["ixx"], a["ixy"], a["ixz"]], [a["ixy"], a["iyy"], a["iyz"]], [a["ixz"], a["iyz"], a["izz"]]])
    assert inertial.find("origin").get("rpy").split() == ["0.00000"] * 3  # so no rotation of the tensor is needed
    b = mj.body(link)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, b.iquat)
    R = R.reshape(3, 3)
    np.testing.assert_allclose(b.mass[0], float(inertial.find("mass").get("value")), rtol=1e-12)
    np.testing.assert_allclose(b.ipos, [float(x) for x in inertial.find("origin").get("xyz").split()], atol=1e-12)
    np.testing.assert_allclose(R @ np.diag(b.inertia) @ R.T, I_urdf, atol=1e-12)


@pytest.mark.parametrize("name", ARM_JOINTS)
def test_arm_joint_limits_velocity_effort_and_damping_match_the_urdf(model, mj, urdf_xml, name):
    limit = _urdf_joint(urdf_xml, name).find("limit")
    lo, hi = float(limit.get("lower")), float(limit.get("upper"))
    i = model.joints[model.getJointId(name)].idx_q
    np.testing.assert_allclose([model.lowerPositionLimit[i], model.upperPositionLimit[i]], [lo, hi], atol=1e-15)
    np.testing.assert_allclose(mj.joint(name).range, [lo, hi], atol=1e-15)
    act = mj.actuator(name.replace("_joint", "_vel"))
    assert act.trnid[0] == mj.joint(name).id
    vel, eff = float(limit.get("velocity")), float(limit.get("effort"))
    np.testing.assert_allclose(act.ctrlrange, [-vel, vel], atol=1e-15)
    np.testing.assert_allclose(act.forcerange, [-eff, eff], atol=1e-15)
    damping = float(_urdf_joint(urdf_xml, name).find("dynamics").get("damping"))
    assert mj.dof_damping[mj.joint(name).dofadr[0]] == pytest.approx(damping)


def test_differential_drive_data_matches_the_urdf_wheels(mj, mjcf_xml, urdf_xml):
    custom = {n.get("name"): n for n in mjcf_xml.find("custom")}
    assert custom["vkc_base_type"].get("data") == "differential"
    r = float(custom["vkc_base_wheel_radius"].get("data"))
    b = float(custom["vkc_base_wheel_separation"].get("data"))
    w_max = float(custom["vkc_base_wheel_velocity_limit"].get("data"))
    wheel = _urdf_joint(urdf_xml, "wheel_left_joint")
    assert r == float(urdf_xml.find("link[@name='wheel_left_link']/collision/geometry/sphere").get("radius"))
    # the wheel axles are at base_link's origin, which is one wheel radius above the floor (base_footprint)
    assert r == pytest.approx(float(_urdf_joint(urdf_xml, "base_footprint_joint").find("origin").get("xyz").split()[2]))
    y_left = float(wheel.find("origin").get("xyz").split()[1])
    y_right = float(_urdf_joint(urdf_xml, "wheel_right_joint").find("origin").get("xyz").split()[1])
    assert b == pytest.approx(y_left - y_right)
    assert w_max == float(wheel.find("limit").get("velocity"))
    assert w_max == float(_urdf_joint(urdf_xml, "wheel_right_joint").find("limit").get("velocity"))
    # the base servos' ctrlrange is the box around the wheels' diamond |v ± ω b/2| ≤ r ω_max
    np.testing.assert_allclose(mj.actuator("base_x_vel").ctrlrange, [-r * w_max, r * w_max])
    np.testing.assert_allclose(mj.actuator("base_y_vel").ctrlrange, [-r * w_max, r * w_max])
    np.testing.assert_allclose(mj.actuator("base_yaw_vel").ctrlrange, [-2 * r * w_max / b, 2 * r * w_max / b])
    assert r * w_max == pytest.approx(1.0, abs=1e-3)  # PAL's 1 m/s top speed


# ------------------------------------------------------------------------------------------- Pinocchio = MuJoCo
def test_pinocchio_matches_mujoco_poses_and_jacobians(model, mj, rng):
    """Tool, F/T and torso frames and the tool frames' 6×17 world Jacobians ([v; ω] of the frame origin)."""
    data, d = model.createData(), mujoco.MjData(mj)
    qadr = [mj.joint(model.names[j]).qposadr[0] for j in range(1, model.njoints)]
    vadr = [mj.joint(model.names[j]).dofadr[0] for j in range(1, model.njoints)]
    assert [model.joints[j].idx_q for j in range(1, model.njoints)] == list(range(17))
    sites = [mj.site(i).name for i in range(mj.nsite)]
    assert set(GRASP_SITES + TOOL_SITES + FT_SITES) <= set(sites)
    for _ in range(25):
        q = _random_configuration(model, rng)
        d.qpos[qadr] = q
        mujoco.mj_kinematics(mj, d)
        mujoco.mj_comPos(mj, d)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for site in sites:  # every site (Pinocchio 4.1 misplaces a site in a jointless body of a jointless body)
            T = data.oMf[model.getFrameId(site)]
            np.testing.assert_allclose(T.translation, d.site(site).xpos, atol=1e-9, err_msg=site)
            np.testing.assert_allclose(T.rotation, d.site(site).xmat.reshape(3, 3), atol=1e-9, err_msg=site)
        for body in (mj.body(i).name for i in range(1, mj.nbody)):
            T = data.oMf[model.getFrameId(body)]
            np.testing.assert_allclose(T.translation, d.body(body).xpos, atol=1e-9, err_msg=body)
            np.testing.assert_allclose(T.rotation, d.body(body).xmat.reshape(3, 3), atol=1e-9, err_msg=body)
        for site in TOOL_SITES:
            J = pin.getFrameJacobian(model, data, model.getFrameId(site), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            jacp, jacr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
            mujoco.mj_jacSite(mj, d, jacp, jacr, d.site(site).id)
            np.testing.assert_allclose(J, np.vstack((jacp, jacr))[:, vadr], atol=1e-9, err_msg=site)


# ------------------------------------------------------------------------------------------- the simulation model
def _to_home(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """Base at the origin, arms in the model's vkc_home_arm_configuration, at rest."""
    mujoco.mj_resetData(m, d)
    home = m.numeric("vkc_home_arm_configuration").data
    for name, value in zip(ARM_JOINTS, home, strict=True):
        d.qpos[m.joint(name).qposadr[0]] = value


def _collidable() -> mujoco.MjModel:
    """The model with every robot geom colliding with every other, except parent-child bodies and the file's
    <exclude>d pairs (robot geoms have contype = conaffinity = 0 in the file, as in pr2.xml)."""
    m = mujoco.MjModel.from_xml_path(str(MJCF))
    for field in (m.geom_contype, m.geom_conaffinity, m.body_contype, m.body_conaffinity):
        field[:] = 1
    return m


def _contacts(m: mujoco.MjModel, d: mujoco.MjData) -> list[tuple[str, str]]:
    return [(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[: d.ncon]]


def test_home_pose_has_no_contacts_even_with_every_geom_collidable(mj):
    d = mujoco.MjData(mj)
    _to_home(mj, d)
    mujoco.mj_forward(mj, d)
    assert d.ncon == 0
    m = _collidable()
    d = mujoco.MjData(m)
    _to_home(m, d)
    mujoco.mj_forward(m, d)
    assert _contacts(m, d) == []


def test_the_contact_check_sees_an_arm_in_the_body(model, rng):
    """The check above can fail: some random arm configurations put a hand or forearm into the torso or base."""
    m = _collidable()
    d = mujoco.MjData(m)
    hits = 0
    for _ in range(100):
        d.qpos[:] = _random_configuration(model, rng, base_range=0.0)
        mujoco.mj_forward(m, d)
        hits += any({"torso_shoulders", "torso_lift_column", "base_body"} & set(pair) for pair in _contacts(m, d))
    assert 0 < hits < 100


def test_arms_are_gravity_compensated(mj, rng):
    """At rest, gravity's generalized force is cancelled on every joint, and the servos hold the home pose."""
    d = mujoco.MjData(mj)
    model = pin.buildModelFromMJCF(str(MJCF))
    for _ in range(10):
        d.qpos[:] = _random_configuration(model, rng)
        d.qvel[:] = 0
        mujoco.mj_forward(mj, d)
        np.testing.assert_allclose(d.qfrc_gravcomp, d.qfrc_bias, atol=1e-9)
    _to_home(mj, d)
    q0 = d.qpos.copy()
    for _ in range(500):
        mujoco.mj_step(mj, d)
    np.testing.assert_allclose(d.qpos, q0, atol=1e-6)


def test_home_posture_holds_the_grasp_frames_where_documented(model):
    """The nominal posture: grasp frames 0.50 m ahead of, 0.30 m below and ±0.20 m beside the torso, hand z axes
    vertical (the left hand's up, the right hand's down: the hands are mirror-built), mirrored in the x-z plane."""
    data = model.createData()
    q = pin.neutral(model)
    home = mujoco.MjModel.from_xml_path(str(MJCF)).numeric("vkc_home_arm_configuration").data
    assert home.shape == (14,)
    for name, value in zip(ARM_JOINTS, home, strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    T_wt = data.oMf[model.getFrameId("torso_lift_link")]
    T_l, T_r = (T_wt.actInv(data.oMf[model.getFrameId(site)]) for site in GRASP_SITES)
    np.testing.assert_allclose(T_l.translation, [0.50, 0.20, -0.30], atol=1e-4)
    np.testing.assert_allclose(T_r.translation, [0.50, -0.20, -0.30], atol=1e-4)
    np.testing.assert_allclose(T_l.rotation[:, 2], [0, 0, 1], atol=1e-4)
    np.testing.assert_allclose(T_r.rotation[:, 2], [0, 0, -1], atol=1e-4)
    M = np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(M @ T_l.rotation[:, 0], T_r.rotation[:, 0], atol=1e-3)


def test_tool_frames_are_the_grasp_frames_with_both_z_axes_up_and_v_is_the_torso_at_home(model):
    """The controller's tool frames: the left grasp frame, and the right one turned π about its x axis. The mirrored
    grasp frames are 180° apart at home, where v's half-way rotation is undefined; the tool frames are 116° apart
    about the vertical, and v's frame at home is the torso's."""
    from controller.kinematics import RobotKinematics
    from controller.vkc import virtual_end_effector

    data = model.createData()
    q = pin.neutral(model)
    home = mujoco.MjModel.from_xml_path(str(MJCF)).numeric("vkc_home_arm_configuration").data
    for name, value in zip(ARM_JOINTS, home, strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    for grasp, tool, flip in zip(GRASP_SITES, TOOL_SITES, (np.eye(3), np.diag([1.0, -1.0, -1.0])), strict=True):
        G, T = data.oMf[model.getFrameId(grasp)], data.oMf[model.getFrameId(tool)]
        np.testing.assert_allclose(T.translation, G.translation, atol=1e-12)
        np.testing.assert_allclose(T.rotation, G.rotation @ flip, atol=1e-12)
    angle = lambda R: np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))  # noqa: E731
    G_l, G_r = (data.oMf[model.getFrameId(s)].rotation for s in GRASP_SITES)
    assert angle(G_l.T @ G_r) > 179.9  # why the grasp frames cannot be the tool frames
    kin = RobotKinematics.from_mjcf(MJCF)
    s = kin.compute(kin.home)
    assert 110 < angle(s.T_te1[:3, :3].T @ s.T_te2[:3, :3]) < 120
    np.testing.assert_allclose(s.T_te1[:3, 2], [0, 0, 1], atol=1e-3)
    np.testing.assert_allclose(s.T_te2[:3, 2], [0, 0, 1], atol=1e-3)
    np.testing.assert_allclose(virtual_end_effector(s.T_te1, s.T_te2)[:3, :3], np.eye(3), atol=1e-3)


def test_the_controller_loads_it():
    """RobotKinematics.from_mjcf reads this file's robot description (skipped while the installed controller
    reads only the PR2's joint names)."""
    from controller import kinematics

    if not hasattr(kinematics, "RobotDescription"):
        pytest.skip("this controller.kinematics knows only the PR2 (no RobotDescription read from the MJCF)")
    kin = kinematics.RobotKinematics.from_mjcf(MJCF)
    mj = mujoco.MjModel.from_xml_path(str(MJCF))
    assert kin.base_type == "differential"
    assert tuple(kin.joint_names) == BASE_JOINTS + ARM_JOINTS
    assert (kin.left_tool_frame, kin.right_tool_frame) == TOOL_SITES
    assert (kin.base_frame, kin.torso_frame) == ("base_footprint", "torso_lift_link")
    np.testing.assert_array_equal(kin.home_arm_configuration, mj.numeric("vkc_home_arm_configuration").data)
    v_max = [mj.actuator(a).ctrlrange[1] for a in ("base_x_vel", "base_y_vel", "base_yaw_vel")]
    v_max += [mj.actuator(n.replace("_joint", "_vel")).ctrlrange[1] for n in ARM_JOINTS]
    np.testing.assert_allclose(kin.v_max, v_max)
    s = kin.compute(kin.home)
    np.testing.assert_allclose(s.T_te1[:3, 3], [0.50, 0.20, -0.30], atol=1e-4)
    np.testing.assert_allclose(s.T_te2[:3, 3], [0.50, -0.20, -0.30], atol=1e-4)


def test_the_generator_reproduces_the_committed_file():
    spec = importlib.util.spec_from_file_location(
        "build_tiago_dual_mjcf", ROOT / "scripts" / "build_tiago_dual_mjcf.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.build(module.HOME_ARM_CONFIGURATION) == MJCF.read_text()
