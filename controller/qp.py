"""A thin persistent OSQP workspace: a fixed sparsity pattern built explicitly, ``update`` + warm start every tick.

OSQP solves ``min ½ xᵀP x + qᵀx  s.t.  l ≤ A x ≤ u``. The controllers know the sparsity of their ``P`` and ``A``
once and for all (which Jacobian block goes where), so :class:`SparsePattern` builds each matrix from a boolean mask
with an explicit entry at every structurally non-zero position — ``csc_matrix(dense)`` would silently drop entries
that happen to be zero at set-up and make later value updates impossible — and precomputes, for every block, the
index array into the CSC ``data`` vector. A tick then writes the new block values into one preallocated ``Ax``
vector with fancy indexing and calls ``OSQP.update(q=, l=, u=, Ax=)``; ``setup`` runs once, on the first solve (so
that OSQP's scaling is computed from real data), never per tick.

Tolerances come from :class:`~controller.config.ControllerConfig` (``eps_abs = eps_rel = 1e-6`` by default): the
solution is a velocity, integrated over a 5 ms tick and over minutes, and the relative-pose rows of QP 2 carry
slack weights up to 1e6; OSQP's default 1e-3 leaves residuals of ~1e-3 m/s on those rows, i.e. millimetres of
squeeze drift per second on a rigid table. 1e-6 keeps the per-tick residual far below the 1e-4 m closed-chain budget.

Every solve is checked: :meth:`QPWorkspace.solve` returns ``(x, ok, status)`` with ``ok`` only for OSQP's
``solved`` status and a finite ``x``; data OSQP would refuse never reaches it and OSQP's own errors become a failed
solve, so no solver exception escapes and OSQP prints nothing.

Recovery (:meth:`QPWorkspace.solve_with_recovery`, what both controllers call for every QP, every tick). OSQP stalls
("solved inaccurate" or "maximum iterations reached" at ``max_iter``) when an arm nears a singularity or a joint
limit: its ADMM iterations crawl on the ill-conditioned mix of unit joint weights and slack weights of 1e4-1e6, and a
warm start from the previous tick no longer helps (issue 11: 1429 consecutive failures of QP 2 under a 20 N push).
Softer slack weights make the same problem well conditioned. The ladder, a deterministic state machine per
workspace and per tick:

====  =======================================================  ==============================================
step  attempt                                                  on failure
====  =======================================================  ==============================================
0     nominal: this tick's data, the configured weights,       go to 1 (the warm start is cleared)
      warm-started from the last successful solution
1     relaxed: slack weights × ``RELAXATION[0]`` = 1e-2,       go to 2
      cold start (x = y = 0, ρ back to its initial 0.01)
2     relaxed more: slack weights × ``RELAXATION[1]`` = 1e-4,  fail: cold start for the next tick; the
      cold start                                               controller falls back (its module docstring)
====  =======================================================  ==============================================

Each attempt may take ``max_iter`` iterations. The nominal slack weights are restored right after the ladder, so
the next tick starts again at step 0, warm-started from whichever attempt succeeded. A relaxed solution is a true
solution of the same rows with softer priorities: every hard bound (joint velocity and position-limit bounds, base
and VKC limits) still holds; the tasks are tracked less tightly against the joint-velocity cost for that tick.

Measured on 400 failed solves recorded in a 50 000-tick ``controller.soak --seed 1`` (366 of the master-slave QP,
34 of QP 2; before the SVD-based measures), each solved again from a cold start: unchanged weights solved 80 of
184 (median 2 400 iterations), slack × 1e-2 all 184 (median 150-200 iterations, at most 2 185), slack × 1e-4 all
of them in at most 145, added joint damping (W + 10) all in a median of 550-1 250, Ruiz scaling 177.
"""

from __future__ import annotations

import math

import numpy as np
import osqp
import scipy.sparse as sp

from controller.config import ControllerConfig

_SOLVED = int(osqp.SolverStatus.OSQP_SOLVED)
_INFTY = 1e30  # OSQP_INFTY: OSQP reads a bound beyond it as infinite, so a lower bound there exceeds any upper one
RELAXATION = (1e-2, 1e-4)
"""Factors on the slack weights of the recovery attempts 1 and 2 (see the module docstring)."""


def attempt_status(attempt: int, nominal_status: str) -> str:
    """The status text of one ladder (both backends' ``cmd.qp1_status``/``qp2_status``): the nominal attempt's
    status (``"ok"`` when it solved, OSQP's status text when every attempt failed), or, when relaxed attempt
    ``attempt`` ≥ 1 solved, ``"relaxed slack ×<factor> after <the nominal attempt's status>"``."""
    return f"relaxed slack ×{RELAXATION[attempt - 1]:g} after {nominal_status}" if attempt > 0 else nominal_status


