"""controller.qp: explicit sparsity patterns, a persistent OSQP workspace updated in place, status checking."""

from __future__ import annotations

import numpy as np
import osqp
import pytest

from controller.config import ControllerConfig
from controller.qp import RELAXATION, QPWorkspace, SparsePattern, solver_settings


def test_pattern_keeps_explicit_zeros_and_maps_blocks():
    mask = np.array([[1, 0, 1], [1, 1, 0], [0, 1, 1]], dtype=bool)
    pat = SparsePattern(mask)
    assert pat.nnz == 6
    M = pat.matrix()
    assert M.nnz == 6  # all entries stored although every value is 0.0
    block = np.array([[5.0, 6.0]])
    pat.data[pat.index(slice(1, 2), slice(0, 2))] = block.ravel()
    pat.data[pat.entries([0, 2], [2, 2])] = [7.0, 8.0]
    dense = pat.matrix().toarray()
    np.testing.assert_array_equal(dense, [[0, 0, 7], [5, 6, 0], [0, 0, 8]])
    with pytest.raises(ValueError):
        pat.index(slice(0, 1), slice(1, 2))  # (0, 1) is not in the pattern


def _box_qp(settings):
    """min ½xᵀPx + qᵀx, P = diag(2, 2), with x0 + x1 = b and box bounds: the solution is known in closed form."""
    P = np.eye(2, dtype=bool)
    A = np.array([[1, 1], [1, 0], [0, 1]], dtype=bool)
    qp = QPWorkspace(P, A, settings)
    qp.P.data[:] = 2.0
    qp.A.data[:] = 1.0
    return qp


def test_workspace_solves_updates_in_place_and_never_sets_up_twice():
    qp = _box_qp(solver_settings(ControllerConfig()))
    qp.l[:] = [1.0, -10, -10]
    qp.u[:] = [1.0, 10, 10]
    x, ok, status = qp.solve()
    assert ok and status == "ok"
    np.testing.assert_allclose(x, [0.5, 0.5], atol=1e-5)
    solver = qp._solver
    qp.q[:] = [1.0, -1.0]  # min x0² + x1² + x0 − x1 s.t. x0 + x1 = 1 → x = (0, 1)
    x, ok, _ = qp.solve()
    np.testing.assert_allclose(x, [0.0, 1.0], atol=1e-5)
    qp.P.data[:] = [2.0, 20.0]  # weight x1 ten times more, q = 0 again: x = (10/11, 1/11)
    qp.P_changed = True
    qp.q[:] = 0.0
    x, ok, _ = qp.solve()
    np.testing.assert_allclose(x, [10 / 11, 1 / 11], atol=1e-5)
    qp.u[1] = 0.2  # an active bound
    x, ok, _ = qp.solve()
    np.testing.assert_allclose(x, [0.2, 0.8], atol=1e-5)
    assert qp._solver is solver


def test_failures_are_reported_not_hidden():
    qp = _box_qp(solver_settings(ControllerConfig()))
    qp.l[:] = [5.0, -1, -1]  # x0 + x1 = 5 with |x| ≤ 1: primal infeasible
    qp.u[:] = [5.0, 1, 1]
    x, ok, status = qp.solve()
    assert not ok and "infeasible" in status
    assert np.all(x == 0) and np.all(np.isfinite(x))
    qp2 = _box_qp(solver_settings(ControllerConfig(max_iter=1)))
    qp2.l[:] = [1.0, -10, -10]
    qp2.u[:] = [1.0, 10, 10]
    x, ok, status = qp2.solve()
    assert not ok and "maximum iterations" in status


def test_lower_triangular_P_is_refused():
    with pytest.raises(ValueError, match="upper triangular"):
        QPWorkspace(np.ones((2, 2), dtype=bool), np.eye(2, dtype=bool), {})


def _stiff_slack_qp(max_iter):
    """min ‖x‖² + 1e6 ‖s‖² s.t. J x − s = b, |x| ≤ 1, with σ_min(J) = 3e-3: a near-singular task whose nominal
    solve needs about 220 OSQP iterations (what a nearly straight arm does to QP 2)."""
    rng = np.random.default_rng(0)
    U, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    V, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    J = U @ np.diag([1.0, 0.5, 0.1, 3e-3]) @ V.T
    A = np.zeros((8, 8), dtype=bool)
    A[:4, :4] = True
    A[:4, 4:] = np.eye(4, dtype=bool)
    A[4:, :4] = np.eye(4, dtype=bool)
    qp = QPWorkspace(np.eye(8, dtype=bool), A, solver_settings(ControllerConfig(max_iter=max_iter)), slack=range(4, 8))
    qp.P.data[:] = 2.0 * np.r_[np.ones(4), np.full(4, 1e6)]
    pos = qp.A._position
    qp.A.data[pos[:4, :4].ravel()] = J.ravel()
    qp.A.data[pos[np.arange(4), 4 + np.arange(4)]] = -1.0
    qp.A.data[pos[4 + np.arange(4), np.arange(4)]] = 1.0
    qp.l[:4] = qp.u[:4] = [0.3, -0.2, 0.5, 0.4]
    qp.l[4:], qp.u[4:] = -1.0, 1.0
    return qp


