"""controller.tick: the per-tick fast path equals the readable reference path (kinematics + vkc + the generic rows)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import AdmittanceTask, ControllerConfig, PoseTask, RobotKinematics, VelocityTask
from controller.kinematics import default_model_path
from controller.rotations import exp_map
from controller.tick import TickKinematics, matmul3, matvec3, trace_contraction
from controller.vkc import VirtualKinematicChain, virtual_end_effector
from controller.vkc_controller import task_rows, vkc_task_rows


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
def test_vkc_task_rows_equal_the_generic_rows_with_C(kin, feedforward):
    """The VKC controller's closed-form task rows (Python lists) equal :func:`task_rows` with ``J_v = C`` and
    ``J_ω = [0 | 0 | J_ang]`` for every task type."""
    config = ControllerConfig(feedforward=feedforward, gain_translation=2.0, gain_orientation=3.0)
    vkc = VirtualKinematicChain.from_kinematics(kin)
    tk = TickKinematics(kin, vkc.T_bt)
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


def _T(R, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _rotated_torso_model(tmp_path) -> RobotKinematics:
    """The PR2 model with the torso lift link turned by 0.3 rad about (0, 0.6, 0.8) on the base."""
    half = 0.15
    quat = (math.cos(half), 0.0, 0.6 * math.sin(half), 0.8 * math.sin(half))
    text = default_model_path().read_text()
    old = '<body name="torso_lift_link" pos="-0.05 0 0.939675">'
    assert old in text
    text = text.replace(old, old[:-1] + f' quat="{" ".join(repr(x) for x in quat)}">')
    path = tmp_path / "pr2_rotated_torso.xml"
    path.write_text(text)
    return RobotKinematics.from_mjcf(path)


def test_tick_with_a_rotated_torso_equals_the_reference(tmp_path):
    """Torso axes ≠ base axes (not the PR2, but allowed by the model): the tick rotates its base-frame results."""
    kin = _rotated_torso_model(tmp_path)
    vkc = VirtualKinematicChain.from_kinematics(kin)
    assert np.abs(vkc.T_bt[:3, :3] - np.eye(3)).max() > 0.1
    tk = TickKinematics(kin, vkc.T_bt)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = kin.random_configuration(rng)
        t = tk.compute(q)
        s = kin.compute(q)
        T_tv = virtual_end_effector(s.T_te1, s.T_te2)
        st = vkc.compute(q[:3], T_tv)
        np.testing.assert_allclose(t.J_te1, s.J_te1, atol=1e-13)
        np.testing.assert_allclose(t.J_te2, s.J_te2, atol=1e-13)
        np.testing.assert_allclose(t.J_we1, s.J_we1, atol=1e-13)
        np.testing.assert_allclose(t.J_we2, s.J_we2, atol=1e-13)
        np.testing.assert_allclose(t.R_te1, s.T_te1[:3, :3], atol=1e-13)
        np.testing.assert_allclose(t.p_te2, s.T_te2[:3, 3], atol=1e-13)
        np.testing.assert_allclose(t.R_tv, T_tv[:3, :3], atol=1e-12)
        np.testing.assert_allclose(t.p_wv, st.T_wv[:3, 3], atol=1e-12)
        np.testing.assert_allclose(t.R_wv, st.T_wv[:3, :3], atol=1e-12)
        np.testing.assert_allclose(t.chi, st.chi, atol=1e-12)
        np.testing.assert_allclose(t.C, st.C, atol=1e-12)
        np.testing.assert_allclose(t.p_we(1), s.T_we1[:3, 3], atol=1e-13)


def test_trace_contraction_is_the_per_arm_closed_form(kin):
    """Both arms at once (one batched product) equal ``manipulability._trace_contraction`` arm by arm."""
    from controller.manipulability import _trace_contraction

    vkc = VirtualKinematicChain.from_kinematics(kin)
    tk = TickKinematics(kin, vkc.T_bt)
    rng = np.random.default_rng(11)
    for _ in range(10):
        t = tk.compute(kin.random_configuration(rng))
        g = trace_contraction(t.Z)
        np.testing.assert_allclose(g[:7], _trace_contraction(t.J_te1, t.B[:, :7]), atol=1e-12)
        np.testing.assert_allclose(g[7:], _trace_contraction(t.J_te2, t.B[:, 7:]), atol=1e-12)


def test_small_python_products_equal_numpy():
    rng = np.random.default_rng(0)
    A, B, x = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.normal(size=3)
    np.testing.assert_allclose(matmul3(A.tolist(), B.tolist()), A @ B, atol=1e-15)
    np.testing.assert_allclose(matvec3(A.tolist(), x.tolist()), A @ x, atol=1e-15)