class SparsePattern:
    """A CSC matrix with an explicit entry at each ``True`` of ``mask`` (m×n), and block index maps into its data."""

    def __init__(self, mask: np.ndarray):
        mask = np.asarray(mask, dtype=bool)
        self.shape = mask.shape
        rows, cols = np.nonzero(mask.T)  # column-major order = CSC data order
        rows, cols = cols, rows
        self.nnz = rows.size
        self._position = -np.ones(mask.shape, dtype=np.int64)
        self._position[rows, cols] = np.arange(self.nnz)
        self.data = np.zeros(self.nnz)
        indptr = np.concatenate(([0], np.cumsum(mask.sum(axis=0))))
        self._indices = rows.astype(np.int32)
        self._indptr = indptr.astype(np.int32)

    def index(self, rows, cols) -> np.ndarray:
        """Data positions of the dense block ``[rows, cols]`` in row-major order (for ``data[idx] = block.ravel()``)."""
        rows = np.arange(self.shape[0])[rows]
        cols = np.arange(self.shape[1])[cols]
        idx = self._position[np.ix_(rows, cols)].ravel()
        if np.any(idx < 0):
            raise ValueError("block contains positions outside the sparsity pattern")
        return idx

    def entries(self, rows, cols) -> np.ndarray:
        """Data positions of the individual entries ``(rows[i], cols[i])``."""
        idx = self._position[np.asarray(rows), np.asarray(cols)]
        if np.any(idx < 0):
            raise ValueError("entry outside the sparsity pattern")
        return idx

    def matrix(self) -> sp.csc_matrix:
        """The CSC matrix with the current ``data`` (explicit zeros kept)."""
        return sp.csc_matrix((self.data.copy(), self._indices.copy(), self._indptr.copy()), shape=self.shape)