def test_recovery_ladder_solves_a_stalled_qp_with_relaxed_slack_and_restores_the_weights():
    nominal = _stiff_slack_qp(max_iter=200)
    x, ok, status = nominal.solve()
    assert not ok and status == "solved inaccurate"
    qp = _stiff_slack_qp(max_iter=200)
    P_before = qp.P.data.copy()
    x, ok, status = qp.solve_with_recovery()
    assert ok and qp.attempt == 2 and status == f"relaxed slack ×{RELAXATION[1]:g} after solved inaccurate"
    assert np.all(np.abs(x[:4]) <= 1.0 + 1e-6)  # hard bounds hold in a relaxed solution
    np.testing.assert_array_equal(qp.P.data, P_before)  # the next tick starts nominal again
    assert qp.P_changed
    assert qp.iterations > 200  # the failed nominal attempt is counted too
    x, ok, status = _stiff_slack_qp(max_iter=4000).solve_with_recovery()
    assert ok and status == "ok"  # with enough iterations the nominal attempt solves: no relaxation


def test_ladder_that_cannot_recover_reports_the_nominal_failure():
    qp = _stiff_slack_qp(max_iter=5)
    x, ok, status = qp.solve_with_recovery()
    assert not ok and qp.attempt == -1 and status == "maximum iterations reached"
    assert np.all(x == 0.0)
    no_slack = _box_qp(solver_settings(ControllerConfig()))
    no_slack.l[:] = [5.0, -1, -1]
    no_slack.u[:] = [5.0, 1, 1]
    x, ok, status = no_slack.solve_with_recovery()  # no slack declared: no relaxed attempts
    assert not ok and no_slack.attempt == -1 and "infeasible" in status


@pytest.mark.parametrize(
    "spoil, expected",
    [
        (lambda qp: qp.l.__setitem__(1, np.nan), "invalid QP data"),
        (lambda qp: qp.q.__setitem__(0, np.inf), "invalid QP data"),
        (lambda qp: qp.A.data.__setitem__(0, np.nan), "invalid QP data"),
        (lambda qp: (qp.l.__setitem__(1, 2.0), qp.u.__setitem__(1, 1.0)), "lower bound above its upper bound"),
        (lambda qp: qp.lu.__setitem__((slice(None), 0), 1e31), "lower bound above its upper bound"),
    ],
)
def test_data_osqp_would_refuse_fails_the_solve_silently(capfd, spoil, expected):
    """Issue 11, reproducer 2: OSQP printed "ERROR in validate_data" and raised OSQPException."""
    qp = _box_qp(solver_settings(ControllerConfig()))
    qp.l[:] = [1.0, -10, -10]
    qp.u[:] = [1.0, 10, 10]
    assert qp.solve()[1]
    for first in (True, False):  # at set-up and on an update
        if first:
            qp.reset()
        spoil(qp)
        x, ok, status = qp.solve()
        assert not ok and expected in status and np.all(x == 0.0)
        qp.l[:] = [1.0, -10, -10]
        qp.u[:] = [1.0, 10, 10]
        qp.q[:] = 0.0
        qp.A.data[:] = 1.0
        qp.A_changed = True
        x, ok, status = qp.solve()
        assert ok  # the next good solve is unaffected
        np.testing.assert_allclose(x, [0.5, 0.5], atol=1e-5)
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == ""


def test_an_error_raised_inside_osqp_becomes_a_failed_solve_and_the_workspace_is_set_up_again():
    qp = _box_qp(solver_settings(ControllerConfig()))
    qp.l[:] = [1.0, -10, -10]
    qp.u[:] = [1.0, 10, 10]
    assert qp.solve()[1]

    class Broken:
        def update_data_vec(self, *args):
            raise osqp.OSQPException(1)

    qp._raw = Broken()
    x, ok, status = qp.solve()
    assert not ok and status.startswith("OSQP error: OSQPException") and np.all(x == 0.0)
    x, ok, status = qp.solve()
    assert ok
    np.testing.assert_allclose(x, [0.5, 0.5], atol=1e-5)


def test_a_ladder_captures_its_nominal_data_and_the_answer_only_when_asked():
    """QPWorkspace.capture (the test entry point behind ``qp_data``): off, nothing is kept; on, the nominal attempt's
    data (not the relaxed weights) and the answer of the attempt that solved, once per ladder (consumed)."""
    qp = _stiff_slack_qp(max_iter=200)
    qp.solve_with_recovery()
    assert qp.take_captured() is None
    qp = _stiff_slack_qp(max_iter=200)
    qp.capture = True
    P_nominal = qp.P.data.copy()
    x, ok, _ = qp.solve_with_recovery()
    assert ok and qp.attempt == 2
    d = qp.take_captured()
    np.testing.assert_array_equal(d["P"], P_nominal)
    for k in ("q", "l", "u"):
        np.testing.assert_array_equal(d[k], getattr(qp, k))
    np.testing.assert_array_equal(d["A"], qp.A.data)
    np.testing.assert_array_equal(d["x"], x)
    assert d["y"].shape == (qp.m,)
    assert qp.take_captured() is None
    qp.l[4:] = 2.0  # a lower bound above its upper one: no answer
    qp.solve_with_recovery()
    assert qp.take_captured()["x"] is None
