"""vkc_gym/assets/pr2.xml against ../shared/docs/pr2-facts.md and against the real PR2 URDF."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from controller.kinematics import default_model_path

# pr2-facts.md §2: (parent→joint origin xyz, axis, hard limits right, hard limits left, velocity limit)
ARM_FACTS = {
    "shoulder_pan_joint": ((0.0, -0.188, 0.0), "z", (-2.2854, 0.7146), (-0.7146, 2.2854), 2.088),
    "shoulder_lift_joint": ((0.1, 0.0, 0.0), "y", (-0.5236, 1.3963), (-0.5236, 1.3963), 2.082),
    "upper_arm_roll_joint": ((0.0, 0.0, 0.0), "x", (-3.9, 0.8), (-0.8, 3.9), 3.27),
    "elbow_flex_joint": ((0.4, 0.0, 0.0), "y", (-2.3213, 0.0), (-2.3213, 0.0), 3.3),
    "forearm_roll_joint": ((0.0, 0.0, 0.0), "x", None, None, 3.6),
    "wrist_flex_joint": ((0.321, 0.0, 0.0), "y", (-2.18, 0.0), (-2.18, 0.0), 3.078),
    "wrist_roll_joint": ((0.0, 0.0, 0.0), "x", None, None, 3.6),
}
AXES = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}
# §4 masses, by link suffix
MASSES = {
    "shoulder_pan_link": 25.799322,
    "shoulder_lift_link": 2.74988,
    "upper_arm_link": 6.01769,
    "elbow_flex_link": 1.90327,
    "forearm_link": 2.57968,
    "wrist_flex_link": 0.61402,
    "gripper_palm_link": 0.58007,
    "upper_arm_roll_link": 0.1,
    "forearm_roll_link": 0.1,
    "wrist_roll_link": 0.1,
}


@pytest.fixture(scope="module")
def mjcf_bodies():
    root = ET.parse(default_model_path()).getroot()
    return {b.get("name"): b for b in root.iter("body")}


def _joint_origin_in_parent_joint_frame(kin, name):
    """Placement of a joint relative to the previous arm joint (or torso for shoulder_pan), rpy must be 0."""
    m = kin.model
    jid = m.getJointId(name)
    return m.jointPlacements[jid]


@pytest.mark.parametrize("side", ["l", "r"])
@pytest.mark.parametrize("suffix", ARM_FACTS)
def test_arm_joint_origin_axis_limits_velocity(kin, side, suffix):
    xyz, axis, lim_r, lim_l, vel = ARM_FACTS[suffix]
    name = f"{side}_{suffix}"
    placement = _joint_origin_in_parent_joint_frame(kin, name)
    expected_xyz = np.array(xyz) * (np.array([1, -1, 1]) if side == "l" else 1)
    if suffix == "shoulder_pan_joint":
        # the pan joint's parent joint is the base yaw joint: subtract the torso's placement
        torso = kin.model.frames[kin.model.getFrameId("torso_lift_link")].placement
        placement = torso.actInv(placement)
    np.testing.assert_allclose(placement.translation, expected_xyz, atol=1e-12)
    np.testing.assert_allclose(placement.rotation, np.eye(3), atol=1e-12)
    shortname = kin.model.joints[kin.model.getJointId(name)].shortname()
    assert shortname == f"JointModelR{axis.upper()}", shortname
    k = kin.joint_names.index(name)
    limits = lim_l if side == "l" else lim_r
    if limits is None:
        assert kin.q_lower[k] == -np.inf and kin.q_upper[k] == np.inf
    else:
        np.testing.assert_allclose([kin.q_lower[k], kin.q_upper[k]], limits, atol=1e-12)
    assert kin.v_max[k] == pytest.approx(vel)
    assert AXES[axis]


@pytest.mark.parametrize("side", ["l", "r"])
@pytest.mark.parametrize("link", sorted(MASSES))
def test_link_masses(mjcf_bodies, side, link):
    body = mjcf_bodies[f"{side}_{link}"]
    inertial = body.find("inertial")
    assert float(inertial.get("mass")) == pytest.approx(MASSES[link])


def test_base_velocity_limits_and_torso_height(kin):
    np.testing.assert_allclose(kin.v_max[:3], [1.0, 1.0, 2.0])
    root = ET.parse(default_model_path()).getroot()
    lift = float(root.find("custom/numeric[@name='torso_lift_height']").get("data"))
    assert 0.0 <= lift <= 0.33  # torso_lift_joint limits
    torso = kin.model.frames[kin.model.getFrameId("torso_lift_link")].placement
    base = kin.model.frames[kin.model.getFrameId("base_footprint")].placement
    np.testing.assert_allclose(base.actInv(torso).translation, [-0.05, 0.0, 0.051 + 0.739675 + lift], atol=1e-12)


def test_tool_frames_at_zero_configuration(kin):
    s = kin.compute(np.zeros(17))
    np.testing.assert_allclose(s.T_te1[:3, 3], [1.001, 0.188, 0.0], atol=1e-12)
    np.testing.assert_allclose(s.T_te2[:3, 3], [1.001, -0.188, 0.0], atol=1e-12)
    np.testing.assert_allclose(s.T_te1[:3, :3], np.eye(3), atol=1e-12)


def _reference_urdf() -> Path:
    import importlib.metadata as md

    dist = md.distribution("example-robot-data")  # a test extra: `make test` installs it
    for f in dist.files or []:
        if str(f).endswith("pr2_description/urdf/pr2.urdf"):
            return Path(dist.locate_file(f))
    pytest.fail("example-robot-data is installed but ships no pr2_description/urdf/pr2.urdf")


def test_arm_chains_match_the_real_pr2_urdf(kin, rng):
    ref = pin.buildModelFromUrdf(str(_reference_urdf()))
    ref_data = ref.createData()
    torso_ref = ref.getFrameId("torso_lift_link")
    for _ in range(50):
        q = kin.random_configuration(rng)
        q_ref = pin.neutral(ref)
        q_ref[ref.joints[ref.getJointId("torso_lift_joint")].idx_q] = rng.uniform(0.0, 0.33)
        for k, name in enumerate(kin.joint_names[3:], start=3):
            jm = ref.joints[ref.getJointId(name)]
            if jm.nq == 2:  # continuous joints are (cos, sin) in the URDF model
                q_ref[jm.idx_q : jm.idx_q + 2] = np.cos(q[k]), np.sin(q[k])
            else:
                q_ref[jm.idx_q] = q[k]
        pin.framesForwardKinematics(ref, ref_data, q_ref)
        s = kin.compute(q)
        for tool, T_ours, arm in (
            ("l_gripper_tool_frame", s.T_te1, kin.left_arm),
            ("r_gripper_tool_frame", s.T_te2, kin.right_arm),
        ):
            T_ref = (ref_data.oMf[torso_ref].actInv(ref_data.oMf[ref.getFrameId(tool)])).homogeneous
            np.testing.assert_allclose(T_ours, T_ref, atol=1e-6, err_msg=f"{tool} at {q[arm]}")
