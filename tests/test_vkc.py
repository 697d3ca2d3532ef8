"""controller.vkc: the virtual end-effector, J_tv, C, re-anchoring, and the rows (6), (7), (8), (9), (10)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from oracles import extended_chain_forward  # (pytest puts tests/ on sys.path)

from controller.rotations import exp_map, log_map, quat_from_matrix, quaternion_error
from controller.vkc import (
    VirtualKinematicChain,
    chi_from_pose,
    orientation_rows,
    pose_from_chi,
    relative_pose,
    relative_pose_rows,
    virtual_end_effector,
    vkc_constraint_targets,
    world_translation_rows,
)

H = 1e-6


@pytest.fixture(scope="module")
def vkc(kin):
    return VirtualKinematicChain.from_kinematics(kin)


def _twist_fd(T_of_t):
    """Origin velocity + angular velocity (same axes as T's reference) of a pose trajectory, by central differences."""
    Tp, Tm = T_of_t(H), T_of_t(-H)
    v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * H)
    w = log_map(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * H)
    return np.concatenate((v, w))


def test_virtual_end_effector_is_midpoint_and_halfway_rotation(kin, rng):
    s = kin.compute(kin.random_configuration(rng))
    T = virtual_end_effector(s.T_te1, s.T_te2)
    np.testing.assert_allclose(T[:3, 3], 0.5 * (s.T_te1[:3, 3] + s.T_te2[:3, 3]))
    R1, R2, Rv = s.T_te1[:3, :3], s.T_te2[:3, :3], T[:3, :3]
    np.testing.assert_allclose(log_map(R1.T @ Rv), log_map(Rv.T @ R2), atol=1e-12)  # equal halves
    np.testing.assert_allclose(Rv @ Rv.T, np.eye(3), atol=1e-12)


def test_home_pose_is_far_from_the_wrist_singularity(kin, vkc):
    s = kin.compute(kin.home)
    st = vkc.compute(kin.home[:3], virtual_end_effector(s.T_te1, s.T_te2))
    assert abs(st.chi[4]) < 0.1  # b ≈ 0: v's x axis forward
    assert abs(np.linalg.det(st.J_tv)) == pytest.approx(np.cos(st.chi[4]), rel=1e-9)  # |det J_tv| = cos b


def test_re_anchoring_reproduces_the_measured_pose(kin, vkc, rng):
    for _ in range(10):
        q = kin.random_configuration(rng)
        s = kin.compute(q)
        T_tv = virtual_end_effector(s.T_te1, s.T_te2)
        np.testing.assert_allclose(pose_from_chi(chi_from_pose(T_tv)), T_tv, atol=1e-12)
        st = vkc.compute(q[:3], T_tv)
        np.testing.assert_allclose(st.T_wv, s.T_wt @ T_tv, atol=1e-12)  # T_bt read from the model is right


def test_J_tv_and_C_match_finite_differences(vkc, rng):
    for _ in range(10):
        qb = rng.uniform([-1, -1, -np.pi], [1, 1, np.pi])
        chi = rng.uniform([-0.5] * 3 + [-np.pi, -1.2, -np.pi], [0.5] * 3 + [np.pi, 1.2, np.pi])
        st = vkc.compute(qb, pose_from_chi(chi))
        np.testing.assert_allclose(st.chi, chi, atol=1e-12)
        u = rng.normal(size=9)
        fd = _twist_fd(lambda t, qb=qb, chi=chi, u=u: extended_chain_forward(vkc, qb + t * u[:3], chi + t * u[3:]))
        np.testing.assert_allclose(st.C @ u, fd, atol=1e-7)
        fd_t = _twist_fd(lambda t, chi=chi, u=u: pose_from_chi(chi + t * u[3:]))
        np.testing.assert_allclose(st.J_tv @ u[3:], fd_t, atol=1e-7)


