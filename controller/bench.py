"""Benchmark: microseconds per controller ``step`` on the PR2 and TIAGo++ (kinematics + QP 1 + QP 2 + gradient).

    python -m controller.bench [--robot pr2|tiago_dual] [--ticks N] [--warmup N] [--json out.json]
    python -m controller.bench --peers [--ticks N] [--block N] [--json out.json] [--placo-python PATH]
    python -m controller.bench --profile [--robot pr2|tiago_dual] [--ticks N]
    python -m controller.bench --threads [--robot pr2|tiago_dual] [--ticks N]

With ``--peers`` it compares ours (feed-forward off and on) with placo, pink and mink (DAQP and OSQP) on the same
model and target instead (``evaluation.peers``, run in its own process: it needs MuJoCo for mink, which
:mod:`controller` never imports; the ``peers`` extra; placo, whose ``pin`` is not the project's, runs from its own
virtual environment, named by ``--placo-python``).

With ``--profile`` it runs the compiled VKC and master-slave ticks in the same closed loop with the core's per-part
timers on (``VKCCore.set_profile``; off, as in every other run, each timer is one untaken branch) and prints, per
part of the C++ call, the mean µs per tick and its share: the Pinocchio pass, the rest of the kinematics, the
measures (SVDs and trace contractions), the QP rows, each QP's update, factorisation (OSQP's matrix update and KKT
refactorisation) and solve, the output; and, beside them, what the whole ``step`` costs outside the C++ call (the
Python wrapper: input checks, output arrays, the command), once per QP solver the built core has
(``ControllerConfig.qp_solver``: OSQP, and eiquadprog on the condensed form, whose "factorisation" part is the
condensation and "solve" eiquadprog's run). With ``--threads`` it steps two compiled VKC controllers
from two threads at once (the core releases the GIL for its C++ work) and from one thread in turn, in alternating
rounds, and prints both throughputs and their ratio (ticks per second, both controllers together).

By default it runs both robots, the PR2 (``vkc_gym/assets/pr2.xml``, holonomic base) and TIAGo++
(``vkc_gym/assets/tiago_dual.xml``, differential-drive base), every controller of both in the same interleaved loop,
and prints the TIAGo++/PR2 ratio of each controller's medians (issue 16's target: the VKC tick's ≤ 1.2); ``--robot``
runs one of them. The output ends, as it did before TIAGo++, with the PR2's (the first robot's) summary lines
unprefixed, the VKC tick's ``VKC (compiled) p99 … median … µs`` last.

Runs each controller in closed loop on the kinematic model (``q += q̇ dt``, dt = 5 ms) tracking the Sec. 6.3
Lissajous reference with the default :class:`ControllerConfig` (the paper's setting, feed-forward off; the VKC
controller once more with feed-forward on), and prints the median and 99th percentile of the wall time of the
whole ``step`` call, the mean OSQP iterations of each QP, and the same statistics of the calling thread's CPU time
(``time.thread_time``), which excludes time the thread spent preempted on a busy machine. Every controller runs on
both backends (:mod:`controller.native`: the compiled tick, the default, and the readable Python path), stepped in
one loop in blocks of 50 ticks with rotating order, so that their ratio is fair on a busy machine; when the core has
eiquadprog, the VKC and master-slave controllers also run compiled with ``qp_solver="eiquadprog"`` in the same loop
(``VKC, eiquadprog``), and a line per robot prints its median against OSQP's and their ratio. The last lines are
each robot's default-backend ``VKC (...) ... median X µs`` and, with both robots, ``ratio tiago_dual/pr2 = R``
(the VKC tick's median on the default backend). The JSON holds every robot's figures under ``robots`` and the
ratios under ``tiago_dual/pr2``; its top-level controller entries are the first robot's (the PR2, or the robot of
``--robot``), as before both robots were run. Targets (the PR2): VKC median ≤ 30 µs in the machine's fast state
(≤ 45 µs slow), p99 ≤ 80 µs. The figures depend on the machine's state: on
this VM a busy process on the other core slows a tick by up to 1.5-2× (measured), so run it on an otherwise idle
machine; the load average and the time of one small numpy call (a 6×7 by 7×6 matrix product, ≈1 µs on an idle
modern core) are printed with them, since numpy's per-call overhead, not arithmetic, dominates a Python tick.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from controller import native
from controller.config import ControllerConfig
from controller.kinematics import RobotKinematics, default_model_path
from controller.master_slave import MasterSlaveController
from controller.rotations import exp_map
from controller.tasks import PoseTask
from controller.vkc import virtual_end_effector
from controller.vkc_controller import VKCController

DT = 0.005
#: ``--robot``: each robot's MJCF, beside the PR2's default (controller.kinematics.default_model_path)
ROBOT_MODELS = {"pr2": "pr2.xml", "tiago_dual": "tiago_dual.xml"}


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


BLOCK = 50  # ticks a controller runs in a row before the next one's turn (run())


def run(controllers, kin: RobotKinematics | None = None, ticks: int = 4000, warmup: int = 200, block: int = BLOCK):
    """Run each controller in its own closed loop on the same reference, interleaved in blocks of ``block`` ticks in
    an order that rotates from block to block, so that a slow spell of the machine hits all of them alike (their
    figures are comparable as ratios) while each block runs on the caches its own controller warmed (alternating
    every tick penalises the faster one: measured 50 against 35 µs for the compiled tick). Each controller starts at
    its own robot's home posture (``controller.kin``; ``kin`` none or that model) and tracks the reference anchored
    there. Returns one figures dict per controller."""
    n = len(controllers)
    starts = []
    for c in controllers:
        robot = c.kin if kin is None else kin
        s = robot.compute(robot.home)
        T_tv0 = virtual_end_effector(s.T_te1, s.T_te2)
        starts.append((s.T_wt @ T_tv0, T_tv0[:3, :3].copy()))
    qs = [(c.kin if kin is None else kin).home.copy() for c in controllers]
    for c, q in zip(controllers, qs):
        c.reset(q)
    rec = [{"t": [], "cpu": [], "it1": [], "it2": [], "fails": 0} for _ in range(n)]
    total = warmup + ticks
    for b, start in enumerate(range(0, total, block)):
        for j in ((b + k) % n for k in range(n)):
            ctrl, r = controllers[j], rec[j]
            T_wv0, R_tv0 = starts[j]
            for i in range(start, min(start + block, total)):
                task = lissajous(T_wv0, R_tv0, i * DT)
                c0 = time.thread_time()
                t0 = time.perf_counter()
                cmd = ctrl.step(qs[j], task, DT)
                elapsed = time.perf_counter() - t0
                cpu = time.thread_time() - c0
                qs[j] = qs[j] + cmd.qdot * DT
                if i >= warmup:
                    r["t"].append(elapsed)
                    r["cpu"].append(cpu)
                    r["it1"].append(cmd.qp1_iterations)
                    r["it2"].append(cmd.qp2_iterations)
                    r["fails"] += not cmd.ok
    out = []
    for r in rec:
        us = np.array(r["t"]) * 1e6
        cpu_us = np.array(r["cpu"]) * 1e6
        out.append(
            {
                "cpu_median_us": float(np.median(cpu_us)),
                "cpu_p99_us": float(np.percentile(cpu_us, 99)),
                "median_us": float(np.median(us)),
                "p99_us": float(np.percentile(us, 99)),
                "mean_us": float(us.mean()),
                "qp1_iterations": float(np.mean(r["it1"])),
                "qp2_iterations": float(np.mean(r["it2"])),
                "failures": r["fails"],
            }
        )
    return out


def matmul_time_us(n: int = 20000) -> float:
    """Time of one 6×7 by 7×6 numpy matrix product [µs]: a gauge of the machine's speed right now."""
    J = np.ones((6, 7))
    c0 = time.perf_counter()
    for _ in range(n):
        J @ J.T
    return (time.perf_counter() - c0) / n * 1e6


