"""vkc_gym.sensing: the wrench at v from the wrist sensors, its transport to v, and the gravity-aligned tare."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from controller.rotations import exp_map
from vkc_gym.scene import TableCarryScene
from vkc_gym.sensing import WristWrenchSensing, virtual_end_effector, wrench_at_point, yaw_frame


def _random_rotation(rng):
    axis = rng.normal(size=3)
    return exp_map(axis / np.linalg.norm(axis) * rng.uniform(0.1, 2.5))


def test_virtual_end_effector_is_midpoint_and_half_rotation(rng):
    for _ in range(20):
        R1, R2 = _random_rotation(rng), _random_rotation(rng)
        p1, p2 = rng.normal(size=3), rng.normal(size=3)
        p_v, R_v = virtual_end_effector(p1, R1, p2, R2)
        np.testing.assert_allclose(p_v, 0.5 * (p1 + p2))
        half = R1.T @ R_v
        np.testing.assert_allclose(half @ half, R1.T @ R2, atol=1e-9)  # two half-steps make the whole
        np.testing.assert_allclose(R_v.T @ R_v, np.eye(3), atol=1e-12)
        # v is the geodesic midpoint: as far (in angle) from each hand
        a1 = np.arccos(np.clip((np.trace(R1.T @ R_v) - 1) / 2, -1, 1))
        a2 = np.arccos(np.clip((np.trace(R2.T @ R_v) - 1) / 2, -1, 1))
        assert a1 == pytest.approx(a2, abs=1e-9)


def test_virtual_end_effector_equals_the_controllers(rng):
    from controller.vkc import virtual_end_effector as controller_virtual_end_effector

    for _ in range(20):
        R1, R2 = _random_rotation(rng), _random_rotation(rng)
        p1, p2 = rng.normal(size=3), rng.normal(size=3)
        T1, T2 = np.eye(4), np.eye(4)
        T1[:3, :3], T1[:3, 3], T2[:3, :3], T2[:3, 3] = R1, p1, R2, p2
        T_v = controller_virtual_end_effector(T1, T2)
        p_v, R_v = virtual_end_effector(p1, R1, p2, R2)
        np.testing.assert_allclose(p_v, T_v[:3, 3], atol=1e-12)
        np.testing.assert_allclose(R_v, T_v[:3, :3], atol=1e-9)


def test_wrench_transport_matches_the_moment_of_a_known_force(rng):
    """A force F acting on the robot at point p reads −R_sᵀF at a sensor at p; at v it has torque (p − p_v) × F."""
    F = np.array([3.0, -4.0, 12.0])
    p = np.array([0.7, 0.2, 0.9])
    R_s = _random_rotation(rng)
    p_v = np.array([0.6, 0.0, 0.8])
    h = wrench_at_point([-R_s.T @ F], [np.zeros(3)], [R_s], [p], p_v)
    np.testing.assert_allclose(h[:3], F, atol=1e-12)
    np.testing.assert_allclose(h[3:], np.cross(p - p_v, F), atol=1e-12)


def test_squeeze_cancels_in_the_net_wrench(rng):
    """Equal and opposite forces along the line between the hands (internal force) sum to zero at v."""
    p1, p2 = np.array([0.6, 0.2, 0.8]), np.array([0.6, -0.2, 0.8])
    f = 25.0 * (p2 - p1) / np.linalg.norm(p2 - p1)
    R1, R2 = _random_rotation(rng), _random_rotation(rng)
    h = wrench_at_point([-R1.T @ f, R2.T @ f], [np.zeros(3)] * 2, [R1, R2], [p1, p2], 0.5 * (p1 + p2))
    np.testing.assert_allclose(h, 0.0, atol=1e-12)


def test_yaw_frame_is_gravity_aligned(rng):
    R = _random_rotation(rng)
    G = yaw_frame(R)
    np.testing.assert_allclose(G[:, 2], [0, 0, 1])
    x = R[:, 0].copy()
    x[2] = 0
    np.testing.assert_allclose(G[:, 0], x / np.linalg.norm(x), atol=1e-12)


def test_the_vectorised_reading_equals_the_reference_transport():
    scene = _held_scene(0.4)
    sensing = WristWrenchSensing(scene)
    scene.data.xfrc_applied[scene.table_body] = [5.0, -3.0, 2.0, 0.5, 0.2, -0.4]
    _settle(scene, sensing, n=50, tare=False)
    d = scene.data
    p_v = np.array([0.4, -0.1, 0.9])
    forces = [f for f, _ in scene.wrist_wrenches()]
    torques = [t for _, t in scene.wrist_wrenches()]
    R_ws = [d.site_xmat[i].reshape(3, 3) for i in scene.ft_sites]
    p_ws = [d.site_xpos[i] for i in scene.ft_sites]
    np.testing.assert_allclose(sensing.raw_world(p_v), wrench_at_point(forces, torques, R_ws, p_ws, p_v), atol=1e-12)


def _held_scene(yaw=0.0):
    scene = TableCarryScene()
    q = scene.kin.home_configuration(base=(0.3, -0.2, yaw))
    scene.reset(q)
    scene.model.body_gravcomp[scene.table_body] = 1.0
    scene.data.eq_active[scene.person_eq] = 0
    return scene


def _settle(scene, sensing, n=300, tare=True):
    m, d = scene.model, scene.data
    for i in range(n):
        mujoco.mj_step(m, d)
        if tare and i >= n // 2:
            sensing.tare_sample()
    if tare:
        sensing.tare()


@pytest.mark.parametrize("yaw", [0.0, 0.9])
def test_in_simulation_a_push_on_the_table_reads_as_the_push_at_v(yaw):
    scene = _held_scene(yaw)
    sensing = WristWrenchSensing(scene)
    _settle(scene, sensing)
    h0, _, _ = sensing.measure()
    assert np.abs(h0[:3]).max() < 0.5 and np.abs(h0[3:]).max() < 0.2, h0  # tared: ≈ 0 at rest
    F = np.array([12.0, -8.0, 5.0])
    scene.data.xfrc_applied[scene.table_body, :3] = F
    _settle(scene, sensing, n=200, tare=False)
    h_v, p_wv, R_wv = sensing.measure()
    f_w = R_wv @ h_v[:3]
    tau_w = R_wv @ h_v[3:]
    np.testing.assert_allclose(f_w, F, atol=0.05 * np.linalg.norm(F))
    p_com = scene.data.xipos[scene.table_body]
    np.testing.assert_allclose(tau_w, np.cross(p_com - p_wv, F), atol=0.05 * np.linalg.norm(F))


def test_the_tare_removes_the_share_of_the_tables_weight_the_robot_carries():
    scene = TableCarryScene()
    scene.reset()  # the person holds the far end: the robot carries part of the 10 kg table
    sensing = WristWrenchSensing(scene)
    m, d = scene.model, scene.data
    for _ in range(300):
        mujoco.mj_step(m, d)
    p_wv, _ = sensing.v_pose()
    raw = sensing.raw_world(p_wv)
    grippers = 2 * 9.81 * m.body_mass[m.site_bodyid[scene.ft_sites[0]]]
    table = 9.81 * m.body_subtreemass[scene.table_body]
    assert -(grippers + table) < raw[2] < -grippers - 5.0, raw  # a downward load of part of the table
    for _ in range(100):
        mujoco.mj_step(m, d)
        sensing.tare_sample()
    sensing.tare()
    np.testing.assert_allclose(sensing.h_g0[2], raw[2], rtol=0.05)
    h_v, _, _ = sensing.measure()
    assert np.linalg.norm(h_v[:3]) < 0.5 and np.linalg.norm(h_v[3:]) < 0.2


@pytest.mark.parametrize("yaw", [0.0, 0.9, -2.5])
def test_the_fast_measure_equals_the_reference(yaw):
    """WristWrenchSensing.measure (Python floats, per tick) equals measure_reference (numpy) to rounding."""
    scene = _held_scene(yaw)
    sensing = WristWrenchSensing(scene)
    _settle(scene, sensing, n=100)
    scene.data.xfrc_applied[scene.table_body] = [5.0, -3.0, 2.0, 0.5, 0.2, -0.4]
    _settle(scene, sensing, n=30, tare=False)
    for a, b in zip(sensing.measure(), sensing.measure_reference(), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-10)
    assert np.abs(sensing.measure()[0]).max() > 0.1


def test_the_pair_equals_two_readings_bitwise():
    """wrench_v_pair (one evaluation of the frames, the per-tick path of a noisy sensor) gives exactly what
    wrench_v gives without and with the reading error, and its force-only exact part is the first three."""
    scene = _held_scene(0.7)
    sensing = WristWrenchSensing(scene)
    _settle(scene, sensing, n=100)
    scene.data.xfrc_applied[scene.table_body] = [5.0, -3.0, 2.0, 0.5, 0.2, -0.4]
    _settle(scene, sensing, n=30, tare=False)
    err = np.random.default_rng(3).normal(scale=0.5, size=12).tolist()
    exact = sensing.wrench_v()
    sensing.reading_error = err
    noisy = sensing.wrench_v()
    sensing.reading_error = None
    assert sensing.wrench_v_pair(err) == (exact, noisy)
    assert sensing.wrench_v_pair(err, force_only=True) == (exact[:3], noisy)
    assert noisy != exact
