"""controller.native: the compiled tick (controller._core) equals the readable Python path of VKCController.

The two backends run side by side on the same inputs (the Python backend's closed loop drives ``q`` in the
benchmark sequence; the compiled backend drives the TableCarry physics and the Python one follows), and their joint
velocities must agree to 1e-9 on every tick. Bad inputs and failed solves behave the same on both.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller import (
    AdmittanceTask,
    ConfigError,
    ControllerConfig,
    InputError,
    MasterSlaveController,
    PoseTask,
    TaskError,
    VelocityTask,
    VKCController,
    native,
)
from controller.bench import DT, lissajous
from controller.vkc import virtual_end_effector

TOL = 1e-9

pytestmark = pytest.mark.skipif(not native.AVAILABLE, reason=native.UNAVAILABLE_REASON or "no compiled core")


def _pair(kin, cls=VKCController, master=None, **config):
    extra = {} if master is None else {"master": master}
    py = cls(kin, ControllerConfig(backend="python", **config), **extra)
    cc = cls(kin, ControllerConfig(backend="compiled", **config), **extra)
    assert (py.backend, cc.backend) == ("python", "compiled")
    return py, cc


def _same_command(a, b, tol=TOL):
    assert np.abs(a.qdot - b.qdot).max() <= tol
    assert np.abs(a.vkc_velocity - b.vkc_velocity).max() <= tol
    assert (a.ok, a.status, a.qp1_status, a.qp2_status) == (b.ok, b.status, b.qp1_status, b.qp2_status)
    assert (a.qp1_iterations, a.qp2_iterations) == (b.qp1_iterations, b.qp2_iterations)


def _bench_start(kin):
    q = kin.home.copy()
    s = kin.compute(q)
    T_tv0 = virtual_end_effector(s.T_te1, s.T_te2)
    return q, s.T_wt @ T_tv0, T_tv0[:3, :3]


@pytest.mark.parametrize(("feedforward", "ticks"), [(False, 4200), (True, 800)])
def test_the_benchmark_sequence_gives_the_same_joint_velocities(kin, feedforward, ticks):
    """``python -m controller.bench``'s sequence (200 warm-up + 4000 timed ticks of the Sec. 6.3 reference)."""
    py, cc = _pair(kin, feedforward=feedforward)
    q, T_wv0, R_tv0 = _bench_start(kin)
    py.reset(q)
    cc.reset(q)
    worst = 0.0
    for i in range(ticks):
        task = lissajous(T_wv0, R_tv0, i * DT)
        a, b = py.step(q, task, DT), cc.step(q, task, DT)
        _same_command(a, b)
        worst = max(worst, np.abs(a.qdot - b.qdot).max())
        q = q + a.qdot * DT
    assert worst <= TOL
    # what the command reports beyond the velocities
    for name in ("manipulability_left", "manipulability_right", "vkc_manipulability_left", "dual_arm_manipulability"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-9)
    for name in (
        "p_wv",
        "R_wv",
        "p_tv",
        "R_tv",
        "translation_error",
        "orientation_error",
        "relative_orientation_error",
    ):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), atol=1e-12)
    assert not b.qdot.flags.writeable


@pytest.mark.parametrize("kind", ["velocity", "admittance", "posture"])
def test_every_task_type_and_the_posture_term_give_the_same_joint_velocities(kin, kind):
    py, cc = _pair(kin, vkc_posture_gain=0.5 if kind == "posture" else 0.0)
    q, T_wv0, R_tv0 = _bench_start(kin)
    py.reset(q)
    cc.reset(q)
    phase = np.arange(6)
    for i in range(400):
        if kind == "velocity":
            task = VelocityTask(0.1 * np.sin(0.01 * i + phase))
        elif kind == "admittance":
            task = AdmittanceTask(np.array([5, 5, 5, 0.5, 0.5, 0.5]) * np.sin(0.02 * i + phase))
        else:
            task = lissajous(T_wv0, R_tv0, 3.0 * i * DT)
        a, b = py.step(q, task, DT), cc.step(q, task, DT)
        _same_command(a, b)
        q = q + a.qdot * DT