def _print(name: str, r: dict) -> None:
    print(
        f"  {name:42s} median {r['median_us']:7.1f} µs   p99 {r['p99_us']:7.1f} µs   mean {r['mean_us']:7.1f} µs"
        f"   {'eiquadprog' if 'eiquadprog' in name else 'OSQP'} iterations {r['qp1_iterations']:.1f} /"
        f" {r['qp2_iterations']:.1f}   failures {r['failures']}"
    )
    print(f"  {'':42s} thread CPU time: median {r['cpu_median_us']:7.1f} µs   p99 {r['cpu_p99_us']:7.1f} µs")


#: the controllers timed: (class, label, ControllerConfig changes)
GROUPS = (
    (VKCController, "VKC (two QPs)", {}),
    (VKCController, "VKC, feed-forward on", {"feedforward": True}),
    (MasterSlaveController, "master-slave (one QP)", {}),
)


def _eiquadprog_label(name: str) -> str:
    """The label of controller ``name`` (a :data:`GROUPS` label) run with ``qp_solver="eiquadprog"``."""
    return ("VKC" if name.startswith("VKC") else "master-slave") + ", eiquadprog"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m controller.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=sorted(ROBOT_MODELS), help="one robot only (default: pr2 and tiago_dual)")
    parser.add_argument("--ticks", type=int, help="timed ticks per controller (default 4000; 2000 with --peers)")
    parser.add_argument("--warmup", type=int, default=200, help="untimed ticks first (default 200)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument("--peers", action="store_true", help="compare with pink and mink (the peers extra)")
    parser.add_argument("--block", type=int, default=10, help="--peers: ticks per block of one solver (default 10)")
    parser.add_argument("--placo-python", help="--peers: an interpreter that has placo (evaluation.peers)")
    parser.add_argument("--profile", action="store_true", help="the compiled tick's time by part (C++ timers)")
    parser.add_argument("--threads", action="store_true", help="two compiled controllers in two threads vs one")
    args = parser.parse_args(argv)
    if args.ticks is None:
        args.ticks = 2000 if args.peers else 4000
    if args.ticks < 1 or args.warmup < 0 or args.block < 1:
        parser.error(f"--ticks and --block must be ≥ 1 and --warmup ≥ 0, got {args.ticks}, {args.block}, {args.warmup}")
    if args.peers:
        return _peers(args)
    if args.profile or args.threads:
        if not native.AVAILABLE:
            print(f"controller.bench: the compiled core is not available ({native.UNAVAILABLE_REASON})")
            return 1
        kin = RobotKinematics.from_mjcf(default_model_path().parent / ROBOT_MODELS[args.robot or "pr2"])
        _machine_line(args.ticks)
        return _profile(kin, args) if args.profile else _threads(kin, args)
    robots = [args.robot] if args.robot else list(ROBOT_MODELS)
    kins = {name: RobotKinematics.from_mjcf(default_model_path().parent / ROBOT_MODELS[name]) for name in robots}
    for name, kin in kins.items():
        print(f"robot: {name} ({kin.path.name}, {kin.base_type} base)")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"controller.bench: {args.ticks} ticks per controller, dt = {DT * 1e3:g} ms, Sec. 6.3 Lissajous reference")
    matmul_us = matmul_time_us()
    print(f"machine: {os.cpu_count()} CPUs, load average {load:.2f} at start, one 6×7 numpy matmul {matmul_us:.2f} µs")
    t0 = time.perf_counter()
    cpu0 = _cpu_times()
    results = {name: {} for name in robots}
    defaults = {name: VKCController(kin, ControllerConfig()).backend for name, kin in kins.items()}  # what runs here
    reason = native.UNAVAILABLE_REASON or "compiled core built"
    said = ", ".join(f"{name}: {backend}" for name, backend in defaults.items())
    print(f"backends by default: {said} (controller.native: {reason}); each controller also on the Python one")
    both = len(robots) > 1
    for cls, name, changes in GROUPS:
        runs = []  # (robot, label, controller): every robot and backend of this controller in one interleaved loop
        for robot, kin in kins.items():
            configs = [(name, ControllerConfig(**changes))]
            if defaults[robot] != "python" and not changes and "eiquadprog" in native.qp_solvers():
                # the compiled core's dense QP solver beside OSQP, in the same interleaved loop
                configs.append((_eiquadprog_label(name), ControllerConfig(qp_solver="eiquadprog")))
            if defaults[robot] != "python":
                configs.append((f"{name}, python", ControllerConfig(backend="python", **changes)))
            runs += [(robot, label, cls(kin, config)) for label, config in configs]
        for (robot, label, _), r in zip(runs, run([c for _, _, c in runs], None, args.ticks, args.warmup)):
            results[robot][label] = r
            _print(f"{robot}: {label}" if both else label, r)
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
        f"targets: PR2 VKC median ≤ 30 µs (≤ 45 µs in the machine's slow state), p99 ≤ 80 µs; TIAGo++ / PR2 VKC"
        f" median ≤ 1.2; load average {load:.2f} and one matmul {matmul_end_us:.2f} µs at end;"
        f" total {time.perf_counter() - t0:.1f} s"
    )
    ratios = {}
    if both:
        a, b = results["tiago_dual"], results["pr2"]
        for label in a:
            ratios[label] = {k: a[label][k] / b[label][k] for k in ("median_us", "cpu_median_us", "p99_us")}
            r = ratios[label]
            print(
                f"  tiago_dual / pr2  {label:33s} median {r['median_us']:5.2f}   thread CPU median"
                f" {r['cpu_median_us']:5.2f}   p99 {r['p99_us']:5.2f}"
            )
    if both:
        vkc = ratios["VKC (two QPs)"]
        print(
            f"ratio tiago_dual/pr2 = {vkc['median_us']:.2f} (VKC median, {defaults['tiago_dual']} vs"
            f" {defaults['pr2']}, same interleaved run; thread CPU {vkc['cpu_median_us']:.2f}; target ≤ 1.2)"
        )
    for robot in robots:
        for name in ("VKC (two QPs)", "master-slave (one QP)"):
            eiq = results[robot].get(_eiquadprog_label(name))
            if eiq is not None:
                r = results[robot][name]
                print(
                    f"{robot}: {_eiquadprog_label(name)}: median {eiq['median_us']:.1f} µs against OSQP's"
                    f" {r['median_us']:.1f} µs (compiled, same run): eiquadprog / osqp = "
                    f"{eiq['median_us'] / r['median_us']:.2f}, p99 {eiq['p99_us']:.1f} / {r['p99_us']:.1f} µs"
                )
    # the first robot's (the PR2's by default) summary last and unprefixed, as before both robots ran: its default
    # backend's VKC figure is the output's last line
    for robot in (*robots[1:], robots[0]):
        for name in ("master-slave (one QP)", "VKC (two QPs)"):
            r, py = results[robot][name], results[robot].get(f"{name}, python", results[robot][name])
            label = "master-slave" if name.startswith("master") else "VKC"
            ratio = py["median_us"] / r["median_us"]
            head = f"{label} ({defaults[robot]}) p99 {r['p99_us']:.1f} µs   python / {defaults[robot]} = {ratio:.2f}"
            print(f"{robot + ': ' if robot != robots[0] else ''}{head}   median {r['median_us']:.1f} µs")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        figures = {"matmul_us": matmul_us, "matmul_end_us": matmul_end_us, "load_average": load}
        figures.update(results[robots[0]])  # the first robot's figures under the controllers' names, as before
        figures["robots"] = results
        figures["backends"] = defaults
        if both:
            figures["tiago_dual/pr2"] = ratios
        args.json.write_text(json.dumps(figures, indent=2))
    return 0


