"""One layout spec per QP: named variable and row blocks, the slack variables, the weights of the diagonal ``P``, the
CSC pattern of ``A`` with its constant entries and the data positions of every block a tick writes.

Each controller's QPs are described here once (:func:`qp1_layout`, :func:`qp2_layout` of the VKC controller,
:func:`master_slave_layout` of the master-slave one) and the description is the only one: the Python path builds its
OSQP workspaces from it (:meth:`controller.qp.QPWorkspace.from_layout`) and writes its rows through its block
positions; the compiled core (``native/``) is handed the same arrays at construction (:meth:`QPLayout.core_arrays`,
:func:`controller.native.make_vkc_core`) and builds no pattern and knows no offset of its own. Changing a QP's rows
is one edit, here.

A QP is ``min ½ xᵀP x + qᵀx  s.t.  l ≤ A x ≤ u`` (OSQP's form). ``P`` is diagonal: variable block ``name`` is
weighted by the :class:`~controller.config.ControllerConfig` field ``weights[name]`` (``P = 2 diag(w)``). ``A`` has
an explicit entry at each structurally non-zero position (:class:`~controller.qp.SparsePattern`): the entries that
never change (the ``−I`` of the slacks, the ``+I`` of the bounds, a differential base's wheel rows) have their values
in ``constant``; every other entry belongs to exactly one written block. A written block is a dense array a tick
computes (``r × c``, row-major), mapped entry by entry onto ``A``: ``block[i, j]`` goes to row ``rows[i, j]``,
column ``cols[i, j]``, i.e. to data position ``blocks[name][i, j]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controller.qp import SparsePattern


@dataclass(frozen=True, eq=False)
class QPLayout:
    """The structure of one QP (module docstring).

    Attributes:
        name: ``"qp1"``, ``"qp2"`` or ``"master-slave"``.
        variables: variable block name → slice of the variable vector, in order, covering it.
        rows: row block name → slice of the constraint rows, in order, covering them.
        weights: variable block name → the ``ControllerConfig`` field that weighs it in ``P`` (one number, or one
            per variable of the block).
        slack: indices of the slack variables, which the recovery ladder relaxes (:mod:`controller.qp`).
        pattern: the CSC pattern of ``A`` (its ``data`` holds the constant entries).
        constant: data positions of the constant entries (their values are ``pattern.data`` there).
        blocks: written block name → its data positions (``r × c``).
    """

    name: str
    variables: dict
    rows: dict
    weights: dict
    slack: np.ndarray
    pattern: SparsePattern
    constant: np.ndarray
    blocks: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.pattern.shape[1]

    @property
    def m(self) -> int:
        return self.pattern.shape[0]

    @property
    def A_mask(self) -> np.ndarray:
        mask = np.zeros(self.pattern.shape, dtype=bool)
        mask[self.pattern._indices, np.repeat(np.arange(self.n), np.diff(self.pattern._indptr))] = True
        return mask

    def P_diagonal(self, config) -> np.ndarray:
        """The diagonal of ``P`` (= its CSC data) for ``config``: ``2 w`` per variable (module docstring)."""
        P = np.empty(self.n)
        for name, sl in self.variables.items():
            P[sl] = getattr(config, self.weights[name])
        return 2.0 * P

    def block_view(self, data: np.ndarray, name: str) -> np.ndarray | None:
        """A writable view of ``data`` (this QP's CSC data) shaped as block ``name``, when its positions are a strided
        column-major run (``pos[i, j] = p₀ + i + s j``), else None (write through ``data[blocks[name]]`` then)."""
        pos = self.blocks[name]
        r, c = pos.shape
        p0 = int(pos[0, 0])
        s = int(pos[0, 1] - p0) if c > 1 else r
        if s < r or not np.array_equal(pos, p0 + np.arange(r)[:, None] + s * np.arange(c)[None, :]):
            return None
        if p0 + s * c > data.size:
            return None
        return data[p0 : p0 + s * c].reshape(c, s)[:, :r].T

    def core_arrays(self) -> dict:
        """What the compiled core is handed (``VKCCore.set_layout``): ``n``, ``m``, the pattern (``indptr``,
        ``indices``), the constant entries (``constant_positions``, ``constant_values``), ``slack``, each row block's
        first row under ``row <name>``, each variable block's first variable under ``var <name>`` and each written
        block's positions under ``block <name>`` (row-major)."""
        d = {
            "n": self.n,
            "m": self.m,
            "indptr": self.pattern._indptr.astype(np.int32),
            "indices": self.pattern._indices.astype(np.int32),
            "constant_positions": self.constant.astype(np.int32),
            "constant_values": self.pattern.data[self.constant].copy(),
            "slack": self.slack.astype(np.int32),
        }
        for name, sl in self.rows.items():
            d[f"row {name}"] = sl.start
        for name, sl in self.variables.items():
            d[f"var {name}"] = sl.start
        for name, pos in self.blocks.items():
            d[f"block {name}"] = np.ascontiguousarray(pos, dtype=np.int32).ravel()  # row-major
        return d


def _spans(*parts) -> dict:
    """name → slice for consecutive blocks ``(name, size)``; a size of 0 leaves the block out."""
    out, k = {}, 0
    for name, size in parts:
        if size:
            out[name] = slice(k, k + size)
            k += size
    return out


class _Builder:
    """A mask of ``A`` filled block by block: written blocks (their row/column maps) and constant entries."""

    def __init__(self, m: int, n: int):
        self.mask = np.zeros((m, n), dtype=bool)
        self.written: dict = {}
        self.constants: list = []

    def block(self, name: str, rows: np.ndarray, cols: np.ndarray) -> None:
        rows, cols = np.broadcast_arrays(np.asarray(rows), np.asarray(cols))
        if np.any(self.mask[rows, cols]):
            raise ValueError(f"QP layout: block {name!r} overlaps another block")
        self.mask[rows, cols] = True
        self.written[name] = (rows, cols)

    def dense(self, name: str, rows: slice, cols) -> None:
        r = np.arange(self.mask.shape[0])[rows]
        c = np.arange(self.mask.shape[1])[cols]
        self.block(name, r[:, None], c[None, :])

    def constant(self, rows, cols, values) -> None:
        rows, cols, values = np.broadcast_arrays(np.asarray(rows), np.asarray(cols), np.asarray(values, dtype=float))
        if np.any(self.mask[rows, cols]):
            raise ValueError("QP layout: a constant entry overlaps a block")
        self.mask[rows, cols] = True
        self.constants.append((rows.ravel(), cols.ravel(), values.ravel()))

    def layout(self, name, variables, rows, weights, slack) -> QPLayout:
        pattern = SparsePattern(self.mask)
        blocks = {k: pattern._position[r, c] for k, (r, c) in self.written.items()}
        positions = []
        for r, c, v in self.constants:
            pos = pattern.entries(r, c)
            pattern.data[pos] = v
            positions.append(pos)
        constant = np.sort(np.concatenate(positions)) if positions else np.zeros(0, dtype=np.int64)
        covered = np.zeros(pattern.nnz, dtype=int)
        for pos in (*blocks.values(), constant):
            np.add.at(covered, pos.ravel(), 1)
        if np.any(covered != 1):
            raise ValueError(f"QP layout {name}: every entry of A must be in exactly one block or constant")
        return QPLayout(name, variables, rows, weights, np.asarray(slack, dtype=np.int64), pattern, constant, blocks)


def _wheel_rows(half_track: float) -> np.ndarray:
    """A differential base's wheel rows over ``(v_forward, ψ̇)``: ``[[1, b/2], [1, −b/2]]`` (their bound ``r ω_max``)."""
    return np.array([[1.0, half_track], [1.0, -half_track]])


def qp1_layout(half_track: float | None = None) -> QPLayout:
    """QP 1 of the VKC controller (Table 1) over ``[q̇_b 3, χ̇ 6, ν 6]``: the task rows (6, ``A_task | −I``), the
    bounds on ``q̇_b`` and ``χ̇``; with a differential base (``half_track`` = b/2 [m]) its two wheel rows over
    ``(v_forward, ψ̇)``. The slacks are free. Written: ``task`` (6×9, over ``[q̇_b, χ̇]``)."""
    wheels = 2 if half_track is not None else 0
    var = _spans(("base", 3), ("vkc", 6), ("slack", 6))
    rows = _spans(("task", 6), ("base bounds", 3), ("vkc bounds", 6), ("wheels", wheels))
    b = _Builder(15 + wheels, 15)
    b.dense("task", rows["task"], slice(0, 9))
    b.constant(np.arange(6), 9 + np.arange(6), -1.0)
    b.constant(6 + np.arange(9), np.arange(9), 1.0)
    if wheels:
        b.constant(np.array([[15], [16]]), np.array([[0, 2]]), _wheel_rows(half_track))
    weights = {"base": "base_weight", "vkc": "vkc_weight", "slack": "qp1_slack_weight"}
    return b.layout("qp1", var, rows, weights, np.arange(9, 15))


def qp2_layout(n_arm: int) -> QPLayout:
    """QP 2 of the VKC controller (Table 2) over ``[q̇_1 n, q̇_2 n, ν_vkc 12, ν_rel 6]``: the VKC constraint (8)
    (rows 0-5 arm 1, 6-11 arm 2, ``| −I``), the relative-pose rows (9-10, ``| −I``), the joint bounds. Written:
    ``vkc`` (6×2n: ``[J_te1 | J_te2]``, column j into its arm's six rows) and ``relative`` (6×2n)."""
    n, m = n_arm, 2 * n_arm
    var = _spans(("arms", m), ("vkc slack", 12), ("relative slack", 6))
    rows = _spans(("vkc", 12), ("relative", 6), ("joint bounds", m))
    b = _Builder(18 + m, m + 18)
    cols = np.arange(m)[None, :]
    b.block("vkc", np.arange(6)[:, None] + 6 * (cols >= n), cols)
    b.dense("relative", rows["relative"], slice(0, m))
    b.constant(np.arange(18), m + np.arange(18), -1.0)
    b.constant(18 + np.arange(m), np.arange(m), 1.0)
    weights = {
        "arms": "joint_velocity_weight",
        "vkc slack": "vkc_slack_weight",
        "relative slack": "relative_slack_weight",
    }
    return b.layout("qp2", var, rows, weights, np.arange(m, m + 18))


def master_slave_layout(n_arm: int, master: int, half_track: float | None = None) -> QPLayout:
    """The master-slave controller's one QP (Table 3) over ``[q̇_b 3, q̇_1 n, q̇_2 n, ν_task 6, ν_rel 6]`` with master
    arm ``master`` (1 left, 2 right): the task rows over the base and the master's columns (``| −I``), the
    relative-pose rows over the arms (``| −I``), the bounds on ``q̇_b`` and the arms, a differential base's wheel rows.
    Written: ``task`` (6×(3+n), over ``[q̇_b, q̇_master]``) and ``relative`` (6×2n)."""
    n, nq = n_arm, 3 + 2 * n_arm
    wheels = 2 if half_track is not None else 0
    var = _spans(("base", 3), ("arms", 2 * n), ("task slack", 6), ("relative slack", 6))
    rows = _spans(("task", 6), ("relative", 6), ("base bounds", 3), ("joint bounds", 2 * n), ("wheels", wheels))
    b = _Builder(nq + 12 + wheels, nq + 12)
    master_cols = np.r_[0:3, 3 + (master - 1) * n + np.arange(n)]
    b.dense("task", rows["task"], master_cols)
    b.dense("relative", rows["relative"], slice(3, nq))
    b.constant(np.arange(12), nq + np.arange(12), -1.0)
    b.constant(12 + np.arange(nq), np.arange(nq), 1.0)
    if wheels:
        b.constant(np.array([[nq + 12], [nq + 13]]), np.array([[0, 2]]), _wheel_rows(half_track))
    weights = {
        "base": "base_weight",
        "arms": "joint_velocity_weight",
        "task slack": "qp1_slack_weight",
        "relative slack": "relative_slack_weight",
    }
    return b.layout("master-slave", var, rows, weights, np.arange(nq, nq + 12))


def controller_layouts(kin, master: int = 0) -> tuple[QPLayout, ...]:
    """The QPs of a controller on the model ``kin`` (a :class:`~controller.kinematics.RobotKinematics`), which both
    backends build from: the VKC controller's QP 1 and QP 2 (``master`` 0), or the master-slave controller's one QP
    with master arm ``master`` (1 left, 2 right). A differential base adds its wheel rows (half track b/2)."""
    half_track = 0.5 * float(kin.description.base_wheel_separation) if kin.base_type == "differential" else None
    if master:
        return (master_slave_layout(kin.n_arm, master, half_track),)
    return qp1_layout(half_track), qp2_layout(kin.n_arm)


def hold_layout(n_arm: int) -> QPLayout:
    """The QP of the configuration optimisation (:func:`controller.optimization.optimize_configuration`, Sec. 6.2)
    over ``[q̇_1 n, q̇_2 n, ν 12]``: twelve hold rows (both tool frames, or the relative pose in rows 0-5; ``| −I``)
    and the joint bounds. Written: ``hold`` (12×2n)."""
    m = 2 * n_arm
    var = _spans(("arms", m), ("slack", 12))
    rows = _spans(("hold", 12), ("joint bounds", m))
    b = _Builder(12 + m, m + 12)
    b.dense("hold", rows["hold"], slice(0, m))
    b.constant(np.arange(12), m + np.arange(12), -1.0)
    b.constant(12 + np.arange(m), np.arange(m), 1.0)
    weights = {"arms": "joint_velocity_weight", "slack": "vkc_slack_weight"}
    return b.layout("hold", var, rows, weights, np.arange(m, m + 12))
