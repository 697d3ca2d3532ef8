"""controller.native: the compiled tick (controller._core) equals the readable Python path, as measured on every CPU.

Recorded episodes are replayed open loop to both backends (the section "recorded episodes" below): at a fixed OSQP ρ
the commands and, per part, each QP's data, QP 1's answer, the measures and the gradient agree to 1e-12 on every
tick; at the default settings the statuses are equal and the commands within what OSQP's tolerances allow. Bad
inputs and failed solves behave the same on both.
"""

from __future__ import annotations

import math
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


def test_arms_of_six_and_seven_joints_run_compiled_and_other_arms_are_refused(kin, kin6):
    """Arm sizes come from the model: the PR2 (7-joint arms) and its 6-joint variant both run the compiled core;
    another arm size is refused, naming it."""
    from types import SimpleNamespace

    for k in (kin, kin6):
        for cls in (VKCController, MasterSlaveController):
            assert native.unsupported_reason(cls(k, ControllerConfig(backend="python")).tick) == ""
            assert cls(k, ControllerConfig(backend="compiled")).backend == "compiled"
    tick = VKCController(kin6, ControllerConfig(backend="python")).tick
    five = SimpleNamespace(kin=tick.kin, model=SimpleNamespace(nq=10, nv=10))
    assert "the arms have 10 joints" in native.unsupported_reason(five)
    assert "two arms of 6 or 7 joints" in native.unsupported_reason(five)


@pytest.mark.filterwarnings("ignore:controller:UserWarning")
def test_an_extension_built_before_the_differential_base_is_named_not_crashed_into(kin_tiago, monkeypatch):
    """A stale build (no set_differential_base) runs TIAGo++ on the Python path under "auto", saying why, and
    "compiled" is refused naming the rebuild."""
    from types import SimpleNamespace

    monkeypatch.setattr(native, "_core", SimpleNamespace(VKCCore=object))
    assert VKCController(kin_tiago, ControllerConfig()).backend == "python"
    with pytest.raises(ConfigError, match=r"predates the differential base.*rebuild"):
        VKCController(kin_tiago, ControllerConfig(backend="compiled"))


# ------------------------------------------------------------- recorded episodes replayed on both backends
# The equivalence the compiled core keeps with the readable Python path, measured so that it holds on every CPU.
# OSQP's adaptive ρ re-estimates ρ from the ratio of its residuals; on QP 2 the primal residual is ~1e-17, so that
# ratio is rounding noise, and ρ (hence the iteration count and, carried by the warm start, the later ticks) depends
# on the last bits of numpy's BLAS/LAPACK products, i.e. on the CPU's OpenBLAS kernel. So:
#
# * the inputs are recorded once, by the compiled core (no BLAS: bitwise the same on every CPU) in closed loop, and
#   replayed open loop to both backends: the same (q, task, dt), resets and set_config calls, tick by tick;
# * strict (test_a_fixed_rho_replay_...): with ``adaptive_rho=False`` (ρ = RHO every iteration) OSQP's iterates are a
#   fixed function of the data, so the commands must agree to TOL_STRICT on every tick;
# * per part (test_every_part_of_every_tick_...): the QP data (P, q, A, l, u) of each QP, QP 1's answer, the
#   measures and the gradient (14), as each backend computed them (VKCController.qp_data), to TOL_STRICT;
# * default settings (test_the_default_settings_...): adaptive ρ on, equal statuses, 99 % of ticks within
#   TYPICAL_FRACTION of, and every tick within, a bound derived from OSQP's termination test (_solver_bound).
RHO = 0.1
FIXED_RHO = {"adaptive_rho": False, "rho": RHO}
TOL_STRICT = 1e-12
#: 99 % of ticks under the default settings stay within this fraction of the bound OSQP's tolerances allow
#: (_solver_bound). Not an absolute 1e-7: once a solve stops one termination check earlier on one backend (adaptive
#: ρ), the warm start carries that ε-sized difference on for the rest of the episode (measured up to 1.6e-5 on
#: TIAGo++'s 60 s TableCarry, 3 % of its bound), so any absolute figure below the tolerances is one kernel's luck.
TYPICAL_FRACTION = 0.1


class _Recorder:
    """Wraps a controller's ``reset``, ``set_config`` and ``step`` and records each call's inputs, in order."""

    def __init__(self, ctrl):
        self.config = ctrl.config
        self.calls = []
        self._reset, self._set_config, self._step = ctrl.reset, ctrl.set_config, ctrl.step
        ctrl.reset, ctrl.set_config, ctrl.step = self.reset, self.set_config, self.step

    def reset(self, q0):
        self.calls.append(("reset", np.array(q0, dtype=float)))
        return self._reset(q0)

    def set_config(self, config):
        self.calls.append(("config", config))
        return self._set_config(config)

    def step(self, q, task, dt):
        self.calls.append(("step", np.array(q, dtype=float), task, float(dt)))
        return self._step(q, task, dt)


class _Episode:
    """A recorded episode: the controller class (and master arm), its robot model, first configuration and the
    calls; ``seen`` what the recording run's commands went through."""

    def __init__(self, name, kin, cls, master, rec, seen=()):
        self.name, self.kin, self.cls, self.master = name, kin, cls, master
        self.config, self.calls, self.seen = rec.config, rec.calls, set(seen)

    @property
    def ticks(self) -> int:
        return sum(c[0] == "step" for c in self.calls)