def _machine_line(ticks: int) -> None:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"controller.bench: {ticks} ticks per controller, dt = {DT * 1e3:g} ms; machine: {os.cpu_count()} CPUs, load"
        f" average {load:.2f}, one 6×7 numpy matmul {matmul_time_us():.2f} µs"
    )


def _profiled_run(ctrl, kin: RobotKinematics, ticks: int, warmup: int) -> tuple[dict, dict]:
    """``ctrl`` (compiled) in the closed loop of :func:`run` with the core's timers on, read after every tick:
    ``({part: µs per tick, one entry per tick}, {"step": µs, "outside": µs of the step outside the C++ call,
    "iterations": (QP 1, QP 2) per tick})``."""
    q = kin.home.copy()
    ctrl.reset(q)
    s = kin.compute(q)
    T_tv0 = virtual_end_effector(s.T_te1, s.T_te2)
    T_wv0, R_tv0 = s.T_wt @ T_tv0, T_tv0[:3, :3].copy()
    core = ctrl._backend._core
    parts: dict = {}
    other = {"step": [], "outside": [], "iterations": []}
    for i in range(warmup + ticks):
        task = lissajous(T_wv0, R_tv0, i * DT)
        core.set_profile(True)  # (clears the timers)
        t0 = time.perf_counter()
        cmd = ctrl.step(q, task, DT)
        elapsed = (time.perf_counter() - t0) * 1e6
        q = q + cmd.qdot * DT
        if i < warmup:
            continue
        raw = core.profile()
        raw.pop("ticks")
        for name, ns in raw.items():
            parts.setdefault(name, []).append(ns * 1e-3)
        other["step"].append(elapsed)
        other["outside"].append(elapsed - sum(raw.values()) * 1e-3)
        other["iterations"].append((cmd.qp1_iterations, cmd.qp2_iterations))
    core.set_profile(False)
    return parts, other


