"""vkc_gym.robots: the TIAGo++ environment data against its MJCF, and the specs' input checks."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from controller.config import ControllerConfig
from controller.errors import ConfigError
from vkc_gym.robots import ROBOTS, TASKS, RobotSpec, robot_spec, tiago_dual

GRAVITY = 9.81  # [m/s²]


@pytest.fixture(scope="module")
def spec() -> RobotSpec:
    return robot_spec("tiago_dual")


@pytest.fixture(scope="module")
def mj(spec) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(spec.model_path))


@pytest.fixture(scope="module")
def home(spec, mj):
    """MuJoCo data at the home posture (base at the origin), kinematics and site Jacobians computed."""
    d = mujoco.MjData(mj)
    for name, value in zip(spec.description.joint_names[3:], spec.description.home_arm_configuration, strict=True):
        d.qpos[mj.joint(name).qposadr[0]] = value
    mujoco.mj_forward(mj, d)
    return d


def _arm_jacobian(spec, mj, d, side: int) -> np.ndarray:
    """6×7 Jacobian [v; ω] of a tool site on its own arm's joints, world axes (= torso axes at zero base yaw)."""
    jacp, jacr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    mujoco.mj_jacSite(mj, d, jacp, jacr, mj.site(spec.tool_sites[side]).id)
    names = (spec.description.left_arm_joint_names, spec.description.right_arm_joint_names)[side]
    cols = [mj.joint(n).dofadr[0] for n in names]
    return np.vstack((jacp, jacr))[:, cols]


def _effort(spec, mj, side: int) -> np.ndarray:
    names = (spec.description.left_arm_joint_names, spec.description.right_arm_joint_names)[side]
    return np.array([mj.actuator(n.replace("_joint", "_vel")).forcerange[1] for n in names])


def test_lookup_and_unknown_robot():
    assert robot_spec("tiago_dual") is tiago_dual.SPEC is ROBOTS["tiago_dual"]
    with pytest.raises(ConfigError, match=r"'tiago'.*tiago_dual"):
        robot_spec("tiago")
    with pytest.raises(ConfigError, match="unknown robot"):
        robot_spec(None)


def test_names_exist_in_the_model(spec, mj):
    assert spec.description.base_type == "differential"
    for site in (*spec.tool_sites, *spec.ft_sites):
        assert mj.site(site).id >= 0
    for site, (force, torque) in zip(spec.ft_sites, spec.ft_sensors, strict=True):
        assert mj.sensor(force).type[0] == mujoco.mjtSensor.mjSENS_FORCE
        assert mj.sensor(torque).type[0] == mujoco.mjtSensor.mjSENS_TORQUE
        for sensor in (force, torque):
            assert mj.sensor(sensor).objid[0] == mj.site(site).id


def test_handles_match_the_home_grasp_frames(spec, mj, home):
    p_left, p_right = (home.site(s).xpos for s in spec.tool_sites)
    assert np.linalg.norm(p_left - p_right) == pytest.approx(spec.table.handle_separation, abs=1e-3)
    # both grasp frames at one height (0.739 m above the floor), their z axes (the handles' axes) vertical
    assert p_left[2] == pytest.approx(p_right[2], abs=1e-4)
    assert p_left[2] == pytest.approx(0.7385, abs=1e-3)
    for site in spec.tool_sites:
        z = home.site(site).xmat.reshape(3, 3)[:, 2]
        assert abs(z[2]) == pytest.approx(1.0, abs=1e-6)
    assert spec.grasp_offset_tool == (0.0, 0.0, 0.0)


def test_the_table_and_the_admittance_are_within_the_arms_efforts_at_home(spec, mj, home):
    """The module's reasons: the robot's share of the table's weight (a quarter per hand) and the admittance's pull
    at 0.8 m/s (half of D_x v per hand, along x) each need less than half of every arm joint's effort limit."""
    weight_per_hand = spec.table.mass * GRAVITY / 4
    pull_per_hand = spec.admittance_damping[0] * 0.8 / 2
    for side in (0, 1):
        J, effort = _arm_jacobian(spec, mj, home, side), _effort(spec, mj, side)
        lift = np.abs(J.T @ np.array([0, 0, -weight_per_hand, 0, 0, 0])) / effort
        pull = np.abs(J.T @ np.array([pull_per_hand, 0, 0, 0, 0, 0])) / effort
        assert lift.max() == pytest.approx(0.42, abs=0.01)
        assert pull.max() == pytest.approx(0.06, abs=0.01)


