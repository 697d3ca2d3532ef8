"""controller.controller_base: what both controllers share (input guards, the held relative pose, reset, the
fallback of a singular configuration), checked through the controllers."""

from __future__ import annotations

import copy
import pickle
from pathlib import Path

import numpy as np
import pytest
from test_vkc_controller import DT, relative_error, v_pose

from controller import (
    AdmittanceTask,
    ConfigError,
    ControllerConfig,
    InputError,
    MasterSlaveController,
    PoseTask,
    RelativePose,
    RobotKinematics,
    TaskError,
    VelocityTask,
    VKCController,
    VKCError,
    controller_base,
    native,
)
from controller.tasks import trusted_admittance_task, trusted_pose_task, trusted_velocity_task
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


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_a_robot_with_six_joint_arms_is_controlled_without_code_changes(kin6, cls):
    """The controllers size their QPs from the model: a second robot (6-joint arms) tracks a pose and holds its
    hands' relative pose."""
    ctrl = cls(kin6, ControllerConfig())
    q = kin6.home.copy()
    ctrl.reset(q)
    T_wv, T_tv = v_pose(kin6, q)
    task = PoseTask(T_wv[:3, 3] + [0.05, 0.02, 0.0], T_tv[:3, :3])
    for _ in range(600):
        cmd = ctrl.step(q, task, DT)
        assert cmd.ok, cmd.status
        q = q + cmd.qdot * DT
    assert cmd.qdot.shape == (15,) and cmd.left_arm_velocity.shape == cmd.right_arm_velocity.shape == (6,)
    k, e0 = ctrl.config.gain_translation, np.linalg.norm([0.05, 0.02, 0.0])
    assert np.linalg.norm(cmd.translation_error) < 1.2 * e0 * np.exp(-k * 599 * DT)  # (7): decays at the rate k
    ep, eo = relative_error(kin6, q, ctrl.relative_pose)
    assert ep < 1e-4 and eo < 1e-4


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_a_differential_base_never_moves_sideways(kin, kin_differential, cls):
    """A sideways twist of v at a turned base: the holonomic base slides sideways, the differential one never does
    (to 1e-12), while v still gets the commanded twist (the arms, the yaw and forward motion make it)."""
    sideways = {}
    for robot in (kin, kin_differential):
        ctrl = cls(robot, ControllerConfig())
        q = robot.home_configuration((0.2, -0.1, 0.7))
        ctrl.reset(q)
        T_wv0, _ = v_pose(robot, q)
        worst = 0.0
        for _ in range(100):
            cmd = ctrl.step(q, VelocityTask([0.0, 0.1, 0.0, 0.0, 0.0, 0.0]), DT)
            assert cmd.ok, cmd.status
            c, s = np.cos(q[2]), np.sin(q[2])
            worst = max(worst, abs(-s * cmd.qdot[0] + c * cmd.qdot[1]))
            q = q + cmd.qdot * DT
        sideways[robot.base_type] = worst
        T_wv, _ = v_pose(robot, q)
        R_wb = np.array([[np.cos(0.7), -np.sin(0.7), 0.0], [np.sin(0.7), np.cos(0.7), 0.0], [0.0, 0.0, 1.0]])
        np.testing.assert_allclose(R_wb.T @ (T_wv[:3, 3] - T_wv0[:3, 3]), [0.0, 0.05, 0.0], atol=2e-3)
    assert sideways["holonomic"] > 1e-2
    assert sideways["differential"] < 1e-12


def test_a_differential_base_falls_back_without_sideways_velocity(kin_differential):
    """The fallback (last command × fallback_scale) is clipped in the base axes of this tick's yaw."""
    ctrl = VKCController(kin_differential, ControllerConfig())
    q = kin_differential.home_configuration((0.0, 0.0, 0.3))
    ctrl.reset(q)
    good = ctrl.step(q, VelocityTask([0.2, 0.1, 0.0, 0.0, 0.0, 0.3]), DT)
    assert good.ok and np.linalg.norm(good.base_velocity[:2]) > 1e-2
    q = q.copy()
    q[2] += 0.4  # the base has turned since the last good command
    ctrl.set_config(ctrl.config.replace(max_iter=1))
    bad = ctrl.step(q, VelocityTask([0.0, -0.2, 0.1, 0.0, 0.0, 0.0]), DT)
    assert not bad.ok
    c, s = np.cos(q[2]), np.sin(q[2])
    assert abs(-s * bad.qdot[0] + c * bad.qdot[1]) < 1e-15
    forward = c * good.qdot[0] + s * good.qdot[1]
    assert c * bad.qdot[0] + s * bad.qdot[1] == pytest.approx(0.5 * forward, rel=1e-12)