#: the controllers --profile times, each with every QP solver of the built core (native.qp_solvers)
GROUPS_PROFILED = (("VKC (two QPs)", VKCController), ("master-slave (one QP)", MasterSlaveController))


def _profile(kin: RobotKinematics, args) -> int:
    """``--profile``: the compiled VKC and master-slave ticks by part (module docstring). Medians per part, per
    tick, so that a preempted tick on a busy machine does not count (means beside them)."""
    print(f"robot: {kin.path.name} ({kin.base_type} base); the C++ call of one tick by part, µs per tick:")
    runs = [(label, cls, solver) for label, cls in GROUPS_PROFILED for solver in native.qp_solvers()]
    for label, cls, solver in runs:
        ctrl = cls(kin, ControllerConfig(backend="compiled", qp_solver=solver))
        label = label if solver == "osqp" else f"{label}, {solver}"  # (OSQP's: the reference's label)
        parts, other = _profiled_run(ctrl, kin, args.ticks, args.warmup)
        if cls is MasterSlaveController:  # its one QP is timed as QP 1
            parts = {k.replace("qp1", "qp"): v for k, v in parts.items() if not k.startswith("qp2")}
        med = {k: float(np.median(v)) for k, v in parts.items()}
        total = float(np.median(np.sum(list(parts.values()), axis=0)))
        step, outside = float(np.median(other["step"])), float(np.median(other["outside"]))
        its = np.mean(other["iterations"], axis=0)
        print(f"  {label}: step median {step:.2f} µs = C++ call {total:.2f} µs + outside it {outside:.2f} µs")
        print(f"    {'part':22s} {'median':>8s} {'mean':>8s}   share of the C++ medians")
        for name, us in med.items():
            print(f"    {name:22s} {us:8.2f} {np.mean(parts[name]):8.2f}   {100 * us / sum(med.values()):5.1f} %")
        mean_outside = np.mean(other["outside"])
        print(f"    {'outside the C++ call':22s} {outside:8.2f} {mean_outside:8.2f}   (Python wrapper + binding)")
        qp = {k: sum(v for n, v in med.items() if n.endswith(k)) for k in ("update", "factorisation", "solve")}
        print(
            f"    QPs together: update {qp['update']:.2f}, factorisation {qp['factorisation']:.2f}, solve"
            f" {qp['solve']:.2f} µs; mean {solver} iterations {its[0]:.1f} / {its[1]:.1f}"
        )
    return 0