def test_home_manipulability_is_yoshikawas_measure_at_home(spec, mj, home):
    measures = [np.sqrt(np.linalg.det(J @ J.T)) for J in (_arm_jacobian(spec, mj, home, s) for s in (0, 1))]
    assert spec.home_manipulability == pytest.approx(np.mean(measures), rel=1e-9)
    assert spec.home_manipulability == pytest.approx(0.0495, abs=1e-4)


def test_controller_config_per_task(spec):
    table = spec.controller_config("table_carry")
    assert table.vkc_posture_gain == spec.table_carry_posture_gain
    assert table.admittance_damping == spec.admittance_damping
    assert table.admittance_mass == tuple(float(m) for m in spec.admittance_mass)
    assert spec.controller_config("lissajous").vkc_posture_gain == spec.lissajous_posture_gain
    assert spec.controller_config("velocity_wave") == ControllerConfig()
    assert set(TASKS) == {"table_carry", "lissajous", "velocity_wave"}
    with pytest.raises(ConfigError, match="'carry'"):
        spec.controller_config("carry")


def test_table_mass_and_bad_tables():
    assert tiago_dual.TABLE.mass == pytest.approx(10.0)
    with pytest.raises(ConfigError, match="handle_separation"):
        dataclasses.replace(tiago_dual.TABLE, handle_separation=0.9)
    with pytest.raises(ConfigError, match=r"TableSpec.top_mass .*-1"):
        dataclasses.replace(tiago_dual.TABLE, top_mass=-1.0)
    with pytest.raises(ConfigError, match=r"TableSpec\.length"):
        dataclasses.replace(tiago_dual.TABLE, length=float("nan"))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("admittance_damping", (40.0, 40.0, 40.0, 10.0, 10.0)),
        ("admittance_damping", (40.0, 40.0, 0.0, 10.0, 10.0, 10.0)),
        ("admittance_mass", (20.0, 20.0, 20.0, 5.0, 5.0, -5.0)),
        ("table_carry_posture_gain", float("inf")),
        ("lissajous_posture_gain", True),
        ("grasp_offset_tool", (0.0, 0.0)),
        ("name", ""),
        ("table", None),
    ],
)
def test_bad_robot_spec_values_are_refused_by_name(field, value):
    with pytest.raises(ConfigError, match=field):
        dataclasses.replace(tiago_dual.SPEC, **{field: value})


def test_missing_model_file_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="model_path"):
        dataclasses.replace(tiago_dual.SPEC, model_path=tmp_path / "nothing.xml")


def test_the_table_is_the_pr2_scenes_table():
    """The module says TIAGo++ carries the PR2 scene's table (assets/table_carry.xml); if that table changes, either
    follow it here or say why TIAGo++'s differs."""
    root = ET.parse(tiago_dual.MODEL_PATH.parent / "table_carry.xml").getroot()
    table = root.find(".//body[@name='table']")
    geoms = {g.get("name"): g for g in table.iter("geom")}
    sites = {s.get("name"): s for s in table.iter("site")}
    top = [float(x) for x in geoms["table_top"].get("size").split()]
    legs = [geoms[f"table_leg_{i}"] for i in range(1, 5)]
    t = tiago_dual.TABLE
    assert (2 * top[0], 2 * top[1], 2 * top[2]) == pytest.approx((t.length, t.width, t.top_thickness))
    assert float(geoms["table_top"].get("mass")) == pytest.approx(t.top_mass)
    for leg in legs:
        assert 2 * float(leg.get("size").split()[2]) == pytest.approx(t.leg_length)
        assert float(leg.get("mass")) == pytest.approx(t.leg_mass)
    y = [float(sites[f"table_handle_{s}"].get("pos").split()[1]) for s in ("left", "right")]
    assert y[0] - y[1] == pytest.approx(t.handle_separation)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_home_tool_frames_are_far_from_a_half_turn_apart(name):
    """v's frame is the half-way rotation of the tool frames, undefined when they are a half turn apart (its axis
    flips sign under any perturbation, and v's frame by 180° with it). Every robot's home keeps 30° from that."""
    kin = robot_spec(name).kinematics()
    s = kin.compute(kin.home)
    R = s.T_te1[:3, :3].T @ s.T_te2[:3, :3]
    angle = np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
    assert angle < 150.0, f"{name}: the home tool frames are {angle:.3f}° apart"
    assert kin.home_tool_frame_angle_deg() == pytest.approx(angle, abs=1e-9)