def test_translation_and_orientation_rows_match_finite_differences(vkc, rng):
    qb = np.array([0.4, -0.3, 0.8])
    chi = np.array([0.6, 0.0, -0.25, 0.1, -0.2, 0.3])
    st = vkc.compute(qb, pose_from_chi(chi))
    R_des = exp_map([0.2, -0.1, 0.3]) @ st.T_tv[:3, :3]
    u = rng.normal(size=9)
    A_t, b_t = world_translation_rows(st.C, st.T_wv[:3, 3], st.T_wv[:3, 3] + 0.1, 2.0)
    fd = (
        extended_chain_forward(vkc, qb + H * u[:3], chi + H * u[3:])[:3, 3]
        - extended_chain_forward(vkc, qb - H * u[:3], chi - H * u[3:])[:3, 3]
    )
    np.testing.assert_allclose(A_t @ u, fd / (2 * H), atol=1e-7)
    np.testing.assert_allclose(b_t, 0.2)
    A_o, b_o, err = orientation_rows(st.J_tv, st.T_tv[:3, :3], R_des, 3.0)

    def e(t):
        return quaternion_error(quat_from_matrix(pose_from_chi(chi + t * u[3:])[:3, :3]), quat_from_matrix(R_des))

    np.testing.assert_allclose(A_o @ u[3:], (e(H) - e(-H)) / (2 * H), atol=1e-7)
    np.testing.assert_allclose(b_o, -3.0 * err)


def test_vkc_constraint_moves_the_tools_rigidly_with_v(kin, rng):
    """(8) with the point transfer: if each tool follows its target twist, both keep their pose in v's frame."""
    s = kin.compute(kin.home)
    T_tv = virtual_end_effector(s.T_te1, s.T_te2)
    V = rng.normal(size=6)
    V1, V2 = vkc_constraint_targets(V, T_tv, s.T_te1, s.T_te2)

    def moved(T, t):
        M = np.eye(4)
        M[:3, :3] = exp_map(V[3:] * t)
        Tv = T_tv.copy()
        Tv[:3, :3] = M[:3, :3] @ T_tv[:3, :3]
        Tv[:3, 3] = T_tv[:3, 3] + V[:3] * t
        return Tv @ np.linalg.inv(T_tv) @ T  # tool rigidly attached to v

    np.testing.assert_allclose(_twist_fd(lambda t: moved(s.T_te1, t)), V1, atol=1e-7)
    np.testing.assert_allclose(_twist_fd(lambda t: moved(s.T_te2, t)), V2, atol=1e-7)


def test_relative_pose_rows_match_finite_differences(kin, rng):
    for _ in range(10):
        q = kin.random_configuration(rng)
        s = kin.compute(q)
        p_des = rng.normal(size=3)
        R_des = exp_map(rng.normal(size=3) * 0.3) @ relative_pose(s.T_te1, s.T_te2)[1]
        A, b, err_p, err_o = relative_pose_rows(s.J_te1, s.J_te2, s.T_te1, s.T_te2, p_des, R_des, 10.0, 5.0)
        qd = np.concatenate((np.zeros(3), rng.normal(size=14)))

        def f(t, q=q, qd=qd, p_des=p_des, R_des=R_des):
            st = kin.compute(q + t * qd)
            p12, R12 = relative_pose(st.T_te1, st.T_te2)
            return np.concatenate((p12 - p_des, quaternion_error(quat_from_matrix(R12), quat_from_matrix(R_des))))

        np.testing.assert_allclose(A @ qd[3:], (f(H) - f(-H)) / (2 * H), atol=2e-7)
        np.testing.assert_allclose(b, np.concatenate((-10 * err_p, -5 * err_o)))
        np.testing.assert_allclose(f(0.0), np.concatenate((err_p, err_o)), atol=1e-12)
        # the relative pose does not depend on the base
        qb = q.copy()
        qb[:3] += [1.0, -2.0, 0.5]
        sb = kin.compute(qb)
        np.testing.assert_allclose(relative_pose(sb.T_te1, sb.T_te2)[0], relative_pose(s.T_te1, s.T_te2)[0], atol=1e-12)


# --------------------------------------------------------------------------- the block (8), per robot and backend
TIAGO = Path(__file__).resolve().parents[1] / "vkc_gym" / "assets" / "tiago_dual.xml"
BLOCK_TOL = 1e-12


@pytest.fixture(scope="module", params=["pr2", "tiago_dual"])
def robot_kin(request, kin):
    from controller import RobotKinematics

    return kin if request.param == "pr2" else RobotKinematics.from_mjcf(TIAGO)


