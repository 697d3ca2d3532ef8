"""controller.kinematics: Pinocchio on the MJCF agrees with MuJoCo, with finite differences, and fails loudly."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from controller import kinematics
from controller.errors import InputError, JointMismatchError, ModelError
from controller.kinematics import RobotDescription, RobotKinematics, default_model_path


@pytest.fixture(scope="module")
def mj():
    model = mujoco.MjModel.from_xml_path(str(default_model_path()))
    return model, mujoco.MjData(model)


def test_joint_order_and_limits_come_from_the_file(kin):
    assert kin.joint_names[:4] == ("base_x_joint", "base_y_joint", "base_yaw_joint", "l_shoulder_pan_joint")
    assert kin.joint_names[10] == "r_shoulder_pan_joint" and kin.joint_names[-1] == "r_wrist_roll_joint"
    assert len(kin.joint_names) == kin.nq == 17 and kin.n_arm == 7
    np.testing.assert_array_equal(kin.q_lower[[0, 1, 2, 7, 9, 14, 16]], -np.inf)
    assert kin.v_max.shape == (17,) and np.all(kin.v_max > 0)
    assert np.all(np.isfinite(kin.v_max))


@pytest.mark.parametrize("site", ["l_gripper_tool_frame", "r_gripper_tool_frame"])
def test_pinocchio_matches_mujoco_poses_and_jacobians(kin, mj, site, rng):
    model, data = mj
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    jnt = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in kin.joint_names]
    qadr = model.jnt_qposadr[jnt]
    vadr = model.jnt_dofadr[jnt]
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(60):
        q = kin.random_configuration(rng)
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        state = kin.compute(q)
        T = state.T_we1 if site.startswith("l_") else state.T_we2
        J = state.J_we1 if site.startswith("l_") else state.J_we2
        np.testing.assert_allclose(T[:3, 3], data.site_xpos[sid], atol=1e-9)
        np.testing.assert_allclose(T[:3, :3], data.site_xmat[sid].reshape(3, 3), atol=1e-9)
        np.testing.assert_allclose(J, np.vstack((jacp, jacr))[:, vadr], atol=1e-9)


def _rotation_log(R):
    angle = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    if angle < 1e-12:
        return np.zeros(3)
    return angle / (2 * np.sin(angle)) * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


def test_world_jacobians_match_finite_differences(kin, rng):
    eps = 1e-6
    for _ in range(5):
        q = kin.random_configuration(rng)
        s = kin.compute(q)
        for T_name, J_name in (("T_we1", "J_we1"), ("T_we2", "J_we2")):
            J_fd = np.zeros((6, 17))
            for j in range(17):
                dq = np.zeros(17)
                dq[j] = eps
                Tp, Tm = getattr(kin.compute(q + dq), T_name), getattr(kin.compute(q - dq), T_name)
                J_fd[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
                J_fd[3:, j] = _rotation_log(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * eps)  # world angular velocity
            np.testing.assert_allclose(getattr(s, J_name), J_fd, atol=1e-7)


def test_torso_relative_jacobians_match_finite_differences(kin, rng):
    eps = 1e-6
    q = kin.random_configuration(rng)
    s = kin.compute(q)
    for T_name, J_name, arm in (("T_te1", "J_te1", kin.left_arm), ("T_te2", "J_te2", kin.right_arm)):
        J_fd = np.zeros((6, 7))
        for j in range(7):
            dq = np.zeros(17)
            dq[arm.start + j] = eps
            Tp, Tm = getattr(kin.compute(q + dq), T_name), getattr(kin.compute(q - dq), T_name)
            J_fd[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
            J_fd[3:, j] = _rotation_log(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * eps)
        np.testing.assert_allclose(getattr(s, J_name), J_fd, atol=1e-7)
        # base motion does not move a tool frame relative to the torso
        dq = np.zeros(17)
        dq[:3] = 0.3
        np.testing.assert_allclose(getattr(kin.compute(q + dq), T_name), getattr(s, T_name), atol=1e-12)


def test_arm_jacobian_derivatives_match_finite_differences(kin, rng):
    eps = 1e-6
    for _ in range(5):
        q = kin.random_configuration(rng)
        s = kin.compute(q, hessians=True)
        for J_name, H_name, arm in (("J_te1", "H_te1", kin.left_arm), ("J_te2", "H_te2", kin.right_arm)):
            H_fd = np.zeros((6, 7, 7))
            for j in range(7):
                dq = np.zeros(17)
                dq[arm.start + j] = eps
                H_fd[:, :, j] = (getattr(kin.compute(q + dq), J_name) - getattr(kin.compute(q - dq), J_name)) / (
                    2 * eps
                )
            np.testing.assert_allclose(getattr(s, H_name), H_fd, atol=1e-8)


def test_home_pose_is_within_limits_and_symmetric(kin):
    s = kin.compute(kin.home)
    assert np.all(kin.home >= kin.q_lower) and np.all(kin.home <= kin.q_upper)
    p1, p2 = s.T_te1[:3, 3], s.T_te2[:3, 3]
    np.testing.assert_allclose(p1 * [1, -1, 1], p2, atol=1e-9)
    assert 0.35 < p1[1] - p2[1] < 0.45


def test_bad_configurations_are_refused(kin):
    with pytest.raises(InputError, match="shape"):
        kin.compute(np.zeros(16))
    q = np.zeros(17)
    q[5] = np.nan
    with pytest.raises(InputError, match="l_upper_arm_roll_joint"):
        kin.compute(q)
    q[5] = np.inf
    with pytest.raises(InputError, match="non-finite"):
        kin.compute(q)


@pytest.mark.parametrize("bad", [["0.1"] * 17, [True] * 17, [None] * 17, [[0.0, 1.0]] * 16 + [[0.0]]])
def test_a_configuration_of_non_numbers_raises_input_error_naming_q(kin, bad):
    """Issue 11, reproducer 3: q given as strings raised a bare ValueError."""
    with pytest.raises(InputError, match=r"configuration q must be"):
        kin.check_configuration(bad)


def test_missing_model_file_names_the_file(tmp_path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(ModelError, match=r"nope\.xml"):
        RobotKinematics.from_mjcf(missing)


def test_malformed_model_file_names_the_file(tmp_path):
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(ModelError, match=r"broken\.xml"):
        RobotKinematics.from_mjcf(bad)


def test_joint_missing_from_the_model_is_named(tmp_path):
    text = default_model_path().read_text()
    # drop the left wrist roll joint (its body stays, now welded) and its actuator
    text = text.replace('<joint name="l_wrist_roll_joint" class="arm_joint" axis="1 0 0" limited="false"/>', "")
    text = "\n".join(line for line in text.splitlines() if 'joint="l_wrist_roll_joint"' not in line)
    path = tmp_path / "pr2_missing_joint.xml"
    path.write_text(text)
    with pytest.raises(JointMismatchError, match="l_wrist_roll_joint"):
        RobotKinematics.from_mjcf(path)


def test_joint_without_velocity_actuator_is_named(tmp_path):
    text = default_model_path().read_text()
    text = "\n".join(line for line in text.splitlines() if 'joint="r_elbow_flex_joint"' not in line)
    path = tmp_path / "pr2_no_actuator.xml"
    path.write_text(text)
    with pytest.raises(JointMismatchError, match="r_elbow_flex_joint"):
        RobotKinematics.from_mjcf(path)


def test_the_description_comes_from_the_mjcf(kin):
    """Frames, base joints and their drive, arms and the home posture are what the MJCF's <custom> entries say."""
    d = kin.description
    assert (d.base_type, d.base_frame, d.torso_frame) == ("holonomic", "base_footprint", "torso_lift_link")
    assert (kin.left_tool_frame, kin.right_tool_frame) == ("l_gripper_tool_frame", "r_gripper_tool_frame")
    assert (kin.base_slice, kin.left_arm, kin.right_arm, kin.arms) == (
        slice(0, 3),
        slice(3, 10),
        slice(10, 17),
        slice(3, 17),
    )
    np.testing.assert_array_equal(kin.home[kin.arms], kin.home_arm_configuration)