@pytest.mark.parametrize(("master", "ticks"), [("left", 4200), ("right", 400)])
def test_the_master_slave_controller_gives_the_same_joint_velocities(kin, master, ticks):
    """The master-slave baseline on the benchmark sequence, then hold-still velocity and admittance ticks."""
    py, cc = _pair(kin, MasterSlaveController, master=master)
    q, T_wv0, R_tv0 = _bench_start(kin)
    py.reset(q)
    cc.reset(q)
    phase = np.arange(6)
    for i in range(ticks):
        task = lissajous(T_wv0, R_tv0, i * DT)
        if i % 3 == 1:
            task = VelocityTask(0.05 * np.sin(0.01 * i + phase))
        elif i % 3 == 2 and i > ticks // 2:
            task = AdmittanceTask(np.array([5, 5, 5, 0.5, 0.5, 0.5]) * np.sin(0.02 * i + phase))
        a, b = py.step(q, task, DT), cc.step(q, task, DT)
        _same_command(a, b)
        q = q + a.qdot * DT
    assert b.qp2_status == "not used" and not np.any(b.vkc_velocity)
    assert b.dual_arm_manipulability == pytest.approx(a.dual_arm_manipulability, rel=1e-9)


def test_hard_sequences_differ_no_more_than_the_python_path_from_itself(kin):
    """Random forcing every tick (OSQP needs 100+ iterations and several ρ updates on QP 2): here the Python path
    itself moves by ~1e-8 when its input moves by one part in 1e15, so neither backend's rounding is meaningful below
    that. The compiled path must stay within 10× of that sensitivity (measured on the same sequence)."""
    py, cc = _pair(kin)
    twin = VKCController(kin, ControllerConfig(backend="python"))
    rng = np.random.default_rng(7)
    q, _, _ = _bench_start(kin)
    for c in (py, cc, twin):
        c.reset(q)
    d_compiled = d_python = 0.0
    for _ in range(400):
        h = rng.normal(scale=[5, 5, 5, 0.5, 0.5, 0.5])
        a, b = py.step(q, AdmittanceTask(h), DT), cc.step(q, AdmittanceTask(h), DT)
        c = twin.step(q, AdmittanceTask(h * (1 + 1e-15)), DT)
        d_compiled = max(d_compiled, np.abs(a.qdot - b.qdot).max())
        d_python = max(d_python, np.abs(a.qdot - c.qdot).max())
        assert b.ok == a.ok
        q = q + a.qdot * DT
    assert d_python > 0.0
    assert d_compiled <= max(TOL, 10.0 * d_python)


def test_a_rotated_torso_and_a_task_that_brings_its_relative_pose(tmp_path):
    """Torso axes ≠ base axes (the tick rotates its base-frame results), and a first step without reset whose
    task carries a RelativePose (χ_0 taken at that step). Tolerance 1e-8 (measured 1.1e-9): the Python path rotates
    the Jacobians with one batched numpy product, the compiled one with a loop, and on this 5× faster reference
    OSQP amplifies such 1e-16 differences (see test_hard_sequences_differ_no_more_than_the_python_path_from_itself)."""
    from test_tick import _rotated_torso_model  # (pytest puts tests/ on sys.path)

    from controller import RelativePose

    kin = _rotated_torso_model(tmp_path)
    py, cc = _pair(kin, vkc_posture_gain=0.2)
    q, T_wv0, R_tv0 = _bench_start(kin)
    s = kin.compute(q)
    rel = RelativePose(  # 1 mm off the measured one: the relative rows correct it
        s.T_te1[:3, :3].T @ (s.T_te2[:3, 3] - s.T_te1[:3, 3]) + [0, 0.001, 0], s.T_te1[:3, :3].T @ s.T_te2[:3, :3]
    )
    for i in range(300):
        base = lissajous(T_wv0, R_tv0, 5.0 * i * DT)
        task = PoseTask(base.p_wv, base.R_tv, relative=rel)
        a, b = py.step(q, task, DT), cc.step(q, task, DT)
        _same_command(a, b, tol=1e-8)
        q = q + a.qdot * DT
    np.testing.assert_allclose(cc.nominal_chi, py.nominal_chi, atol=1e-12)


