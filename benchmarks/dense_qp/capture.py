"""Capture the per-tick QPs of real runs of the compiled controller into one ``.npz`` (the input of the dense-QP
micro-benchmark, :mod:`benchmarks.dense_qp`).

Each run is one controller from reset, stepped in sequence; after every step its QPs are read through the test entry
point :meth:`~controller.native.CompiledBackend.qp_data` (``capture_qp_data`` on): per QP the data of the recovery
ladder's nominal attempt as it went to OSQP (``P``'s diagonal, ``q``, ``A``'s CSC data in the fixed pattern, ``l``,
``u``) and OSQP's answer ``(x, y)``. The runs:

* ``bench VKC ff`` / ``bench master-slave ff``: the PR2 in closed loop on its kinematic model (``q += q̇ dt``,
  dt = 5 ms) tracking ``controller.bench``'s Sec. 6.3 Lissajous target, feed-forward on;
* ``TableCarry VKC``: one ``vkc_gym/TableCarry-v0`` episode (the PR2, its defaults, seed 0), zero action (the
  analytic controller), every controller tick of it;
* ``stress VKC ff``: the bench's closed loop with the target run 20× faster (:data:`STRESS_SPEED`) and the
  velocity limits scaled by :data:`STRESS_LIMIT_SCALE`, so that QP 1's and QP 2's velocity bounds hold the answer
  on most ticks (in the three runs above no bound is active: an active-set solver's cost grows with the bounds it
  adds, so its speed has to be measured where they bind too).

Layout of the file, per run ``r`` and QP ``k`` (``qp1``, ``qp2``; the master-slave controller has ``qp1`` only):
``r/k/P`` (T, n), ``r/k/q`` (T, n), ``r/k/A`` (T, nnz), ``r/k/l``, ``r/k/u`` (T, m), ``r/k/x`` (T, n), ``r/k/y``
(T, m), ``r/k/nominal`` (T,) whether the ladder's nominal attempt solved (else ``x``, ``y`` are the relaxed
attempt's, or NaN when none solved), ``r/k/A_indices``, ``r/k/A_indptr`` (the fixed pattern); ``runs`` (names),
``eps_abs``, ``eps_rel`` (the OSQP tolerances the runs used), ``settings`` (the OSQP settings as JSON).
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np

from controller.bench import DT, lissajous
from controller.config import ControllerConfig
from controller.kinematics import RobotKinematics
from controller.master_slave import MasterSlaveController
from controller.qp import solver_settings
from controller.vkc import virtual_end_effector
from controller.vkc_controller import VKCController

QPS = ("qp1", "qp2")
#: the stress run: the Lissajous target's time scale and ``ControllerConfig.velocity_limit_scale``
STRESS_SPEED, STRESS_LIMIT_SCALE = 20.0, 0.02


class _Recorder:
    """The QP data of every step of one controller, in order."""

    def __init__(self, ctrl):
        if ctrl.backend != "compiled":
            raise RuntimeError(
                f"the capture reads the compiled core's QPs, but this controller runs the {ctrl.backend!r} backend"
                " (build controller._core: python setup.py build_ext --inplace)"
            )
        self.ctrl = ctrl
        self.ticks: dict[str, list[dict]] = {k: [] for k in QPS}
        ctrl.capture_qp_data()

    def record(self, cmd) -> None:
        d = self.ctrl.qp_data(cmd)
        for k, status in zip(QPS, (cmd.qp1_status, cmd.qp2_status)):
            if d[k] is not None:
                self.ticks[k].append({**d[k], "nominal": status == "ok"})

    def arrays(self, run: str) -> dict[str, np.ndarray]:
        out = {}
        for k, ticks in self.ticks.items():
            if not ticks:
                continue
            n, m = ticks[0]["q"].size, ticks[0]["l"].size
            for t in ticks:
                if not (
                    np.array_equal(t["A_indices"], ticks[0]["A_indices"])
                    and np.array_equal(t["A_indptr"], ticks[0]["A_indptr"])
                ):
                    raise RuntimeError(f"{run} {k}: the CSC pattern changed within the run")
            for name in ("P", "q", "A", "l", "u"):
                out[f"{run}/{k}/{name}"] = np.array([t[name] for t in ticks])
            out[f"{run}/{k}/x"] = np.array([np.full(n, np.nan) if t["x"] is None else t["x"] for t in ticks])
            out[f"{run}/{k}/y"] = np.array([np.full(m, np.nan) if t["y"] is None else t["y"] for t in ticks])
            out[f"{run}/{k}/nominal"] = np.array([t["nominal"] for t in ticks])
            out[f"{run}/{k}/A_indices"] = np.asarray(ticks[0]["A_indices"], dtype=np.int64)
            out[f"{run}/{k}/A_indptr"] = np.asarray(ticks[0]["A_indptr"], dtype=np.int64)
        return out


def bench_run(cls, ticks: int, config: ControllerConfig, speed: float = 1.0) -> _Recorder:
    """``controller.bench``'s closed loop (:func:`controller.bench.run`, one controller, no timing) on the PR2,
    the target's time scaled by ``speed``."""
    kin = RobotKinematics.from_mjcf()
    ctrl = cls(kin, config)
    s = kin.compute(kin.home)
    T_tv0 = virtual_end_effector(s.T_te1, s.T_te2)
    T_wv0, R_tv0 = s.T_wt @ T_tv0, T_tv0[:3, :3].copy()
    q = kin.home.copy()
    ctrl.reset(q)
    rec = _Recorder(ctrl)
    for i in range(ticks):
        cmd = ctrl.step(q, lissajous(T_wv0, R_tv0, speed * i * DT), DT)
        rec.record(cmd)
        q = q + cmd.qdot * DT
    return rec