class QPWorkspace:
    """One persistent OSQP problem of fixed structure; ``P`` must be upper-triangular in its mask (OSQP's convention).

    Usage per tick: write values into ``P.data``/``A.data`` (via the pattern's index arrays) and into ``q``, ``l``,
    ``u``; mark what changed with ``P_changed``/``A_changed``; call :meth:`solve`.
    """

    def __init__(self, P_mask: np.ndarray, A_mask: np.ndarray, settings: dict, slack=None):
        """``slack``: the indices of the slack variables (their ``P`` entries must be diagonal), which
        :meth:`solve_with_recovery` relaxes; None disables the relaxed attempts."""
        P_mask = np.asarray(P_mask, dtype=bool)
        if np.any(np.tril(P_mask, -1)):
            raise ValueError("P_mask must be upper triangular (OSQP reads the upper triangle of P)")
        self.P = SparsePattern(P_mask)
        self.A = SparsePattern(A_mask)
        n = P_mask.shape[0]
        m = A_mask.shape[0]
        if A_mask.shape[1] != n:
            raise ValueError(f"A has {A_mask.shape[1]} columns for {n} variables")
        self.n, self.m = n, m
        self.q = np.zeros(n)
        self.lu = np.zeros((2, m))  # [l; u]: an equality row is written once, broadcast to both
        self.l = self.lu[0]
        self.u = self.lu[1]
        self.settings = dict(settings)
        self._solver: osqp.OSQP | None = None
        self._raw = None  # the extension object of _solver
        self.P_changed = True
        self.A_changed = True
        self.iterations = 0
        self._warm = False
        if slack is None:
            self._slack = None
        else:
            slack = np.asarray(slack, dtype=np.int64)
            self._slack = self.P.entries(slack, slack)
        self.attempt = 0  # which attempt of the last solve_with_recovery succeeded (see RELAXATION), −1: none

    layout = None  # the controller.qp_layout.QPLayout this workspace was built from (from_layout)

    @classmethod
    def from_layout(cls, layout, settings: dict) -> QPWorkspace:
        """The workspace of a :class:`~controller.qp_layout.QPLayout`: its pattern with the constant entries in place,
        ``P`` diagonal, its slacks relaxed by the ladder."""
        ws = cls(np.eye(layout.n, dtype=bool), layout.A_mask, settings, slack=layout.slack)
        if not (
            np.array_equal(ws.A._indptr, layout.pattern._indptr)
            and np.array_equal(ws.A._indices, layout.pattern._indices)
        ):
            raise AssertionError(f"QP layout {layout.name}: the workspace's pattern differs from the layout's")
        ws.A.data[:] = layout.pattern.data
        ws.layout = layout
        return ws

    def _setup(self) -> None:
        solver = osqp.OSQP()
        solver.setup(self.P.matrix(), self.q.copy(), self.A.matrix(), self.l.copy(), self.u.copy(), **self.settings)
        self._solver = solver
        self._raw = solver._solver  # the extension object: skips the Python wrapper's per-call bookkeeping
        self.P_changed = self.A_changed = False

    def update_settings(self, **settings) -> None:
        """Change solver settings that OSQP allows after set-up (tolerances, iteration cap)."""
        self.settings.update(settings)
        if self._solver is not None:
            self._solver.update_settings(**settings)

    def reset(self) -> None:
        """Restore the initial solver state: the next :meth:`solve` runs OSQP's set-up again (cold start, initial
        ρ), exactly as in a fresh workspace with the same data. Once per episode, never per tick."""
        self._solver = None
        self._raw = None
        self.P_changed = self.A_changed = True
        self.iterations = 0

    def reset_warm_start(self) -> None:
        """Forget the previous solution (the next solve starts cold, from zero)."""
        if self._solver is not None:
            self._solver.warm_start(x=np.zeros(self.n), y=np.zeros(self.m))

    def cold_start(self) -> None:
        """Forget the previous solution and OSQP's adapted ρ: the next solve starts from zero at the initial ρ
        (cheaper than :meth:`reset`, which redoes OSQP's set-up)."""
        if self._solver is not None:
            self.reset_warm_start()
            self._raw.update_rho(self.settings["rho"])

    def solve(self) -> tuple[np.ndarray, bool, str]:
        """Push the changed data into the workspace and solve; ``(x, ok, status)``, ``x`` zeros when not ok.

        Data OSQP would refuse (non-finite, or some ``l > u``) is not passed to it: the solve fails with that
        status and OSQP prints nothing; an error raised by OSQP itself becomes a failed solve, never an exception
        (the workspace is then set up afresh on the next solve)."""
        lu, A_x, P_x = self.lu, self.A.data, self.P.data
        if (
            not math.isfinite(lu.sum() + A_x.sum() + P_x.sum() + self.q.sum())
            or np.any(lu[0] > lu[1])
            or lu[0].max(initial=-_INFTY) >= _INFTY
            or lu[1].min(initial=_INFTY) <= -_INFTY
        ):
            self.iterations = 0
            return np.zeros(self.n), False, "invalid QP data (non-finite, or a lower bound above its upper bound)"
        try:
            self._push()
            raw = self._raw
            raw.solve()
        except Exception as exc:  # OSQP's own errors (e.g. OSQPException): a failed solve, never raised
            self.reset()
            return np.zeros(self.n), False, f"OSQP error: {type(exc).__name__}: {exc}"
        info = raw.info
        self.iterations = info.iter
        x = raw.solution.x
        if info.status_val == _SOLVED and x is not None and math.isfinite(x.sum()):
            return x, True, "ok"
        status = str(info.status)
        self.reset_warm_start()
        return np.zeros(self.n), False, status if status != "solved" else "non-finite solution"

    def _push(self) -> None:
        raw = self._raw
        if raw is None:
            self._setup()
            return
        # positional arguments: pybind11's keyword matching costs ~1-2 µs a call at these sizes
        raw.update_data_vec(self.q, self.l, self.u)  # (q, l, u)
        if self.P_changed or self.A_changed:
            P_x = self.P.data if self.P_changed else None
            A_x = self.A.data if self.A_changed else None
            raw.update_data_mat(P_x, None, A_x, None)  # (P_x, P_i, A_x, A_i)
            self.P_changed = self.A_changed = False

    def solve_with_recovery(self) -> tuple[np.ndarray, bool, str]:
        """One tick of the recovery ladder (module docstring): the nominal attempt, then on failure the relaxed
        attempts of :data:`RELAXATION`; ``(x, ok, status)`` of the first attempt that succeeds, else the nominal
        attempt's failure.

        :attr:`attempt` is the index of the successful attempt (0 nominal, k ≥ 1 the slack weights ×
        ``RELAXATION[k−1]``) or −1; :attr:`iterations` sums all attempts. The nominal slack weights are back in
        ``P`` afterwards (pushed with the next solve)."""
        if self.capture:
            self._capture_data()
        x, ok, status = self.solve()
        self.attempt = 0
        if ok:
            if self.capture:
                self._capture_answer(x)
            return x, ok, status
        its = self.iterations
        if self._slack is not None:
            idx = self._slack
            nominal = self.P.data[idx].copy()
            try:
                for k, factor in enumerate(RELAXATION, start=1):
                    self.P.data[idx] = nominal * factor
                    self.P_changed = True
                    self.cold_start()
                    x, ok, _ = self.solve()
                    its += self.iterations
                    if ok:
                        self.attempt = k
                        status = attempt_status(k, status)
                        break
            finally:
                self.P.data[idx] = nominal
                self.P_changed = True
        self.iterations = its
        if self.capture and ok:
            self._capture_answer(x)
        if not ok:
            self.attempt = -1
            self.cold_start()
        return x, ok, status

    # ---- test entry point (controller.controller_base.ControllerBase.qp_data; the compiled twin is QP::capture_data in
    # native/qp.hpp): with ``capture`` on, each ladder keeps a copy of its nominal attempt's data and of the
    # answer of the attempt that solved; off (the default), nothing is copied
    capture = False
    _captured = None

    def _capture_data(self) -> None:
        self._captured = {
            "P": self.P.data.copy(),
            "q": self.q.copy(),
            "A": self.A.data.copy(),
            "A_indices": self.A._indices.astype(np.int64),
            "A_indptr": self.A._indptr.astype(np.int64),
            "l": self.l.copy(),
            "u": self.u.copy(),
            "x": None,
            "y": None,
        }

    def _capture_answer(self, x) -> None:
        self._captured["x"] = np.array(x, dtype=float)
        self._captured["y"] = np.array(self._raw.solution.y, dtype=float)

    def take_captured(self) -> dict | None:
        """The data the last ladder captured (``capture`` on) since the last call, else None; clears it."""
        d, self._captured = self._captured, None
        return d


