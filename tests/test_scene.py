"""vkc_gym.scene: the table-carrying scene holds still, keeps its grasp, renders, and refuses bad models."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from controller.errors import JointMismatchError, ModelError
from vkc_gym.scene import ROBOT_XML, TABLE_CARRY_XML, JointMap, TableCarryScene, load_model
from vkc_gym.scene_check import hold_still


@pytest.fixture(scope="module")
def scene():
    return TableCarryScene()


def test_joint_map_matches_pinocchio_by_name(scene):
    m = scene.model
    for k, name in enumerate(scene.kin.joint_names):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert scene.joints.qpos[k] == m.jnt_qposadr[j]
        assert m.actuator_trnid[scene.joints.actuator[k], 0] == j


def test_reset_grasps_the_table_without_contacts(scene):
    scene.reset()
    assert scene.data.ncon == 0
    np.testing.assert_allclose(scene.grasp_drift(), 0.0, atol=1e-12)
    # the tool frames sit on the handles
    d = scene.data
    for t, h in zip(scene.tool_sites, scene.handle_sites):
        assert np.linalg.norm(d.site_xpos[t] - d.site_xpos[h]) < 2e-3
    # every weld is satisfied at reset
    assert np.abs(d.efc_pos[: d.nefc]).max() < 1e-9


def test_pinocchio_and_mujoco_agree_in_the_scene(scene, rng):
    """The scene's robot is the same file: tool-frame poses agree for random base and arm configurations."""
    m, d = scene.model, scene.data
    for _ in range(20):
        q = scene.kin.random_configuration(rng)
        d.qpos[scene.joints.qpos] = q
        mujoco.mj_kinematics(m, d)
        s = scene.kin.compute(q)
        np.testing.assert_allclose(d.site_xpos[scene.tool_sites[0]], s.T_we1[:3, 3], atol=1e-9)
        np.testing.assert_allclose(d.site_xmat[scene.tool_sites[1]].reshape(3, 3), s.T_we2[:3, :3], atol=1e-9)


def test_zero_command_holds_for_ten_seconds(scene):
    report = hold_still(scene, 10.0)
    assert report["finite"]
    assert report["warnings"] == 0
    assert report["max_grasp_drift_m"] < 1e-3
    assert report["contacts"] == 0
    assert report["table_tilt_rad"] < np.radians(3)


def test_wrist_sensors_read_a_plausible_static_load(scene):
    scene.reset()
    for _ in range(500):
        scene.set_command(np.zeros(17))
        mujoco.mj_step(scene.model, scene.data)
    forces = [f for f, _ in scene.wrist_wrenches()]
    total = np.linalg.norm(forces[0] + forces[1])
    # the robot carries part of a 10 kg table: more than the grippers' own weight, less than the whole table
    assert 2.0 < total < 98.1, total


def test_render_returns_an_image_of_the_requested_size(scene):
    scene.reset()
    renderer = scene.make_renderer(160, 120)
    image = scene.render(renderer)
    renderer.close()
    assert image.shape == (120, 160, 3)
    assert image.std() > 5  # not a blank frame


def test_missing_and_malformed_scene_files_name_the_file(tmp_path):
    with pytest.raises(ModelError, match=r"absent\.xml"):
        load_model(tmp_path / "absent.xml")
    bad = tmp_path / "garbled.xml"
    bad.write_text("<mujoco><worldbody><geom type='sphere'/></mujoco>")
    with pytest.raises(ModelError, match=r"garbled\.xml"):
        load_model(bad)


def test_joint_present_in_one_model_only_is_named(tmp_path):
    text = ROBOT_XML.read_text().replace('name="r_wrist_flex_joint"', 'name="r_wrist_flex_joint_renamed"')
    text = text.replace('joint="r_wrist_flex_joint"', 'joint="r_wrist_flex_joint_renamed"')
    robot = tmp_path / "pr2.xml"
    robot.write_text(text)
    scene_xml = tmp_path / "scene.xml"
    scene_xml.write_text(TABLE_CARRY_XML.read_text())
    model = load_model(scene_xml)
    with pytest.raises(JointMismatchError, match="r_wrist_flex_joint"):
        JointMap.build(model)


