"""controller.rows: the VKC controller's fast task and relative rows equal the generic/readable forms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller import AdmittanceTask, ControllerConfig, PoseTask, VelocityTask
from controller.rotations import exp_map, quat_from_matrix
from controller.rows import relative_rows, task_rows, vkc_task_rows
from controller.tick import TickKinematics
from controller.vkc import VirtualKinematicChain, relative_pose_rows


@pytest.fixture
def tk(kin) -> TickKinematics:
    return TickKinematics(kin, VirtualKinematicChain.from_kinematics(kin).T_bt)


def _tasks(rng, T_wv, T_tv):
    yield PoseTask(
        T_wv[:3, 3] + rng.normal(scale=0.2, size=3),
        exp_map(rng.normal(scale=0.5, size=3)) @ T_tv[:3, :3],
        v_wv=rng.normal(size=3),
        omega_tv=rng.normal(size=3),
    )
    yield VelocityTask(rng.normal(size=6))
    yield AdmittanceTask(rng.normal(scale=[20, 20, 20, 3, 3, 3]))


@pytest.mark.parametrize("feedforward", [False, True])
def test_vkc_task_rows_equal_the_generic_rows_with_C(kin, tk, feedforward):
    """The VKC controller's closed-form task rows (Python lists) equal :func:`task_rows` with ``J_v = C`` and
    ``J_ω = [0 | 0 | J_ang]`` for every task type."""
    config = ControllerConfig(feedforward=feedforward, gain_translation=2.0, gain_orientation=3.0)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = kin.random_configuration(rng)
        t = tk.compute(q)
        J_omega = np.zeros((3, 9))
        J_omega[:, 6:] = t.J_tv_ang
        for task in _tasks(rng, _T(t.R_wv, t.p_wv), _T(t.R_tv, t.p_tv)):
            A_ref, b_ref, et_ref, eo_ref = task_rows(task, config, t.C, J_omega, t.p_wv, t.R_wv, t.Q_tv, t.R_wb)
            A, b, et, eo = vkc_task_rows(task, config, t)
            np.testing.assert_allclose(np.array(A), A_ref, atol=1e-13)
            np.testing.assert_allclose(b, b_ref, atol=1e-12)
            np.testing.assert_allclose(et, et_ref, atol=1e-14)
            np.testing.assert_allclose(eo, eo_ref, atol=1e-14)


def test_relative_rows_equal_the_readable_relative_pose_rows(kin, tk):
    """The relative-pose rows (9-10) from a Tick equal :func:`controller.vkc.relative_pose_rows`."""
    rng = np.random.default_rng(99)
    for _ in range(10):
        q = kin.random_configuration(rng)
        t = tk.compute(q)
        s = kin.compute(q)
        R_des = exp_map(rng.normal(size=3))
        p_des = rng.normal(size=3)
        A_ref, b_ref, _, _ = relative_pose_rows(s.J_te1, s.J_te2, s.T_te1, s.T_te2, p_des, R_des, 3.0, 4.0)
        A, b, _, _ = relative_rows(t, p_des, tuple(quat_from_matrix(R_des)), 3.0, 4.0)
        np.testing.assert_allclose(A, A_ref, atol=1e-13)
        np.testing.assert_allclose(b, b_ref, atol=1e-13)


def _T(R, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


# ------------------------------------------------------------ the block (6)-(7), per robot: the readable rows
TIAGO = Path(__file__).resolve().parents[1] / "vkc_gym" / "assets" / "tiago_dual.xml"
BLOCK_TOL = 1e-12


@pytest.mark.parametrize("robot", ["pr2", "tiago_dual"])
@pytest.mark.parametrize("feedforward", [False, True])
def test_pose_task_rows_equal_the_readable_6_and_7(kin, robot, feedforward):
    """The pose task's rows of :func:`task_rows` and :func:`vkc_task_rows` (what both controllers' Python paths
    write) equal the readable (7) :func:`~controller.vkc.world_translation_rows` and (6)
    :func:`~controller.vkc.orientation_rows` of the extended chain's ``C`` and ``J_tv`` (the Pinocchio model of
    :class:`~controller.vkc.VirtualKinematicChain`), to 1e-12, with and without feed-forward."""
    from controller import RobotKinematics
    from controller.vkc import orientation_rows, virtual_end_effector, world_translation_rows

    k = kin if robot == "pr2" else RobotKinematics.from_mjcf(TIAGO)
    chain = VirtualKinematicChain.from_kinematics(k)
    tick = TickKinematics(k, chain.T_bt)
    config = ControllerConfig(feedforward=feedforward, gain_translation=2.0, gain_orientation=3.0)
    rng = np.random.default_rng(9)
    for _ in range(10):
        q = k.random_configuration(rng, margin=0.1)
        s = k.compute(q)
        st = chain.compute(q[:3], virtual_end_effector(s.T_te1, s.T_te2))
        t = tick.compute(q)
        task = next(_tasks(rng, st.T_wv, st.T_tv))
        A_t, b_t = world_translation_rows(
            st.C, st.T_wv[:3, 3], task.p_wv, config.gain_translation, task.v_wv if feedforward else None
        )
        A_o, b_o, err_o = orientation_rows(
            st.J_tv, st.T_tv[:3, :3], task.R_tv, config.gain_orientation, task.omega_tv if feedforward else None
        )
        J_omega = np.zeros((3, 9))
        J_omega[:, 3:] = st.J_tv[3:]
        generic = task_rows(task, config, st.C, J_omega, st.T_wv[:3, 3], st.T_wv[:3, :3], t.Q_tv, t.R_wb)
        for A, b, _, eo in (generic, vkc_task_rows(task, config, t)):
            A, b = np.array(A), np.array(b)
            assert np.abs(A[:3] - A_t).max() <= BLOCK_TOL
            assert np.abs(b[:3] - b_t).max() <= BLOCK_TOL * max(1.0, np.abs(b_t).max())
            assert np.abs(A[3:, :3]).max() == 0.0  # the base does not turn v relative to the torso
            assert np.abs(A[3:, 3:] - A_o).max() <= BLOCK_TOL
            assert np.abs(b[3:] - b_o).max() <= BLOCK_TOL * max(1.0, np.abs(b_o).max())
            assert np.abs(np.array(eo) - err_o).max() <= BLOCK_TOL


@pytest.mark.parametrize("robot", ["pr2", "tiago_dual"])
@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_6_and_7_are_what_each_backend_writes_into_qp1(kin, robot, backend):
    """Through the per-tick QP-data entry point: QP 1's task rows 0-5 (their ``A`` block over ``[q̇_b, χ̇]``,
    ``l = u``) as each backend wrote them equal the readable (7) and (6) of that tick (a differential base's base
    columns in its own axes, ``A[:, :2] R_z(ψ)``), to 1e-12, over a moving pose task with feed-forward."""
    import scipy.sparse as sp

    from controller import RobotKinematics, VKCController, native
    from controller.vkc import orientation_rows, virtual_end_effector, world_translation_rows

    if backend == "compiled" and not native.AVAILABLE:
        pytest.skip(native.UNAVAILABLE_REASON)
    k = kin if robot == "pr2" else RobotKinematics.from_mjcf(TIAGO)
    ctrl = VKCController(k, ControllerConfig(backend=backend, feedforward=True))
    c = ctrl.config
    ctrl.capture_qp_data()
    q = k.home_configuration((0.1, -0.2, 0.4))
    ctrl.reset(q)
    s = k.compute(q)
    T_tv = virtual_end_effector(s.T_te1, s.T_te2)
    p0 = (s.T_wt @ T_tv)[:3, 3]
    for i in range(20):
        v = np.array([0.02, -0.01, 0.005])
        task = PoseTask(p0 + v * i * 0.005, exp_map([0.0, 0.0, 0.01 * i]) @ T_tv[:3, :3], v_wv=v, omega_tv=[0, 0, 2.0])
        cmd = ctrl.step(q, task, 0.005)
        assert cmd.ok and "clipped" not in cmd.status, cmd.status
        s = k.compute(q)
        st = ctrl.vkc.compute(q[:3], virtual_end_effector(s.T_te1, s.T_te2))
        A_t, b_t = world_translation_rows(st.C, st.T_wv[:3, 3], task.p_wv, c.gain_translation, task.v_wv)
        A_o, b_o, _ = orientation_rows(st.J_tv, st.T_tv[:3, :3], task.R_tv, c.gain_orientation, task.omega_tv)
        A_ref = np.zeros((6, 9))
        A_ref[:3] = A_t
        A_ref[3:, 3:] = A_o
        if k.base_type == "differential":
            cy, sy = np.cos(q[2]), np.sin(q[2])
            A_ref[:, :2] = A_ref[:, :2] @ np.array([[cy, -sy], [sy, cy]])
        qp1 = ctrl.qp_data(cmd)["qp1"]
        A1 = sp.csc_matrix((qp1["A"], qp1["A_indices"], qp1["A_indptr"]), shape=(qp1["l"].size, qp1["x"].size))
        assert np.abs(A1.toarray()[:6, :9] - A_ref).max() <= BLOCK_TOL
        np.testing.assert_array_equal(qp1["l"][:6], qp1["u"][:6])
        assert np.abs(qp1["l"][:6] - np.concatenate((b_t, b_o))).max() <= BLOCK_TOL
        q = q + cmd.qdot * 0.005
