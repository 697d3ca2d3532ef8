"""controller.vkc_controller: the two-QP VKC controller in closed loop on the kinematic model (q += q̇ dt)."""

from __future__ import annotations

import numpy as np
import pytest

from controller import (
    AdmittanceTask,
    ControllerConfig,
    PoseTask,
    RelativePose,
    VelocityTask,
    VKCController,
)
from controller.rotations import exp_map, log_map
from controller.vkc import relative_pose, virtual_end_effector

DT = 0.005


def v_pose(kin, q):
    """Measured pose of v: (T_wv, T_tv)."""
    s = kin.compute(q)
    T_tv = virtual_end_effector(s.T_te1, s.T_te2)
    return s.T_wt @ T_tv, T_tv


def relative_error(kin, q, rel: RelativePose):
    s = kin.compute(q)
    p12, R12 = relative_pose(s.T_te1, s.T_te2)
    return np.linalg.norm(p12 - rel.p_e1e2), np.linalg.norm(log_map(rel.R_e1e2.T @ R12))


def test_task_already_satisfied_gives_zero_velocity(kin, ctrl):
    T_wv, T_tv = v_pose(kin, kin.home)
    cmd = ctrl.step(kin.home, PoseTask(T_wv[:3, 3], T_tv[:3, :3]), DT)
    # only the (small) manipulability-gradient term moves the arms, inside the tools' null space
    np.testing.assert_allclose(cmd.base_velocity, 0, atol=1e-6)
    np.testing.assert_allclose(cmd.vkc_velocity, 0, atol=1e-6)


@pytest.mark.parametrize("k", [1.0, 2.0])
def test_pose_error_decays_at_the_commanded_rate(kin, k):
    """|Δt_wv| and |Δε_tv| decay like exp(−k t): the fitted exponent is k (discrete Euler: −ln(1−k dt)/dt)."""
    ctrl = VKCController(kin, ControllerConfig(gain_translation=k, gain_orientation=k))
    q = kin.home.copy()
    ctrl.reset(q)
    T_wv, T_tv = v_pose(kin, q)
    task = PoseTask(T_wv[:3, 3] + [0.04, -0.03, 0.02], exp_map([0.05, -0.04, 0.06]) @ T_tv[:3, :3])
    e_t, e_o = [], []
    for _ in range(int(1.5 / DT)):
        cmd = ctrl.step(q, task, DT)
        assert cmd.ok
        e_t.append(np.linalg.norm(cmd.translation_error))
        e_o.append(np.linalg.norm(cmd.orientation_error))
        q = q + cmd.qdot * DT
    t = np.arange(len(e_t)) * DT
    expected = -np.log(1 - k * DT) / DT
    rate_t = -np.polyfit(t, np.log(e_t), 1)[0]
    rate_o = -np.polyfit(t, np.log(e_o), 1)[0]
    assert rate_t == pytest.approx(expected, rel=0.02)
    assert rate_o == pytest.approx(expected, rel=0.02)
    # and the measured pose (independent of the controller's own report) agrees
    T_wv_end, _ = v_pose(kin, q)
    assert np.linalg.norm(T_wv_end[:3, 3] - task.p_wv) == pytest.approx(e_t[-1] * (1 - k * DT), rel=0.05)


def lissajous_task(T_wv0, T_tv0, t, feedforward_velocity=True):
    """Sec. 6.3: x = a cos(w_x t − δ_x), y = b cos(w_y t − δ_y), z constant; v rotates about its own x axis by
    0.2 sin(0.1 t). Centred so that the reference starts at v's initial position."""
    a, b, wx, wy, dx, dy = 1.0, 0.2, 0.018, 0.012, 0.7853, 0.0
    c = T_wv0[:3, 3] - [a * np.cos(-dx), b * np.cos(-dy), 0.0]
    p = c + np.array([a * np.cos(wx * t - dx), b * np.cos(wy * t - dy), 0.0])
    v = np.array([-a * wx * np.sin(wx * t - dx), -b * wy * np.sin(wy * t - dy), 0.0])
    angle = 0.2 * np.sin(0.1 * t)
    R0 = T_tv0[:3, :3]
    R = R0 @ exp_map([angle, 0, 0])
    omega_tv = R0[:, 0] * 0.02 * np.cos(0.1 * t)  # about v's x axis (fixed in the torso), torso frame
    return PoseTask(p, R, v_wv=v, omega_tv=omega_tv)