def test_module_names_are_the_default_robots(kin):
    """The module-level names kept for older code (vkc_gym, evaluation) are the default robot's (the PR2's)."""
    assert kinematics.JOINT_NAMES == kin.joint_names
    assert kinematics.NQ == kin.nq
    assert (kinematics.BASE, kinematics.LEFT_ARM, kinematics.RIGHT_ARM, kinematics.ARMS) == (
        kin.base_slice,
        kin.left_arm,
        kin.right_arm,
        kin.arms,
    )
    assert kinematics.LEFT_TOOL_FRAME == kin.left_tool_frame and kinematics.TORSO_FRAME == kin.torso_frame
    np.testing.assert_array_equal(kinematics.HOME_ARM_CONFIGURATION, kin.home_arm_configuration)
    with pytest.raises(AttributeError, match="NOT_A_NAME"):
        kinematics.NOT_A_NAME


def test_a_robot_with_six_joint_arms_loads_from_its_description(kin6, rng):
    """A second robot (the PR2 without wrist roll joints) loads with no code change; its Jacobians are right."""
    assert kin6.nq == 15 and kin6.n_arm == 6 and kin6.right_arm == slice(9, 15)
    assert "l_wrist_roll_joint" not in kin6.joint_names
    q = kin6.random_configuration(rng)
    s = kin6.compute(q, hessians=True)
    assert s.J_te1.shape == (6, 6) and s.H_te2.shape == (6, 6, 6) and s.J_we1.shape == (6, 15)
    eps = 1e-6
    for j in range(6):
        dq = np.zeros(15)
        dq[kin6.right_arm.start + j] = eps
        Tp, Tm = kin6.compute(q + dq).T_te2, kin6.compute(q - dq).T_te2
        np.testing.assert_allclose(s.J_te2[:3, j], (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps), atol=1e-7)