def _kinematic_episode(name, kin, cls, master=None, yaw=0.0) -> _Episode:
    """A kinematic closed loop (q += q̇ dt) through the stretches the backends must agree on: the benchmark's
    reference ten times faster, with and without feed-forward and the posture term; velocity tasks driving the base
    into its limits (TIAGo++: the wheel polygon); a failed tick after the base turned and the limits shrank (the
    fallback), then the recovery; random admittance forcing (QP 2's hard cases) under an iteration cap of 15 (the
    recovery ladder's relaxed attempts, and failures); a joint driven into its position limit; a clipped reference."""
    extra = {} if master is None else {"master": master}
    ctrl = cls(kin, ControllerConfig(backend="compiled", vkc_posture_gain=0.0), **extra)
    rec = _Recorder(ctrl)
    seen = set()
    differential = kin.base_type == "differential"
    q = kin.home_configuration((0.1, -0.05, yaw))
    ctrl.reset(q)
    s = kin.compute(q)
    T_tv0 = virtual_end_effector(s.T_te1, s.T_te2)
    T_wv0, R_tv0 = s.T_wt @ T_tv0, T_tv0[:3, :3]

    def run(task, n=1):
        nonlocal q
        for _ in range(n):
            cmd = ctrl.step(q, task(len(rec.calls)) if callable(task) else task, DT)
            seen.add("recovered" if "recovered" in cmd.status else "fallback" if not cmd.ok else "ok")
            if "clipped" in cmd.status:
                seen.add("clipped")
            if differential:
                assert abs(_base_axes(q, cmd.qdot)[1]) <= 1e-9  # never sideways
                rim, limit = _rim(kin, cmd.qdot, q)
                assert rim <= limit * ctrl.config.velocity_limit_scale + 1e-9
                if rim > 0.999 * limit * ctrl.config.velocity_limit_scale:
                    seen.add("wheel limit")
            q = q + cmd.qdot * DT
        return cmd

    run(lambda i: lissajous(T_wv0, R_tv0, 10.0 * i * DT), 120)
    ctrl.set_config(ctrl.config.replace(feedforward=True, vkc_posture_gain=0.5))
    run(lambda i: lissajous(T_wv0, R_tv0, 10.0 * i * DT), 60)
    ctrl.set_config(ctrl.config.replace(feedforward=False, vkc_posture_gain=0.0))
    phase = np.arange(6)
    run(lambda i: VelocityTask(0.1 * np.sin(0.01 * i + phase)), 30)
    drive = VelocityTask([1.5, 0.0, 0.0, 0.0, 0.0, 0.5])
    run(drive, 40)
    # the base turns and the limits shrink in one tick that cannot be solved: the fallback, then recovery
    q = q.copy()
    q[2] += 0.4
    ctrl.set_config(ctrl.config.replace(max_iter=1, velocity_limit_scale=0.2))
    q_failed = q
    cmd = run(drive)
    assert not cmd.ok and "last command × 0.5" in cmd.status
    if differential:  # the last command × 0.5, scaled into the shrunk wheel polygon in this tick's base axes
        rim, limit = _rim(kin, cmd.qdot, q_failed)
        assert rim == pytest.approx(0.2 * limit, rel=1e-9)
    run(drive)
    ctrl.set_config(ctrl.config.replace(max_iter=4000))
    run(drive, 10)
    ctrl.set_config(ctrl.config.replace(velocity_limit_scale=1.0, max_iter=15))
    rng = np.random.default_rng(7)
    run(lambda i: AdmittanceTask(rng.normal(scale=[5, 5, 5, 0.5, 0.5, 0.5])), 60)
    ctrl.set_config(ctrl.config.replace(max_iter=4000))
    run(lambda i: AdmittanceTask(rng.normal(scale=[5, 5, 5, 0.5, 0.5, 0.5])), 40)
    # a joint near its upper position limit, pushed towards it: the position-limit velocity bound binds
    j = 3 + int(np.argmax(np.isfinite(kin.q_upper[3:])))
    q = q.copy()
    q[j] = kin.q_upper[j] - 0.03
    ctrl.reset(q)
    run(lambda i: AdmittanceTask(np.array([5, 5, 5, 0.5, 0.5, 0.5]) * np.sin(0.05 * i + phase)), 40)
    ctrl.set_config(ctrl.config.replace(reference_twist_limit=(0.002, 0.002)))
    s = kin.compute(q)
    run(
        PoseTask(s.T_wt[:3, 3] + s.T_wt[:3, :3] @ virtual_end_effector(s.T_te1, s.T_te2)[:3, 3] + [0.2, 0, 0], R_tv0),
        10,
    )
    assert {"ok", "fallback", "clipped"} <= seen
    return _Episode(name, kin, cls, master, rec, seen)


def _rotated_torso_episode(tmp_path) -> _Episode:
    """Torso axes ≠ base axes (the tick rotates its base-frame results), and a first step without reset whose task
    carries a RelativePose 1 mm off the measured one (χ_0 taken at that step)."""
    from test_tick import _rotated_torso_model  # (pytest puts tests/ on sys.path)

    from controller import RelativePose

    kin = _rotated_torso_model(tmp_path)
    ctrl = VKCController(kin, ControllerConfig(backend="compiled", vkc_posture_gain=0.2))
    rec = _Recorder(ctrl)
    q, T_wv0, R_tv0 = _bench_start(kin)
    s = kin.compute(q)
    rel = RelativePose(
        s.T_te1[:3, :3].T @ (s.T_te2[:3, 3] - s.T_te1[:3, 3]) + [0, 0.001, 0], s.T_te1[:3, :3].T @ s.T_te2[:3, :3]
    )
    for i in range(150):
        base = lissajous(T_wv0, R_tv0, 5.0 * i * DT)
        q = q + ctrl.step(q, PoseTask(base.p_wv, base.R_tv, relative=rel), DT).qdot * DT
    return _Episode("pr2 rotated torso VKC", kin, VKCController, None, rec, {"ok"})


def _table_carry_episode(robot: str, controller: str, steps: int) -> _Episode:
    """``steps`` agent steps of a TableCarry episode (seed 3) under small seeded random actions (so the env calls
    set_config with new weights every step), its controller's calls recorded."""
    import gymnasium as gym

    import vkc_gym  # noqa: F401  (registers the environments)

    env = gym.make("vkc_gym/TableCarry-v0", robot=robot, controller=controller)
    inner = env.unwrapped
    ctrl = inner.controller
    assert ctrl.backend == "compiled"
    rec = _Recorder(ctrl)
    env.reset(seed=3)
    rng = np.random.default_rng(5)
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-0.3, 0.3, env.action_space.shape))
        if terminated or truncated:
            break
    env.close()
    cls = VKCController if controller == "vkc" else MasterSlaveController
    return _Episode(
        f"{robot} TableCarry {controller}", inner.kin, cls, ctrl.master if controller != "vkc" else None, rec
    )


def _replay(ep: _Episode, on_tick, **settings):
    """Feed the episode's calls to a Python-backend and a compiled-backend controller built from the recorded
    configuration with ``settings`` (OSQP's) on top, capturing each tick's QP data; ``on_tick(a, b, da, db, qs)``
    gets both commands, both backends' :meth:`~controller.controller_base.ControllerBase.qp_data` and the Python
    backend's workspaces."""
    extra = {} if ep.master is None else {"master": ep.master}
    ctrls = [ep.cls(ep.kin, ep.config.replace(backend=b, **settings), **extra) for b in ("python", "compiled")]
    assert [c.backend for c in ctrls] == ["python", "compiled"]
    for c in ctrls:
        c.capture_qp_data()
    for call in ep.calls:
        if call[0] == "reset":
            for c in ctrls:
                c.reset(call[1])
        elif call[0] == "config":
            for c in ctrls:
                c.set_config(call[1].replace(backend=c.config.backend, **settings))
        else:
            _, q, task, dt = call
            a, b = (c.step(q, task, dt) for c in ctrls)
            on_tick(a, b, ctrls[0].qp_data(a), ctrls[1].qp_data(b), ctrls[0]._backend._workspaces())