def solver_settings(config: ControllerConfig) -> dict:
    """OSQP settings shared by every QP of both controllers.

    Tolerances and the iteration cap come from the config (1e-6, see :mod:`controller.qp`). Ruiz scaling is off:
    the rows are velocities of order 1, and measured with scaling off OSQP needs fewer iterations both on the
    Sec. 6.3 reference (15/24 vs 18/20 per QP, 87 vs 129 µs of OSQP time per tick) and in the hard cases of the
    random near-limit test (mean 31/132 vs 44/251 iterations, 0 vs 1 failure in 1,500 ticks).

    Initial ρ = 0.01 (``config.rho``) and relaxation α = 1.2 (OSQP's defaults: 0.1 and 1.6), measured over 3,000
    ticks each of the Sec. 6.3 reference (kinematic loop), of a TableCarry episode (its recorded (q, task) sequence
    replayed) and of
    the random near-limit stress test (mean iterations QP 1 / QP 2, failures):

    ============  ==============  ==============  ====================
    ρ, α          Sec. 6.3        TableCarry      near-limit stress
    ============  ==============  ==============  ====================
    0.1, 1.6      15.1 / 15.4     17.7 / 26.7     28 / 221, 2 failed
    0.01, 1.6     10.3 / 10.5     12.9 / 26.5     27 / 232, 0 failed
    0.01, 1.2     5.0 / 6.2       7.4 / 11.6      19 / 300, 2 failed
    0.01, 1.0     5.0 / 6.6       5.0 / 8.5       19 / 596, 199 failed
    ============  ==============  ==============  ====================

    so α = 1.2 halves the iterations of normal operation (commands within 4e-6 of the defaults') at the price of
    2 in 3,000 stress-test ticks ending in the documented fallback (random configurations at the joint limits with
    nearly singular arms, where even the defaults need hundreds of iterations). Adaptive ρ stays on (every 50
    iterations, OSQP 1.x's iteration-based default, so solves are deterministic): without it the hard cases hit
    the iteration cap almost every tick (``config.adaptive_rho=False`` runs every iteration at ``config.rho``: the
    deterministic setting the backend-equivalence tests use, not a tuned one). Termination is checked every 5
    iterations; no polishing (warm-started ADMM at 1e-6 is accurate enough for velocities).
    """
    return {
        "eps_abs": config.eps_abs,
        "eps_rel": config.eps_rel,
        "max_iter": config.max_iter,
        "rho": config.rho,
        "alpha": 1.2,
        "polishing": False,
        "warm_starting": True,
        "verbose": False,
        "check_termination": 5,
        "scaling": 0,
        "adaptive_rho": config.adaptive_rho,
        "adaptive_rho_interval": 50,
    }