def _with_custom(tmp_path, old: str, new: str):
    text = default_model_path().read_text()
    assert old in text
    path = tmp_path / "pr2_description.xml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ('<text name="vkc_torso_frame" data="torso_lift_link"/>', "", "vkc_torso_frame"),
        ('data="holonomic"', 'data="omni"', "'omni'"),
        ('data="base_footprint"/>', 'data="base_footprint base_link"/>', "vkc_base_frame"),
        (" r_wrist_roll_joint", "", "left arm has 7 joints and the right arm 6"),
        ("1.392 -1.159", "1.392", "13 values for 14 arm joints"),
        ('data="base_x_joint base_y_joint base_yaw_joint"', 'data="base_x_joint base_yaw_joint"', "three joints"),
        ('data="l_gripper_tool_frame"', 'data="l_gripper_tool_frme"', "l_gripper_tool_frme"),
        ('name="vkc_home_arm_configuration"', 'name="home"', "vkc_home_arm_configuration"),
    ],
)
def test_a_bad_description_is_named(tmp_path, old, new, match):
    with pytest.raises(ModelError, match=match):
        RobotKinematics.from_mjcf(_with_custom(tmp_path, old, new))


def test_tool_frames_a_half_turn_apart_at_home_are_refused(tmp_path, kin):
    """v's half-way rotation is undefined at a half turn: turning the right tool frame so that the two are 179.9°
    apart at home (as TIAGo++'s mirrored URDF grasp frames were) is refused, naming the angle; 140° is accepted."""
    s = kin.compute(kin.home)
    R_rel = s.T_te1[:3, :3].T @ s.T_te2[:3, :3]
    for angle_deg, refused in ((179.9, True), (140.0, False)):
        # the site's rotation R_s turns the relative rotation into one of angle_deg about x: R_rel R_s = R_x(angle)
        R_s = R_rel.T @ pin.exp3(np.array([np.radians(angle_deg), 0.0, 0.0]))
        w, x, y, z = (float(c) for c in pin.Quaternion(R_s).coeffs()[[3, 0, 1, 2]])
        path = _with_custom(
            tmp_path,
            '<site name="r_gripper_tool_frame" pos="0.18 0 0"/>',
            f'<site name="r_gripper_tool_frame" pos="0.18 0 0" quat="{w!r} {x!r} {y!r} {z!r}"/>',
        )
        if refused:
            with pytest.raises(ModelError, match=r"179\.9\d*° apart at home"):
                RobotKinematics.from_mjcf(path)
        else:
            assert RobotKinematics.from_mjcf(path).home_tool_frame_angle_deg() == pytest.approx(angle_deg, abs=1e-6)


def test_description_lists_joint_names_in_controller_order(kin):
    d = RobotDescription.from_mjcf(kinematics._parse_mjcf(default_model_path()), default_model_path())
    assert d == kin.description and d.joint_names == kin.joint_names