def _close(a, b) -> float:
    """max |a − b| / max(1, |a|) over the entries: absolute for values up to 1, relative beyond (P's slack weights
    2e6, the duals of the slack rows)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    return float((np.abs(a - b) / np.maximum(1.0, np.abs(a))).max(initial=0.0))


def _a_bound_binds(d: dict) -> bool:
    """Whether an inequality row (a velocity, position-limit or wheel bound) holds its answer at a bound, to ten of
    OSQP's tolerances (1e-5: ADMM ends within ~1e-6 of an active bound, not on it)."""
    import scipy.sparse as sp

    for qp in (d["qp1"], d["qp2"]):
        if qp is None or qp["x"] is None:
            continue
        A = sp.csc_matrix((qp["A"], qp["A_indices"], qp["A_indptr"]), shape=(qp["l"].size, qp["x"].size))
        Ax, ineq = A @ qp["x"], qp["l"] < qp["u"]
        if np.any(np.minimum(np.abs(Ax - qp["l"]), np.abs(Ax - qp["u"]))[ineq] <= 1e-5):
            return True
    return False


def _strict_and_parts(ep: _Episode) -> dict:
    """Replay ``ep`` at a fixed ρ; per tick the largest command difference and per part the largest
    difference (:func:`_close`), and which statuses differed."""
    worst = {"command": 0.0}
    mismatches = []
    seen = set()

    def on_tick(a, b, da, db, _):
        d = max(np.abs(a.qdot - b.qdot).max(), np.abs(a.vkc_velocity - b.vkc_velocity).max())
        worst["command"] = max(worst["command"], d)
        same = (a.ok, a.status, a.qp1_status, a.qp2_status, a.qp1_iterations, a.qp2_iterations) == (
            b.ok,
            b.status,
            b.qp1_status,
            b.qp2_status,
            b.qp1_iterations,
            b.qp2_iterations,
        )
        if not same:
            mismatches.append(
                (a.status, b.status, a.qp1_iterations, b.qp1_iterations, a.qp2_iterations, b.qp2_iterations)
            )
        seen.add("recovered" if "recovered" in b.status else "fallback" if not b.ok else "ok")
        if _a_bound_binds(db):
            seen.add("bound active")
        parts = {
            "measures": _close(
                [a.manipulability_left, a.manipulability_right, a.vkc_manipulability_left, a.vkc_manipulability_right],
                [b.manipulability_left, b.manipulability_right, b.vkc_manipulability_left, b.vkc_manipulability_right],
            ),
            "gradient (14)": _close(da["gradient"], db["gradient"]),
            "errors": max(
                _close(getattr(a, k), getattr(b, k))
                for k in (
                    "translation_error",
                    "orientation_error",
                    "relative_translation_error",
                    "relative_orientation_error",
                )
            ),
            "J_arms": _close(a._tick.J_arms, b._tick.J_arms),
            "p_wv, R_wv": max(_close(a.p_wv, b.p_wv), _close(a.R_wv, b.R_wv)),
        }
        if da["gradient_coefficients"] is not None:
            parts["gradient coefficients"] = _close(da["gradient_coefficients"], db["gradient_coefficients"])
        for qp in ("qp1", "qp2"):
            x, y = da[qp], db[qp]
            assert (x is None) == (y is None), qp
            if x is None:
                continue
            np.testing.assert_array_equal(x["A_indices"], y["A_indices"])
            np.testing.assert_array_equal(x["A_indptr"], y["A_indptr"])
            for k in ("P", "q", "A", "l", "u"):
                parts[f"{qp} {k}"] = _close(x[k], y[k])
            assert (x["x"] is None) == (y["x"] is None), qp
            if qp == "qp1" and x["x"] is not None:
                parts["qp1 answer"] = _close(x["x"], y["x"])
        for k, v in parts.items():
            worst[k] = max(worst.get(k, 0.0), v)

    _replay(ep, on_tick, **FIXED_RHO)
    return {"worst": worst, "mismatches": mismatches, "seen": seen}


_EPISODES = {}


def _episode(name: str, tmp_path_factory) -> _Episode:
    """The recorded episodes, each recorded once per session (by the compiled core: the same on every CPU)."""
    if name not in _EPISODES:
        from controller import RobotKinematics

        if name.startswith("tiago"):
            kin = RobotKinematics.from_mjcf(TIAGO)
        elif name.startswith("pr2 six-joint"):
            from conftest import six_joint_arm_text  # (pytest puts tests/ on sys.path)

            path = tmp_path_factory.mktemp("robot6") / "pr2_six_joint_arms.xml"
            path.write_text(six_joint_arm_text())
            kin = RobotKinematics.from_mjcf(path)
        else:
            kin = RobotKinematics.from_mjcf()
        builders = {
            "pr2 kinematic VKC": lambda: _kinematic_episode(name, kin, VKCController),
            "pr2 kinematic master-slave": lambda: _kinematic_episode(name, kin, MasterSlaveController, "left"),
            "pr2 six-joint kinematic VKC": lambda: _kinematic_episode(name, kin, VKCController),
            "pr2 six-joint kinematic master-slave": lambda: _kinematic_episode(
                name, kin, MasterSlaveController, "right"
            ),
            "tiago kinematic VKC": lambda: _kinematic_episode(name, kin, VKCController, yaw=0.3),
            "tiago kinematic master-slave": lambda: _kinematic_episode(name, kin, MasterSlaveController, "right", 0.3),
            "pr2 rotated torso VKC": lambda: _rotated_torso_episode(tmp_path_factory.mktemp("torso")),
            "pr2 TableCarry VKC": lambda: _table_carry_episode("pr2", "vkc", 30),
            "pr2 TableCarry master-slave": lambda: _table_carry_episode("pr2", "master_slave", 30),
            "tiago TableCarry VKC": lambda: _table_carry_episode("tiago_dual", "vkc", 30),
            "tiago TableCarry master-slave": lambda: _table_carry_episode("tiago_dual", "master_slave", 30),
            "pr2 TableCarry VKC 60 s": lambda: _table_carry_episode("pr2", "vkc", 10**6),
            "tiago TableCarry VKC 60 s": lambda: _table_carry_episode("tiago_dual", "vkc", 10**6),
        }
        _EPISODES[name] = builders[name]()
    return _EPISODES[name]