@pytest.mark.slow
def test_relative_pose_held_over_60_s_of_a_moving_reference(kin):
    """The arms follow the VKC: hands' relative pose within 1e-4 m / 1e-4 rad over 60 s of the Lissajous."""
    ctrl = VKCController(kin, ControllerConfig(feedforward=True))
    q = kin.home.copy()
    ctrl.reset(q)
    rel = ctrl.relative_pose
    T_wv0, T_tv0 = v_pose(kin, q)
    worst_p = worst_o = 0.0
    track = []
    for i in range(int(60 / DT)):
        t = i * DT
        cmd = ctrl.step(q, lissajous_task(T_wv0, T_tv0, t), DT)
        assert cmd.ok, cmd.status
        worst_p = max(worst_p, np.linalg.norm(cmd.relative_translation_error))
        worst_o = max(worst_o, np.linalg.norm(cmd.relative_orientation_error))
        if i % 500 == 0:  # an independent measurement from the kinematics
            ep, eo = relative_error(kin, q, rel)
            assert ep < 1e-4 and eo < 1e-4
        if t > 10:
            track.append(np.linalg.norm(cmd.translation_error))
        q = q + cmd.qdot * DT
    assert worst_p < 1e-4 and 2 * worst_o < 1e-4  # |Δε| ≈ angle/2
    assert np.mean(track) < 1e-3  # with feed-forward the world tracking error is sub-millimetre


@pytest.mark.slow
def test_joint_limits_never_exceeded_over_10000_random_ticks(kin):
    """Random configurations near the limits, random references (pose, velocity, admittance), 10,000 ticks."""
    rng = np.random.default_rng(2024)
    cfg = ControllerConfig()
    ctrl = VKCController(kin, cfg)
    v_max = kin.v_max * cfg.velocity_limit_scale
    lo_q, hi_q = kin.q_lower, kin.q_upper
    finite = np.isfinite(lo_q)
    ticks = 0
    near = 0
    while ticks < 10_000:
        q = kin.random_configuration(rng, margin=0.0)
        # push a few joints to within a hair of (or onto) a limit
        idx = rng.choice(np.flatnonzero(finite), size=4, replace=False)
        side = rng.integers(0, 2, size=4)
        q[idx] = np.where(side == 1, hi_q[idx], lo_q[idx]) - np.where(side == 1, 1, -1) * rng.uniform(0, 0.03, 4)
        ctrl.reset(q)
        T_wv, T_tv = v_pose(kin, q)
        kind = rng.integers(0, 3)
        if kind == 0:
            task = PoseTask(
                T_wv[:3, 3] + rng.normal(scale=0.3, size=3), exp_map(rng.normal(scale=0.5, size=3)) @ T_tv[:3, :3]
            )
        elif kind == 1:
            task = VelocityTask(rng.normal(scale=[0.3, 0.3, 0.3, 0.5, 0.5, 0.5]))
        else:
            task = AdmittanceTask(rng.normal(scale=[30, 30, 30, 5, 5, 5]))
        for _ in range(100):
            cmd = ctrl.step(q, task, DT)
            assert np.all(np.isfinite(cmd.qdot))
            assert np.all(np.abs(cmd.qdot) <= v_max + 1e-9)
            q = q + cmd.qdot * DT
            assert np.all(q[finite] >= lo_q[finite]) and np.all(q[finite] <= hi_q[finite])
            near += int(np.any(np.minimum(q - lo_q, hi_q - q)[finite] < 0.1))
            ticks += 1
    assert near > 5000  # the test really exercised the limits (ticks with a joint within 0.1 rad of one)


def test_velocity_task_moves_v_with_the_commanded_twist(kin, ctrl):
    """C u = V_bv*: v's measured world twist, in base axes, is the commanded one (base yawed, so axes matter)."""
    q = kin.home_configuration((0.5, -0.2, 0.6))
    ctrl.reset(q)
    V = np.array([0.05, -0.03, 0.02, 0.1, -0.05, 0.08])
    for _ in range(3):  # warm up
        cmd = ctrl.step(q, VelocityTask(V), DT)
        q = q + cmd.qdot * DT
    cmd = ctrl.step(q, VelocityTask(V), DT)
    assert cmd.ok
    h = 1e-5
    T0, _ = v_pose(kin, q)
    T1, _ = v_pose(kin, q + cmd.qdot * h)
    R_wb = kin.compute(q).T_wb[:3, :3]
    v_w = (T1[:3, 3] - T0[:3, 3]) / h
    w_w = log_map(T1[:3, :3] @ T0[:3, :3].T) / h
    np.testing.assert_allclose(R_wb.T @ v_w, V[:3], atol=2e-4)
    np.testing.assert_allclose(R_wb.T @ w_w, V[3:], atol=2e-4)