def test_8_equals_the_rigid_transfer_and_finite_differences_on_both_robots(robot_kin, rng):
    """:func:`vkc_constraint_8` against the readable rigid-body transfer ``[v + ω × (t_tei − t_tv); ω]``
    (``tests/oracles.py``) to 1e-12, and against central differences of tools carried rigidly
    by a moving v, at random configurations and twists."""
    from oracles import transfer_twist  # (pytest puts tests/ on sys.path)

    from controller.vkc import vkc_constraint_8

    k = robot_kin
    for _ in range(10):
        s = k.compute(k.random_configuration(rng, margin=0.1))
        T_tv = virtual_end_effector(s.T_te1, s.T_te2)
        V = rng.normal(size=6)
        rows = np.array(vkc_constraint_8(V, T_tv[:3, 3], s.T_te1[:3, 3], s.T_te2[:3, 3]))
        for i, T in enumerate((s.T_te1, s.T_te2)):
            ref = transfer_twist(V, T[:3, 3] - T_tv[:3, 3])
            assert np.abs(rows[6 * i : 6 * i + 6] - ref).max() <= BLOCK_TOL * max(1.0, np.abs(ref).max())

            def moved(t, T=T, T_tv=T_tv, V=V):
                Tv = T_tv.copy()
                Tv[:3, :3] = exp_map(V[3:] * t) @ T_tv[:3, :3]
                Tv[:3, 3] = T_tv[:3, 3] + V[:3] * t
                return Tv @ np.linalg.inv(T_tv) @ T

            np.testing.assert_allclose(_twist_fd(moved), rows[6 * i : 6 * i + 6], atol=1e-7)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_8_is_what_each_backend_writes_into_qp2(robot_kin, backend):
    """Through the per-tick QP-data entry point: QP 2's rows 0-11 (``l = u``) as each backend wrote them equal
    :func:`vkc_constraint_8` of that tick's ``χ̇`` (the command's), ``J_tv`` and the tool and v origins, to 1e-12,
    over a moving pose task."""
    from controller import ControllerConfig, PoseTask, VKCController, native
    from controller.tick import TickKinematics
    from controller.vkc import vkc_constraint_8

    if backend == "compiled" and not native.AVAILABLE:
        pytest.skip(native.UNAVAILABLE_REASON)
    k = robot_kin
    ctrl = VKCController(k, ControllerConfig(backend=backend))
    tick = TickKinematics(k, ctrl.vkc.T_bt)
    ctrl.capture_qp_data()
    q = k.home.copy()
    ctrl.reset(q)
    s = k.compute(q)
    T_tv = virtual_end_effector(s.T_te1, s.T_te2)
    p0 = (s.T_wt @ T_tv)[:3, 3]
    for i in range(20):
        cmd = ctrl.step(q, PoseTask(p0 + np.array([0.002, -0.001, 0.0005]) * i, T_tv[:3, :3]), 0.005)
        assert cmd.ok, cmd.status
        d = ctrl.qp_data(cmd)
        t = tick.compute(q)
        chi = cmd.vkc_velocity
        V = (*chi[:3], *(np.array(t.J_ang) @ chi[3:]))
        expect = np.array(vkc_constraint_8(V, cmd._tick.tv, cmd._tick.t1, cmd._tick.t2))
        qp2 = d["qp2"]
        np.testing.assert_array_equal(qp2["l"][:12], qp2["u"][:12])
        assert np.abs(qp2["l"][:12] - expect).max() <= BLOCK_TOL
        q = q + cmd.qdot * 0.005


# ------------------------------------------------------------------ the block (9)-(10), per robot and backend
def _relative_reference(T1, T2):
    """``(R_1ᵀ(p_2 − p_1), R_1ᵀ R_2)`` in numpy: the readable reference of (9)'s relative pose."""
    return T1[:3, :3].T @ (T2[:3, 3] - T1[:3, 3]), T1[:3, :3].T @ T2[:3, :3]