FAST = [
    "pr2 kinematic VKC",
    "pr2 kinematic master-slave",
    "pr2 six-joint kinematic VKC",
    "pr2 six-joint kinematic master-slave",
    "tiago kinematic VKC",
    "tiago kinematic master-slave",
    "pr2 rotated torso VKC",
    "pr2 TableCarry VKC",
    "pr2 TableCarry master-slave",
    "tiago TableCarry VKC",
    "tiago TableCarry master-slave",
]
SLOW = [pytest.param(n, marks=pytest.mark.slow) for n in ("pr2 TableCarry VKC 60 s", "tiago TableCarry VKC 60 s")]
_STRICT = {}


def _strict(name, tmp_path_factory) -> dict:
    if name not in _STRICT:
        _STRICT[name] = _strict_and_parts(_episode(name, tmp_path_factory))
    return _STRICT[name]


@pytest.mark.parametrize("name", FAST + SLOW)
def test_a_fixed_rho_replay_gives_the_same_commands_on_every_tick(name, tmp_path_factory):
    """Strict: at a fixed ρ (``adaptive_rho=False``, ρ = RHO) the two backends, fed the same recorded calls, give
    the same statuses and iteration counts and joint and VKC velocities within TOL_STRICT on every tick (measured
    ≤ 1e-14; a gain off by one part in 1e9 in one row moves them by more than 1e-11)."""
    r = _strict(name, tmp_path_factory)
    print(
        f"{name}: {_episode(name, tmp_path_factory).ticks} ticks, commands max {r['worst']['command']:.1e}, {r['seen']}"
    )
    assert not r["mismatches"], r["mismatches"][:5]
    assert r["worst"]["command"] <= TOL_STRICT
    if "kinematic" in name:  # the stretches the episode is built for were replayed, not only recorded
        assert {"ok", "fallback", "recovered", "bound active"} <= r["seen"]


@pytest.mark.parametrize("name", FAST + SLOW)
def test_every_part_of_every_tick_is_the_same_on_both_backends(name, tmp_path_factory):
    """Per part, in the same fixed-ρ replay: each QP's data as it goes to OSQP (P, q, A in its fixed CSC pattern, l,
    u), QP 1's answer, the measures |γ_i|, |γ_vi|, the gradient (14) (|γ_i| g_i and its coefficients), the arm
    Jacobians, v's pose and the task errors, within TOL_STRICT on every tick: absolute up to 1, relative beyond
    (:func:`_close`; measured ≤ 1e-14)."""
    worst = _strict(name, tmp_path_factory)["worst"]
    print(name, {k: f"{v:.1e}" for k, v in worst.items()})
    bad = {k: v for k, v in worst.items() if v > TOL_STRICT}
    assert not bad, bad


def _osqp_tolerances(d: dict, P: np.ndarray, config) -> tuple[float, float]:
    """``(ε_prim, ε_dual)`` of OSQP's termination test for the answer ``(x, y)`` of the data ``d`` (scaling off,
    unscaled termination: :func:`~controller.qp.solver_settings`): ``ε_prim = eps_abs + eps_rel max(‖Ax‖∞, ‖z‖∞)``
    with ``z = Π_[l,u](Ax)``, ``ε_dual = eps_abs + eps_rel max(‖Px‖∞, ‖Aᵀy‖∞, ‖q‖∞)``."""
    import scipy.sparse as sp

    x, y = d["x"], d["y"]
    A = sp.csc_matrix((d["A"], d["A_indices"], d["A_indptr"]), shape=(d["l"].size, x.size))
    Ax = A @ x
    z = np.clip(Ax, d["l"], d["u"])
    e_p = config.eps_abs + config.eps_rel * max(np.abs(Ax).max(), np.abs(z).max())
    e_d = config.eps_abs + config.eps_rel * max(np.abs(P * x).max(), np.abs(A.T @ y).max(), np.abs(d["q"]).max())
    return e_p, e_d


def _solver_bound(da: dict, db: dict, slack, attempt: int, config) -> tuple[float, float]:
    """``(‖x_a − x_b‖∞ over the non-slack variables, its bound)`` for one QP both backends solved.

    Derivation. OSQP stops at an ``(x, y)`` whose residuals satisfy ``‖Px + q + Aᵀy‖∞ ≤ ε_dual`` and
    ``‖Ax − z‖∞ ≤ ε_prim`` (:func:`_osqp_tolerances`, from ``eps_abs``, ``eps_rel`` and the problem's scale), with
    ``z ∈ [l, u]`` and ``y`` in its normal cone. Such an ``x`` is the exact minimiser of the same QP with ``q``
    moved by the dual residual and ``l``, ``u`` by the primal one. The minimiser of a strongly convex QP moves by at
    most ``‖δq‖₂ / λ_min(P)`` when ``q`` moves by ``δq`` (P is diagonal here, ``λ_min`` its smallest entry, slack
    weights × the recovery ladder's factor on a relaxed attempt); every row is either a bound on one variable
    (moves it by at most the bound's move) or an equality row with its own free slack, ``a·x − ν = b``, whose right
    side moving by ``δb`` moves the non-slack variables by at most ``‖δb‖₂ / σ₊`` (``σ₊`` the smallest non-zero
    singular value of those rows over the non-slack columns: the pseudo-inverse, reached as the slack weight → ∞).
    The two backends' data differ by ``δq``, ``δl``, ``δu`` (what each computed: QP 2's right side carries QP 1's
    answer), and each answer carries its own residuals (∞-norm to 2-norm: × √n, √m), so

        ‖x_a − x_b‖∞ ≤ (‖δq‖₂ + √n (ε_dual,a + ε_dual,b)) / λ_min + max(1, 1/σ₊) (‖δb‖₂ + √m (ε_prim,a + ε_prim,b)).

    With the default 1e-6 tolerances this is ~1e-5 to 1e-4 per QP: far above the backends' usual difference (one
    termination check apart, ~1e-6) and below a 1e-3 error in a row."""
    import scipy.sparse as sp

    from controller.qp import RELAXATION

    n, m = da["x"].size, da["l"].size
    P = np.array(da["P"], dtype=float)
    if attempt > 0:
        P[slack] *= RELAXATION[attempt - 1]
    e_pa, e_da = _osqp_tolerances(da, P, config)
    e_pb, e_db = _osqp_tolerances(db, P, config)
    free = np.setdiff1d(np.arange(n), slack)
    A = sp.csc_matrix((da["A"], da["A_indices"], da["A_indptr"]), shape=(m, n)).toarray()
    eq = da["l"] == da["u"]
    s = np.linalg.svd(A[np.ix_(eq, free)], compute_uv=False)
    s_plus = s[s > 1e-9 * s[0]].min()
    dq = np.linalg.norm(da["q"] - db["q"])
    db_ = max(np.linalg.norm(da["l"] - db["l"]), np.linalg.norm(da["u"] - db["u"]))
    bound = (dq + math.sqrt(n) * (e_da + e_db)) / P.min() + max(1.0, 1.0 / s_plus) * (
        db_ + math.sqrt(m) * (e_pa + e_pb)
    )
    return float(np.abs(da["x"][free] - db["x"][free]).max()), bound