def _with_torso_lift_joint(tmp_path, locked: str | None, positions: str | None = None):
    """The PR2 with its torso lift as a slide joint (as on the real robot), optionally locked by the description."""
    text = default_model_path().read_text()
    old = '<body name="torso_lift_link" pos="-0.05 0 0.939675">'
    assert old in text
    text = text.replace(old, old + '\n<joint name="torso_lift_joint" type="slide" axis="0 0 1" range="-0.2 0.13"/>')
    custom = '<text name="vkc_base_type" data="holonomic"/>'
    if locked is not None:
        text = text.replace(custom, custom + f'\n<text name="vkc_locked_joints" data="{locked}"/>')
    if positions is not None:
        text = text.replace(custom, custom + f'\n<numeric name="vkc_locked_positions" data="{positions}"/>')
    path = tmp_path / "pr2_torso_joint.xml"
    path.write_text(text)
    return path


def test_joints_the_description_locks_are_held_at_their_positions(kin, tmp_path, rng):
    """A model with more joints than the controller drives (a torso lift): unnamed, it is refused; locked, the
    controller's model is the robot with that joint fixed, at 0 by default or at vkc_locked_positions."""
    with pytest.raises(JointMismatchError, match="torso_lift_joint"):
        RobotKinematics.from_mjcf(_with_torso_lift_joint(tmp_path, None))
    at_zero = RobotKinematics.from_mjcf(_with_torso_lift_joint(tmp_path, "torso_lift_joint"))
    lifted = RobotKinematics.from_mjcf(_with_torso_lift_joint(tmp_path, "torso_lift_joint", "0.05"))
    assert at_zero.joint_names == kin.joint_names and lifted.nq == kin.nq == 17
    for _ in range(3):
        q = kin.random_configuration(rng)
        s, s0, s1 = kin.compute(q), at_zero.compute(q), lifted.compute(q)
        np.testing.assert_allclose(s0.T_we1, s.T_we1, atol=1e-12)
        np.testing.assert_allclose(s1.T_we2[:3, 3], s.T_we2[:3, 3] + [0.0, 0.0, 0.05], atol=1e-12)
        np.testing.assert_allclose(s1.J_te1, s.J_te1, atol=1e-12)
    with pytest.raises(ModelError, match="2 values for 1 locked joints"):
        RobotKinematics.from_mjcf(_with_torso_lift_joint(tmp_path, "torso_lift_joint", "0.05 0.1"))
    with pytest.raises(JointMismatchError, match="head_pan_joint"):
        RobotKinematics.from_mjcf(_with_torso_lift_joint(tmp_path, "torso_lift_joint head_pan_joint", "0 0"))


# ---------------------------------------------------------------------- a differential base's wheels (issue 16)
TIAGO = default_model_path().parent / "tiago_dual.xml"


def _tiago_with(tmp_path, old: str, new: str):
    text = TIAGO.read_text()
    assert old in text
    path = tmp_path / "tiago_dual_description.xml"
    path.write_text(text.replace(old, new))
    return path


def test_a_differential_base_reads_its_wheels(kin):
    d = RobotKinematics.from_mjcf(TIAGO).description
    assert (d.base_type, d.base_wheel_radius, d.base_wheel_separation) == ("differential", 0.0985, 0.4044)
    assert d.base_wheel_velocity_limit == pytest.approx(1.0 / 0.0985, rel=1e-12)  # 1 m/s at the rim
    pr2 = kin.description  # a holonomic base has no wheel entries
    assert (pr2.base_wheel_radius, pr2.base_wheel_separation, pr2.base_wheel_velocity_limit) == (None, None, None)


@pytest.mark.parametrize("entry", ["radius", "separation", "velocity_limit"])
@pytest.mark.parametrize(
    ("value", "match"),
    [
        (None, "is missing from <custom>; a differential base needs it"),
        ("0", "must be a positive finite number.*got 0.0"),
        ("-0.1", "must be a positive finite number.*got -0.1"),
        ("nan", "must be a positive finite number.*got nan"),
        ("0.1 0.2", "must be one number"),
    ],
)
def test_a_missing_or_bad_wheel_entry_is_named(tmp_path, entry, value, match):
    name = f"vkc_base_wheel_{entry}"
    start = TIAGO.read_text().index(f'<numeric name="{name}"')
    old = TIAGO.read_text()[start:].split("/>", 1)[0] + "/>"
    new = "" if value is None else f'<numeric name="{name}" data="{value}"/>'
    with pytest.raises(ModelError, match=f"{name}.*{match}" if value is not None else f'"{name}"> {match}'):
        RobotKinematics.from_mjcf(_tiago_with(tmp_path, old, new))