def _table_carry_twins(robot: str, steps: int | None, tol: float):
    """A TableCarry episode with zero actions (``steps`` agent steps, or to its end): the compiled controller drives
    the physics; a Python-backend twin gets every reset, configuration and tick the env gives it, and must command
    the same: to ``tol``, or, on the ticks where OSQP's answer is not determined that finely, within 10× of how far a
    second Python twin moves when its q moves by one part in 1e15 (measured alongside; see
    test_hard_sequences_...). Returns (truncated, terminated, ticks)."""
    import gymnasium as gym

    import vkc_gym  # noqa: F401  (registers the environments)

    env = gym.make("vkc_gym/TableCarry-v0", robot=robot)
    inner = env.unwrapped
    ctrl = inner.controller
    assert ctrl.backend == "compiled"
    twins = [type(ctrl)(inner.kin, ctrl.config.replace(backend="python")) for _ in range(2)]
    d_compiled, d_python, ticks = [], [], [0]
    step, reset, set_config = ctrl.step, ctrl.reset, ctrl.set_config

    def twin_step(q, task, dt):
        a = step(q, task, dt)
        b = twins[0].step(q, task, dt)
        c = twins[1].step(q * (1.0 + 1e-15), task, dt)
        assert (a.ok, a.status, a.qp1_iterations) == (b.ok, b.status, b.qp1_iterations)
        d_compiled.append(np.abs(a.qdot - b.qdot).max())
        d_python.append(np.abs(c.qdot - b.qdot).max())
        ticks[0] += 1
        return a

    def twin_reset(q0):
        reset(q0)
        for t in twins:
            t.reset(q0)

    def twin_set_config(config):
        set_config(config)
        for t in twins:
            t.set_config(config.replace(backend="python"))

    ctrl.step, ctrl.reset, ctrl.set_config = twin_step, twin_reset, twin_set_config
    env.reset(seed=3)
    action = np.zeros(env.action_space.shape)
    done, n = False, 0
    while not done and (steps is None or n < steps):
        _, _, terminated, truncated, _ = env.step(action)
        done, n = terminated or truncated, n + 1
    env.close()
    d_compiled, d_python = np.array(d_compiled), np.array(d_python)
    print(
        f"TableCarry {robot} {n} steps: compiled vs python max {d_compiled.max():.2e}, ticks > {tol:g}:"
        f" {np.sum(d_compiled > tol)} of {ticks[0]}; python vs python(q × (1 + 1e-15)) max {d_python.max():.2e}"
    )
    assert d_compiled.max() <= max(tol, 10.0 * d_python.max())
    return truncated, terminated, ticks[0]


@pytest.mark.slow
def test_a_table_carry_episode_gives_the_same_joint_velocities():
    """A 60 s PR2 TableCarry episode with zero actions (see _table_carry_twins)."""
    truncated, terminated, ticks = _table_carry_twins("pr2", None, TOL)
    assert truncated and not terminated  # the whole 60 s
    assert ticks >= 1200 * 10


def test_tiago_table_carry_runs_the_compiled_tick_and_matches_the_python_one():
    """TIAGo++'s TableCarry (issue 16) runs the compiled tick by default; its first 1.25 s against Python twins.
    (Its QP 2 takes 15-55 OSQP iterations a tick here, and later in the episode (1.8 s in, measured) the two
    backends' QP 2 stop one termination check apart, 15 against 20 iterations, after which their commands differ by
    up to 2e-6, OSQP's own tolerance: both are solutions to eps_abs = 1e-6; the window ends before that.)"""
    _, terminated, ticks = _table_carry_twins("tiago_dual", 25, TOL_TIAGO)
    assert not terminated and ticks >= 25 * 10


# ---------------------------------------------------------------------------------- bad input and failure
@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_bad_inputs_raise_the_same_errors_on_both_backends(kin, backend, cls):
    ctrl = cls(kin, ControllerConfig(backend=backend))
    q, T_wv0, R_tv0 = _bench_start(kin)
    ctrl.reset(q)
    task = lissajous(T_wv0, R_tv0, 0.0)
    bad_q = q.copy()
    bad_q[5] = np.nan
    with pytest.raises(InputError, match="non-finite value nan"):
        ctrl.step(bad_q, task, DT)
    with pytest.raises(InputError, match="shape"):
        ctrl.step(q[:16], task, DT)
    with pytest.raises(InputError, match="dt"):
        ctrl.step(q, task, 0.0)
    with pytest.raises(InputError, match="dt"):
        ctrl.step(q, task, "fast")
    with pytest.raises(TaskError, match="unknown task type"):
        ctrl.step(q, object(), DT)
    with pytest.raises(InputError):
        ctrl.reset(np.full(17, np.inf))
    with pytest.raises(ConfigError, match="backend"):
        ctrl.set_config(ctrl.config.replace(backend="python" if backend == "compiled" else "compiled"))
    with pytest.raises(ConfigError):
        ctrl.set_config("fast")
    assert ctrl.step(q, task, DT).ok  # nothing was lost