def _check_data_apart_from_qp1s_answer(a, da: dict, db: dict, over: list) -> None:
    """Under the default settings the QP data must still agree to TOL_STRICT (:func:`_close`), except the right side
    of the VKC controller's rows (8) (QP 2's rows 0-11), which carries QP 1's answer χ̇: there by at most what that
    answer's difference moves them, ``V_tei = [v + ω × (t_i − t_v); ω]`` with ``ω = J_ang χ̇_ang`` (``J_ang``'s three
    columns unit vectors, ``‖J_ang‖₂ ≤ √3``): ``‖δ‖∞ ≤ ‖δχ̇_lin‖∞ + √3 ‖δχ̇_ang‖₂ max(1, max_i ‖t_i − t_v‖)``."""
    for name in ("qp1", "qp2"):
        x, y = da[name], db[name]
        if (x is None) != (y is None):
            over.append((name, "ran on one backend only"))
        if x is None or y is None:
            continue
        for k in ("P", "q", "A", "l", "u"):
            u, v = x[k], y[k]
            if name == "qp2" and k in ("l", "u"):
                u, v = u[12:], v[12:]
            if _close(u, v) > TOL_STRICT:
                over.append((name, k, _close(u, v)))
    x1a, x1b, qp2 = da["qp1"], db["qp1"], da["qp2"]
    if qp2 is not None and db["qp2"] is not None and x1a["x"] is not None and x1b["x"] is not None:
        dchi = x1a["x"][3:9] - x1b["x"][3:9]
        tv = np.array(a._tick.tv)
        r = max(np.linalg.norm(np.array(a._tick.t1) - tv), np.linalg.norm(np.array(a._tick.t2) - tv))
        allowed = np.abs(dchi[:3]).max() + math.sqrt(3.0) * np.linalg.norm(dchi[3:]) * max(1.0, r) + TOL_STRICT
        moved = max(
            np.abs(qp2["l"][:12] - db["qp2"]["l"][:12]).max(), np.abs(qp2["u"][:12] - db["qp2"]["u"][:12]).max()
        )
        if moved > allowed:
            over.append(("qp2 rows (8)", moved, allowed))


def _default_settings_replay(ep: _Episode) -> dict:
    """Replay ``ep`` with the default OSQP settings (adaptive ρ on); per tick the command difference and the bound
    of :func:`_solver_bound` (the larger of the QPs' bounds, × 2 for the clip of the base into a differential
    base's wheel polygon), the QPs' answers against their own bounds, and the status mismatches."""
    diffs, bounds, over, mismatches = [], [], [], []
    last = [0.0]

    def on_tick(a, b, da, db, qs):
        if (a.ok, a.status, a.qp1_status, a.qp2_status) != (b.ok, b.status, b.qp1_status, b.qp2_status):
            mismatches.append((a.status, b.status))
        _check_data_apart_from_qp1s_answer(a, da, db, over)
        tick_bound = None
        for i, name in enumerate(("qp1", "qp2")):
            x, y = da[name], db[name]
            if x is None or x["x"] is None or y is None or y["x"] is None:
                continue
            d, bound = _solver_bound(x, y, qs[i]._slack, qs[i].attempt, ep.config)
            if d > bound:
                over.append((name, d, bound))
            tick_bound = max(tick_bound or 0.0, 2.0 * bound)
        if tick_bound is None or not a.ok:  # the fallback: the last command × fallback_scale, clipped
            tick_bound = last[0]
        last[0] = tick_bound
        diffs.append(max(np.abs(a.qdot - b.qdot).max(), np.abs(a.vkc_velocity - b.vkc_velocity).max()))
        bounds.append(tick_bound)

    _replay(ep, on_tick)
    return {"diffs": np.array(diffs), "bounds": np.array(bounds), "over": over, "mismatches": mismatches}


@pytest.mark.parametrize("name", FAST + SLOW)
def test_the_default_settings_agree_within_the_solvers_tolerance(name, tmp_path_factory):
    """Default settings (adaptive ρ, eps_abs = eps_rel = 1e-6): the same statuses on every tick; the QP data equal
    to TOL_STRICT except where they carry QP 1's answer, and there within what it moves them
    (:func:`_check_data_apart_from_qp1s_answer`); on every tick the QPs' answers and the commands within the bound
    that OSQP's termination test allows (:func:`_solver_bound`, derived from eps_abs, eps_rel and each tick's data:
    1e-4 to 5e-4), and on 99 % of ticks within TYPICAL_FRACTION of it (measured: the commands ≤ 1.6e-5, ≤ 3 % of
    the bound)."""
    r = _default_settings_replay(_episode(name, tmp_path_factory))
    d, b = r["diffs"], r["bounds"]
    ratio = np.where(d == 0.0, 0.0, d / np.maximum(b, 1e-300))
    print(
        f"{name}: {d.size} ticks, max {d.max():.1e}, 99th percentile {np.quantile(d, 0.99):.1e}, > 1e-7:"
        f" {np.sum(d > 1e-7)}; bound min {b.min():.1e} median {np.median(b):.1e}; max diff / bound {ratio.max():.3f}"
    )
    assert not r["mismatches"], r["mismatches"][:5]
    assert not r["over"], r["over"][:5]
    assert np.mean(ratio <= TYPICAL_FRACTION) >= 0.99
    assert np.all(d <= b)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_a_fixed_rho_is_a_construction_setting_on_both_backends(kin, backend):
    """``rho``/``adaptive_rho`` reach OSQP through :func:`~controller.qp.solver_settings` (both backends) at set-up;
    a running controller refuses to change them, naming the field and both values."""
    from controller.qp import solver_settings

    config = ControllerConfig(backend=backend, **FIXED_RHO)
    assert {k: solver_settings(config)[k] for k in FIXED_RHO} == FIXED_RHO
    assert {k: solver_settings(ControllerConfig())[k] for k in FIXED_RHO} == {"adaptive_rho": True, "rho": 0.01}
    ctrl = VKCController(kin, config)
    q, T_wv0, R_tv0 = _bench_start(kin)
    assert ctrl.step(q, lissajous(T_wv0, R_tv0, 0.0), DT).ok
    with pytest.raises(ConfigError, match=r"ControllerConfig\.adaptive_rho cannot change .*False → True"):
        ctrl.set_config(ctrl.config.replace(adaptive_rho=True))
    with pytest.raises(ConfigError, match=r"ControllerConfig\.rho cannot change .*0\.1 → 0\.01"):
        ctrl.set_config(ctrl.config.replace(rho=0.01))
    with pytest.raises(ConfigError, match=r"ControllerConfig\.rho must be finite and in \(0, 1e\+06\], got 0\.0"):
        ControllerConfig(rho=0.0)


