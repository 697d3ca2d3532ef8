"""controller.controller_base: what both controllers share (input guards, the held relative pose, reset, the
fallback of a singular configuration), checked through the controllers."""

from __future__ import annotations

import numpy as np
import pytest
from test_vkc_controller import DT, relative_error, v_pose

from controller import (
    AdmittanceTask,
    ControllerConfig,
    InputError,
    MasterSlaveController,
    PoseTask,
    RelativePose,
    TaskError,
    VelocityTask,
    VKCController,
)
from controller.tasks import trusted_velocity_task
from controller.vkc import relative_pose


def test_bad_input_raises_clear_errors(kin, ctrl):
    T_wv, T_tv = v_pose(kin, kin.home)
    task = PoseTask(T_wv[:3, 3], T_tv[:3, :3])
    q = kin.home.copy()
    q[5] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        ctrl.step(q, task, DT)
    with pytest.raises(InputError, match="shape"):
        ctrl.step(kin.home[:16], task, DT)
    with pytest.raises(TaskError, match=r"dict.*PoseTask, VelocityTask, AdmittanceTask"):
        ctrl.step(kin.home, {"p": 1}, DT)
    with pytest.raises(InputError, match="dt"):
        ctrl.step(kin.home, task, 0.0)
    with pytest.raises(InputError, match="dt"):
        ctrl.step(kin.home, task, float("inf"))
    with pytest.raises(InputError, match="non-finite"):
        PoseTask([np.inf, 0, 0], np.eye(3))
    with pytest.raises(InputError):
        VelocityTask(np.zeros(5))


def test_task_relative_pose_overrides_the_held_one(kin, ctrl):
    s = kin.compute(kin.home)
    p12, R12 = relative_pose(s.T_te1, s.T_te2)
    target = RelativePose(p12 + np.array([0.0, 0.01, 0.0]), R12)
    q = kin.home.copy()
    for _ in range(400):
        cmd = ctrl.step(q, VelocityTask(np.zeros(6), relative=target), DT)
        q = q + cmd.qdot * DT
    assert ctrl.relative_pose is target
    ep, _ = relative_error(kin, q, target)
    assert ep < 1e-5
    assert np.all(np.abs(cmd.base_velocity) < 1e-6)


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_singular_arms_give_finite_commands_and_measures(kin, cls):
    """At q = 0 both arms are stretched (J Jᵀ singular): no NaN anywhere, manipulability exactly 0."""
    ctrl = cls(kin, ControllerConfig())
    q = np.zeros(17)
    ctrl.reset(q)
    cmd = ctrl.step(q, VelocityTask(np.full(6, 0.1)), DT)
    values = [cmd.manipulability_left, cmd.vkc_manipulability_left, cmd.dual_arm_manipulability]
    assert np.all(np.isfinite(cmd.qdot)) and np.all(np.isfinite(values))
    assert cmd.manipulability_left == pytest.approx(0.0, abs=1e-12)
    assert isinstance(cmd.status, str)


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_reset_restores_the_initial_solver_state_bitwise(kin, cls):
    """Two runs from one q0 with one controller object (reset between) equal a fresh controller's, bit for bit,
    although the first run adapted OSQP's ρ and left warm starts."""
    q0 = kin.home.copy()
    T_wv0, T_tv0 = v_pose(kin, q0)

    def run(c):
        c.reset(q0)
        q, out = q0.copy(), []
        for i in range(150):
            task = PoseTask(T_wv0[:3, 3] + [0.2 * np.sin(0.05 * i), 0.1, 0.0], T_tv0[:3, :3])
            cmd = c.step(q, task, DT)
            q = q + cmd.qdot * DT
            out.append(cmd.qdot)
        return np.array(out)

    c = cls(kin, ControllerConfig())
    first = run(c)
    second = run(c)
    fresh = run(cls(kin, ControllerConfig()))
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(first, fresh)


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_issue_11_reproducer_2_absurd_references_never_reach_the_solver(kin, cls, capfd):
    """VelocityTask([1e31, 0, 0, 0, 0, 0]) raised a bare OSQPException and OSQP printed "ERROR in validate_data";
    references of 1e25 spoiled the next good tick. Now the task refuses values beyond ±1e6 by name, the controller
    clips any twist beyond ``reference_twist_limit`` (and says so), OSQP prints nothing, the next tick is as good
    as a fresh controller's."""
    with pytest.raises(InputError, match=r"VelocityTask\.V_bv has the absurd value 1e\+31"):
        VelocityTask([1e31, 0, 0, 0, 0, 0])
    q = kin.home.copy()
    ctrl, fresh = cls(kin), cls(kin)
    ctrl.reset(q)
    fresh.reset(q)
    good = VelocityTask([0.1, 0.0, 0.0, 0.0, 0.0, 0.1])
    for _ in range(3):
        ctrl.step(q, good, DT)
        fresh.step(q, good, DT)
    lin, ang = ctrl.config.reference_twist_limit
    for bad in (
        VelocityTask([1e6, 0, 0, 0, 0, -1e6]),
        AdmittanceTask([0, 0, 1e6, 1e6, 0, 0]),
        PoseTask(v_pose(kin, q)[0][:3, 3] + [-1e6, 0, 0], np.eye(3)),
        trusted_velocity_task(np.array([1e31, 0, 0, 0, 0, 0])),  # past the constructor's checks
    ):
        cmd = ctrl.step(q, bad, DT)
        assert cmd.ok and f"task reference clipped to {lin:g} m/s, {ang:g} rad/s" in cmd.status
        assert np.all(np.abs(cmd.qdot) <= kin.v_max + 1e-9)
        after, reference = ctrl.step(q, good, DT), fresh.step(q, good, DT)
        assert after.ok and after.status == "ok"
        np.testing.assert_allclose(after.qdot, reference.qdot, atol=2e-5)
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_a_non_finite_trusted_task_fails_safely(kin, cls):
    """The trusted (unchecked) constructors promise finite values; if one breaks that promise the QP data guard
    turns it into a failed tick with the fallback, not an exception."""
    ctrl = cls(kin)
    q = kin.home.copy()
    ctrl.reset(q)
    ok = ctrl.step(q, VelocityTask([0.1, 0, 0, 0, 0, 0]), DT)
    cmd = ctrl.step(q, trusted_velocity_task(np.array([np.inf, 0, 0, 0, 0, 0])), DT)
    assert not cmd.ok and "invalid QP data" in cmd.status and "last command × 0.5" in cmd.status
    np.testing.assert_allclose(cmd.qdot, 0.5 * ok.qdot)
    assert ctrl.step(q, VelocityTask([0.1, 0, 0, 0, 0, 0]), DT).ok
