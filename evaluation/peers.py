"""Peers in the benchmark: our VKC controller against generic differential-IK libraries on the same problem.

    python -m controller.bench --peers [--ticks N]     (runs: python -m evaluation.peers [--ticks N])

Five solvers, each in its own closed loop on the kinematic model (``q ← q + q̇ dt``, dt = 5 ms) of the same PR2 MJCF,
tracking the same moving target (the Sec. 6.3 Lissajous of :func:`controller.bench.lissajous`):

* ``ours``: :class:`~controller.vkc_controller.VKCController` with the default configuration;
* ``pink+daqp``, ``pink+OSQP``: pink (Pinocchio) ``solve_ik`` through qpsolvers with DAQP or OSQP;
* ``mink+daqp``, ``mink+OSQP``: mink (MuJoCo) ``solve_ik`` likewise.

The peers' tasks are what our controller's two QPs enforce, in the form such libraries offer: a frame task per hand
whose target is the moving midpoint target composed with that hand's fixed offset from the midpoint (measured at
the start), a relative-frame task holding the right hand in the left hand's frame, a posture task towards the start
configuration, configuration limits and velocity limits. Timed per tick: for ours the ``step`` call plus the
configuration update, for a peer ``solve_ik`` plus ``integrate_inplace`` (setting the targets is outside the timing,
as building our task is). Ticks run in blocks of ``--block`` ticks, the order of the five solvers rotating from block
to block, so that a change of the machine's state affects all of them alike; the figures are ratios within one run.
The last line is ``ratio mink+daqp/ours = X``.

mink needs MuJoCo, which :mod:`controller` never imports (it drives a real robot), so the harness lives here, in
:mod:`evaluation`, and ``python -m controller.bench --peers`` runs it in a process of its own
(``python -m evaluation.peers``): nothing in :mod:`controller` imports it.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from controller.config import ControllerConfig
from controller.kinematics import RobotKinematics
from controller.vkc import virtual_end_effector
from controller.vkc_controller import VKCController

#: The packages of the ``peers`` extra (``pip install .[peers]``), by import name.
PEER_PACKAGES = ("pink", "mink", "daqp", "qpsolvers")
SOLVERS = ("ours", "pink+daqp", "pink+OSQP", "mink+daqp", "mink+OSQP")
#: Task costs of the peers (dimensionless weights of their least-squares objective).
HAND_POSITION_COST, HAND_ORIENTATION_COST = 1.0, 1.0
RELATIVE_POSITION_COST, RELATIVE_ORIENTATION_COST = 10.0, 10.0
POSTURE_COST = 1e-3
#: Tikhonov damping of the peers' QPs (their default is 1e-12).
DAMPING = 1e-6


def missing_packages() -> list[str]:
    """The packages of the ``peers`` extra that are not installed."""
    return [p for p in PEER_PACKAGES if importlib.util.find_spec(p) is None]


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


class _Ours:
    def __init__(self, kin: RobotKinematics, q0: np.ndarray, target: _Target):
        self.kin, self.target = kin, target
        self.ctrl = VKCController(kin, ControllerConfig())
        self.ctrl.reset(q0)
        self.q = q0.copy()

    def tick(self, i: int) -> float:
        task = self.target.task(i)
        t0 = time.perf_counter()
        cmd = self.ctrl.step(self.q, task, self.target.dt)
        self.q = self.q + cmd.qdot * self.target.dt
        return time.perf_counter() - t0

    def v_position(self) -> np.ndarray:
        s = self.kin.compute(self.q)
        return (s.T_wt @ virtual_end_effector(s.T_te1, s.T_te2))[:3, 3]


class _Pink:
    def __init__(self, kin: RobotKinematics, q0: np.ndarray, target: _Target, solver: str):
        import pink
        import pinocchio as pin
        from pink.limits import ConfigurationLimit, VelocityLimit
        from pink.tasks import FrameTask, PostureTask, RelativeFrameTask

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

    def v_position(self) -> np.ndarray:
        s = self.kin.compute(self.configuration.q[self.kin.idx_q])
        return (s.T_wt @ virtual_end_effector(s.T_te1, s.T_te2))[:3, 3]


class _Mink:
    def __init__(self, kin: RobotKinematics, q0: np.ndarray, target: _Target, solver: str):
        import mink
        import mujoco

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

    def v_position(self) -> np.ndarray:
        s = self.kin.compute(self.configuration.q[self.qadr])
        return (s.T_wt @ virtual_end_effector(s.T_te1, s.T_te2))[:3, 3]


def run_peers(ticks: int, warmup: int, block: int, dt: float) -> dict[str, dict]:
    """Run the five solvers interleaved; per solver the median and p90 [µs] of the timed part of a tick and v's
    final distance from its target [m]."""
    from qpsolvers.warnings import SparseConversionWarning

    with warnings.catch_warnings():
        # qpsolvers warns that it converts the peers' dense matrices for OSQP (part of their per-tick cost)
        warnings.filterwarnings("ignore", category=SparseConversionWarning)
        warnings.filterwarnings("ignore", category=PendingDeprecationWarning, module="osqp")  # qpsolvers → osqp 1.x
        return _run_peers(ticks, warmup, block, dt)


def _run_peers(ticks: int, warmup: int, block: int, dt: float) -> dict[str, dict]:
    kin = RobotKinematics.from_mjcf()
    q0 = kin.home.copy()
    target = _Target(kin, q0, dt)
    runners = {
        "ours": _Ours(kin, q0, target),
        "pink+daqp": _Pink(kin, q0, target, "daqp"),
        "pink+OSQP": _Pink(kin, q0, target, "osqp"),
        "mink+daqp": _Mink(kin, q0, target, "daqp"),
        "mink+OSQP": _Mink(kin, q0, target, "osqp"),
    }
    names = list(runners)
    times: dict[str, list[float]] = {n: [] for n in names}
    total = warmup + ticks
    for b, start in enumerate(range(0, total, block)):
        k = b % len(names)
        for name in names[k:] + names[:k]:
            runner = runners[name]
            for i in range(start, min(start + block, total)):
                elapsed = runner.tick(i)
                if i >= warmup:
                    times[name].append(elapsed)
    goal = target.hands(total - 1)[0][:3, 3]
    out = {}
    for name in names:
        us = np.array(times[name]) * 1e6
        out[name] = {
            "median_us": float(np.median(us)),
            "p90_us": float(np.percentile(us, 90)),
            "v_error_m": float(np.linalg.norm(runners[name].v_position() - goal)),
        }
    return out


def print_peers(results: dict[str, dict], ticks: int, block: int) -> None:
    ours = results["ours"]["median_us"]
    print(
        f"controller.bench --peers: {ticks} timed ticks per solver in blocks of {block}, rotating order; same PR2"
        " MJCF, same moving Lissajous target (timings are ratios within this run; the machine's load moves them)"
    )
    for name, r in results.items():
        ratio = r["median_us"] / ours
        print(
            f"  {name:10s} median {r['median_us']:8.1f} µs   p90 {r['p90_us']:8.1f} µs   ratio {ratio:6.2f}"
            f"   v from its target at the end {r['v_error_m'] * 1e3:6.2f} mm"
        )
    for name in SOLVERS[1:]:
        if name != "mink+daqp":
            print(f"ratio {name}/ours = {results[name]['median_us'] / ours:.2f}")
    print(f"ratio mink+daqp/ours = {results['mink+daqp']['median_us'] / ours:.2f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000, help="timed ticks per solver (default 2000)")
    parser.add_argument("--warmup", type=int, default=200, help="untimed ticks first (default 200)")
    parser.add_argument("--block", type=int, default=10, help="ticks per block of one solver (default 10)")
    parser.add_argument("--dt", type=float, default=0.005, help="control period [s] (default 0.005)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    if args.ticks < 1 or args.warmup < 0 or args.block < 1:
        parser.error(f"--ticks and --block must be ≥ 1 and --warmup ≥ 0, got {args.ticks}, {args.block}, {args.warmup}")
    missing = missing_packages()
    if missing:
        print(
            f"controller.bench --peers needs {', '.join(missing)}: pip install 'vkc-gym[peers]'"
            " (or pip install pin-pink mink daqp qpsolvers)",
            file=sys.stderr,
        )
        return 2
    results = run_peers(args.ticks, args.warmup, args.block, args.dt)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
    print_peers(results, args.ticks, args.block)
    return 0


if __name__ == "__main__":
    sys.exit(main())