def table_carry_run(agent_steps: int, seed: int = 0) -> _Recorder:
    """One TableCarry-v0 episode (PR2, defaults), zero action, for at most ``agent_steps`` agent steps."""
    import gymnasium as gym

    import vkc_gym  # noqa: F401  (registers the environments)

    env = gym.make("vkc_gym/TableCarry-v0")
    inner = env.unwrapped
    ctrl = inner.controller
    rec = _Recorder(ctrl)
    step = ctrl.step

    def recorded_step(q, task, dt):
        cmd = step(q, task, dt)
        rec.record(cmd)
        return cmd

    ctrl.step = recorded_step  # the env calls controller.step once per control tick
    env.reset(seed=seed)
    for k in QPS:  # the ticks of the reset's settling, if any, are not the episode's
        rec.ticks[k].clear()
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    for _ in range(agent_steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    env.close()
    return rec


def capture(path, bench_ticks: int = 2000, table_carry_steps: int = 200) -> dict[str, int]:
    """Run the four runs and write them to ``path`` (``.npz``). Returns each run's number of ticks."""
    if bench_ticks < 1 or table_carry_steps < 1:
        raise ValueError(f"bench_ticks and table_carry_steps must be ≥ 1, got {bench_ticks}, {table_carry_steps}")
    config = ControllerConfig(feedforward=True)
    runs = {
        "bench VKC ff": lambda: bench_run(VKCController, bench_ticks, config),
        "bench master-slave ff": lambda: bench_run(MasterSlaveController, bench_ticks, config),
        "TableCarry VKC": lambda: table_carry_run(table_carry_steps),
        "stress VKC ff": lambda: bench_run(
            VKCController, bench_ticks, replace(config, velocity_limit_scale=STRESS_LIMIT_SCALE), STRESS_SPEED
        ),
    }
    arrays: dict[str, np.ndarray] = {}
    sizes = {}
    used = None
    for name, make in runs.items():
        rec = make()
        arrays.update(rec.arrays(name))
        sizes[name] = len(rec.ticks["qp1"])
        cfg = rec.ctrl.config
        if used is None:
            used = cfg
        elif (cfg.eps_abs, cfg.eps_rel) != (used.eps_abs, used.eps_rel):
            raise RuntimeError(f"{name} ran with other OSQP tolerances than the first run")
    arrays["runs"] = np.array(list(runs))
    arrays["eps_abs"] = np.array(used.eps_abs)
    arrays["eps_rel"] = np.array(used.eps_rel)
    arrays["settings"] = np.array(json.dumps(solver_settings(used)))
    np.savez_compressed(path, **arrays)
    return sizes