# ------------------------------------------------------------------ threads (the core releases the GIL) and timers
def _closed_loop(ctrl, kin, ticks: int, barrier=None) -> list:
    """``ticks`` closed-loop ticks of the benchmark's reference from home: each command's bytes and statuses."""
    q, T_wv0, R_tv0 = _bench_start(kin)
    ctrl.reset(q)
    if barrier is not None:
        barrier.wait()
    out = []
    for i in range(ticks):
        cmd = ctrl.step(q, lissajous(T_wv0, R_tv0, 10 * i * DT), DT)
        out.append((cmd.qdot.tobytes(), cmd.vkc_velocity.tobytes(), cmd.status, cmd.qp1_iterations, cmd.qp2_iterations))
        q = q + cmd.qdot * DT
    return out


def test_two_controllers_stepped_from_two_threads_give_bitwise_the_sequential_commands(kin):
    """The compiled step runs its C++ work without the GIL (VKCCore.step_*): two controllers stepped at once from
    two threads give bitwise the commands each gives alone (the cores share no state)."""
    import threading

    def make():
        return [
            VKCController(kin, ControllerConfig(backend="compiled")),
            MasterSlaveController(kin, ControllerConfig(backend="compiled")),
        ]

    ticks = 300
    alone = [_closed_loop(c, kin, ticks) for c in make()]
    results = [None, None]
    barrier = threading.Barrier(2)

    def run(k, ctrl):
        results[k] = _closed_loop(ctrl, kin, ticks, barrier)

    threads = [threading.Thread(target=run, args=(k, c)) for k, c in enumerate(make())]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert results[0] == alone[0]
    assert results[1] == alone[1]


def test_the_per_part_timers_cover_each_part_of_a_tick_and_are_off_by_default(kin):
    """VKCCore.set_profile (``python -m controller.bench --profile``): each part of the C++ call is timed, a QP
    that does not run is not, and nothing is timed when the timers are off (the default)."""
    q, T_wv0, R_tv0 = _bench_start(kin)
    vkc, ms = (
        VKCController(kin, ControllerConfig(backend="compiled")),
        MasterSlaveController(kin, ControllerConfig(backend="compiled")),
    )
    for ctrl in (vkc, ms):
        ctrl.reset(q)
        ctrl.step(q, lissajous(T_wv0, R_tv0, 0.0), DT)
        assert ctrl._backend._core.profile()["ticks"] == 0  # off: nothing timed
        ctrl._backend._core.set_profile(True)
        for i in range(3):
            ctrl.step(q, lissajous(T_wv0, R_tv0, i * DT), DT)
        p = ctrl._backend._core.profile()
        assert p.pop("ticks") == 3
        ran = {k for k, v in p.items() if v > 0.0}
        assert all(v >= 0.0 for v in p.values())
        expect = {
            "pinocchio",
            "kinematics",
            "measures",
            "rows",
            "qp1 update",
            "qp1 factorisation",
            "qp1 solve",
            "output",
        }
        if ctrl is vkc:
            expect |= {"qp2 update", "qp2 factorisation", "qp2 solve"}
        assert ran == expect
        ctrl._backend._core.set_profile(False)
        ctrl.step(q, lissajous(T_wv0, R_tv0, 0.0), DT)
        assert ctrl._backend._core.profile()["ticks"] == 0


# ------------------------------------------------------------------ one field list, one layout per QP
@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_the_core_is_handed_exactly_the_keys_it_reads(kin, cls):
    """config_dict gives VKCCore.set_config the keys it reads (``_core.CONFIG_KEYS`` and one P diagonal per QP
    layout), no more; a missing or unknown key is refused, naming it."""
    from controller import _core

    ctrl = cls(kin, ControllerConfig(backend="compiled"))
    d = native.config_dict(ctrl.config, ctrl.kin, ctrl._backend.layouts, ctrl._backend._master)
    p_keys = {f"P {layout.name}" for layout in ctrl._backend.layouts}
    assert set(d) == set(_core.CONFIG_KEYS) | p_keys
    missing = dict(d)
    del missing["gain_orientation"]
    with pytest.raises(ValueError, match="missing key 'gain_orientation'"):
        ctrl._backend._core.set_config(missing)
    with pytest.raises(ValueError, match="unknown key 'gain_typo'"):
        ctrl._backend._core.set_config({**d, "gain_typo": 1.0})


def test_every_core_field_reaches_the_compiled_core_and_no_other_does(kin):
    """config.FIELD_USE's "core" fields (native.CONFIG_FIELDS) each change what ``ControllerBase.set_config`` hands the
    core's ``set_config`` (recorded on its way in, once per call), on the VKC or the master-slave controller; the
    "solver" and "python" fields change none of it. (The core takes exactly the keys it reads:
    test_the_core_is_handed_exactly_the_keys_it_reads.)"""
    from test_config import _another_value  # (pytest puts tests/ on sys.path)

    from controller.config import FIELD_USE

    class Recording:  # the core, with what its set_config was handed recorded (the core itself still takes it)
        def __init__(self, core):
            self.core, self.handed = core, []

        def set_config(self, d):
            self.handed.append(d)
            self.core.set_config(d)

        def __getattr__(self, name):
            return getattr(self.core, name)

    reached = set()
    for cls in (VKCController, MasterSlaveController):
        ctrl = cls(kin, ControllerConfig(backend="compiled"))
        core = ctrl._backend._core = Recording(ctrl._backend._core)
        ctrl.set_config(ControllerConfig(backend="compiled"))
        (base,) = core.handed
        for name in FIELD_USE:
            if name == "backend" or name in ("rho", "adaptive_rho"):  # fixed for a controller's lifetime
                continue
            core.handed.clear()
            ctrl.set_config(ControllerConfig(backend="compiled", **{name: _another_value(name)}))
            (d,) = core.handed  # what the core was handed, once per set_config
            if any(not np.array_equal(np.asarray(d[k]), np.asarray(base[k])) for k in base):
                reached.add(name)
            ctrl.set_config(ControllerConfig(backend="compiled"))
    assert reached == set(native.CONFIG_FIELDS)
    assert set(native.CONFIG_FIELDS) == {n for n, use in FIELD_USE.items() if use == "core"}