def test_an_unknown_or_unavailable_backend_is_refused(kin, monkeypatch):
    with pytest.raises(ConfigError, match="backend"):
        ControllerConfig(backend="gpu")
    monkeypatch.setattr(native, "UNAVAILABLE_REASON", "controller._core is not built (test)")
    with pytest.raises(ConfigError, match="not built"):
        VKCController(kin, ControllerConfig(backend="compiled"))
    with pytest.warns(UserWarning, match="Python backend"):
        monkeypatch.setattr(native, "_announced", False)
        assert VKCController(kin, ControllerConfig()).backend == "python"  # auto falls back, and says so


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_failed_solves_give_the_same_documented_fallback_on_both_backends(kin, cls):
    py, cc = _pair(kin, cls)
    q, T_wv0, R_tv0 = _bench_start(kin)
    py.reset(q)
    cc.reset(q)
    task = lissajous(T_wv0, R_tv0, 0.0)
    good = [c.step(q, task, DT) for c in (py, cc)]
    _same_command(*good)
    for c in (py, cc):
        c.set_config(c.config.replace(max_iter=1))
    far = PoseTask(T_wv0[:3, 3] + [0.0, -0.2, 0.1], R_tv0)  # new data: one iteration cannot solve it
    for k in (0.5, 0.25):
        bad = [c.step(q, far, DT) for c in (py, cc)]
        _same_command(*bad)
        assert not bad[1].ok and "last command × 0.5" in bad[1].status and bad[1].qp1_status != "ok"
        assert bad[1].status == bad[0].status
        np.testing.assert_allclose(bad[1].qdot, k * good[1].qdot, atol=1e-15)
        assert np.isfinite(bad[1].dual_arm_manipulability)
    for c in (py, cc):
        c.set_config(c.config.replace(max_iter=4000))
    rec = [c.step(q, far, DT) for c in (py, cc)]
    _same_command(*rec)
    assert rec[1].ok  # recovers


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_the_recovery_ladder_and_reference_clipping_behave_the_same_on_both_backends(kin, cls):
    """An iteration cap of 15 under random forcing: nominal attempts fail, relaxed ones recover or fail too; then
    a tight reference_twist_limit clips the task and relative-pose twists. Same statuses, same commands."""
    caps = (10, 20) if cls is MasterSlaveController else (15, 15)  # iteration caps of the two halves
    py, cc = _pair(kin, cls, max_iter=caps[0])
    rng = np.random.default_rng(7)
    q, T_wv0, R_tv0 = _bench_start(kin)
    py.reset(q)
    cc.reset(q)
    seen = set()
    for i in range(150):
        if i == 75:
            for c in (py, cc):
                c.set_config(c.config.replace(max_iter=caps[1]))
        h = rng.normal(scale=[5, 5, 5, 0.5, 0.5, 0.5])
        a, b = py.step(q, AdmittanceTask(h), DT), cc.step(q, AdmittanceTask(h), DT)
        _same_command(a, b)
        seen.add("recovered" if "recovered" in b.status else "failed" if not b.ok else "ok")
        q = q + a.qdot * DT
    assert {"recovered", "failed"} <= seen
    for c in (py, cc):
        c.set_config(c.config.replace(max_iter=4000, reference_twist_limit=(0.002, 0.002)))
    a, b = (c.step(q, PoseTask(T_wv0[:3, 3] + [0.2, 0.0, 0.0], R_tv0), DT) for c in (py, cc))
    _same_command(a, b)
    assert b.ok and "task reference clipped to 0.002 m/s" in b.status


def test_reset_restores_a_fresh_controller(kin):
    q, T_wv0, R_tv0 = _bench_start(kin)
    a = VKCController(kin, ControllerConfig(backend="compiled"))
    first = [a.step(q, lissajous(T_wv0, R_tv0, i * DT), DT).qdot for i in range(20)]
    a.reset(q)
    again = [a.step(q, lissajous(T_wv0, R_tv0, i * DT), DT).qdot for i in range(20)]
    np.testing.assert_array_equal(np.array(first), np.array(again))