def test_admittance_follows_the_wrench(kin, ctrl):
    """(19): v moves with D⁻¹ h^v, rotated from v's frame into the world."""
    q = kin.home.copy()
    h_v = np.array([4.0, -2.0, 1.0, 0.0, 0.0, 0.3])
    cmd = ctrl.step(q, AdmittanceTask(h_v), DT)
    assert cmd.ok
    D = np.asarray(ctrl.config.admittance_damping)
    hstep = 1e-5
    T0, _ = v_pose(kin, q)
    T1, _ = v_pose(kin, q + cmd.qdot * hstep)
    R_wv = T0[:3, :3]
    np.testing.assert_allclose(R_wv.T @ (T1[:3, 3] - T0[:3, 3]) / hstep, h_v[:3] / D[:3], atol=2e-4)
    np.testing.assert_allclose(R_wv.T @ log_map(T1[:3, :3] @ T0[:3, :3].T) / hstep, h_v[3:] / D[3:], atol=2e-4)


def test_weights_split_motion_between_base_and_arms_and_set_config_is_in_place(kin):
    # the Python backend, whose OSQP workspace is inspectable (the compiled one gives the same commands)
    ctrl = VKCController(kin, ControllerConfig(backend="python"))
    ctrl.reset(kin.home)
    T_wv, T_tv = v_pose(kin, kin.home)
    task = PoseTask(T_wv[:3, 3] + [0.1, 0.05, 0.0], T_tv[:3, :3])
    cmd_equal = ctrl.step(kin.home, task, DT)
    solver = ctrl._backend._qp1._solver
    ctrl.set_config(ctrl.config.replace(base_weight=(100.0, 100.0, 100.0)))
    cmd_heavy = ctrl.step(kin.home, task, DT)
    assert ctrl._backend._qp1._solver is solver  # no new OSQP set-up
    assert np.linalg.norm(cmd_heavy.base_velocity) < 0.1 * np.linalg.norm(cmd_equal.base_velocity)
    assert np.linalg.norm(cmd_heavy.vkc_velocity[:3]) > np.linalg.norm(cmd_equal.vkc_velocity[:3])
    # the world velocity of v is the same either way: the task rows are satisfied
    assert cmd_heavy.ok and cmd_equal.ok


def test_feedforward_removes_the_tracking_lag(kin):
    errs = {}
    for ff in (False, True):
        ctrl = VKCController(kin, ControllerConfig(feedforward=ff))
        q = kin.home.copy()
        ctrl.reset(q)
        T_wv0, T_tv0 = v_pose(kin, q)
        e = []
        for i in range(int(8 / DT)):
            task = lissajous_task(T_wv0, T_tv0, 20.0 + i * DT)
            cmd = ctrl.step(q, task, DT)
            q = q + cmd.qdot * DT
            e.append(np.linalg.norm(cmd.translation_error))
        errs[ff] = np.mean(e[-200:])
    assert errs[True] < 0.1 * errs[False]


def test_failed_qp_gives_the_documented_safe_command(kin):
    ctrl = VKCController(kin, ControllerConfig())
    q = kin.home.copy()
    ctrl.reset(q)
    T_wv, T_tv = v_pose(kin, q)
    task = PoseTask(T_wv[:3, 3] + [0.1, 0, 0], T_tv[:3, :3])
    good = ctrl.step(q, task, DT)
    assert good.ok
    ctrl.set_config(ctrl.config.replace(max_iter=1))
    task = PoseTask(T_wv[:3, 3] + [0.0, -0.2, 0.1], T_tv[:3, :3])  # new data: one iteration cannot solve it
    bad = ctrl.step(q, task, DT)
    assert not bad.ok and "failed" in bad.status and "last command × 0.5" in bad.status
    assert "relaxed attempts failed too" in bad.status  # one iteration is too few for the recovery ladder too
    assert bad.qp1_status != "ok"
    np.testing.assert_allclose(bad.qdot, 0.5 * good.qdot)
    worse = ctrl.step(q, task, DT)
    np.testing.assert_allclose(worse.qdot, 0.25 * good.qdot)  # repeated failures decay to zero
    assert np.all(np.isfinite(worse.qdot)) and np.isfinite(worse.dual_arm_manipulability)
    ctrl.set_config(ctrl.config.replace(max_iter=4000))
    assert ctrl.step(q, task, DT).ok  # recovers


