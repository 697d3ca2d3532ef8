"""Peers in the benchmark: our VKC controller against whole-body and differential-IK libraries on the same problem.

    python -m controller.bench --peers [--ticks N] [--placo-python PATH]
                                            (runs: python -m evaluation.peers [--ticks N] [--placo-python PATH])

Seven solvers, each in its own closed loop on the kinematic model (``q ← q + q̇ dt``, dt = 5 ms) of the same PR2
MJCF, tracking the same moving target (the Sec. 6.3 Lissajous of :func:`controller.bench.lissajous`):

* ``ours``: :class:`~controller.vkc_controller.VKCController` with the default configuration (the paper's:
  feed-forward off, so with gain k = 1/s it trails the moving target by millimetres);
* ``ours+ff``: the same with ``ControllerConfig(feedforward=True)``, which sits on the target as the peers do: the
  line to compare with placo, a solver that tracks as closely;
* ``placo``: placo (Rhoban's C++ whole-body kinematics on Pinocchio and eiquadprog) in a process and virtual
  environment of its own (:mod:`evaluation.placo_peer`, which says why); run when ``--placo-python`` (or
  ``$VKC_PLACO_PYTHON``) names an interpreter that has placo, or when this one has it;
* ``pink+daqp``, ``pink+OSQP``: pink (Pinocchio) ``solve_ik`` through qpsolvers with DAQP or OSQP;
* ``mink+daqp``, ``mink+OSQP``: mink (MuJoCo) ``solve_ik`` likewise.

The peers' tasks are what our controller's two QPs enforce, in the form such libraries offer: a frame task per hand
whose target is the moving midpoint target composed with that hand's fixed offset from the midpoint (measured at
the start), a relative-frame task holding the right hand in the left hand's frame, a posture task towards the start
configuration, a regularisation (damping) of the step, configuration limits and velocity limits. Timed per tick:
for ours the ``step`` call plus the configuration update, for pink and mink ``solve_ik`` plus
``integrate_inplace``, for placo ``solve(True)`` plus ``update_kinematics`` (setting the targets is outside the
timing, as building our task is). Ticks run in blocks of ``--block`` ticks, the order of the solvers rotating from
block to block, so that a change of the machine's state affects all of them alike (placo's blocks run in its own
process while this one waits for the answer); the figures are ratios within one run.

Tracking error, the same code for every solver (:func:`tracking_errors`): after each timed tick, the distance [mm]
of ``v`` (the midpoint of the hands, :func:`~controller.vkc.virtual_end_effector`) from the target that tick was
given, and the angle [rad] between ``v``'s world orientation and the target's, from the configuration the solver
reached and our kinematics of the MJCF; mean and max over the timed ticks, and the distance at the end.

The output ends with one ``ratio NAME/ours = X`` line per peer (:func:`parse_ratios` reads them): ``ratio
placo/ours`` is placo's median over ``ours+ff`` (equal tracking), the others' are over ``ours`` (feed-forward off),
and the last line is ``ratio mink+daqp/ours = X``.

mink needs MuJoCo, which :mod:`controller` never imports (it drives a real robot), so the harness lives here, in
:mod:`evaluation`, and ``python -m controller.bench --peers`` runs it in a process of its own
(``python -m evaluation.peers``): nothing in :mod:`controller` imports it.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from controller.config import ControllerConfig
from controller.kinematics import RobotKinematics
from controller.vkc import virtual_end_effector
from controller.vkc_controller import VKCController
from evaluation.metrics import quaternion_vector_error, translation_error

#: The packages of the ``peers`` extra (``pip install .[peers]``), by import name. placo is not among them: it pins
#: ``pin==3.8.0``, which the project's compiled core is not built on (:mod:`evaluation.placo_peer`).
PEER_PACKAGES = ("pink", "mink", "daqp", "qpsolvers")
SOLVERS = ("ours", "ours+ff", "placo", "pink+daqp", "pink+OSQP", "mink+daqp", "mink+OSQP")
#: the line ``ratio placo/ours`` compares placo with (equal tracking); every other peer's ratio is over ``ours``
PLACO_REFERENCE = "ours+ff"
#: the version of placo measured against, and the variable that names an interpreter which has it
PLACO_VERSION = "0.10.2"
PLACO_PYTHON_ENV = "VKC_PLACO_PYTHON"
PLACO_WORKER = Path(__file__).resolve().parent / "placo_peer.py"
#: Task costs of the peers (dimensionless weights of their least-squares objective).
HAND_POSITION_COST, HAND_ORIENTATION_COST = 1.0, 1.0
RELATIVE_POSITION_COST, RELATIVE_ORIENTATION_COST = 10.0, 10.0
POSTURE_COST = 1e-3
#: Tikhonov damping of the peers' QPs (pink's and mink's default is 1e-12; placo's regularisation task magnitude).
DAMPING = 1e-6


class PeerError(RuntimeError):
    """A peer could not be run (placo's process failed or answered out of protocol)."""


def missing_packages() -> list[str]:
    """The packages of the ``peers`` extra that are not installed."""
    return [p for p in PEER_PACKAGES if importlib.util.find_spec(p) is None]


def placo_python(option: str | None = None) -> tuple[str | None, str]:
    """The interpreter to run placo with and where that came from, or ``(None, why placo is not run)``:
    ``option`` (``--placo-python``), else ``$VKC_PLACO_PYTHON``, else this interpreter if it has placo."""
    if option:
        return option, "--placo-python"
    if os.environ.get(PLACO_PYTHON_ENV):
        return os.environ[PLACO_PYTHON_ENV], f"${PLACO_PYTHON_ENV}"
    if importlib.util.find_spec("placo") is not None:
        return sys.executable, "this interpreter"
    return None, (
        f"no interpreter with placo: placo {PLACO_VERSION} pins pin==3.8.0, so it gets a virtual environment of its"
        f" own (python3 -m venv .venv-placo && .venv-placo/bin/pip install placo=={PLACO_VERSION}), named by"
        f" --placo-python .venv-placo/bin/python or ${PLACO_PYTHON_ENV}"
    )


class _Target:
    """The moving target of v and the hands' fixed offsets from v, from the start configuration."""

    def __init__(self, kin: RobotKinematics, q0: np.ndarray, dt: float):
        from controller.bench import lissajous

        s = kin.compute(q0)
        self.T_tv0 = virtual_end_effector(s.T_te1, s.T_te2)
        self.T_wv0 = s.T_wt @ self.T_tv0
        self.R_wt0 = s.T_wt[:3, :3]
        T_vw = np.linalg.inv(self.T_wv0)
        self.T_ve1, self.T_ve2 = T_vw @ s.T_we1, T_vw @ s.T_we2
        self.T_e1e2 = np.linalg.inv(s.T_we1) @ s.T_we2
        self._lissajous = lissajous
        self.dt = dt

    def task(self, i: int):
        return self._lissajous(self.T_wv0, self.T_tv0[:3, :3], i * self.dt)

    def hands(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(T_wv*, T_we1*, T_we2*)`` at tick ``i``: v's target in the world and each hand's composed with it."""
        task = self.task(i)
        T = np.eye(4)
        T[:3, :3] = self.R_wt0 @ task.R_tv
        T[:3, 3] = task.p_wv
        return T, T @ self.T_ve1, T @ self.T_ve2


class _Runner:
    """One solver's closed loop: ``tick(i)`` runs tick ``i`` and returns its timed part [s]; ``q()`` is the
    configuration reached (controller order). :meth:`block` runs a few ticks and records each configuration."""

    def __init__(self):
        self.qs: list[np.ndarray] = []

    def block(self, start: int, stop: int) -> list[float]:
        times = []
        for i in range(start, stop):
            times.append(self.tick(i))
            self.qs.append(self.q())
        return times

    def close(self) -> None:
        pass


class _Ours(_Runner):
    def __init__(self, kin: RobotKinematics, q0: np.ndarray, target: _Target, config: ControllerConfig):
        super().__init__()
        self.kin, self.target = kin, target
        self.ctrl = VKCController(kin, config)
        self.ctrl.reset(q0)
        self._q = q0.copy()

    def tick(self, i: int) -> float:
        task = self.target.task(i)
        t0 = time.perf_counter()
        cmd = self.ctrl.step(self._q, task, self.target.dt)
        self._q = self._q + cmd.qdot * self.target.dt
        return time.perf_counter() - t0

    def q(self) -> np.ndarray:
        return self._q.copy()


class _Pink(_Runner):
    def __init__(self, kin: RobotKinematics, q0: np.ndarray, target: _Target, solver: str):
        import pink
        import pinocchio as pin
        from pink.limits import ConfigurationLimit, VelocityLimit
        from pink.tasks import FrameTask, PostureTask, RelativeFrameTask

        super().__init__()
        self.pin, self.pink, self.kin, self.target, self.solver = pin, pink, kin, target, solver
        model = kin.model.copy()
        model.velocityLimit[kin.idx_v] = kin.v_max
        self.model = model
        q_pin = kin._to_pin(q0)
        self.configuration = pink.Configuration(model, model.createData(), q_pin)
        self.hand1 = FrameTask(kin.left_tool_frame, HAND_POSITION_COST, HAND_ORIENTATION_COST)
        self.hand2 = FrameTask(kin.right_tool_frame, HAND_POSITION_COST, HAND_ORIENTATION_COST)
        relative = RelativeFrameTask(
            kin.right_tool_frame, kin.left_tool_frame, RELATIVE_POSITION_COST, RELATIVE_ORIENTATION_COST
        )
        relative.set_target(pin.SE3(target.T_e1e2[:3, :3].copy(), target.T_e1e2[:3, 3].copy()))
        posture = PostureTask(POSTURE_COST)
        posture.set_target(q_pin)
        self.tasks = [self.hand1, self.hand2, relative, posture]
        self.limits = [ConfigurationLimit(model), VelocityLimit(model)]

    def tick(self, i: int) -> float:
        pin = self.pin
        _, T1, T2 = self.target.hands(i)
        self.hand1.set_target(pin.SE3(T1[:3, :3].copy(), T1[:3, 3].copy()))
        self.hand2.set_target(pin.SE3(T2[:3, :3].copy(), T2[:3, 3].copy()))
        dt = self.target.dt
        t0 = time.perf_counter()
        v = self.pink.solve_ik(
            self.configuration, self.tasks, dt, solver=self.solver, damping=DAMPING, limits=self.limits
        )
        self.configuration.integrate_inplace(v, dt)
        return time.perf_counter() - t0

    def q(self) -> np.ndarray:
        return self.configuration.q[self.kin.idx_q].copy()


class _Mink(_Runner):
    def __init__(self, kin: RobotKinematics, q0: np.ndarray, target: _Target, solver: str):
        import mink
        import mujoco

        super().__init__()
        self.mink, self.kin, self.target, self.solver = mink, kin, target, solver
        model = mujoco.MjModel.from_xml_path(str(kin.path))
        qadr = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in kin.joint_names]
        self.qadr = np.array(qadr)
        qpos = model.qpos0.copy()
        qpos[self.qadr] = q0
        self.configuration = mink.Configuration(model, qpos)
        kw = {"position_cost": HAND_POSITION_COST, "orientation_cost": HAND_ORIENTATION_COST}
        self.hand1 = mink.FrameTask(kin.left_tool_frame, "site", **kw)
        self.hand2 = mink.FrameTask(kin.right_tool_frame, "site", **kw)
        relative = mink.RelativeFrameTask(
            kin.right_tool_frame,
            "site",
            kin.left_tool_frame,
            "site",
            position_cost=RELATIVE_POSITION_COST,
            orientation_cost=RELATIVE_ORIENTATION_COST,
        )
        relative.set_target(mink.SE3.from_matrix(target.T_e1e2))
        posture = mink.PostureTask(model, cost=POSTURE_COST)
        posture.set_target(qpos)
        self.tasks = [self.hand1, self.hand2, relative, posture]
        velocities = dict(zip(kin.joint_names, kin.v_max.tolist(), strict=True))
        self.limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, velocities)]

    def tick(self, i: int) -> float:
        SE3 = self.mink.SE3
        _, T1, T2 = self.target.hands(i)
        self.hand1.set_target(SE3.from_matrix(T1))
        self.hand2.set_target(SE3.from_matrix(T2))
        dt = self.target.dt
        t0 = time.perf_counter()
        v = self.mink.solve_ik(
            self.configuration, self.tasks, dt, solver=self.solver, damping=DAMPING, limits=self.limits
        )
        self.configuration.integrate_inplace(v, dt)
        return time.perf_counter() - t0

    def q(self) -> np.ndarray:
        return self.configuration.q[self.qadr].copy()


class _Placo(_Runner):
    """placo in its own process (:mod:`evaluation.placo_peer`, started with ``python``), one request per block."""

    def __init__(self, kin: RobotKinematics, q0: np.ndarray, target: _Target, python: str):
        super().__init__()
        self.target, self.python = target, python
        self._stderr = tempfile.TemporaryFile(mode="w+")  # placo's prints; shown when it fails
        try:
            self.proc = subprocess.Popen(
                [python, str(PLACO_WORKER)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=self._stderr,
                text=True,
            )
        except OSError as exc:
            raise PeerError(f"placo's interpreter {python!r} could not be started: {exc}") from exc
        spec = {
            "mjcf": str(kin.path),
            "joints": list(kin.joint_names),
            "q0": q0.tolist(),
            "q_lower": kin.q_lower.tolist(),
            "q_upper": kin.q_upper.tolist(),
            "v_max": kin.v_max.tolist(),
            "dt": target.dt,
            "left": kin.left_tool_frame,
            "right": kin.right_tool_frame,
            "T_e1e2": target.T_e1e2.tolist(),
            "costs": {
                "hand_position": HAND_POSITION_COST,
                "hand_orientation": HAND_ORIENTATION_COST,
                "relative_position": RELATIVE_POSITION_COST,
                "relative_orientation": RELATIVE_ORIENTATION_COST,
                "posture": POSTURE_COST,
                "regularization": DAMPING,
            },
        }
        try:
            self._request(spec)
        except PeerError:
            self._stderr.close()
            raise

    def _request(self, message: dict) -> dict:
        try:
            self.proc.stdin.write(json.dumps(message) + "\n")
            self.proc.stdin.flush()
            line = self.proc.stdout.readline()
        except (BrokenPipeError, OSError):
            line = ""
        if not line:
            code = self.proc.wait(timeout=30)
            self._stderr.seek(0)
            said = self._stderr.read().strip().splitlines()
            raise PeerError(
                f"placo's process ({self.python} {PLACO_WORKER.name}) ended with exit code {code}"
                + (f": {said[-1]}" if said else "")
            )
        return json.loads(line)

    def block(self, start: int, stop: int) -> list[float]:
        targets = []
        for i in range(start, stop):
            _, T1, T2 = self.target.hands(i)
            targets.append([T1.tolist(), T2.tolist()])
        answer = self._request({"targets": targets})
        if len(answer.get("times", ())) != stop - start or len(answer.get("q", ())) != stop - start:
            raise PeerError(f"placo's process answered {stop - start} ticks with {sorted(answer)}")
        self.qs += [np.array(q) for q in answer["q"]]
        return answer["times"]

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write("\n")
                self.proc.stdin.close()
                self.proc.wait(timeout=30)
            except (BrokenPipeError, OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        self._stderr.close()


def tracking_errors(kin: RobotKinematics, target: _Target, qs: list[np.ndarray], first: int) -> dict[str, float]:
    """``v``'s distance [m] and angle [rad] from the target of each tick ``i ≥ first`` at the configuration
    ``qs[i]`` reached after it (our kinematics of the MJCF, for every solver alike): mean and max, and the final
    distance (``v_error_m``)."""
    p, p_ref, R, R_ref = [], [], [], []
    for i in range(first, len(qs)):
        s = kin.compute(qs[i])
        T = s.T_wt @ virtual_end_effector(s.T_te1, s.T_te2)
        T_ref = target.hands(i)[0]
        p.append(T[:3, 3])
        p_ref.append(T_ref[:3, 3])
        R.append(T[:3, :3])
        R_ref.append(T_ref[:3, :3])
    distance = translation_error(np.array(p_ref), np.array(p))
    angle = 2.0 * np.arcsin(np.minimum(1.0, quaternion_vector_error(np.array(R_ref), np.array(R))))
    return {
        "position_error_mean_m": float(distance.mean()),
        "position_error_max_m": float(distance.max()),
        "angle_error_mean_rad": float(angle.mean()),
        "angle_error_max_rad": float(angle.max()),
        "v_error_m": float(distance[-1]),
    }


def run_peers(
    ticks: int, warmup: int, block: int, dt: float, placo: str | None = None, solvers=None
) -> dict[str, dict]:
    """Run the solvers interleaved (``solvers``, default every one of :data:`SOLVERS` that can run here: placo with
    the interpreter ``placo``, when given); per solver the median, p90 and p99 [µs] of the timed part of a tick and
    its :func:`tracking_errors`."""
    solvers = default_solvers(placo) if solvers is None else list(solvers)
    unknown = [s for s in solvers if s not in SOLVERS]
    if unknown:
        raise ValueError(f"unknown solvers {unknown}: the bench knows {SOLVERS}")
    if "placo" in solvers and placo is None:
        raise ValueError("the solver 'placo' needs an interpreter that has placo (placo_python())")
    with warnings.catch_warnings():
        if importlib.util.find_spec("qpsolvers") is not None:
            from qpsolvers.warnings import SparseConversionWarning

            # qpsolvers warns that it converts the peers' dense matrices for OSQP (part of their per-tick cost)
            warnings.filterwarnings("ignore", category=SparseConversionWarning)
        warnings.filterwarnings("ignore", category=PendingDeprecationWarning, module="osqp")  # qpsolvers → osqp 1.x
        return _run_peers(ticks, warmup, block, dt, placo, solvers)


def default_solvers(placo: str | None) -> list[str]:
    """The solvers a run compares: every one of :data:`SOLVERS`, placo only with its interpreter ``placo``."""
    return [s for s in SOLVERS if s != "placo" or placo is not None]


def _run_peers(ticks: int, warmup: int, block: int, dt: float, placo: str | None, solvers) -> dict[str, dict]:
    kin = RobotKinematics.from_mjcf()
    q0 = kin.home.copy()
    target = _Target(kin, q0, dt)
    make = {
        "ours": lambda: _Ours(kin, q0, target, ControllerConfig()),
        "ours+ff": lambda: _Ours(kin, q0, target, ControllerConfig(feedforward=True)),
        "placo": lambda: _Placo(kin, q0, target, placo),
        "pink+daqp": lambda: _Pink(kin, q0, target, "daqp"),
        "pink+OSQP": lambda: _Pink(kin, q0, target, "osqp"),
        "mink+daqp": lambda: _Mink(kin, q0, target, "daqp"),
        "mink+OSQP": lambda: _Mink(kin, q0, target, "osqp"),
    }
    runners: dict[str, _Runner] = {}
    try:
        for name in solvers:
            runners[name] = make[name]()
        names = list(runners)
        times: dict[str, list[float]] = {n: [] for n in names}
        total = warmup + ticks
        for b, start in enumerate(range(0, total, block)):
            k = b % len(names)
            stop = min(start + block, total)
            for name in names[k:] + names[:k]:
                elapsed = runners[name].block(start, stop)
                times[name] += elapsed[max(0, warmup - start) :]
    finally:
        for runner in runners.values():
            runner.close()
    out = {}
    for name in names:
        us = np.array(times[name]) * 1e6
        out[name] = {
            "median_us": float(np.median(us)),
            "p90_us": float(np.percentile(us, 90)),
            "p99_us": float(np.percentile(us, 99)),
            **tracking_errors(kin, target, runners[name].qs, warmup),
        }
    return out


def parse_ratios(text: str) -> dict[str, float]:
    """The ``ratio NAME/ours = X`` lines of :func:`print_peers`'s output, ``{NAME: X}``."""
    ratios = {}
    for line in text.splitlines():
        if line.startswith("ratio ") and "/ours = " in line:
            name, rest = line[len("ratio ") :].split("/ours = ", 1)
            ratios[name] = float(rest.split()[0])
    return ratios


def print_peers(results: dict[str, dict], ticks: int, block: int, placo_note: str = "") -> None:
    ours = results["ours"]["median_us"]
    ref = results.get(PLACO_REFERENCE, results["ours"])["median_us"]
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(
        f"controller.bench --peers: {ticks} timed ticks per solver in blocks of {block}, rotating order; same PR2"
        " MJCF, same moving Lissajous target (timings are ratios within this run; the machine's load moves them);"
        f" load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the end"
    )
    if placo_note:
        print(f"placo: {placo_note}")
    print(
        "  tracking error: v (the hands' midpoint) from the target of each timed tick, mean / max, by our kinematics"
        " of the configuration each solver reached; ratios: median over ours (feed-forward off) / over ours+ff"
    )
    for name, r in results.items():
        print(
            f"  {name:9s} median {r['median_us']:7.1f} µs   p90 {r['p90_us']:7.1f} µs   p99 {r['p99_us']:7.1f} µs"
            f"   ratio {r['median_us'] / ours:5.2f} / {r['median_us'] / ref:5.2f}"
            f"   tracking {r['position_error_mean_m'] * 1e3:7.3f} / {r['position_error_max_m'] * 1e3:7.3f} mm"
            f"   {r['angle_error_mean_rad']:.1e} / {r['angle_error_max_rad']:.1e} rad"
        )
    if "ours+ff" in results:
        print(f"ratio ours+ff/ours = {results['ours+ff']['median_us'] / ours:.2f}")
    if "placo" in results:
        p, o = results["placo"], results[PLACO_REFERENCE]
        print(
            f"ratio placo/ours = {p['median_us'] / ref:.2f} (over {PLACO_REFERENCE}: tracking"
            f" {o['position_error_mean_m'] * 1e3:.3f} mm against placo's {p['position_error_mean_m'] * 1e3:.3f} mm)"
        )
    for name in SOLVERS:
        if name in results and name not in ("ours", "ours+ff", "placo", "mink+daqp"):
            print(f"ratio {name}/ours = {results[name]['median_us'] / ours:.2f}")
    if "mink+daqp" in results:
        print(f"ratio mink+daqp/ours = {results['mink+daqp']['median_us'] / ours:.2f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000, help="timed ticks per solver (default 2000)")
    parser.add_argument("--warmup", type=int, default=200, help="untimed ticks first (default 200)")
    parser.add_argument("--block", type=int, default=10, help="ticks per block of one solver (default 10)")
    parser.add_argument("--dt", type=float, default=0.005, help="control period [s] (default 0.005)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument(
        "--placo-python",
        help=f"an interpreter that has placo {PLACO_VERSION}, to run it in its own process"
        f" (default ${PLACO_PYTHON_ENV}, else this interpreter if it has placo, else placo is not run)",
    )
    args = parser.parse_args(argv)
    if args.ticks < 1 or args.warmup < 0 or args.block < 1:
        parser.error(f"--ticks and --block must be ≥ 1 and --warmup ≥ 0, got {args.ticks}, {args.block}, {args.warmup}")
    if not args.dt > 0:
        parser.error(f"--dt must be positive, got {args.dt}")
    missing = missing_packages()
    if missing:
        print(
            f"controller.bench --peers needs {', '.join(missing)}: pip install 'vkc-gym[peers]'"
            " (or pip install pin-pink mink daqp qpsolvers)",
            file=sys.stderr,
        )
        return 2
    placo, source = placo_python(args.placo_python)
    if placo is not None and not Path(placo).is_file() and not _on_path(placo):
        print(f"controller.bench --peers: placo's interpreter {placo!r} ({source}) does not exist", file=sys.stderr)
        return 2
    note = f"{placo} ({source}), its own process" if placo is not None else f"not run ({source})"
    try:
        results = run_peers(args.ticks, args.warmup, args.block, args.dt, placo)
    except PeerError as exc:
        print(f"controller.bench --peers: {exc}", file=sys.stderr)
        return 1
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
    print_peers(results, args.ticks, args.block, note)
    return 0


def _on_path(command: str) -> bool:
    import shutil

    return shutil.which(command) is not None


if __name__ == "__main__":
    sys.exit(main())