# ---------------------------------------------------------------------- a differential base: TIAGo++ (issue 16)
#: Compiled vs Python on TIAGo++. Its QP 2 is ~10× more sensitive to rounding than the PR2's (the Python path itself
#: moves by ~1e-13 when q moves by one part in 1e15, against ~1e-14 for the PR2), and the two backends' SVDs of the
#: arm Jacobians (LAPACK dgesvd / Eigen's Jacobi SVD) differ in the last bit, so the commands agree to ~1e-13
#: (measured 1.5e-13 on the benchmark's reference, 7e-13 twenty times faster), not to 1e-16 as on the PR2.
TOL_TIAGO = 1e-12
TIAGO = Path(__file__).resolve().parents[1] / "vkc_gym" / "assets" / "tiago_dual.xml"


@pytest.fixture(scope="module")
def kin_tiago():
    from controller import RobotKinematics

    return RobotKinematics.from_mjcf(TIAGO)


def _base_axes(q, qdot):
    """``(v_forward, v_sideways, ψ̇)`` of the command ``qdot`` at the base yaw ``q[2]``."""
    c, s = np.cos(q[2]), np.sin(q[2])
    return c * qdot[0] + s * qdot[1], -s * qdot[0] + c * qdot[1], qdot[2]


def _rim(kin, qdot, q):
    """The faster wheel's rim speed |v_forward| + |ψ̇| b/2 of a command, and r ω_max (× the default scale 1)."""
    v, _, w = _base_axes(q, qdot)
    d = kin.description
    return abs(v) + abs(w) * 0.5 * d.base_wheel_separation, d.base_wheel_radius * d.base_wheel_velocity_limit


@pytest.mark.parametrize(("cls", "master"), [(VKCController, None), (MasterSlaveController, "left")])
def test_tiago_on_a_moving_target_gives_the_same_joint_velocities(kin_tiago, cls, master):
    """The benchmark's reference ten times faster (the base drives and turns): the same commands, iterations and
    statuses, no sideways base velocity."""
    py, cc = _pair(kin_tiago, cls, master=master)
    assert cc._core is not None
    q, T_wv0, R_tv0 = _bench_start(kin_tiago)
    py.reset(q)
    cc.reset(q)
    worst = side = 0.0
    for i in range(300):
        task = lissajous(T_wv0, R_tv0, 10.0 * i * DT)
        a, b = py.step(q, task, DT), cc.step(q, task, DT)
        _same_command(a, b, tol=TOL_TIAGO)
        worst = max(worst, np.abs(a.qdot - b.qdot).max())
        side = max(side, abs(_base_axes(q, b.qdot)[1]))
        q = q + a.qdot * DT
    assert side <= 1e-9
    assert np.linalg.norm(q[:2] - kin_tiago.home[:2]) > 0.03  # the base drove
    np.testing.assert_allclose(b.p_wv, a.p_wv, atol=1e-12)


class _Twins:
    """A Python controller, its compiled twin and a second Python twin that sees ``q × (1 + 1e-15)``: where the
    wheel limits bind and the arms take up the rest, OSQP needs tens to hundreds of iterations and its answer is not
    determined to 1e-12 (the Python path moves by up to ~1e-10 under that perturbation of q), so there the compiled
    path must stay within 10× of the Python path's own sensitivity (as in
    test_hard_sequences_differ_no_more_than_the_python_path_from_itself)."""

    def __init__(self, kin, cls, master, q, **config):
        extra = {} if master is None else {"master": master}
        self.py, self.cc = _pair(kin, cls, master=master, **config)
        self.twin = cls(kin, ControllerConfig(backend="python", **config), **extra)
        for c in self.all:
            c.reset(q)
        self.d_compiled = self.d_python = 0.0

    @property
    def all(self):
        return (self.py, self.cc, self.twin)

    def step(self, q, task):
        a, b = self.py.step(q, task, DT), self.cc.step(q, task, DT)
        c = self.twin.step(q * (1.0 + 1e-15), task, DT)
        assert (a.ok, a.status, a.qp1_status, a.qp2_status) == (b.ok, b.status, b.qp1_status, b.qp2_status)
        self.d_compiled = max(
            self.d_compiled, np.abs(a.qdot - b.qdot).max(), np.abs(a.vkc_velocity - b.vkc_velocity).max()
        )
        self.d_python = max(self.d_python, np.abs(a.qdot - c.qdot).max())
        return a, b

    def check(self):
        assert self.d_compiled <= max(TOL_TIAGO, 10.0 * self.d_python), (self.d_compiled, self.d_python)