@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_the_core_solves_the_python_layouts_qp(kin, cls):
    """The compiled core builds no pattern of its own: its QPs' CSC pattern and constant entries are the Python
    workspaces' (controller.qp_layout), as captured in a tick."""
    py, cc = _pair(kin, cls)
    q, T_wv0, R_tv0 = _bench_start(kin)
    for c in (py, cc):
        c.reset(q)
        c.capture_qp_data(True)
    task = lissajous(T_wv0, R_tv0, 0.0)
    da, db = py.qp_data(py.step(q, task, DT)), cc.qp_data(cc.step(q, task, DT))
    for qp, ws in zip(("qp1", "qp2"), py._backend._workspaces()):
        L = ws.layout
        assert np.array_equal(db[qp]["A_indptr"], L.pattern._indptr)
        assert np.array_equal(db[qp]["A_indices"], L.pattern._indices)
        assert np.array_equal(db[qp]["A"][L.constant], L.pattern.data[L.constant])
        assert np.array_equal(db[qp]["P"], da[qp]["P"])


# ------------------------------------------------------------------ the compiled core's QP solver: eiquadprog
needs_eiquadprog = pytest.mark.skipif(
    "eiquadprog" not in native.qp_solvers(), reason="controller._core built without eiquadprog's headers"
)


def _active_set_bound(da: dict, db: dict, slack, attempt: int, config) -> tuple[float, float]:
    """:func:`_solver_bound` for OSQP's answer ``da`` against an active-set solver's ``db``, with the term that
    bound leaves out when a bound row is active: moving a box bound by ``δ`` moves that variable by ``δ``, but the
    others, coupled to it through the slack rows (the condensed Hessian ``H = diag(P_free) + AₑᵀWAₑ``, W up to
    1e6), by more (measured: 80 δ). For the condensed QP (strongly convex, ``H ⪰ λ I`` with λ the smallest free
    entry of P) over boxes ``B_a``, ``B_b`` apart by ``δ`` per side, the two optimality conditions taken at each
    other's projections give ``‖x_a − x_b‖²_H ≤ δ (‖∇f(x_a)‖₁ + ‖∇f(x_b)‖₁)``, and at a solution ``∇f = −A_Bᵀ y_B``
    (the bound rows' multipliers). OSQP's answer lies within ``ε_prim`` of its bounds (ADMM's ``z`` on them, ``Ax``
    within ε_prim), so with ``δ = ε_prim,a + ε_prim,b`` the bound gains ``√(δ (‖A_Bᵀy_a‖₁ + ‖A_Bᵀy_b‖₁) / λ)``."""
    import scipy.sparse as sp

    from controller.qp import RELAXATION

    d, bound = _solver_bound(da, db, slack, attempt, config)
    n, m = da["x"].size, da["l"].size
    P = np.array(da["P"], dtype=float)
    if attempt > 0:
        P[slack] *= RELAXATION[attempt - 1]
    e_pa, _ = _osqp_tolerances(da, P, config)
    e_pb, _ = _osqp_tolerances(db, P, config)
    free = np.setdiff1d(np.arange(n), slack)
    A = sp.csc_matrix((da["A"], da["A_indices"], da["A_indptr"]), shape=(m, n)).toarray()
    rows = np.flatnonzero(~np.any(A[:, slack] != 0, axis=1))  # the rows without a slack: the bounds (and wheels)
    g = sum(np.abs(A[np.ix_(rows, free)].T @ x["y"][rows]).sum() for x in (da, db))
    return d, bound + math.sqrt((e_pa + e_pb) * g / P[free].min())


def _solver_replay(ep: _Episode) -> dict:
    """Replay ``ep`` to two compiled controllers, ``qp_solver="osqp"`` and ``"eiquadprog"`` (every recorded
    configuration with max_iter = 4000: the episodes' iteration caps are OSQP's stress, not eiquadprog's); per tick
    the status mismatches, the command difference and its bound (:func:`_active_set_bound` of each QP, OSQP's answer
    against eiquadprog's, × 2 for a differential base's clip; the last bound on a fallback tick), eiquadprog's
    constraint violation over OSQP's ε_prim at its answer, and whether a bound held it."""
    import scipy.sparse as sp

    extra = {} if ep.master is None else {"master": ep.master}
    over = {"max_iter": 4000}
    ctrls = [
        ep.cls(ep.kin, ep.config.replace(backend="compiled", qp_solver=s, **over), **extra)
        for s in ("osqp", "eiquadprog")
    ]
    for c in ctrls:
        c.capture_qp_data()
    r = {"diffs": [], "bounds": [], "over": [], "mismatches": [], "violation": 0.0, "active": 0, "ticks": 0}
    r["osqp relaxed"], r["dual"] = 0, 0.0
    last = [0.0]
    for call in ep.calls:
        if call[0] == "reset":
            for c in ctrls:
                c.reset(call[1])
            continue
        if call[0] == "config":
            for c in ctrls:
                c.set_config(call[1].replace(backend="compiled", qp_solver=c.config.qp_solver, **over))
            continue
        _, q, task, dt = call
        a, b = (c.step(q, task, dt) for c in ctrls)
        da, db = ctrls[0].qp_data(a), ctrls[1].qp_data(b)
        r["ticks"] += 1
        attempts = [[c._backend._core.attempt(i) for i in (1, 2)] for c in ctrls]
        # OSQP's own inaccuracy: a nominal attempt OSQP ends "solved inaccurate" on and eiquadprog solves, OSQP's
        # ladder then solving a relaxed QP (another minimiser): counted, not compared
        if "recovered" in a.status and "recovered" not in b.status and b.ok:
            r["osqp relaxed"] += 1
            last[0] = math.inf
            continue
        if (a.ok, a.status, a.qp1_status, a.qp2_status) != (b.ok, b.status, b.qp1_status, b.qp2_status):
            r["mismatches"].append((a.status, b.status))
        tick_bound = None
        for i, (name, layout) in enumerate(zip(("qp1", "qp2"), ctrls[0]._backend.layouts)):
            x, y = da[name], db[name]
            if x is None or x["x"] is None or y is None or y["x"] is None:
                continue
            assert attempts[0][i] == attempts[1][i]
            d, bound = _active_set_bound(x, y, layout.slack, max(attempts[0][i], 0), ep.config)
            if d > bound:
                r["over"].append((name, d, bound))
            r.setdefault("qp_diffs", []).append((r["ticks"], i, d, bound, *attempts[0]))
            tick_bound = max(tick_bound or 0.0, 2.0 * bound)
            # eiquadprog's answer within its bounds to OSQP's own allowance ε_prim
            A = sp.csc_matrix((y["A"], y["A_indices"], y["A_indptr"]), shape=(y["l"].size, y["x"].size))
            Ax = A @ y["x"]
            P = np.asarray(y["P"], dtype=float)
            e_prim, e_dual = _osqp_tolerances(y, P, ep.config)
            viol = float(np.abs(Ax - np.clip(Ax, y["l"], y["u"])).max())
            r["violation"] = max(r["violation"], viol / e_prim)
            # and a KKT point: stationary (its y in the normal cone by construction: active rows only, signed)
            dual = float(np.abs(P * y["x"] + y["q"] + A.T @ y["y"]).max())
            r["dual"] = max(r["dual"], dual / e_dual)
        if _a_bound_binds(db):
            r["active"] += 1
        if tick_bound is None or not a.ok:
            tick_bound = last[0]
        last[0] = tick_bound
        r["diffs"].append(max(np.abs(a.qdot - b.qdot).max(), np.abs(a.vkc_velocity - b.vkc_velocity).max()))
        r["bounds"].append(tick_bound)
        assert np.all(np.isfinite(b.qdot)) and np.all(np.isfinite(b.vkc_velocity))
    r["diffs"], r["bounds"] = np.array(r["diffs"]), np.array(r["bounds"])
    r["qp_diffs"] = np.array(r.get("qp_diffs", []))
    return r


