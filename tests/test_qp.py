"""controller.qp: explicit sparsity patterns, a persistent OSQP workspace updated in place, status checking."""

from __future__ import annotations

import numpy as np
import pytest

from controller.config import ControllerConfig
from controller.qp import QPWorkspace, SparsePattern, solver_settings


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