def _threads(kin: RobotKinematics, args, rounds: int = 5) -> int:
    """``--threads``: two compiled VKC controllers stepped from two threads at once against one thread stepping both
    in turn, ``rounds`` alternating rounds of ``args.ticks`` ticks per controller; prints the median throughputs
    and their ratio (the core releases the GIL for its C++ work)."""
    import threading

    s = kin.compute(kin.home)
    T_tv0 = virtual_end_effector(s.T_te1, s.T_te2)
    tasks = [lissajous(s.T_wt @ T_tv0, T_tv0[:3, :3], i * DT) for i in range(max(args.ticks, args.warmup))]

    def loop(ctrl, n: int) -> None:  # the closed loop of run(), the reference made beforehand
        q = kin.home.copy()
        ctrl.reset(q)
        for i in range(n):
            q = q + ctrl.step(q, tasks[i], DT).qdot * DT

    ctrls = [VKCController(kin, ControllerConfig(backend="compiled")) for _ in range(2)]
    loop(ctrls[0], args.warmup)
    one, two = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for c in ctrls:
            loop(c, args.ticks)
        one.append(2 * args.ticks / (time.perf_counter() - t0))
        threads = [threading.Thread(target=loop, args=(c, args.ticks)) for c in ctrls]
        t0 = time.perf_counter()
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        two.append(2 * args.ticks / (time.perf_counter() - t0))
    a, b = float(np.median(one)), float(np.median(two))
    ceiling = _two_thread_ceiling()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"  1 thread  (two controllers in turn): {a:8.0f} ticks/s  (rounds: {', '.join(f'{x:.0f}' for x in one)})")
    print(f"  2 threads (one controller each):     {b:8.0f} ticks/s  (rounds: {', '.join(f'{x:.0f}' for x in two)})")
    print(
        f"  the machine's own 2-thread / 1-thread ratio now: {ceiling:.2f} (hashlib.sha256 of 16 MB, which runs"
        " without the GIL: what two threads can gain on this machine at this load)"
    )
    print(f"ratio 2 threads / 1 thread = {b / a:.2f} (target ≥ 1.7; load average {load:.2f} at end)")
    return 0