@pytest.mark.parametrize(
    ("cls", "master", "twist"),
    [
        (VKCController, None, (1.5, 0.0, 0.0, 0.0, 0.0, 0.0)),
        (MasterSlaveController, "right", (1.5, 0.0, 0.0, 0.0, 0.0, 0.0)),
        (MasterSlaveController, "right", (0.8, 0.0, 0.0, 0.0, 0.0, 1.5)),  # the VKC turns v by χ̇, not the base
    ],
)
def test_tiago_driven_into_its_wheel_limits_gives_the_same_joint_velocities(kin_tiago, cls, master, twist):
    """Driving faster than the wheels allow, straight or turning: the wheel rows bind (the rim speed reaches
    r ω_max, the base turning too in the master-slave case) on both backends alike, with no sideways velocity."""
    q = kin_tiago.home_configuration((0.2, -0.1, 0.3))
    twins = _Twins(kin_tiago, cls, master, q)
    rims = []
    for _ in range(100):
        a, b = twins.step(q, VelocityTask(twist))
        assert b.ok, b.status
        assert abs(_base_axes(q, b.qdot)[1]) <= 1e-9
        rims.append(_rim(kin_tiago, b.qdot, q))
        q = q + a.qdot * DT
    twins.check()
    rim, limit = max(r for r, _ in rims), rims[0][1]
    assert 0.999 * limit < rim <= limit + 1e-9


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_tiago_falls_back_and_recovers_the_same_way_on_both_backends(kin_tiago, cls):
    """A failed tick after the base turned and the limits shrank: the fallback is clipped in this tick's base axes
    and scaled into the new wheel polygon, identically; then the ladder recovers."""
    q = kin_tiago.home_configuration((0.0, 0.0, 0.3))
    twins = _Twins(kin_tiago, cls, None, q)
    task = VelocityTask([1.5, 0.0, 0.0, 0.0, 0.0, 0.5])
    for _ in range(20):
        a, _ = twins.step(q, task)
        q = q + a.qdot * DT
    q = q.copy()
    q[2] += 0.4
    for c in twins.all:
        c.set_config(c.config.replace(max_iter=1, velocity_limit_scale=0.2))
    _, b = twins.step(q, task)
    assert not b.ok and "last command × 0.5" in b.status
    rim, limit = _rim(kin_tiago, b.qdot, q)
    assert rim == pytest.approx(0.2 * limit, rel=1e-9) and abs(_base_axes(q, b.qdot)[1]) <= 1e-12
    for c in twins.all:
        c.set_config(c.config.replace(max_iter=4000))
    _, b = twins.step(q, task)
    assert b.ok
    twins.check()


def test_only_arms_the_core_cannot_build_are_refused(kin6):
    """What the compiled core still refuses: arms other than two of seven one-dof joints (both base types run)."""
    reason = native.unsupported_reason(VKCController(kin6, ControllerConfig(backend="python")).tick)
    assert "the arms have 12 joints" in reason and "two 7-joint arms" in reason
    with pytest.raises(ConfigError, match="backend='compiled' but the arms have 12 joints"):
        VKCController(kin6, ControllerConfig(backend="compiled"))


@pytest.mark.filterwarnings("ignore:controller:UserWarning")
def test_an_extension_built_before_the_differential_base_is_named_not_crashed_into(kin_tiago, monkeypatch):
    """A stale build (no set_differential_base) runs TIAGo++ on the Python path under "auto", saying why, and
    "compiled" is refused naming the rebuild."""
    from types import SimpleNamespace

    monkeypatch.setattr(native, "_core", SimpleNamespace(VKCCore=object))
    assert VKCController(kin_tiago, ControllerConfig()).backend == "python"
    with pytest.raises(ConfigError, match=r"predates the differential base.*rebuild"):
        VKCController(kin_tiago, ControllerConfig(backend="compiled"))