def test_inconsistent_data_fails_safely_in_qp2(kin):
    """A configuration far outside the joint limits with a zero-width velocity budget: bounds cannot all hold
    the VKC rows, but the slack keeps QP 2 feasible; the command stays within bounds and finite."""
    ctrl = VKCController(kin, ControllerConfig(velocity_limit_scale=1e-3))
    q = kin.home.copy()
    q[4] = kin.q_upper[4] + 0.5  # left shoulder lift beyond its limit
    ctrl.reset(q)
    T_wv, T_tv = v_pose(kin, q)
    cmd = ctrl.step(q, PoseTask(T_wv[:3, 3] + [0.3, 0, 0], T_tv[:3, :3]), DT)
    assert np.all(np.isfinite(cmd.qdot))
    assert cmd.qdot[4] < 0  # moves back towards the range
    assert np.all(np.abs(cmd.qdot[3:]) <= kin.v_max[3:] * 1e-3 + 1e-12)


def test_vkc_posture_term_returns_chi_to_its_nominal_pose(kin):
    """With vkc_posture_gain the VKC returns towards χ_0 (taken at reset) while v holds still in the world (the base
    takes the motion over); without it χ stays where a walk left it (the paper's QP 1)."""
    drift = {}
    for k_p in (0.0, 1.0):
        c = VKCController(kin, ControllerConfig(vkc_posture_gain=k_p))
        q = kin.home.copy()
        c.reset(q)
        chi0 = c.nominal_chi
        np.testing.assert_allclose(chi0, c.tick.compute(q).chi)
        c.set_config(c.config.replace(vkc_posture_gain=0.0))  # walk with the paper's QP 1: χ drifts
        for _ in range(200):
            q = q + c.step(q, VelocityTask([0.3, 0.0, 0.0, 0.0, 0.0, 0.2]), DT).qdot * DT
        c.set_config(c.config.replace(vkc_posture_gain=k_p))
        d0 = np.linalg.norm(c.tick.compute(q).chi - chi0)
        T_wv_before, _ = v_pose(kin, q)
        for _ in range(600):  # hold v still in the world for 3 s
            cmd = c.step(q, VelocityTask(np.zeros(6)), DT)
            assert cmd.ok
            q = q + cmd.qdot * DT
        T_wv_after, _ = v_pose(kin, q)
        assert np.linalg.norm(T_wv_after[:3, 3] - T_wv_before[:3, 3]) < 2e-3  # the task stays satisfied
        drift[k_p] = (d0, np.linalg.norm(c.tick.compute(q).chi - chi0))
    assert drift[0.0][0] > 0.05
    assert drift[0.0][1] == pytest.approx(drift[0.0][0], rel=0.02)  # no term: χ stays displaced
    assert drift[1.0][1] < 0.3 * drift[1.0][0]  # the pull: χ back most of the way in 3 s at k_p = 1/s


def test_vkc_posture_gain_is_validated():
    with pytest.raises(Exception, match="vkc_posture_gain"):
        ControllerConfig(vkc_posture_gain=-1.0)


