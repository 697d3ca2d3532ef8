"""controller.admittance: the discrete mass-damper against its difference equation and its continuous solution,
M = 0 as the paper's damper exactly, parameter changes, bad values named, copy and pickle."""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest

from controller import ControllerConfig
from controller.admittance import Admittance, AdmittanceParams
from controller.errors import ConfigError, InputError
from controller.rows import task_rows
from controller.tasks import AdmittanceTask, RelativePose

MASS = (20.0, 20.0, 20.0, 5.0, 5.0, 5.0)
DAMPING = (6.4, 6.4, 6.4, 1.6, 1.6, 1.6)
DT = 0.005


def _wrenches(n: int, seed: int = 0) -> np.ndarray:
    """A wrench sequence with a slow swing, steps and noise [N, N·m] (n, 6)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None] * DT
    return 30.0 * np.sin(2.0 * t + np.arange(6)) + np.where(t > 0.3, 15.0, 0.0) + rng.normal(0.0, 5.0, (n, 6))


def test_each_tick_satisfies_the_backward_euler_difference_equation():
    """M (V_k − V_{k−1}) / dt + D V_k = h_k with V = D⁻¹ h_f, every tick (the law the module docstring states)."""
    adm = Admittance(AdmittanceParams(MASS, DAMPING, DT))
    M, D = np.array(MASS), np.array(DAMPING)
    V_prev = np.zeros(6)
    for h in _wrenches(400):
        V = np.array(adm.step(h)) / D
        residual = M * (V - V_prev) / DT + D * V - h
        assert np.abs(residual).max() <= 1e-10 * (1.0 + np.abs(h).max() + np.abs(M * V / DT).max())
        V_prev = V


@pytest.mark.parametrize("tau", [0.05, 0.5, 3.125])
def test_a_step_converges_to_the_continuous_solution_at_first_order(tau):
    """A wrench step from rest: ``V(t) = D⁻¹ h (1 − e^{−t/τ})``, τ = M/D. Backward Euler's error at a fixed time
    halves with dt (first order) and is below ``dt/τ`` of the step."""
    D = 4.0
    h = np.array([10.0, -5.0, 2.0, 1.0, -0.5, 0.2])
    T = 2.0 * tau
    errors = []
    for dt in (tau / 100, tau / 200, tau / 400):
        adm = Admittance(AdmittanceParams(tau * D, D, dt))
        n = round(T / dt)
        for _ in range(n):
            hf = adm.step(h)
        V = np.array(hf) / D
        exact = h / D * (1.0 - math.exp(-n * dt / tau))
        err = np.abs(V - exact).max()
        assert err <= dt / tau * np.abs(h / D).max()
        errors.append(err)
    assert errors[1] / errors[0] == pytest.approx(0.5, abs=0.02)
    assert errors[2] / errors[1] == pytest.approx(0.5, abs=0.02)


def test_a_sinusoid_reaches_the_continuous_steady_state_gain_and_phase():
    """``h = sin ωt`` through ``τ V̇ D + D V = h``: ``V → D⁻¹ |G| sin(ωt + φ)``, ``G = 1/(1 + iωτ)``, within the
    scheme's O(ω dt) error."""
    tau, D, omega, dt = 0.5, 2.0, 3.0, 1e-4
    adm = Admittance(AdmittanceParams(tau * D, D, dt))
    n = round(6.0 / dt)  # 12 τ: the transient is gone (e^-12)
    t = np.arange(1, n + 1) * dt
    out = np.array([adm.step([math.sin(omega * tk)] * 6)[0] for tk in t]) / D
    G = 1.0 / (1.0 + 1j * omega * tau)
    expected = abs(G) * np.sin(omega * t + np.angle(G)) / D
    tail = t > 5.0
    assert np.abs(out[tail] - expected[tail]).max() <= 2.0 * omega * dt / D


def test_constant_wrench_reaches_the_damper_steady_state():
    adm = Admittance(AdmittanceParams(MASS, DAMPING, DT))
    h = [12.0, -3.0, 7.5, 0.4, -0.8, 1.2]
    for _ in range(40000):  # 200 s: 64 τ of the slowest axis (τ = 3.125 s)
        hf = adm.step(h)
    np.testing.assert_allclose(hf, h, rtol=1e-12)