def test_9_10_equal_their_references_and_finite_differences_on_both_robots(robot_kin, rng):
    """:func:`relative_position_9` against ``R_1ᵀ(p_2 − p_1)`` to 1e-12; the per-tick rows
    (:func:`~controller.rows.relative_rows`, what the Python path writes) against the readable
    :func:`relative_pose_rows` to 1e-12, and those against central differences of the numpy relative pose."""
    from controller.rows import relative_rows
    from controller.tick import TickKinematics
    from controller.vkc import relative_position_9

    k = robot_kin
    tick = TickKinematics(k, VirtualKinematicChain.from_kinematics(k).T_bt)
    n = k.n_arm
    for _ in range(10):
        q = k.random_configuration(rng, margin=0.1)
        s = k.compute(q)
        p_ref, R_ref = _relative_reference(s.T_te1, s.T_te2)
        p12 = relative_position_9(s.T_te1[:3, :3].tolist(), s.T_te1[:3, 3], s.T_te2[:3, 3])
        assert np.abs(np.array(p12) - p_ref).max() <= BLOCK_TOL
        p_des = p_ref + rng.normal(scale=0.01, size=3)
        R_des = exp_map(rng.normal(size=3) * 0.1) @ R_ref
        A, b, err_p, err_o = relative_pose_rows(s.J_te1, s.J_te2, s.T_te1, s.T_te2, p_des, R_des, 10.0, 5.0)
        t = tick.compute(q)
        A_f, b_f, ep_f, eo_f = relative_rows(t, p_des.tolist(), quat_from_matrix(R_des).tolist(), 10.0, 5.0)
        assert np.abs(np.array(A_f) - A).max() <= BLOCK_TOL
        assert np.abs(np.array(b_f) - b).max() <= BLOCK_TOL
        assert max(np.abs(np.array(ep_f) - err_p).max(), np.abs(np.array(eo_f) - err_o).max()) <= BLOCK_TOL
        qd = rng.normal(size=2 * n)

        def f(h, q=q, qd=qd, p_des=p_des, R_des=R_des):
            st = k.compute(np.concatenate((q[:3], q[3:] + h * qd)))
            p, R = _relative_reference(st.T_te1, st.T_te2)
            return np.concatenate((p - p_des, quaternion_error(quat_from_matrix(R), quat_from_matrix(R_des))))

        np.testing.assert_allclose(A @ qd, (f(H) - f(-H)) / (2 * H), atol=2e-7)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_9_10_are_what_each_backend_writes_into_qp2(robot_kin, backend):
    """Through the per-tick QP-data entry point: QP 2's relative-pose rows 12-17 (their ``A`` block over the arm
    joints, ``l = u``) as each backend wrote them equal :func:`~controller.rows.relative_rows` of that tick's
    measured pose against the held one, and the command's relative translation error equals
    :func:`relative_position_9` minus the held ``p_12``, to 1e-12, over a moving pose task."""
    import scipy.sparse as sp

    from controller import ControllerConfig, PoseTask, VKCController, native
    from controller.rows import relative_rows
    from controller.tick import TickKinematics
    from controller.vkc import relative_position_9

    if backend == "compiled" and not native.AVAILABLE:
        pytest.skip(native.UNAVAILABLE_REASON)
    k = robot_kin
    ctrl = VKCController(k, ControllerConfig(backend=backend))
    c = ctrl.config
    tick = TickKinematics(k, ctrl.vkc.T_bt)
    ctrl.capture_qp_data()
    q = k.home.copy()
    ctrl.reset(q)
    held = ctrl.relative_pose
    s = k.compute(q)
    T_tv = virtual_end_effector(s.T_te1, s.T_te2)
    p0 = (s.T_wt @ T_tv)[:3, 3]
    m = 2 * k.n_arm
    for i in range(20):
        cmd = ctrl.step(q, PoseTask(p0 + np.array([0.002, -0.001, 0.0005]) * i, T_tv[:3, :3]), 0.005)
        assert cmd.ok and "clipped" not in cmd.status, cmd.status
        t = tick.compute(q)
        A, b, err_p, _ = relative_rows(
            t,
            held.p_e1e2.tolist(),
            quat_from_matrix(held.R_e1e2).tolist(),
            c.gain_relative_translation,
            c.gain_relative_orientation,
        )
        qp2 = ctrl.qp_data(cmd)["qp2"]
        A2 = sp.csc_matrix((qp2["A"], qp2["A_indices"], qp2["A_indptr"]), shape=(qp2["l"].size, qp2["x"].size))
        assert np.abs(A2.toarray()[12:18, :m] - A).max() <= BLOCK_TOL
        np.testing.assert_array_equal(qp2["l"][12:18], qp2["u"][12:18])
        assert np.abs(qp2["l"][12:18] - np.array(b)).max() <= BLOCK_TOL
        p12 = relative_position_9(t.R1, t.t1, t.t2)
        assert np.abs(cmd.relative_translation_error - (np.array(p12) - held.p_e1e2)).max() <= BLOCK_TOL
        assert np.abs(np.array(err_p) - cmd.relative_translation_error).max() <= BLOCK_TOL
        q = q + cmd.qdot * 0.005
