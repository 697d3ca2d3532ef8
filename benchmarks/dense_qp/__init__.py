"""Which QP solver the compiled core should run: OSQP (today's) against the dense solvers whose wheels ship C++
(eiquadprog 1.3.2, its ``eiquadprog-fast.hpp`` and fixed-size ``eiquadprog-rt.hpp``; ProxQP dense, ``proxsuite``
0.8.0), on the compiled controller's own per-tick QPs (issue 24, item 7).

    python -m benchmarks.dense_qp [--capture FILE.npz] [--bench-ticks N] [--table-carry-steps N] [--rounds N]

1. **Capture** (:mod:`benchmarks.dense_qp.capture`, unless ``--capture`` names an existing file): the PR2's
   ``controller.bench`` moving target (VKC and master-slave, feed-forward on) and one TableCarry-v0 episode (zero
   action), every tick's QPs as the core handed them to OSQP, with OSQP's answers.
2. **Build** ``dense_qp.cpp`` with g++ (:func:`build`) against the wheels' headers under ``site-packages/cmeel.prefix``
   (Eigen, eiquadprog and its ``libeiquadprog.so``, proxsuite) and OSQP's C sources from the ``osqp`` wheel with the
   core's shim (``native/osqp_shim``), as ``CMakeLists.txt`` builds them (OSQP -O3, the rest -O2, no FMA contraction).
3. **Replay** each QP's ticks in sequence from reset through each solver (``dense_qp.cpp`` says how each is driven:
   OSQP warm-started as in the core; ProxQP warm-started from its previous result; eiquadprog has no warm start),
   in blocks of 50 ticks per solver with rotating order, ``--rounds`` rounds; a tick's time is its fastest round's
   (the time of the data's conversion into the solver's form included).
4. **Compare** (:func:`compare`) each answer with OSQP's, against the bound OSQP's tolerances allow
   (:func:`osqp_bound`), and print per solver and QP the median / p99 time, the max ``|x − x_osqp|`` over the
   non-slack variables and its ratio to the bound, and the max constraint violation against OSQP's own allowance
   ``ε_prim``.

Speed figures are ratios within one run (house rules): the table prints each solver's median beside OSQP's.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
SOURCE = HERE / "dense_qp.cpp"
QPS = ("qp1", "qp2")
#: |bound| at or above this is no bound (the core writes none; OSQP's own infinity is 1e30)
INFINITE = 1e20
#: which solver is which in dense_qp.cpp's output (``dense_qp --solvers`` prints them; :func:`solver_names`)
REFERENCE = "osqp"


class BuildError(RuntimeError):
    """The benchmark cannot be built here (no compiler, or a wheel's headers missing): the cause in plain words."""


def _cmeel_prefix() -> Path:
    import cmeel

    return Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix"


def compiler() -> str | None:
    """The C++ compiler the build uses (``$CXX``, else g++), None when there is none."""
    return shutil.which(os.environ.get("CXX", "g++"))


def build(out_dir: Path) -> Path:
    """Compile ``dense_qp.cpp`` into ``out_dir/dense_qp`` (rebuilt when the source is newer). Raises
    :class:`BuildError` naming what is missing."""
    cxx = compiler()
    cc = shutil.which(os.environ.get("CC", "gcc"))
    if cxx is None or cc is None:
        raise BuildError("no C/C++ compiler (g++ and gcc, or $CXX and $CC) was found: apt-get install g++")
    prefix = _cmeel_prefix()
    inc = prefix / "include"
    missing = [
        str(p)
        for p in (
            inc / "eigen3" / "Eigen" / "Dense",
            inc / "eiquadprog" / "eiquadprog-rt.hpp",
            inc / "proxsuite" / "proxqp" / "dense" / "dense.hpp",
            prefix / "lib" / "libeiquadprog.so",
        )
        if not p.exists()
    ]
    import osqp

    osqp_src = Path(osqp.__file__).resolve().parent / "codegen" / "codegen_src"
    if not (osqp_src / "src" / "osqp_api.c").exists():
        missing.append(str(osqp_src / "src" / "osqp_api.c"))
    if missing:
        raise BuildError(
            "missing " + ", ".join(missing) + " (pip install eiquadprog==1.3.2 proxsuite==0.8.0 into this"
            " environment, after pip install --dry-run shows they change no installed package)"
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / "dense_qp"
    shim = ROOT / "native" / "osqp_shim"
    c_sources = [*sorted((osqp_src / "src").glob("*.c")), shim / "amd_order.c", shim / "polish.c"]
    newest = max(p.stat().st_mtime for p in (SOURCE, ROOT / "native" / "dense_qp.hpp", *c_sources))
    if exe.exists() and exe.stat().st_mtime > newest:
        return exe
    osqp_inc = [f"-I{shim}", f"-I{osqp_src / 'inc' / 'public'}"]
    core_inc = [f"-I{ROOT / 'native'}"]  # native/dense_qp.hpp: the core's condensed eiquadprog-rt solve
    objects = []
    for src in c_sources:  # OSQP as CMakeLists.txt builds vkc_osqp: -O3, no FMA contraction
        obj = out_dir / (src.stem + ".o")
        _run(
            [
                cc,
                "-c",
                "-O3",
                "-ffp-contract=off",
                "-fPIC",
                "-w",
                *osqp_inc,
                f"-I{osqp_src / 'inc' / 'private'}",
                str(src),
                "-o",
                str(obj),
            ]
        )
        objects.append(str(obj))
    lib = prefix / "lib"
    _run(
        [
            cxx,
            "-std=c++17",
            "-O2",
            "-ffp-contract=off",
            "-DNDEBUG",
            "-w",
            f"-isystem{inc}",
            f"-isystem{inc / 'eigen3'}",
            *osqp_inc,
            *core_inc,
            str(SOURCE),
            *objects,
            f"-L{lib}",
            "-leiquadprog",
            f"-Wl,-rpath,{lib}",
            "-o",
            str(exe),
        ]
    )
    return exe


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise BuildError(f"{' '.join(cmd[:2])} … failed:\n{r.stderr[-4000:]}")


def solver_names(exe: Path) -> list[str]:
    """The solvers of ``exe``'s output, in its order (``dense_qp --solvers``)."""
    out = subprocess.run([str(exe), "--solvers", "-"], capture_output=True, text=True, check=True).stdout
    return out.splitlines()


def sequences(data) -> list[tuple[str, str]]:
    """``(run, qp)`` of every captured QP sequence, in the file's order."""
    return [(r, k) for r in data["runs"].tolist() for k in QPS if f"{r}/{k}/q" in data.files]


def write_input(data, path: Path) -> None:
    """The captured QPs in dense_qp.cpp's input format."""
    seqs = sequences(data)
    with open(path, "wb") as f:
        np.array([len(seqs)], dtype="<i8").tofile(f)
        for r, k in seqs:
            p = f"{r}/{k}/"
            T, n = data[p + "q"].shape
            m = data[p + "l"].shape[1]
            nnz = data[p + "A_indices"].size
            np.array([n, m, nnz, T], dtype="<i8").tofile(f)
            data[p + "A_indices"].astype("<i8").tofile(f)
            data[p + "A_indptr"].astype("<i8").tofile(f)
            for name in ("P", "q", "A", "l", "u"):
                np.ascontiguousarray(data[p + name], dtype="<f8").tofile(f)


def read_output(data, path: Path, names: list[str]) -> dict:
    """``{(run, qp): {solver: {"x", "y", "time_ns", "ok", "iterations"}}}`` from dense_qp.cpp's output."""
    raw = np.fromfile(path, dtype="<f8")
    at = 0
    out = {}
    for r, k in sequences(data):
        p = f"{r}/{k}/"
        T, n = data[p + "q"].shape
        m = data[p + "l"].shape[1]
        per = {}
        for name in names:
            parts = {}
            for key, size, shape in (
                ("x", T * n, (T, n)),
                ("y", T * m, (T, m)),
                ("time_ns", T, (T,)),
                ("ok", T, (T,)),
                ("iterations", T, (T,)),
            ):
                parts[key] = raw[at : at + size].reshape(shape)
                at += size
            per[name] = parts
        out[(r, k)] = per
    if at != raw.size:
        raise RuntimeError(f"dense_qp's output has {raw.size} numbers, the captured QPs make {at}")
    return out


def settings_args(settings: dict, rounds: int) -> list[str]:
    args = [f"{k}={float(v) if not isinstance(v, bool) else int(v)}" for k, v in settings.items()]
    return [*args, f"rounds={rounds}"]


# ------------------------------------------------------------------------------------------- the comparison
def structure(P, A, l, u) -> dict:
    """The layout of one tick's QP: ``eq`` (rows with l == u), ``slack`` (columns with one entry in A, in an equality
    row, that row's own: the slacks of the controller's rows), ``free`` (the others), and ``sigma_plus`` (the
    smallest non-zero singular value of the equality rows over the free columns)."""
    eq = l == u
    nz = A != 0
    single = nz.sum(axis=0) == 1
    row_of = np.argmax(nz, axis=0)
    slack = np.flatnonzero(single & eq[row_of])
    free = np.setdiff1d(np.arange(A.shape[1]), slack)
    s = np.linalg.svd(A[np.ix_(eq, free)], compute_uv=False) if eq.any() else np.array([1.0])
    return {"eq": eq, "slack": slack, "free": free, "sigma_plus": float(s[s > 1e-9 * s[0]].min())}


def residuals(P, q, A, l, u, x, y) -> tuple[float, float]:
    """``(‖Ax − Π_[l,u](Ax)‖∞, ‖Px + q + Aᵀy‖∞)``: an answer's primal and dual residuals in OSQP's terms, as
    OSQP's termination test measures them (P diagonal)."""
    Ax = A @ x
    return float(np.abs(Ax - np.clip(Ax, l, u)).max()), float(np.abs(P * x + q + A.T @ y).max())


def osqp_tolerances(P, q, A, l, u, x, y, eps_abs: float, eps_rel: float) -> tuple[float, float]:
    """``(ε_prim, ε_dual)`` of OSQP's termination test at its answer (scaling off, unscaled termination:
    :func:`controller.qp.solver_settings`): ``ε_prim = eps_abs + eps_rel max(‖Ax‖∞, ‖z‖∞)``, ``z = Π_[l,u](Ax)``;
    ``ε_dual = eps_abs + eps_rel max(‖Px‖∞, ‖Aᵀy‖∞, ‖q‖∞)`` (the same test as ``tests/test_native.py``)."""
    Ax = A @ x
    z = np.clip(Ax, l, u)
    e_p = eps_abs + eps_rel * max(np.abs(Ax).max(), np.abs(z).max())
    e_d = eps_abs + eps_rel * max(np.abs(P * x).max(), np.abs(A.T @ y).max(), np.abs(q).max())
    return float(e_p), float(e_d)


def osqp_bound(st: dict, P, n: int, m: int, e_prim: float, e_dual: float, r_prim: float, r_dual: float) -> float:
    """The largest ``‖x − x_osqp‖∞`` over the non-slack variables that OSQP's tolerances allow, for one QP whose
    two answers are OSQP's (within ``ε_prim``, ``ε_dual`` of :func:`osqp_tolerances`) and another solver's (with
    its measured residuals ``r_prim``, ``r_dual``: ~1e-15 for an active-set solver, up to its own tolerance for
    ProxQP).

    The derivation of ``tests/test_native.py::_solver_bound``, with the data equal: an answer whose residuals are
    ``(r_p, r_d)`` (``z ∈ [l, u]``, ``y`` in its normal cone) is the exact minimiser of the same QP with ``q`` moved by
    ``r_d`` and ``l``, ``u`` by ``r_p``. The minimiser of a strongly convex QP moves by at most ``‖δq‖₂ / λ_min(P)``
    (P diagonal: its smallest entry); every row of our layout is either one variable's bound (which moves it by at
    most the bound's move) or an equality row with its own slack, whose right side moving by ``δb`` moves the
    non-slack variables by at most ``‖δb‖₂ / σ₊`` (``σ₊``: :func:`structure`). With ∞-norms to 2-norms (× √n, √m):

        ‖x − x_osqp‖∞ ≤ √n (ε_dual + r_dual) / λ_min + max(1, 1/σ₊) √m (ε_prim + r_prim)."""
    return math.sqrt(n) * (e_dual + r_dual) / P.min() + max(1.0, 1.0 / st["sigma_plus"]) * math.sqrt(m) * (
        e_prim + r_prim
    )


def bound_active(A, l, u, x, eq, margin: float = 1e-5) -> bool:
    """Whether an inequality row holds OSQP's answer at one of its bounds, to ``margin`` (ten of OSQP's 1e-6
    tolerances: ADMM ends within ~1e-6 of an active bound, not on it; ``tests/test_native.py::_a_bound_binds``)."""
    Ax = (A @ x)[~eq]
    return bool(np.any(np.minimum(Ax - l[~eq], u[~eq] - Ax) < margin))


def compare(data, answers: dict, eps_abs: float, eps_rel: float) -> list[dict]:
    """Per captured QP and solver: median / p99 time [µs], mean iterations, failures, and over the ticks both it and
    OSQP solved (and the capture's nominal attempt solved): max ``|x − x_osqp|`` (non-slack variables, and all),
    max of that over :func:`osqp_bound`, max constraint violation and max of it over OSQP's ``ε_prim``. Also OSQP's
    replay against the captured core answer (``|x − x_core|``)."""
    import scipy.sparse as sp

    rows = []
    for (r, k), per in answers.items():
        p = f"{r}/{k}/"
        T, n = data[p + "q"].shape
        m = data[p + "l"].shape[1]
        Pd, qd, Ad, ld, ud = (data[p + name] for name in ("P", "q", "A", "l", "u"))
        indices, indptr = data[p + "A_indices"], data[p + "A_indptr"]
        nominal = data[p + "nominal"]
        ref = per[REFERENCE]
        mats = [sp.csc_matrix((Ad[t], indices, indptr), shape=(m, n)).toarray() for t in range(T)]
        st = structure(Pd[0], mats[0], ld[0], ud[0])
        for t in (T // 2, T - 1):  # the layout is fixed within a run
            other = structure(Pd[t], mats[t], ld[t], ud[t])
            if not (np.array_equal(other["slack"], st["slack"]) and np.array_equal(other["eq"], st["eq"])):
                raise RuntimeError(f"{r} {k}: the QP's layout changed within the run (tick {t})")
        # the reference's tolerances per tick
        tol = []
        for t in range(T):
            if ref["ok"][t] == 1:
                tol.append(
                    osqp_tolerances(Pd[t], qd[t], mats[t], ld[t], ud[t], ref["x"][t], ref["y"][t], eps_abs, eps_rel)
                )
            else:
                tol.append(None)
        # OSQP here against the core's captured answer: both within OSQP's tolerances of the exact one
        core_x = data[p + "x"]
        replay, replay_ratio = [], []
        for t in range(T):
            if nominal[t] and tol[t] is not None:
                e_p, e_d = tol[t]
                d = float(np.abs(ref["x"][t] - core_x[t]).max())
                replay.append(d)
                replay_ratio.append(d / osqp_bound(st, Pd[t], n, m, e_p, e_d, e_p, e_d))
        base_median = float(np.median(ref["time_ns"])) / 1e3
        active = sum(bound_active(mats[t], ld[t], ud[t], ref["x"][t], st["eq"]) for t in range(T) if tol[t])
        for name, a in per.items():
            if np.all(a["ok"] < 0):
                rows.append({"run": r, "qp": k, "solver": name, "supported": False})
                continue
            us = a["time_ns"] / 1e3
            dx, dx_all, ratio, viol, viol_ratio, dual = [], [], [], [], [], []
            for t in range(T):
                if a["ok"][t] != 1 or tol[t] is None or not nominal[t]:
                    continue
                x, y = a["x"][t], a["y"][t]
                e_p, e_d = tol[t]
                r_p, r_d = residuals(Pd[t], qd[t], mats[t], ld[t], ud[t], x, y)
                bound = osqp_bound(st, Pd[t], n, m, e_p, e_d, r_p, r_d)
                d = float(np.abs(x[st["free"]] - ref["x"][t][st["free"]]).max())
                dx.append(d)
                dx_all.append(float(np.abs(x - ref["x"][t]).max()))
                ratio.append(d / bound)
                viol.append(r_p)
                viol_ratio.append(r_p / e_p)
                dual.append(r_d)
            rows.append(
                {
                    "run": r,
                    "qp": k,
                    "solver": name,
                    "supported": True,
                    "ticks": T,
                    "n": n,
                    "m": m,
                    "equalities": int(st["eq"].sum()),
                    "slacks": int(st["slack"].size),
                    "median_us": float(np.median(us)),
                    "p99_us": float(np.percentile(us, 99)),
                    "ratio_to_osqp": float(np.median(us)) / base_median,
                    "iterations": float(a["iterations"].mean()),
                    "failed": int(np.sum(a["ok"] != 1)),
                    "compared": len(dx),
                    "max_dx": max(dx, default=float("nan")),
                    "max_dx_all": max(dx_all, default=float("nan")),
                    "max_dx_over_bound": max(ratio, default=float("nan")),
                    "over_bound": int(np.sum(np.array(ratio) > 1.0)),
                    "max_violation": max(viol, default=float("nan")),
                    "max_dual_residual": max(dual, default=float("nan")),
                    "ticks_bound_active": active,
                    "max_violation_over_eps_prim": max(viol_ratio, default=float("nan")),
                    "osqp_replay_vs_core": max(replay, default=float("nan")),
                    "osqp_replay_over_bound": max(replay_ratio, default=float("nan")),
                }
            )
    return rows


def print_table(rows: list[dict]) -> None:
    head = (
        f"{'run':22s} {'QP':4s} {'solver':26s} {'median':>7s} {'p99':>7s} {'/osqp':>6s} {'iter':>5s} "
        f"{'fail':>4s} {'max|dx|':>8s} {'dx/bound':>8s} {'>bound':>6s} {'viol':>8s} {'viol/eps':>8s} {'dual':>8s}"
        f" {'active':>6s}"
    )
    print(head)
    print("-" * len(head))
    for w in rows:
        label = f"{w['run']:22s} {w['qp']:4s} {w['solver']:26s}"
        if not w["supported"]:
            print(f"{label} (not run: no instantiation for this size / layout)")
            continue
        print(
            f"{label} {w['median_us']:7.2f} {w['p99_us']:7.2f} {w['ratio_to_osqp']:6.2f} {w['iterations']:5.1f}"
            f" {w['failed']:4d} {w['max_dx']:8.1e} {w['max_dx_over_bound']:8.3f} {w['over_bound']:6d}"
            f" {w['max_violation']:8.1e} {w['max_violation_over_eps_prim']:8.3f} {w['max_dual_residual']:8.1e}"
            f" {w['ticks_bound_active']:6d}"
        )


def main(argv=None) -> int:
    import argparse
    import tempfile

    parser = argparse.ArgumentParser(prog="python -m benchmarks.dense_qp", description=__doc__.splitlines()[0])
    parser.add_argument("--capture", type=Path, help="the captured QPs (.npz); made first when the file is missing")
    parser.add_argument("--bench-ticks", type=int, default=2000, help="ticks per controller.bench run (2000)")
    parser.add_argument(
        "--table-carry-steps", type=int, default=300, help="TableCarry agent steps, 10 ticks each (300)"
    )
    parser.add_argument("--rounds", type=int, default=3, help="replays of every sequence; a tick's time is its best")
    parser.add_argument("--build-dir", type=Path, default=ROOT / "build" / "dense_qp", help="where the binary goes")
    parser.add_argument("--json", type=Path, help="also write the table's rows to this JSON file")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.bench_ticks < 1 or args.table_carry_steps < 1:
        parser.error("--rounds, --bench-ticks and --table-carry-steps must be ≥ 1")
    try:
        exe = build(args.build_dir)
    except BuildError as exc:
        print(f"benchmarks.dense_qp: cannot build the benchmark: {exc}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        cap = args.capture or Path(tmp) / "qps.npz"
        if not cap.exists():
            from benchmarks.dense_qp.capture import capture

            sizes = capture(cap, args.bench_ticks, args.table_carry_steps)
            print(f"captured {sizes} ticks into {cap}")
        data = np.load(cap)
        settings = json.loads(str(data["settings"]))
        write_input(data, Path(tmp) / "in.bin")
        subprocess.run(
            [str(exe), str(Path(tmp) / "in.bin"), str(Path(tmp) / "out.bin"), *settings_args(settings, args.rounds)],
            check=True,
        )
        answers = read_output(data, Path(tmp) / "out.bin", solver_names(exe))
        rows = compare(data, answers, float(data["eps_abs"]), float(data["eps_rel"]))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"benchmarks.dense_qp: {sysconfig.get_platform()}, load average {load:.2f}; times in µs (conversion of the"
        f" tick's data into the solver's form included), each tick's best of {args.rounds} rounds"
    )
    print_table(rows)
    replay = max(w["osqp_replay_vs_core"] for w in rows if w["supported"])
    ratio = max(w["osqp_replay_over_bound"] for w in rows if w["supported"])
    print(
        f"OSQP replayed here against the core's captured answers: max |x − x_core| = {replay:.1e}"
        f" ({ratio:.3f} of the bound two OSQP answers allow)"
    )
    print(
        "dx: over the non-slack variables; bound: OSQP's tolerances (benchmarks.dense_qp.osqp_bound);"
        " viol: max constraint violation; eps: OSQP's ε_prim at its answer; dual: the answer's max dual residual"
        " ‖Px + q + Aᵀy‖∞; active: ticks where OSQP's answer holds an inequality row at a bound"
    )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0