def test_zero_mass_is_the_paper_s_damper_exactly():
    """M = 0: the wrench passes bitwise, so the controller's (19) gives V = D⁻¹ h exactly; on a mixed M only the
    massless axes pass."""
    adm = Admittance(AdmittanceParams(0.0, DAMPING, DT))
    assert adm.params.gains == (1.0,) * 6
    config = ControllerConfig(admittance_damping=DAMPING)
    rng = np.random.default_rng(3)
    J = rng.normal(size=(6, 9))
    for h in _wrenches(50, seed=1):
        task = adm.task(h)
        assert np.array_equal(task.h_v, h)
        _, b, _, _ = task_rows(task, config, J, None, None, np.eye(3), None, None)
        assert np.array_equal(b, h / np.array(DAMPING))  # R_wv = I: b is D⁻¹ h itself
    mixed = Admittance(AdmittanceParams((0.0, 20.0, 0.0, 5.0, 0.0, 5.0), DAMPING, DT))
    for h in _wrenches(50, seed=2):
        hf = np.array(mixed.step(h))
        assert np.array_equal(hf[[0, 2, 4]], h[[0, 2, 4]])
        assert not np.array_equal(hf[[1, 3, 5]], h[[1, 3, 5]])


def test_from_config_reads_the_mass_and_damping_fields():
    config = ControllerConfig(admittance_damping=DAMPING, admittance_mass=MASS)
    adm = Admittance.from_config(config, DT)
    assert adm.params == AdmittanceParams(MASS, DAMPING, DT)
    assert adm.params.time_constants == tuple(m / d for m, d in zip(MASS, DAMPING))
    assert adm.params.gains == tuple(DT / (m / d + DT) for m, d in zip(MASS, DAMPING))
    assert Admittance.from_config(ControllerConfig(), DT).params.mass == (0.0,) * 6  # the paper's default
    assert AdmittanceParams(3, np.full(6, 2.0), 1).mass == (3.0,) * 6  # one number: every axis


def test_a_parameter_change_keeps_the_filtered_wrench():
    """set_params / set_config keep h_f: the next tick's law uses V_{k−1} = h_f / D_new (module docstring)."""
    adm = Admittance(AdmittanceParams(MASS, DAMPING, DT))
    for h in _wrenches(100):
        adm.step(h)
    hf0 = np.array(adm.wrench)
    D1, M1 = np.array(DAMPING) * 1.7, np.array(MASS) * 0.6
    adm.set_config(ControllerConfig(admittance_damping=tuple(D1), admittance_mass=tuple(M1)))
    assert adm.wrench == tuple(hf0) and adm.params.dt == DT
    h = np.array([5.0, -2.0, 1.0, 0.3, 0.1, -0.2])
    V = np.array(adm.step(h)) / D1
    residual = M1 * (V - hf0 / D1) / DT + D1 * V - h
    assert np.abs(residual).max() <= 1e-9


def test_reset_starts_from_rest_or_from_a_given_wrench():
    adm = Admittance(AdmittanceParams(MASS, DAMPING, DT))
    h = [4.0, 3.0, 2.0, 1.0, 0.5, 0.25]
    adm.step(h)
    adm.reset()
    assert adm.wrench == (0.0,) * 6
    adm.reset(h)
    assert adm.step(h) == tuple(h)  # started in the steady state of h: it stays there
    with pytest.raises(InputError, match=r"Admittance\.reset: wrench\[2\] is not finite: nan"):
        adm.reset([0, 0, math.nan, 0, 0, 0])