# ---------------------------------------------------------------------- manipulability gain scaling (issue 12)
def _linear_terms(kin, cls, config, q0, q):
    """The arm joints' linear objective coefficients of the QP that carries the manipulability term, after one
    hold-still tick at ``q`` (reset at ``q0``); the Python backend, whose QP data are readable (the compiled one's
    commands equal its, tests/test_native.py)."""
    from controller.tasks import VelocityTask

    c = cls(kin, config.replace(backend="python"))
    c.reset(q0)
    c.step(q, VelocityTask(np.zeros(6)), 0.005)
    return (c._backend._qp2.q[0:14] if cls is VKCController else c._backend._qp.q[3:17]).copy(), c


def test_reset_scaling_gives_both_controllers_the_same_term_at_reset(kin):
    """With ``manipulability_gain_scaling="reset"`` the two objectives carry ``−λ ∇log V_i`` at reset: the same
    numbers for (12) and (13), ``−λ g`` with ``g = Tr((JJᵀ)⁻¹ ∂J/∂q J)`` (the gradient of log|γ|)."""
    from controller.config import ControllerConfig

    cfg = ControllerConfig(manipulability_gain=0.3, manipulability_gain_scaling="reset")
    q0 = kin.home
    a, c = _linear_terms(kin, VKCController, cfg, q0, q0)
    b, _ = _linear_terms(kin, MasterSlaveController, cfg, q0, q0)
    g = c.tick.trace_contractions(c.tick.compute(q0)).ravel()
    np.testing.assert_allclose(a, -0.3 * g, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(b, -0.3 * g, rtol=1e-9, atol=1e-12)


def test_paper_scaling_is_the_literal_gradient_of_each_measure(kin, rng):
    from controller.config import ControllerConfig
    from controller.manipulability import vkc_manipulability_gradient, yoshikawa_gradient
    from controller.vkc import virtual_end_effector

    cfg = ControllerConfig(manipulability_gain=2.0, manipulability_gain_scaling="paper")
    q0 = kin.home
    q = q0.copy()
    q[3:] += rng.normal(scale=0.02, size=14)
    a, c = _linear_terms(kin, VKCController, cfg, q0, q)
    b, _ = _linear_terms(kin, MasterSlaveController, cfg, q0, q)
    s = kin.compute(q, hessians=True)
    J_tv = c.vkc.compute(q[:3], virtual_end_effector(s.T_te1, s.T_te2)).J_tv
    gv = np.concatenate(
        (vkc_manipulability_gradient(s.J_te1, s.H_te1, J_tv), vkc_manipulability_gradient(s.J_te2, s.H_te2, J_tv))
    )
    gy = np.concatenate((yoshikawa_gradient(s.J_te1, s.H_te1), yoshikawa_gradient(s.J_te2, s.H_te2)))
    np.testing.assert_allclose(a, 2.0 * gv, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(b, 2.0 * gy, rtol=1e-9, atol=1e-14)
    # "reset" away from q0: the paper's term divided by each arm's reset value (2|γ_v0| for (13), |γ_0| for (12))
    cfg_r = cfg.replace(manipulability_gain_scaling="reset")
    ar, _ = _linear_terms(kin, VKCController, cfg_r, q0, q)
    br, _ = _linear_terms(kin, MasterSlaveController, cfg_r, q0, q)
    t0 = c.tick.compute(q0)
    gv0 = np.repeat(np.array(t0.det_list) / t0.det_tv2, 7)
    g0 = np.repeat(np.array(t0.gamma_list), 7)
    np.testing.assert_allclose(ar, 2.0 * gv / (2.0 * gv0), rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(br, 2.0 * gy / g0, rtol=1e-9, atol=1e-14)


def test_unknown_gain_scaling_is_named():
    from controller.config import ControllerConfig
    from controller.errors import ConfigError

    with pytest.raises(ConfigError, match=r"manipulability_gain_scaling.*'log'"):
        ControllerConfig(manipulability_gain_scaling="log")


# ---------------------------------------------------------------------- a differential base's wheels (issue 16)
TIAGO = Path(__file__).resolve().parents[1] / "vkc_gym" / "assets" / "tiago_dual.xml"
R_TURNED = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def kin_tiago() -> RobotKinematics:
    return RobotKinematics.from_mjcf(TIAGO)


def _base_axes(q, qdot):
    """``(v_forward, v_sideways, ψ̇)`` of the command ``qdot`` at the base yaw ``q[2]``."""
    c, s = np.cos(q[2]), np.sin(q[2])
    return c * qdot[0] + s * qdot[1], -s * qdot[0] + c * qdot[1], qdot[2]


def _rim_limit(kin, scale=1.0):
    d = kin.description
    return d.base_wheel_radius * d.base_wheel_velocity_limit * scale, 0.5 * d.base_wheel_separation


def _wheel_tasks(ctrl, q):
    """An aggressive velocity task (clipped to reference_twist_limit) and a pose task 7 m away, turned 90°."""
    p0 = ctrl.tick.compute(q).p_wv
    return {
        "velocity": lambda: VelocityTask([3.0, 2.0, 0.0, 0.0, 0.0, 4.0]),
        "pose": lambda: PoseTask(p0 + np.array([-4.0, 6.0, 0.0]), R_TURNED),
    }


@pytest.mark.parametrize("scale", [1.0, 0.4])
@pytest.mark.parametrize("task_name", ["velocity", "pose"])
@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_the_wheels_speed_limits_bound_a_differential_command(kin_tiago, cls, task_name, scale):
    """TIAGo++ driven hard: every command's wheel rim speeds |v ± ψ̇ b/2| stay within r ω_max (× the scale) to
    1e-9 and its sideways velocity within 1e-12; the limit binds (reached, so the box bounds alone, which admit
    twice it, would not do), and the QP's own solution already respects it (the wheel rows, not only the clip).
    The Python backend, whose QP solution is readable (the compiled one's commands equal its, tests/test_native.py)."""
    ctrl = cls(kin_tiago, ControllerConfig(backend="python").replace(velocity_limit_scale=scale))
    q = kin_tiago.home_configuration((0.2, -0.1, 0.3))
    ctrl.reset(q)
    task = _wheel_tasks(ctrl, q)[task_name]
    limit, h = _rim_limit(kin_tiago, scale)
    qp = ctrl._backend._qp1 if cls is VKCController else ctrl._backend._qp
    rim, raw_rim = [], []
    for _ in range(150):
        cmd = ctrl.step(q, task(), DT)
        assert cmd.ok, cmd.status
        v, side, w = _base_axes(q, cmd.qdot)
        assert abs(side) <= 1e-12
        rim.append(max(abs(v + w * h), abs(v - w * h)))
        x = qp._raw.solution.x
        raw_rim.append(abs(x[0]) + abs(x[2]) * h)
        q = q + cmd.qdot * DT
    assert max(rim) <= limit + 1e-9
    assert max(rim) > 0.999 * limit
    assert max(raw_rim) <= limit + 1e-3  # within the solver's tolerance


def test_a_differential_fallback_scales_into_the_wheel_limits(kin_tiago):
    """A failed tick after the limits shrank: the fallback (last command × fallback_scale) would exceed the new
    wheel limit; it is scaled uniformly into it (forward speed and turn rate in their ratio, no sideways part)."""
    ctrl = VKCController(kin_tiago, ControllerConfig())
    q = kin_tiago.home_configuration((0.0, 0.0, 0.3))
    ctrl.reset(q)
    task = _wheel_tasks(ctrl, q)["velocity"]
    for _ in range(20):
        good = ctrl.step(q, task(), DT)
        q = q + good.qdot * DT
    assert good.ok
    q = q.copy()
    q[2] += 0.4  # the base has turned since the last good command
    v0, _, w0 = _base_axes(q, good.qdot)  # the last command in this tick's base axes (its sideways part dropped)
    limit, h = _rim_limit(kin_tiago, 0.2)
    assert ctrl.config.fallback_scale * (abs(v0) + abs(w0) * h) > 1.5 * limit  # the fallback must be scaled down
    ctrl.set_config(ctrl.config.replace(max_iter=1, velocity_limit_scale=0.2))
    bad = ctrl.step(q, task(), DT)
    assert not bad.ok
    v, side, w = _base_axes(q, bad.qdot)
    assert abs(side) <= 1e-12
    assert max(abs(v + w * h), abs(v - w * h)) <= limit + 1e-9
    assert abs(v) + abs(w) * h == pytest.approx(limit, rel=1e-9)
    assert v * w0 == pytest.approx(w * v0, rel=1e-9)  # the same direction in (v, ψ̇)


def test_the_holonomic_qps_have_no_wheel_rows(kin, kin_tiago):
    """Only a differential base adds the two wheel rows, from construction (OSQP's fixed sparsity pattern; the
    Python backend's workspaces)."""
    py = ControllerConfig(backend="python")
    assert VKCController(kin, py)._backend._qp1.m == 15 and VKCController(kin_tiago, py)._backend._qp1.m == 17
    assert MasterSlaveController(kin, py)._backend._qp.m == kin.nq + 12
    assert MasterSlaveController(kin_tiago, py)._backend._qp.m == kin_tiago.nq + 14


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_a_differential_base_runs_the_default_backend(kin_tiago, cls):
    """The compiled core runs a differential base too (issue 16): "auto" selects the same backend for TIAGo++ as for
    the PR2 (the compiled one where the extension is built) and "compiled" is accepted there."""
    from controller import native

    assert native.unsupported_reason(cls(kin_tiago, ControllerConfig(backend="python")).tick) == ""
    assert cls(kin_tiago, ControllerConfig().replace(backend="auto")).backend == native.BACKEND
    if native.AVAILABLE:
        assert cls(kin_tiago, ControllerConfig().replace(backend="compiled")).backend == "compiled"


def test_reset_scaling_bounds_the_vkc_term_at_the_vkc_wrist_singularity(kin):
    """Under "reset" scaling the VKC coefficient takes det(J_tv)² = cos² b no smaller than VKC_DET_FLOOR (the
    Z-Y-X wrist's own singularity, not the arms'); above the floor, and under "paper" scaling, it is exact."""
    from types import SimpleNamespace

    from controller.config import ControllerConfig
    from controller.controller_base import VKC_DET_FLOOR

    c = VKCController(kin, ControllerConfig(manipulability_gain=0.3, backend="python"))
    c.reset(kin.home)
    g0 = c._backend._gamma_v0
    for det in (0.9, VKC_DET_FLOOR, 1e-6):
        t = SimpleNamespace(gamma_list=(0.08, 0.07), det_tv2=det)
        k = c._backend._gradient_coefficients(t, vkc=True)
        used = max(det, VKC_DET_FLOOR)
        expect = [-2.0 * 0.3 * g / used / (2.0 * v0) for g, v0 in zip(t.gamma_list, g0, strict=True)]
        np.testing.assert_allclose(k, expect, rtol=1e-15)
    c.set_config(c.config.replace(manipulability_gain_scaling="paper"))
    t = SimpleNamespace(gamma_list=(0.08, 0.07), det_tv2=1e-6)
    k = c._backend._gradient_coefficients(t, vkc=True)
    np.testing.assert_allclose(k, [-2 * 0.3 * 0.08 / 1e-6, -2 * 0.3 * 0.07 / 1e-6])


# ------------------------------------------------------------------------------------------------ copy and pickle
COPY_BACKENDS = ["python", *(["compiled"] if native.AVAILABLE else [])]


def _copies(c):
    return [copy.deepcopy(c), pickle.loads(pickle.dumps(c)), copy.copy(c)]


def _admittance_run(c, q, n, seed):
    """``n`` closed-loop ticks of random wrenches (trusted tasks, as the envs build them), with a configuration
    change half-way: ``(q, commands)``."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        if i == n // 2:
            c.set_config(c.config.replace(vkc_posture_gain=5.0, admittance_damping=20.0))
        cmd = c.step(q, trusted_admittance_task(rng.normal(0.0, 15.0, 6)), DT)
        out.append((cmd.qdot, cmd.vkc_velocity, cmd.status, cmd.qp1_iterations, cmd.qp2_iterations))
        q = q + DT * cmd.qdot
    return q, out


@pytest.mark.parametrize("backend", COPY_BACKENDS)
@pytest.mark.parametrize("when", ["new", "never_reset", "mid_run"])
@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_copies_step_bitwise_like_the_original(kin, cls, when, backend):
    """deepcopy, pickle and copy.copy of a controller (fresh, stepped without a reset, or mid-run after a reset,
    steps and a set_config) give controllers whose next 300 ticks equal the original's, bit for bit."""
    c = cls(kin, ControllerConfig(backend=backend))
    q = kin.home.copy()
    if when == "mid_run":
        c.reset(q)
    if when != "new":
        q, _ = _admittance_run(c, q, 150, seed=1)
    copies = _copies(c)
    assert [x.backend for x in copies] == [backend] * 3
    _, expected = _admittance_run(c, q, 300, seed=2)
    for x in copies:
        _, got = _admittance_run(x, q, 300, seed=2)
        for (qd, chi, status, i1, i2), (qd2, chi2, status2, j1, j2) in zip(expected, got, strict=True):
            assert np.array_equal(qd, qd2) and np.array_equal(chi, chi2)
            assert (status, i1, i2) == (status2, j1, j2)
    assert all(x.config == c.config for x in copies)


def test_a_copy_keeps_the_task_it_was_given_even_if_the_caller_reuses_the_array(kin):
    """A trusted task's array is the caller's: the replay log copies it, so refilling the buffer after the tick does
    not change what a copy replays."""
    c = VKCController(kin, ControllerConfig(backend="python"))
    c.reset(kin.home)
    h = np.zeros(6)
    q = kin.home.copy()
    for i in range(40):
        h[:] = [10.0 * np.sin(0.1 * i), 5.0, 0.0, 0.0, 0.0, 1.0]
        q = q + DT * c.step(q, trusted_admittance_task(h), DT).qdot
    h[:] = np.nan  # the caller's buffer, after the ticks
    twin = copy.deepcopy(c)
    task = trusted_admittance_task(np.full(6, 3.0))
    assert np.array_equal(c.step(q, task, DT).qdot, twin.step(q, task, DT).qdot)


def test_a_controller_too_long_without_reset_refuses_to_copy_until_reset(kin, monkeypatch):
    monkeypatch.setattr(controller_base, "REPLAY_MAX_TICKS", 20)
    c = VKCController(kin, ControllerConfig(backend="python"))
    c.reset(kin.home)
    task = VelocityTask(np.zeros(6))
    for _ in range(25):
        c.step(kin.home, task, DT)
    with pytest.raises(VKCError, match=r"more than 20 ticks since its last reset.*reset\(\)"):
        copy.deepcopy(c)
    c.reset(kin.home)
    c.step(kin.home, task, DT)
    twin = pickle.loads(pickle.dumps(c))
    assert np.array_equal(c.step(kin.home, task, DT).qdot, twin.step(kin.home, task, DT).qdot)


def test_a_copy_refuses_to_rebuild_on_another_backend(kin):
    c = VKCController(kin, ControllerConfig(backend="python"))
    rebuild, (kind, arguments, _, replay) = c.__reduce__()
    with pytest.raises(ConfigError, match="ran the compiled backend: here it runs the python one"):
        rebuild(kind, arguments, "compiled", replay)


# ------------------------------------------------------------------------------------------------ both backends
_I3, _Z3 = np.eye(3), np.zeros(3)
_P = np.array([0.5, 0.0, 1.0])
#: bad calls at every public entry point of a controller: (name, call(controller, kin))
_BAD_CALLS = {
    "trusted admittance, 5 values": lambda c, k: c.step(k.home, trusted_admittance_task(np.zeros(5)), DT),
    "trusted admittance, a list": lambda c, k: c.step(k.home, trusted_admittance_task([0.0] * 6), DT),
    "trusted admittance, None": lambda c, k: c.step(k.home, trusted_admittance_task(None), DT),
    "trusted admittance, a string": lambda c, k: c.step(k.home, trusted_admittance_task("abc"), DT),
    "trusted admittance, 2×3": lambda c, k: c.step(k.home, trusted_admittance_task(np.zeros((2, 3))), DT),
    "trusted admittance, objects": lambda c, k: c.step(k.home, trusted_admittance_task(np.array([None] * 6)), DT),
    "trusted velocity, 7 values": lambda c, k: c.step(k.home, trusted_velocity_task(np.zeros(7)), DT),
    "trusted velocity, bad relative": lambda c, k: c.step(k.home, trusted_velocity_task(np.zeros(6), "x"), DT),
    "trusted pose, p (2,)": lambda c, k: c.step(k.home, trusted_pose_task(np.zeros(2), _I3, _Z3, _Z3), DT),
    "trusted pose, R (4, 4)": lambda c, k: c.step(k.home, trusted_pose_task(_P, np.eye(4), _Z3, _Z3), DT),
    "trusted pose, v None": lambda c, k: c.step(k.home, trusted_pose_task(_P, _I3, None, _Z3), DT),
    "trusted pose, lists": lambda c, k: c.step(
        k.home, trusted_pose_task([0.5, 0, 1], _I3.tolist(), [0] * 3, [0] * 3), DT
    ),
    "step, unknown task": lambda c, k: c.step(k.home, {"h_v": np.zeros(6)}, DT),
    "step, q NaN": lambda c, k: c.step(np.full(k.nq, np.nan), VelocityTask(np.zeros(6)), DT),
    "step, q short": lambda c, k: c.step(k.home[:5], VelocityTask(np.zeros(6)), DT),
    "step, q strings": lambda c, k: c.step(["a"] * k.nq, VelocityTask(np.zeros(6)), DT),
    "step, dt 0": lambda c, k: c.step(k.home, VelocityTask(np.zeros(6)), 0.0),
    "step, dt inf": lambda c, k: c.step(k.home, VelocityTask(np.zeros(6)), np.inf),
    "step, dt a string": lambda c, k: c.step(k.home, VelocityTask(np.zeros(6)), "x"),
    "reset, q NaN": lambda c, k: c.reset(np.full(k.nq, np.nan)),
    "reset, q None": lambda c, k: c.reset(None),
    "set_config, a dict": lambda c, k: c.set_config({"backend": "python"}),
    "set_config, another backend": lambda c, k: c.set_config(c.config.replace(backend="auto")),
    "constructor, no kinematics": lambda c, k: type(c)("pr2", c.config),
    "constructor, a bad config": lambda c, k: type(c)(k, {"backend": "python"}),
}


@pytest.mark.skipif(not native.AVAILABLE, reason=native.UNAVAILABLE_REASON or "no compiled core")
@pytest.mark.parametrize("call", list(_BAD_CALLS), ids=list(_BAD_CALLS))
@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_both_backends_refuse_a_bad_call_with_the_same_error(kin, cls, call):
    """Every public entry point, with tasks of the trusted_* constructors too: the same error class and message on
    both backends (before: IndexError, AttributeError or ValueError on one, a pybind11 TypeError on the other), a
    VKCError naming the bad value; and the refused call changes nothing."""
    errors = []
    for backend in ("python", "compiled"):
        c = cls(kin, ControllerConfig(backend=backend))
        c.reset(kin.home)
        task = VelocityTask(np.zeros(6))
        c.step(kin.home, task, DT)
        with pytest.raises(VKCError) as info:
            _BAD_CALLS[call](c, kin)
        errors.append((type(info.value), str(info.value).replace(repr(backend), "<backend>")))
        twin = cls(kin, ControllerConfig(backend=backend))
        twin.reset(kin.home)
        twin.step(kin.home, task, DT)
        assert np.array_equal(c.step(kin.home, task, DT).qdot, twin.step(kin.home, task, DT).qdot), "state changed"
    assert errors[0] == errors[1]


def test_a_copy_replays_a_task_of_another_dtype_as_it_was(kin):
    """A float32 trusted task is logged as a copy of itself (its dtype kept: numpy's float32 arithmetic differs)."""
    c = VKCController(kin, ControllerConfig(backend="python"))
    q = kin.home.copy()
    for i in range(30):
        q = q + DT * c.step(q, trusted_velocity_task(np.full(6, 0.01 * i, dtype=np.float32)), DT).qdot
    twin = pickle.loads(pickle.dumps(c))
    task = trusted_velocity_task(np.full(6, 0.02, dtype=np.float32))
    assert np.array_equal(c.step(q, task, DT).qdot, twin.step(q, task, DT).qdot)


@pytest.mark.parametrize("backend", COPY_BACKENDS)
def test_a_copy_replays_strided_and_fortran_ordered_inputs_as_they_were(kin, backend):
    """The log joins the bytes of C-contiguous arrays; a strided ``q``, a task array that is a column of a pose
    matrix and a Fortran-ordered rotation are logged flattened instead: a copy steps bitwise like the original."""
    c = VKCController(kin, ControllerConfig(backend=backend))
    T_wv, T_tv = v_pose(kin, kin.home)
    buffer = np.zeros((kin.nq, 2))
    q = kin.home.copy()
    for i in range(40):
        buffer[:, 0] = q
        T = T_wv.copy()
        T[:3, 3] += [0.002 * i, 0.001 * i, 0.0]
        R = np.asfortranarray(T_tv[:3, :3])
        task = trusted_pose_task(T[:3, 3], R, np.zeros(3), np.zeros(3)) if i % 2 else PoseTask(T[:3, 3], R)
        q = q + DT * c.step(buffer[:, 0], task, DT).qdot
    twins = _copies(c)
    task = trusted_pose_task(T_wv[:3, 3], T_tv[:3, :3], np.zeros(3), np.zeros(3))
    expected = c.step(q, task, DT).qdot
    for twin in twins:
        assert np.array_equal(twin.step(q, task, DT).qdot, expected)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_the_replay_log_holds_no_more_than_its_documented_bytes_per_tick(kin, backend):
    """REPLAY_BYTES_PER_TICK is a bound that the log keeps, measured here on admittance ticks (TableCarry's)."""
    import sys

    from controller import native
    from controller.controller_base import REPLAY_BYTES_PER_TICK

    if backend == "compiled" and not native.AVAILABLE:
        pytest.skip(native.UNAVAILABLE_REASON)
    ctrl = VKCController(kin, ControllerConfig(backend=backend))
    q = kin.home.copy()
    ctrl.reset(q)
    before = len(ctrl._replay)
    ticks = 200
    for i in range(ticks):
        ctrl.step(q, AdmittanceTask(np.full(6, 0.1 * np.sin(0.1 * i))), DT)
    calls = ctrl._replay[before:]
    assert len(calls) == ticks
    # what each tick adds: its tuple, its array (header and data) and its float dt; the task class and the held
    # relative pose are shared objects, not per-tick memory
    per_tick = (np.ndarray, bytes, float)
    size = sum(sys.getsizeof(c) + sum(sys.getsizeof(x) for x in c if isinstance(x, per_tick)) for c in calls)
    assert size / ticks <= REPLAY_BYTES_PER_TICK, size / ticks


# ------------------------------------------------------------------------- the backend object and the status
BACKEND_VERBS = ("reset", "set_relative", "set_chi0", "set_config", "solve", "capture", "qp_data")


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_a_controller_holds_one_backend_object_with_the_shared_verbs(kin, cls):
    """Each controller holds one backend (issue 24): the Python one owns the OSQP workspaces; the compiled one has
    none (the Python QPs are no longer built or kept updated beside the core). Both answer the same verbs."""
    from controller.backend import PythonBackend

    py = cls(kin, ControllerConfig(backend="python"))
    assert isinstance(py._backend, PythonBackend) and py.backend == py._backend.name == "python"
    assert len(py._backend._workspaces()) == (2 if cls is VKCController else 1)
    backends = [py._backend]
    if native.AVAILABLE:
        cc = cls(kin, ControllerConfig(backend="compiled"))
        assert isinstance(cc._backend, native.CompiledBackend) and cc.backend == "compiled"
        assert not hasattr(cc._backend, "_workspaces") and not hasattr(cc, "_qp1") and not hasattr(cc, "_qp")
        backends.append(cc._backend)
    for b in backends:
        assert all(callable(getattr(b, verb)) for verb in BACKEND_VERBS), type(b).__name__


def test_the_status_text_is_written_once_for_every_flag():
    """:func:`~controller.controller_base.tick_status`: the statuses of each flag, both controllers' names."""
    from controller.controller_base import (
        QP1_FAILED,
        QP1_RECOVERED,
        QP2_FAILED,
        QP2_RECOVERED,
        REL_CLIPPED,
        TASK_CLIPPED,
        tick_status,
    )
    from controller.qp import attempt_status

    c = ControllerConfig(fallback_scale=0.5, reference_twist_limit=(2.0, 3.0))
    assert tick_status(0, None, True, c) == (True, "ok", "ok", "ok")
    assert tick_status(0, None, False, c) == (True, "ok", "ok", "not used")
    r1 = attempt_status(1, "solved inaccurate")
    assert r1 == "relaxed slack ×0.01 after solved inaccurate"
    assert attempt_status(2, "maximum iterations reached") == "relaxed slack ×0.0001 after maximum iterations reached"
    assert attempt_status(-1, "primal infeasible") == attempt_status(0, "primal infeasible") == "primal infeasible"
    fail = "failed (maximum iterations reached; relaxed attempts failed too): last command × 0.5"
    assert tick_status(QP1_FAILED, ("maximum iterations reached",), True, c) == (
        False,
        f"qp1 {fail}",
        "maximum iterations reached",
        "not run",
    )
    assert tick_status(QP1_RECOVERED | QP2_FAILED, (r1, "maximum iterations reached"), True, c) == (
        False,
        f"qp2 {fail}",
        r1,
        "maximum iterations reached",
    )
    assert tick_status(QP1_FAILED, ("maximum iterations reached",), False, c)[:2] == (False, f"qp {fail}")
    ok, status, s1, s2 = tick_status(QP2_RECOVERED | TASK_CLIPPED | REL_CLIPPED, ("ok", r1), True, c)
    assert ok and (s1, s2) == ("ok", r1)
    assert status == (f"ok: qp2 recovered ({r1}); task and relative-pose reference clipped to 2 m/s, 3 rad/s")
    assert tick_status(QP1_RECOVERED | REL_CLIPPED, (r1,), False, c) == (
        True,
        f"ok: qp recovered ({r1}); relative-pose reference clipped to 2 m/s, 3 rad/s",
        r1,
        "not used",
    )


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_a_refused_set_config_changes_nothing(kin, backend, monkeypatch):
    """A configuration the backend refuses (ConfigError, naming the field: eiquadprog on the Python backend, or on a
    core built without it) is neither the controller's config nor in its replay log afterwards: the controller steps
    and copies as before."""
    if backend == "compiled":
        if not native.AVAILABLE:
            pytest.skip(native.UNAVAILABLE_REASON)
        monkeypatch.setattr(native, "qp_solvers", lambda: ("osqp",))  # a core built without eiquadprog
    ctrl = VKCController(kin, ControllerConfig(backend=backend))
    q0 = kin.home.copy()
    ctrl.reset(q0)
    before = ctrl.config
    with pytest.raises(ConfigError, match="qp_solver"):
        ctrl.set_config(before.replace(qp_solver="eiquadprog", fallback_scale=0.1))
    assert ctrl.config is before
    ctrl.reset(q0)
    task = VelocityTask(np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0]))
    twin = copy.deepcopy(ctrl)
    assert np.array_equal(ctrl.step(q0, task, DT).qdot, twin.step(q0, task, DT).qdot)