def _two_thread_ceiling(rounds: int = 3) -> float:
    """The speed-up two threads get over one on a job that releases the GIL throughout (``hashlib.sha256`` of a
    16 MB buffer), median of ``rounds``: the gauge beside the controllers' ratio (a busy machine has no second core
    to give, whatever the code does)."""
    import hashlib
    import threading

    data = b"\0" * (16 << 20)

    def job() -> None:
        hashlib.sha256(data).digest()

    ratios = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        job()
        job()
        one = time.perf_counter() - t0
        threads = [threading.Thread(target=job) for _ in range(2)]
        t0 = time.perf_counter()
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        ratios.append(one / (time.perf_counter() - t0))
    return float(np.median(ratios))


def _peers(args) -> int:
    """``python -m evaluation.peers`` with the same options, in a process of its own (mink needs MuJoCo, which
    :mod:`controller` never imports); its exit code."""
    cmd = [sys.executable, "-m", "evaluation.peers", "--ticks", str(args.ticks), "--warmup", str(args.warmup)]
    cmd += ["--block", str(args.block), "--dt", repr(DT)]
    if args.json:
        cmd += ["--json", str(args.json)]
    if args.placo_python:
        cmd += ["--placo-python", args.placo_python]
    return subprocess.run(cmd, check=False).returncode


if __name__ == "__main__":
    sys.exit(main())