# ---------------------------------------------------------------- reliability (issue 11)
def push(kin, q0, h_v, seconds=10.0, config=None):
    """Constant admittance push ``h_v`` for ``seconds`` in the kinematic loop from ``q0``; asserts every velocity
    and position limit on every tick. Returns the commands' ok flags, the progress of v along the push in each
    0.1 s window (along ``R_wv e_i`` of the push axis, in m or rad, summed tick by tick so it follows v's turning
    frame), whether a limit was active on every tick of that window (a base, arm-joint or VKC velocity at its
    limit, or an arm joint at its position-limit margin), and the final q."""
    ctrl = VKCController(kin, config)
    ctrl.reset(q0)
    c = ctrl.config
    axis = int(np.flatnonzero(h_v)[0])
    sign = float(np.sign(h_v[axis]))
    task = AdmittanceTask(h_v)
    finite = np.isfinite(kin.q_lower)
    v_max = kin.v_max * c.velocity_limit_scale
    vkc_max = np.asarray(c.vkc_velocity_limit)
    q = np.array(q0, dtype=float)
    oks, steps, limited = [], [], []
    prev = None
    for _ in range(round(seconds / DT)):
        cmd = ctrl.step(q, task, DT)
        assert np.all(np.isfinite(cmd.qdot)) and np.all(np.abs(cmd.qdot) <= v_max + 1e-9), cmd.status
        p, R = np.array(cmd.p_wv), np.array(cmd.R_wv)
        if prev is not None:
            p0, R0 = prev
            d = R0[:, axis] @ (p - p0) if axis < 3 else log_map(R0.T @ R)[axis - 3]
            steps.append(sign * d)
            room = np.minimum(q - kin.q_lower, kin.q_upper - q)[finite]
            limited.append(
                bool(
                    np.any(np.abs(cmd.qdot) >= (1.0 - 1e-6) * v_max)
                    or np.any(np.abs(cmd.vkc_velocity) >= (1.0 - 1e-6) * vkc_max)
                    or np.any(room <= c.position_limit_margin + 1e-3)
                )
            )
        prev = (p, R)
        oks.append(cmd.ok)
        q = q + cmd.qdot * DT
        assert np.all(q[finite] >= kin.q_lower[finite] - 1e-9) and np.all(q[finite] <= kin.q_upper[finite] + 1e-9)
    starts = np.arange(0, len(steps), 20)
    windows = np.add.reduceat(np.array(steps), starts)
    limited_windows = np.logical_and.reduceat(np.array(limited), starts)
    return np.array(oks), windows, limited_windows, q


def longest_false_run(flags) -> int:
    run = best = 0
    for ok in flags:
        run = 0 if ok else run + 1
        best = max(best, run)
    return best


def test_issue_11_reproducer_1_a_20_N_sideways_push_no_longer_freezes(kin):
    """AdmittanceTask([0, 20, 0, 0, 0, 0]) from home for 10 s: QP 2 stalled at t = 2.855 s (left elbow near its
    singularity) and failed on all 1429 later ticks, the fallback decayed the command to 0 and q froze."""
    oks, windows, _, q = push(kin, kin.home, np.array([0.0, 20.0, 0.0, 0.0, 0.0, 0.0]))
    assert oks.all()
    assert np.all(windows > 0.02 * 0.1)  # at least 2 cm/s along y of v in every 0.1 s, to the end
    assert q[1] > 2.0  # the base carried v more than 2 m sideways


def _push_cases():
    """From home: 20/50/100/200 N along ±x, ±y, ±z of v and 5 N·m about each ±axis (30 pushes). From each of 5
    seeded random configurations: the six force directions at one magnitude (20, 50, 100, 200, 200 N by seed) and
    one torque (35 pushes), so every magnitude and direction is met away from home too."""
    cases = []
    for axis in range(6):
        for sign in (1.0, -1.0):
            for magnitude in (20.0, 50.0, 100.0, 200.0) if axis < 3 else (5.0,):
                # (about −y of v from home the VKC wrist reaches pitch +π/2 after ~9.6 s: the case behind
                # controller_base.VKC_DET_FLOOR, which keeps the gradient term from swamping QP 2 there)
                cases.append(pytest.param("home", axis, sign * magnitude))
    for seed, magnitude in enumerate((20.0, 50.0, 100.0, 200.0, 200.0)):
        for axis in range(3):
            for sign in (1.0, -1.0):
                cases.append((seed, axis, sign * magnitude))
        cases.append((seed, 3 + seed % 3, (1.0 if seed % 2 else -1.0) * 5.0))
    return cases


@pytest.mark.slow
@pytest.mark.parametrize("start, axis, value", _push_cases())
def test_constant_push_keeps_v_moving_without_failures_or_limit_violations(kin, start, axis, value):
    """Issue 11: failed ticks ≤ 1 %, never more than 5 in a row, no limit crossed, and v advances along the push
    in every 0.1 s window of the 10 s unless a limit is active throughout that window (none of these pushes meets
    one: the base carries v)."""
    q0 = kin.home if start == "home" else kin.random_configuration(np.random.default_rng(start))
    h_v = np.zeros(6)
    h_v[axis] = value
    oks, windows, limited, _ = push(kin, q0, h_v)
    assert (~oks).sum() <= 0.01 * oks.size and longest_false_run(oks) <= 5
    stalled = (windows <= 0.0) & ~limited
    assert not stalled.any(), f"no progress, no active limit in window {int(np.argmax(stalled))}: {windows.min():.3g}"