@needs_eiquadprog
@pytest.mark.parametrize("name", FAST)
def test_eiquadprog_gives_osqps_commands_within_osqps_tolerance(name, tmp_path_factory):
    """qp_solver="eiquadprog" (the condensed dense solve, native/dense_qp.hpp) against OSQP, both compiled, on the
    recorded episodes: the same statuses on every tick, each QP's answer and the commands within the bound OSQP's
    tolerances allow (:func:`_active_set_bound`), eiquadprog's answer inside every bound to OSQP's ε_prim; the kinematic
    episodes drive velocity, wheel and position-limit bounds active (the stress case)."""
    ep = _episode(name, tmp_path_factory)
    r = _solver_replay(ep)
    d, b = r["diffs"], r["bounds"]
    ratio = np.where(d == 0.0, 0.0, d / np.maximum(b, 1e-300))
    print(
        f"{name}: {r['ticks']} ticks, max |Δ| {d.max():.1e}, max Δ/bound {ratio.max():.3f}, violation/ε_prim"
        f" {r['violation']:.1e}, dual residual/ε_dual {r['dual']:.1e}, ticks with a bound active {r['active']},"
        f" ticks OSQP solved only relaxed {r['osqp relaxed']}"
    )
    assert not r["mismatches"], r["mismatches"][:5]
    assert r["osqp relaxed"] <= 0.05 * r["ticks"]
    assert not r["over"], r["over"][:5]
    assert np.all(d <= b)
    assert r["violation"] <= 1e-2 and r["dual"] <= 1e-2  # a KKT point to rounding (measured ≤ 6e-8, ≤ 1.3e-4)
    if "kinematic" in name:
        assert r["active"] > 0


def _solver_pair(kin, cls=VKCController, **config):
    extra = {} if cls is VKCController else {"master": "left"}
    return tuple(
        cls(kin, ControllerConfig(backend="compiled", qp_solver=s, **config), **extra) for s in ("osqp", "eiquadprog")
    )


@needs_eiquadprog
@pytest.mark.parametrize("cls", [VKCController, MasterSlaveController])
def test_a_failed_eiquadprog_solve_gives_the_documented_fallback(kin, cls):
    """An iteration cap eiquadprog cannot solve in (max_iter = 1: its first active-set step already reaches it):
    every attempt of the ladder fails, the command is the last good one × fallback_scale, with OSQP's status words
    and the same status as OSQP's failure; never NaN; with the cap lifted it recovers."""
    osqp, eiq = _solver_pair(kin, cls)
    q, T_wv0, R_tv0 = _bench_start(kin)
    for c in (osqp, eiq):
        c.reset(q)
    task = lissajous(T_wv0, R_tv0, 0.0)
    good = [c.step(q, task, DT) for c in (osqp, eiq)]
    assert good[1].ok and good[1].status == "ok"
    for c in (osqp, eiq):
        c.set_config(c.config.replace(max_iter=1))
    far = PoseTask(T_wv0[:3, 3] + [0.0, -0.2, 0.1], R_tv0)
    for k in (0.5, 0.25):
        bad = [c.step(q, far, DT) for c in (osqp, eiq)]
        assert not bad[1].ok and "last command × 0.5" in bad[1].status
        assert bad[1].qp1_status == "maximum iterations reached"
        assert (bad[1].status, bad[1].qp1_status, bad[1].qp2_status) == (
            bad[0].status,
            bad[0].qp1_status,
            bad[0].qp2_status,
        )
        np.testing.assert_allclose(bad[1].qdot, k * good[1].qdot, atol=1e-15)
        assert np.all(np.isfinite(bad[1].qdot)) and np.isfinite(bad[1].dual_arm_manipulability)
    for c in (osqp, eiq):
        c.set_config(c.config.replace(max_iter=4000))
    assert eiq.step(q, far, DT).ok


@needs_eiquadprog
def test_the_qp_solver_can_change_on_a_running_controller_and_the_python_backend_refuses_eiquadprog(kin):
    osqp, eiq = _solver_pair(kin)
    q, T_wv0, R_tv0 = _bench_start(kin)
    for c in (osqp, eiq):
        c.reset(q)
    task = lissajous(T_wv0, R_tv0, 0.0)
    a = osqp.step(q, task, DT)
    osqp.set_config(osqp.config.replace(qp_solver="eiquadprog"))
    b, c = osqp.step(q, task, DT), eiq.step(q, task, DT)
    assert b.ok and np.abs(b.qdot - a.qdot).max() <= 1e-4  # within OSQP's tolerance of the first answer
    assert np.abs(b.qdot - c.qdot).max() <= 1e-12  # eiquadprog's answer, whatever ran before
    with pytest.raises(ConfigError, match="qp_solver='eiquadprog' runs on the compiled backend only"):
        VKCController(kin, ControllerConfig(backend="python", qp_solver="eiquadprog"))
    py = VKCController(kin, ControllerConfig(backend="python"))
    with pytest.raises(ConfigError, match="qp_solver='eiquadprog'"):
        py.set_config(py.config.replace(qp_solver="eiquadprog"))


def test_a_core_without_eiquadprog_refuses_it_by_name(kin, monkeypatch):
    monkeypatch.setattr(native, "qp_solvers", lambda: ("osqp",))
    with pytest.raises(ConfigError, match=r"qp_solver='eiquadprog' but the built controller._core has \('osqp',\)"):
        VKCController(kin, ControllerConfig(backend="compiled", qp_solver="eiquadprog"))
