"""controller.master_slave: the Table 3 baseline tracks the same references as the VKC controller."""

from __future__ import annotations

import numpy as np
import pytest

from controller import (
    ControllerConfig,
    InputError,
    MasterSlaveController,
    PoseTask,
    TaskError,
    VelocityTask,
    VKCController,
)
from controller.rotations import exp_map, log_map
from controller.vkc import virtual_end_effector

DT = 0.005


def v_pose(kin, q):
    s = kin.compute(q)
    T_tv = virtual_end_effector(s.T_te1, s.T_te2)
    return s.T_wt @ T_tv, T_tv


@pytest.mark.parametrize("master", ["left", "right"])
def test_pose_error_decays_at_the_commanded_rate(kin, master):
    k = 1.5
    ctrl = MasterSlaveController(kin, ControllerConfig(gain_translation=k, gain_orientation=k), master=master)
    q = kin.home.copy()
    ctrl.reset(q)
    T_wv, T_tv = v_pose(kin, q)
    task = PoseTask(T_wv[:3, 3] + [0.04, -0.03, 0.02], exp_map([0.05, -0.04, 0.06]) @ T_tv[:3, :3])
    e_t, e_o, rel = [], [], []
    for _ in range(int(1.0 / DT)):
        cmd = ctrl.step(q, task, DT)
        assert cmd.ok, cmd.status
        e_t.append(np.linalg.norm(cmd.translation_error))
        e_o.append(np.linalg.norm(cmd.orientation_error))
        rel.append(np.linalg.norm(cmd.relative_translation_error))
        q = q + cmd.qdot * DT
    t = np.arange(len(e_t)) * DT
    expected = -np.log(1 - k * DT) / DT
    assert -np.polyfit(t, np.log(e_t), 1)[0] == pytest.approx(expected, rel=0.02)
    assert -np.polyfit(t, np.log(e_o), 1)[0] == pytest.approx(expected, rel=0.02)
    assert max(rel) < 1e-4
    np.testing.assert_allclose(cmd.vkc_velocity, 0)
    assert cmd.qp2_status == "not used"


def test_velocity_task_realises_the_same_twist_as_the_vkc_controller(kin):
    q0 = kin.home_configuration((0.2, 0.1, -0.4))
    V = np.array([0.04, 0.03, -0.02, 0.05, 0.08, -0.1])
    h = 1e-5
    twists = []
    for cls in (VKCController, MasterSlaveController):
        ctrl = cls(kin, ControllerConfig())
        ctrl.reset(q0)
        cmd = ctrl.step(q0, VelocityTask(V), DT)
        assert cmd.ok
        T0, _ = v_pose(kin, q0)
        T1, _ = v_pose(kin, q0 + cmd.qdot * h)
        R_wb = kin.compute(q0).T_wb[:3, :3]
        twists.append(
            np.concatenate((R_wb.T @ (T1[:3, 3] - T0[:3, 3]), R_wb.T @ log_map(T1[:3, :3] @ T0[:3, :3].T))) / h
        )
    np.testing.assert_allclose(twists[0], V, atol=2e-4)
    np.testing.assert_allclose(twists[1], V, atol=2e-4)


def sinusoid(t, amplitude):
    """The Sec. 6.1 6-D sinusoidal V_bv* (our amplitudes/frequencies; the paper does not print its own)."""
    amp = amplitude * np.array([0.05, 0.05, 0.02, 0.05, 0.05, 0.05])
    freq = np.array([0.5, 0.4, 0.6, 0.3, 0.7, 0.45])
    return amp * np.sin(freq * t + np.arange(6.0))


def run_sinusoid(kin, cls, amplitude=2.0, seconds=6.0):
    ctrl = cls(kin, ControllerConfig())
    q = kin.home.copy()
    ctrl.reset(q)
    diff, dual, rel = [], [], []
    for i in range(int(seconds / DT)):
        cmd = ctrl.step(q, VelocityTask(sinusoid(i * DT, amplitude)), DT)
        assert cmd.ok, cmd.status
        q = q + cmd.qdot * DT
        diff.append(abs(cmd.manipulability_left - cmd.manipulability_right))
        dual.append(cmd.dual_arm_manipulability)
        rel.append(np.linalg.norm(cmd.relative_translation_error))
    return np.mean(diff), np.std(dual), max(rel)


def test_sec_6_1_sinusoid_manipulability_divergence_is_measured(kin):
    """Measured, not assumed (numbers in the controller report). With equal weights Q_b = Q_χ = W = 1 and the same
    V_bv*, the VKC controller lets the arms absorb more of the twist than the master-slave one (whose base takes
    most of the yaw), and its two arms' Yoshikawa measures diverge MORE — the opposite of the paper's Fig. 3. Here we
    assert what holds either way: both track the twist with the closed chain intact, and the divergence is finite and
    non-zero for both, so that the comparison is meaningful."""
    d_vkc, s_vkc, r_vkc = run_sinusoid(kin, VKCController)
    d_ms, s_ms, r_ms = run_sinusoid(kin, MasterSlaveController)
    assert r_vkc < 1e-4 and r_ms < 1e-4
    assert 0 < d_ms and 0 < d_vkc
    assert np.isfinite([d_vkc, d_ms, s_vkc, s_ms]).all()


def test_bad_master_and_bad_task_are_refused(kin):
    with pytest.raises(InputError, match="master"):
        MasterSlaveController(kin, ControllerConfig(), master="both")
    ctrl = MasterSlaveController(kin, ControllerConfig())
    with pytest.raises(TaskError, match="str"):
        ctrl.step(kin.home, "go", DT)


def test_failed_solve_falls_back_safely(kin):
    ctrl = MasterSlaveController(kin, ControllerConfig())
    q = kin.home.copy()
    ctrl.reset(q)
    good = ctrl.step(q, VelocityTask(np.full(6, 0.05)), DT)
    ctrl.set_config(ctrl.config.replace(max_iter=1))
    bad = ctrl.step(q, VelocityTask(np.full(6, -0.08)), DT)  # new data: one iteration cannot solve it
    assert not bad.ok and bad.status.startswith("qp failed")
    np.testing.assert_allclose(bad.qdot, 0.5 * good.qdot)
