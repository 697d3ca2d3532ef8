"""vkc_gym.person_arm: the person's arm is a spring-damper on the relative motion of intended hand and handle."""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pytest

from controller.errors import InputError
from controller.rotations import quat_from_matrix
from vkc_gym.person import PersonPath, draw_path
from vkc_gym.person_arm import ArmImpedance, PersonArm, arm_wrench, rotation_vector_between
from vkc_gym.scene import TableCarryScene


def test_arm_wrench_is_spring_plus_damper_on_relative_motion():
    imp = ArmImpedance(stiffness_n_per_m=1000.0, damping_ns_per_m=50.0, grip_width_m=0.4)
    f, t = arm_wrench(imp, (0.01, 0.0, -0.02), (0.1, -0.2, 0.0), (0.0, 0.0, 0.1), (0.0, 0.5, 0.0))
    assert f == pytest.approx((10.0 + 5.0, -10.0, -20.0))
    assert imp.rotational_stiffness == pytest.approx(1000.0 * 0.16 / 4)
    assert t == pytest.approx((0.0, imp.rotational_damping * 0.5, imp.rotational_stiffness * 0.1))
    with pytest.raises(InputError, match="damping_ns_per_m"):
        ArmImpedance(damping_ns_per_m=-1.0)


def test_rotation_vector_between_quaternions():
    rng = np.random.default_rng(0)
    for _ in range(5):
        q0 = rng.normal(size=4)
        q0 /= np.linalg.norm(q0)
        k = rng.normal(size=3)
        k *= 0.3 / np.linalg.norm(k)
        R0 = np.zeros(9)
        mujoco.mju_quat2Mat(R0, q0)
        Rk = np.zeros(9)
        qk = np.r_[math.cos(0.15), math.sin(0.15) * k / 0.3]
        mujoco.mju_quat2Mat(Rk, qk)
        q1 = quat_from_matrix(Rk.reshape(3, 3) @ R0.reshape(3, 3))
        np.testing.assert_allclose(rotation_vector_between(q0.tolist(), q1.tolist()), k, atol=1e-9)


def test_the_arm_holds_the_table_still_and_pulls_it_along_the_walk():
    scene = TableCarryScene()
    m, d = scene.model, scene.data
    scene.reset()
    d.eq_active[scene.person_eq] = 0
    start = d.site_xpos[scene.person_site][:2].copy()
    walk = PersonPath.sample(draw_path(np.random.default_rng(0), "straight", 0.5, variation=False), start, 0.0, 3, 1e-3)
    arm = PersonArm(scene)
    arm.reset(walk)
    # the person's share of the weight: the centre of mass between the robot's handles and the bar
    assert arm.support_n == pytest.approx(arm.support_share() * m.body_mass[scene.table_body] * 9.81)
    assert 0.4 < arm.support_share() < 0.6
    z0 = d.site_xpos[scene.person_site][2]
    for k in range(0, 300, 5):  # 0.3 s with the robot's servos at zero velocity: the person barely moves yet
        arm.apply(k)
        mujoco.mj_step(m, d, 5)
    assert abs(d.site_xpos[scene.person_site][2] - z0) < 0.01  # the far end held within 1 cm
    for k in range(300, 1500, 5):  # the person walks on; the robot stands: the arm stretches and pulls forward
        arm.apply(k)
        mujoco.mj_step(m, d, 5)
    assert arm.stretch[0] > 0.05
    assert arm.force[0] > 0.8 * arm.impedance.stiffness_n_per_m * arm.stretch[0]


def test_apply_records_the_intended_pose_and_a_copy_writes_its_own_data():
    """apply() leaves the intended pose of its sample in ``intended``; a deep copy (as the env's) writes the copied
    MjData's table wrench, not the original's (its views into MjData are fetched again)."""
    scene = TableCarryScene()
    scene.reset()
    scene.data.eq_active[scene.person_eq] = 0
    start = scene.data.site_xpos[scene.person_site][:2].copy()
    walk = PersonPath.sample(draw_path(np.random.default_rng(1), "turn", 0.8, variation=False), start, 0.0, 3, 1e-3)
    arm = PersonArm(scene)
    arm.reset(walk)
    for k in (0, 700, 1500):
        arm.apply(k)
        assert arm.intended == arm.intended_pose(k)
    before = arm.scene.data.xfrc_applied[scene.table_body].copy()
    twin = copy.deepcopy(arm)
    twin.scene.data.site_xpos[scene.person_site] += 0.05  # moves the copy's handle only
    twin.apply(1500)
    np.testing.assert_array_equal(arm.scene.data.xfrc_applied[scene.table_body], before)
    assert not np.array_equal(twin.scene.data.xfrc_applied[scene.table_body], before)
