"""controller.qp_layout: each QP's one layout spec (blocks, slacks, the CSC pattern and its data positions)."""

from __future__ import annotations

import numpy as np
import pytest

from controller import ControllerConfig
from controller.qp import QPWorkspace
from controller.qp_layout import hold_layout, master_slave_layout, qp1_layout, qp2_layout

LAYOUTS = {
    "qp1": lambda n: qp1_layout(),
    "qp1 differential": lambda n: qp1_layout(0.25),
    "qp2": qp2_layout,
    "master-slave left": lambda n: master_slave_layout(n, 1),
    "master-slave right, differential": lambda n: master_slave_layout(n, 2, 0.25),
    "hold": hold_layout,
}


def _covering(slices: dict, size: int) -> bool:
    k = 0
    for sl in slices.values():
        if sl.start != k:
            return False
        k = sl.stop
    return k == size


@pytest.mark.parametrize("n", [6, 7])
@pytest.mark.parametrize("which", list(LAYOUTS))
def test_blocks_cover_the_qp_and_every_entry_of_A_once(which, n):
    L = LAYOUTS[which](n)
    assert _covering(L.variables, L.n) and _covering(L.rows, L.m)
    assert set(L.weights) == set(L.variables)
    positions = np.concatenate([L.constant, *(p.ravel() for p in L.blocks.values())])
    assert np.array_equal(np.sort(positions), np.arange(L.pattern.nnz))
    assert L.A_mask.sum() == L.pattern.nnz
    # every slack variable has exactly its −1 in one row and nothing else
    A = L.pattern.matrix().toarray()
    for j in L.slack:
        assert sorted(A[:, j]) == [-1.0] + [0.0] * (L.m - 1)


@pytest.mark.parametrize("which", list(LAYOUTS))
def test_each_written_block_lands_where_its_rows_and_columns_say(which):
    """Writing a block through its positions puts entry (i, j) into the row/column block it names: a known value
    per entry, read back from the dense matrix."""
    L = LAYOUTS[which](7)
    data = L.pattern.data.copy()
    for name, pos in L.blocks.items():
        data[pos] = 1000.0 + np.arange(pos.size).reshape(pos.shape)
        view = L.block_view(data, name)
        if view is not None:  # the Python path's fast write is the same as the indexed one
            assert np.array_equal(view, data[pos])
    A = np.zeros(L.pattern.shape)
    cols = np.repeat(np.arange(L.n), np.diff(L.pattern._indptr))
    A[L.pattern._indices, cols] = data
    if L.name == "qp2":
        n = 7
        vkc = A[L.rows["vkc"]]
        assert np.array_equal(vkc[0:6, 0:n], 1000.0 + np.arange(6 * 2 * n).reshape(6, 2 * n)[:, :n])
        assert np.array_equal(vkc[6:12, n : 2 * n], 1000.0 + np.arange(6 * 2 * n).reshape(6, 2 * n)[:, n:])
        assert not np.any(vkc[0:6, n : 2 * n]) and not np.any(vkc[6:12, 0:n])
    elif L.name == "hold":
        assert np.array_equal(A[L.rows["hold"], 0:14], 1000.0 + np.arange(12 * 14).reshape(12, 14))
    else:
        task = A[L.rows["task"]]
        cols = np.flatnonzero(task[0] >= 1000.0)
        assert np.array_equal(task[:, cols], 1000.0 + np.arange(task[:, cols].size).reshape(6, -1))


def test_the_p_diagonal_is_twice_the_configured_weights():
    c = ControllerConfig(base_weight=(1, 2, 3), vkc_weight=(4, 5, 6, 7, 8, 9), qp1_slack_weight=10.0)
    assert np.array_equal(qp1_layout().P_diagonal(c), 2.0 * np.r_[1:10, [10.0] * 6])
    c = ControllerConfig(joint_velocity_weight=2.0, vkc_slack_weight=3.0, relative_slack_weight=5.0)
    assert np.array_equal(qp2_layout(6).P_diagonal(c), 2.0 * np.r_[[2.0] * 12, [3.0] * 12, [5.0] * 6])


def test_a_workspace_built_from_a_layout_holds_its_pattern_and_constants():
    L = master_slave_layout(7, 2, 0.25)
    ws = QPWorkspace.from_layout(L, {"verbose": False})
    assert ws.layout is L
    assert np.array_equal(ws.A.data, L.pattern.data)
    assert ws.A.data is not L.pattern.data
    assert (ws.n, ws.m) == (L.n, L.m)
