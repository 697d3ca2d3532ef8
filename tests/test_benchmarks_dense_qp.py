"""benchmarks.dense_qp: the captured QPs, their layout, and a short replay through every solver, whose answers must
agree with OSQP's within the bound OSQP's tolerances allow (no timing is checked: the speed figures are the
benchmark's output, docs/benchmarks.md)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from benchmarks import dense_qp
from benchmarks.dense_qp import capture as cap
from controller import native
from controller.config import ControllerConfig
from controller.kinematics import RobotKinematics
from controller.vkc_controller import VKCController

pytestmark = pytest.mark.skipif(
    not native.AVAILABLE, reason=f"the capture reads the compiled core's QPs: {native.UNAVAILABLE_REASON}"
)


@pytest.fixture(scope="module")
def captured(tmp_path_factory):
    path = tmp_path_factory.mktemp("dense_qp") / "qps.npz"
    sizes = cap.capture(path, bench_ticks=120, table_carry_steps=6)
    return path, sizes


def test_the_capture_holds_every_run_and_qp(captured):
    path, sizes = captured
    assert sizes == {"bench VKC ff": 120, "bench master-slave ff": 120, "TableCarry VKC": 60, "stress VKC ff": 120}
    data = np.load(path)
    assert dense_qp.sequences(data) == [
        ("bench VKC ff", "qp1"),
        ("bench VKC ff", "qp2"),
        ("bench master-slave ff", "qp1"),
        ("TableCarry VKC", "qp1"),
        ("TableCarry VKC", "qp2"),
        ("stress VKC ff", "qp1"),
        ("stress VKC ff", "qp2"),
    ]
    for r, k in dense_qp.sequences(data):
        T, n = data[f"{r}/{k}/q"].shape
        assert data[f"{r}/{k}/x"].shape == (T, n) and data[f"{r}/{k}/y"].shape == data[f"{r}/{k}/l"].shape
        assert data[f"{r}/{k}/nominal"].all(), (r, k)


def test_the_layout_found_is_the_controllers_slacks(captured):
    """structure() finds, from the data alone, the slack columns the controller declares (QPWorkspace's slack)."""
    data = np.load(captured[0])
    ctrl = VKCController(RobotKinematics.from_mjcf(), ControllerConfig(backend="python"))
    for k, ws in zip(("qp1", "qp2"), ctrl._backend._workspaces()):
        p = f"bench VKC ff/{k}/"
        m, n = data[p + "l"].shape[1], data[p + "q"].shape[1]
        A = sp.csc_matrix((data[p + "A"][0], data[p + "A_indices"], data[p + "A_indptr"]), shape=(m, n)).toarray()
        st = dense_qp.structure(data[p + "P"][0], A, data[p + "l"][0], data[p + "u"][0])
        assert np.array_equal(st["slack"], np.sort(ws._slack)), k
        assert st["eq"].sum() == st["slack"].size  # every equality row has its own slack: the condensed form holds


def test_the_stress_run_holds_bounds_active(captured):
    """The stress run exists to make the active-set solvers add bounds: OSQP's answers sit on some."""
    data = np.load(captured[0])
    for k in ("qp1", "qp2"):
        p = f"stress VKC ff/{k}/"
        m, n = data[p + "l"].shape[1], data[p + "q"].shape[1]
        active = 0
        for t in range(data[p + "q"].shape[0]):
            A = sp.csc_matrix((data[p + "A"][t], data[p + "A_indices"], data[p + "A_indptr"]), shape=(m, n))
            eq = data[p + "l"][t] == data[p + "u"][t]
            active += dense_qp.bound_active(A.toarray(), data[p + "l"][t], data[p + "u"][t], data[p + "x"][t], eq)
        assert active > 0, k


def test_the_capture_refuses_the_python_backend():
    with pytest.raises(RuntimeError, match="'python' backend"):
        cap._Recorder(VKCController(RobotKinematics.from_mjcf(), ControllerConfig(backend="python")))


@pytest.mark.slow  # a fresh checkout compiles ProxQP's headers first (minutes); later runs reuse build/dense_qp
def test_every_solver_agrees_with_osqp_within_its_tolerances(captured, tmp_path):
    """The whole benchmark on the short capture: OSQP replayed in the benchmark equals the core's answers within
    the bound two OSQP answers allow; every dense solver solves every tick, its answer within the bound of
    :func:`~benchmarks.dense_qp.osqp_bound`; the active-set solvers' condensed answers violate no constraint by more
    than OSQP's own ε_prim (the direct form's may: eiquadprog's stopping rule, dense_qp.cpp's EIQ_NORMALISE)."""
    try:
        dense_qp.build(dense_qp.ROOT / "build" / "dense_qp")
    except dense_qp.BuildError as exc:
        pytest.skip(f"the benchmark cannot be built here: {exc}")
    out = tmp_path / "rows.json"
    assert dense_qp.main(["--capture", str(captured[0]), "--rounds", "1", "--json", str(out)]) == 0
    import json

    rows = json.loads(out.read_text())
    names = {w["solver"] for w in rows}
    assert names == {
        "osqp",
        "eiquadprog-fast",
        "eiquadprog-rt",
        "proxqp",
        "eiquadprog-fast condensed",
        "eiquadprog-rt condensed",
        "proxqp condensed",
    }
    for w in rows:
        assert w["supported"], w  # the fixed-size instantiations cover every PR2 layout
        assert w["failed"] == 0 and w["compared"] == w["ticks"], w
        assert w["max_dx_over_bound"] <= 1.0, w
        assert w["osqp_replay_over_bound"] <= 1.0, w
        if w["solver"].startswith("eiquadprog") and w["solver"].endswith("condensed"):
            assert w["max_violation_over_eps_prim"] <= 1.0, w