def test_sensors_on_the_last_step_only_is_the_same_trajectory(scene):
    """advance_physics (sensors off for all but the last step) == mj_step(m, d, n), bitwise, sensors included."""
    from vkc_gym.envs.base import advance_physics

    m = scene.model
    rng = np.random.default_rng(3)
    scene.reset()
    a, b = mujoco.MjData(m), mujoco.MjData(m)
    for d in (a, b):
        mujoco.mj_copyData(d, m, scene.data)
    for _ in range(20):
        ctrl = rng.uniform(-0.2, 0.2, m.nu)
        a.ctrl[:] = b.ctrl[:] = ctrl
        mujoco.mj_step(m, a, 5)
        advance_physics(m, b, 5)
        for name in ("qpos", "qvel", "qacc_warmstart", "sensordata"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert np.abs(b.sensordata).max() > 1.0  # the wrist sensors do carry the table
    assert m.opt.disableflags == mujoco.mjtDisableBit.mjDSBL_ISLAND  # the scene's flags, the sensor one restored


def test_grasp_drift_max_equals_the_array_version(scene):
    scene.reset()
    d = scene.data
    d.ctrl[:] = 0.3
    mujoco.mj_step(scene.model, d, 200)
    assert scene.grasp_drift().max() > 0
    assert scene.grasp_drift_max() == pytest.approx(scene.grasp_drift().max(), rel=1e-9, abs=1e-15)


def test_the_shoulder_pan_links_gravity_compensation_would_be_exactly_zero(scene, rng):
    """pr2.xml leaves gravcomp off l/r_shoulder_pan_link: every joint above them is horizontal or turns about a
    vertical axis, so their compensation is exactly zero whatever the configuration."""
    m = scene.model
    d = mujoco.MjData(m)
    pan = [m.body(f"{side}_shoulder_pan_link").id for side in "lr"]
    assert m.body_gravcomp[pan].tolist() == [0.0, 0.0]
    assert m.body_gravcomp[[m.body(f"{side}_shoulder_lift_link").id for side in "lr"]].tolist() == [1.0, 1.0]
    for _ in range(10):
        d.qpos[scene.joints.qpos] = scene.kin.home + rng.uniform(-0.5, 0.5, len(scene.joints.qpos))
        mujoco.mj_forward(m, d)
        without = d.qfrc_gravcomp.copy()
        m.body_gravcomp[pan] = 1.0
        try:
            mujoco.mj_forward(m, d)
        finally:
            m.body_gravcomp[pan] = 0.0
        np.testing.assert_array_equal(d.qfrc_gravcomp, without)


def test_the_table_collides_with_the_floor_and_every_robot_geom_through_explicit_pairs(scene):
    """table_carry.xml lists table × (floor + every pr2.xml geom) as <pair>s; nothing else is collidable."""
    m = scene.model
    name = lambda g: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)  # noqa: E731
    robot_root = m.body_rootid[m.body("base_x").id]
    robot = {name(g) for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == robot_root}
    table = {"table_top", "table_leg_1", "table_leg_2", "table_leg_3", "table_leg_4"}
    pairs = {frozenset((name(a), name(b))) for a, b in zip(m.pair_geom1, m.pair_geom2)}
    assert len(robot) == 27
    assert m.npair == len(pairs) == 5 * 28
    assert pairs == {frozenset((t, g)) for t in table for g in robot | {"floor"}}
    assert not (m.geom_contype | m.geom_conaffinity).any()


def test_a_dropped_table_lands_on_the_robot_and_the_floor():
    """The pairs make real contacts: with the grasps released, the table falls onto the base and the floor."""
    sc = TableCarryScene()
    m, d = sc.model, sc.data
    sc.reset()
    d.eq_active[:] = 0
    d.ctrl[:3] = [0.8, 0.0, 0.3]  # drive forward and turn under the falling table
    touched = set()
    for _ in range(3000):
        mujoco.mj_step(m, d)
        touched |= {frozenset((m.geom(c.geom1).name, m.geom(c.geom2).name)) for c in d.contact[: d.ncon]}
    names = set().union(*touched)
    assert "floor" in names
    assert names & {"base_slab", "base_spine", "base_deck"}
