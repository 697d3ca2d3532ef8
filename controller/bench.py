"""Benchmark: microseconds per controller ``step`` on the PR2 (kinematics + QP 1 + QP 2 + manipulability gradient).

    python -m controller.bench [--ticks N] [--warmup N] [--json out.json]
    python -m controller.bench --peers [--ticks N] [--block N] [--json out.json]

With ``--peers`` it compares ours with pink and mink (DAQP and OSQP) on the same model and target instead
(:mod:`controller.bench_peers`; needs the ``peers`` extra).

Runs each controller in closed loop on the kinematic model (``q += q̇ dt``, dt = 5 ms) tracking the Sec. 6.3
Lissajous reference with the default :class:`ControllerConfig` (the paper's setting, feed-forward off; the VKC
controller once more with feed-forward on), and prints the median and 99th percentile of the wall time of the
whole ``step`` call, the mean OSQP iterations of each QP, and the same statistics of the calling thread's CPU time
(``time.thread_time``), which excludes time the thread spent preempted on a busy machine. Target: VKC median
≤ 250 µs on the project's 2-core machine. The figures depend on the machine's state: on this VM a busy process
on the other core slows a tick by up to 1.5-2× (measured), so run it on an otherwise idle machine; the load average
and the time of one small numpy call (a 6×7 by 7×6 matrix product, ≈1 µs on an idle modern core) are printed with
them, since numpy's per-call overhead, not arithmetic, dominates a tick.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from controller.config import ControllerConfig
from controller.kinematics import RobotKinematics
from controller.master_slave import MasterSlaveController
from controller.rotations import exp_map
from controller.tasks import PoseTask
from controller.vkc import virtual_end_effector
from controller.vkc_controller import VKCController

DT = 0.005


def lissajous(T_wv0: np.ndarray, R_tv0: np.ndarray, t: float) -> PoseTask:
    """Sec. 6.3: x = a cos(w_x t − δ_x), y = b cos(w_y t − δ_y), z constant, v rolling by 0.2 sin(0.1 t)."""
    a, b, wx, wy, dx, dy = 1.0, 0.2, 0.018, 0.012, 0.7853, 0.0
    c = T_wv0[:3, 3] - np.array([a * np.cos(-dx), b * np.cos(-dy), 0.0])
    p = c + np.array([a * np.cos(wx * t - dx), b * np.cos(wy * t - dy), 0.0])
    v = np.array([-a * wx * np.sin(wx * t - dx), -b * wy * np.sin(wy * t - dy), 0.0])
    R = R_tv0 @ exp_map([0.2 * np.sin(0.1 * t), 0.0, 0.0])
    return PoseTask(p, R, v_wv=v, omega_tv=R_tv0[:, 0] * 0.02 * np.cos(0.1 * t))


def _cpu_times() -> list[int] | None:
    """Aggregate CPU times from /proc/stat (Linux): user nice system idle iowait irq softirq steal ... [jiffies]."""
    try:
        with open("/proc/stat") as f:
            return [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None


def run(controller, kin: RobotKinematics, ticks: int, warmup: int) -> dict:
    q = kin.home.copy()
    controller.reset(q)
    s = kin.compute(q)
    T_tv0 = virtual_end_effector(s.T_te1, s.T_te2)
    T_wv0 = s.T_wt @ T_tv0
    times, cpus, it1, it2, fails = [], [], [], [], 0
    for i in range(warmup + ticks):
        task = lissajous(T_wv0, T_tv0[:3, :3], i * DT)
        c0 = time.thread_time()
        t0 = time.perf_counter()
        cmd = controller.step(q, task, DT)
        elapsed = time.perf_counter() - t0
        cpu = time.thread_time() - c0
        q = q + cmd.qdot * DT
        if i >= warmup:
            times.append(elapsed)
            cpus.append(cpu)
            it1.append(cmd.qp1_iterations)
            it2.append(cmd.qp2_iterations)
            fails += not cmd.ok
    us = np.array(times) * 1e6
    cpu_us = np.array(cpus) * 1e6
    return {
        "cpu_median_us": float(np.median(cpu_us)),
        "cpu_p99_us": float(np.percentile(cpu_us, 99)),
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "mean_us": float(us.mean()),
        "qp1_iterations": float(np.mean(it1)),
        "qp2_iterations": float(np.mean(it2)),
        "failures": fails,
    }


def matmul_time_us(n: int = 20000) -> float:
    """Time of one 6×7 by 7×6 numpy matrix product [µs]: a gauge of the machine's speed right now."""
    J = np.ones((6, 7))
    c0 = time.perf_counter()
    for _ in range(n):
        J @ J.T
    return (time.perf_counter() - c0) / n * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, help="timed ticks per controller (default 4000; 2000 with --peers)")
    parser.add_argument("--warmup", type=int, default=200, help="untimed ticks first (default 200)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument("--peers", action="store_true", help="compare with pink and mink (the peers extra)")
    parser.add_argument("--block", type=int, default=10, help="--peers: ticks per block of one solver (default 10)")
    args = parser.parse_args(argv)
    if args.ticks is None:
        args.ticks = 2000 if args.peers else 4000
    if args.ticks < 1 or args.warmup < 0 or args.block < 1:
        parser.error(f"--ticks and --block must be ≥ 1 and --warmup ≥ 0, got {args.ticks}, {args.block}, {args.warmup}")
    if args.peers:
        return _peers(args)
    kin = RobotKinematics.from_mjcf()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"controller.bench: {args.ticks} ticks per controller, dt = {DT * 1e3:g} ms, Sec. 6.3 Lissajous reference")
    matmul_us = matmul_time_us()
    print(f"machine: {os.cpu_count()} CPUs, load average {load:.2f} at start, one 6×7 numpy matmul {matmul_us:.2f} µs")
    t0 = time.perf_counter()
    cpu0 = _cpu_times()
    results = {}
    for name, ctrl in (
        ("VKC (two QPs)", VKCController(kin, ControllerConfig())),
        ("VKC, feed-forward on", VKCController(kin, ControllerConfig(feedforward=True))),
        ("master-slave (one QP)", MasterSlaveController(kin, ControllerConfig())),
    ):
        r = run(ctrl, kin, args.ticks, args.warmup)
        results[name] = r
        print(
            f"  {name:22s} median {r['median_us']:7.1f} µs   p99 {r['p99_us']:7.1f} µs   mean {r['mean_us']:7.1f} µs"
            f"   OSQP iterations {r['qp1_iterations']:.1f} / {r['qp2_iterations']:.1f}   failures {r['failures']}"
        )
        print(f"  {'':22s} thread CPU time: median {r['cpu_median_us']:7.1f} µs   p99 {r['cpu_p99_us']:7.1f} µs")
    cpu1 = _cpu_times()
    if cpu0 is not None and cpu1 is not None and len(cpu0) > 7:
        d = [b - a for a, b in zip(cpu0, cpu1, strict=True)]
        total = sum(d[:8]) or 1
        print(
            f"CPU time during the run (all CPUs): busy {100 * (total - d[3]) / total:.0f} %, of which stolen by the"
            f" hypervisor {100 * d[7] / total:.0f} % and other niced processes {100 * d[1] / total:.0f} %"
        )
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    matmul_end_us = matmul_time_us()
    print(
        f"target: VKC median ≤ 250 µs; load average {load:.2f} and one matmul {matmul_end_us:.2f} µs at end;"
        f" total {time.perf_counter() - t0:.1f} s"
    )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        figures = {"matmul_us": matmul_us, "matmul_end_us": matmul_end_us, "load_average": load, **results}
        args.json.write_text(json.dumps(figures, indent=2))
    return 0


def _peers(args) -> int:
    from controller import bench_peers  # imports mujoco, pink and mink lazily: never on the controller's import path

    missing = bench_peers.missing_packages()
    if missing:
        print(
            f"controller.bench --peers needs {', '.join(missing)}: pip install 'vkc-gym[peers]'"
            " (or pip install pin-pink mink daqp qpsolvers)",
            file=sys.stderr,
        )
        return 2
    results = bench_peers.run_peers(args.ticks, args.warmup, args.block, DT)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
    bench_peers.print_peers(results, args.ticks, args.block)
    return 0


if __name__ == "__main__":
    sys.exit(main())