def test_task_builds_the_admittance_task_of_the_filtered_wrench():
    adm = Admittance(AdmittanceParams(MASS, DAMPING, DT))
    rel = RelativePose(np.array([0.0, -0.5, 0.0]), np.eye(3))
    task = adm.task([10.0, 0, 0, 0, 0, 0], relative=rel)
    assert isinstance(task, AdmittanceTask) and task.relative is rel
    np.testing.assert_array_equal(task.h_v, adm.wrench)
    assert task.h_v[0] == pytest.approx(10.0 * DT / (20.0 / 6.4 + DT))
    with pytest.raises(InputError, match="relative must be a RelativePose or None, got str"):
        adm.task([0.0] * 6, relative="hold")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"mass": -1.0}, r"AdmittanceParams\.mass\[0\] must be a finite number in \[0, 1e\+12\], got -1\.0"),
        ({"mass": (20.0, 20.0, 20.0, 5.0, math.nan, 5.0)}, r"AdmittanceParams\.mass\[4\] .*got nan"),
        ({"mass": (1.0, True, 1.0, 1.0, 1.0, 1.0)}, r"AdmittanceParams\.mass\[1\] .*got True"),
        ({"mass": 1e13}, r"AdmittanceParams\.mass\[0\] .*got 10000000000000\.0"),
        ({"mass": (20.0, 5.0)}, r"AdmittanceParams\.mass must be a number or 6 numbers, got \(20\.0, 5\.0\)"),
        ({"mass": "heavy"}, r"AdmittanceParams\.mass must be a number or 6 numbers, got 'heavy'"),
        ({"damping": 0.0}, r"AdmittanceParams\.damping\[0\] must be a finite number in \(0, 1e\+12\], got 0\.0"),
        ({"damping": (6.4, 6.4, 6.4, 1.6, 1.6, -1.6)}, r"AdmittanceParams\.damping\[5\] .*got -1\.6"),
        ({"damping": np.ones((2, 3))}, r"AdmittanceParams\.damping must be a number or 6 numbers"),
        ({"dt": 0.0}, r"AdmittanceParams\.dt must be finite and > 0 \[s\], got 0\.0"),
        ({"dt": math.inf}, r"AdmittanceParams\.dt must be finite and > 0 \[s\], got inf"),
        ({"dt": True}, r"AdmittanceParams\.dt must be a number \[s\], got True \(bool\)"),
        ({"dt": "5 ms"}, r"AdmittanceParams\.dt must be a number \[s\], got '5 ms' \(str\)"),
    ],
)
def test_bad_parameters_are_refused_naming_field_axis_and_value(kwargs, message):
    args = {"mass": MASS, "damping": DAMPING, "dt": DT, **kwargs}
    with pytest.raises(ConfigError, match=message):
        AdmittanceParams(**args)


def test_bad_inputs_are_refused_by_name_and_leave_the_state():
    adm = Admittance(AdmittanceParams(MASS, DAMPING, DT))
    adm.step([1.0] * 6)
    state = adm.wrench
    with pytest.raises(InputError, match=r"Admittance\.step: h_v\[3\] is not finite: inf"):
        adm.step([0.0, 0.0, 0.0, math.inf, 0.0, 0.0])
    with pytest.raises(InputError, match=r"Admittance\.step: h_v\[0\] is not finite: nan"):
        adm.step(np.array([math.nan, 1.0, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(InputError, match=r"Admittance\.step: h_v must be 6 numbers .*got 5"):
        adm.step([0.0] * 5)
    with pytest.raises(InputError, match=r"Admittance\.step: h_v must be 6 numbers .*got 3\.0"):
        adm.step(3.0)
    assert adm.wrench == state
    with pytest.raises(ConfigError, match="params must be an AdmittanceParams, got dict"):
        adm.set_params({"mass": MASS})
    with pytest.raises(ConfigError, match="config must be a ControllerConfig, got AdmittanceParams"):
        Admittance.from_config(AdmittanceParams(MASS, DAMPING, DT), DT)
    with pytest.raises(ConfigError, match=r"AdmittanceParams\.dt must be finite and > 0"):
        Admittance.from_config(ControllerConfig(), -DT)


@pytest.mark.parametrize(
    "duplicate", [copy.copy, copy.deepcopy, lambda a: pickle.loads(pickle.dumps(a))], ids=["copy", "deepcopy", "pickle"]
)
def test_a_copy_has_the_state_and_evolves_alone(duplicate):
    adm = Admittance(AdmittanceParams(MASS, DAMPING, DT))
    seq = _wrenches(60)
    for h in seq[:30]:
        adm.step(h)
    twin = duplicate(adm)
    assert twin.params == adm.params and twin.wrench == adm.wrench
    for h in seq[30:]:
        assert twin.step(h) == adm.step(h)  # bitwise: the same law from the same state
    twin.reset()
    assert twin.wrench == (0.0,) * 6 and adm.wrench != twin.wrench
