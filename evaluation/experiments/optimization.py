"""Sec. 6.2 (Fig. 4): improve the VKC-oriented manipulability γ_v (13) of both arms along its closed-form gradient
(14) while the hands' relative pose is held, and picture the configurations before and after.

The optimisation is ``controller.optimization.optimize_configuration``; this module runs it from the PR2's nominal
table-carrying posture, checks the hands' relative pose it kept, and renders both configurations in the MuJoCo
table-carrying scene (the table in the grippers). Then it runs the same from home and from 50 seeded feasible starts
(:func:`random_starts`), both as we read the paper (both tool frames held) and as the paper says literally (only
the hands' relative pose held, keys ending ``_relative_only``): ``ratio_median``, ``ratio_q25``, ``ratio_q75`` and
``n_starts`` summarise the distribution of ``Σ|γ_v| after / before``.

Outputs in ``<out>/optimization/``: ``metrics.json``, ``history.npz`` (γ_v per iteration, both configurations),
``fig4_before.png``, ``fig4_after.png``, ``fig4_configurations.png`` (side by side, γ_v in the titles) and
``fig4_history.png``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evaluation import metrics as M
from evaluation.experiments.common import header
from evaluation.io import atomic_write_bytes, atomic_write_npz, write_metrics

EXPERIMENT = "optimization"
HISTORY_FILE = "history.npz"
STARTS_FILE = "starts.npz"
#: Offscreen picture size [px] of each configuration.
IMAGE_SIZE = (640, 480)
#: Seeded random starts of the distribution (issue 12), besides home and the documented Fig. 4 start.
N_RANDOM_STARTS = 50
#: Standard deviation of the mirrored random arm perturbation of home that makes a random start [rad].
START_SCALE_RAD = 0.3
#: A random start is feasible when every joint is this far inside its limits [rad], both arms' σ_min/σ_max are at
#: least :data:`MIN_CONDITION` and v is at least :data:`MIN_COS_B` from the VKC's Euler singularity (``|cos b|``).
START_MARGIN_RAD = 0.1
MIN_CONDITION = 1e-2
MIN_COS_B = 0.5
#: The two readings of the paper's "fixed relative pose": ours holds both tool frames; the literal one only the
#: hands' relative pose (``controller.optimization.optimize_configuration(hold=...)``); its keys end in this.
HOLDS = {"tools": "", "relative": "_relative_only"}


def optimize(seed: int = 0, max_iterations: int | None = None):
    """Run ``controller.optimization.optimize_configuration`` from the documented Fig. 4 start.

    The start is ``controller.optimization.fig4_start_configuration``: the nominal posture perturbed (mirrored on
    the two arms) and moved along the arms' self motion to a poor γ_v. A ``seed`` ≠ 0 adds a random mirrored
    perturbation (N(0, 0.05 rad)) to the arms of that start.
    """
    from controller.optimization import arm_mirror, fig4_start_configuration, optimize_configuration

    kin = _robot_kinematics()
    q0 = fig4_start_configuration(kin)
    if seed:
        d = np.random.default_rng(seed).normal(scale=0.05, size=kin.n_arm)
        q0 = q0.copy()
        q0[kin.left_arm] += d
        q0[kin.right_arm] += arm_mirror(kin) * d
        q0 = np.clip(q0, kin.q_lower + 0.05, kin.q_upper - 0.05)
    kwargs = {} if max_iterations is None else {"iterations": max_iterations}
    return kin, optimize_configuration(kin, q0, **kwargs)


def _robot_kinematics(name: str | None = None):
    """The kinematics of the robot ``name`` (default: the one :func:`evaluation.experiments.common.set_robot`
    chose, the PR2 unless set)."""
    from controller.kinematics import RobotKinematics
    from evaluation.experiments.common import robot
    from vkc_gym.robots import robot_spec

    name = name or robot()
    return RobotKinematics.from_mjcf() if name == "pr2" else robot_spec(name).kinematics()


def _robot_scene():
    """The table-carrying scene of that robot."""
    from evaluation.experiments.common import robot
    from vkc_gym.robots import robot_spec
    from vkc_gym.scene import TableCarryScene

    if robot() == "pr2":
        return TableCarryScene()
    spec = robot_spec(robot())
    return TableCarryScene(
        spec.scene_path,
        spec.kinematics(),
        tool_sites=spec.tool_sites,
        ft_sites=spec.ft_sites,
        ft_sensors=spec.ft_sensors,
    )


def random_starts(kin, n: int = N_RANDOM_STARTS, seed: int = 0) -> list[np.ndarray]:
    """``n`` feasible starts: home with a mirrored N(0, :data:`START_SCALE_RAD`) perturbation of the arms (the grasp
    stays symmetric, as in the documented start), drawn from ``seed`` until ``n`` pass the feasibility test."""
    from controller.optimization import arm_mirror
    from controller.tick import TickKinematics
    from controller.vkc import VirtualKinematicChain

    tick = TickKinematics(kin, VirtualKinematicChain.from_kinematics(kin).T_bt)
    mirror = arm_mirror(kin)
    rng = np.random.default_rng(seed)
    lo, hi = kin.q_lower + START_MARGIN_RAD, kin.q_upper - START_MARGIN_RAD
    out: list[np.ndarray] = []
    for _ in range(100 * n):
        d = rng.normal(scale=START_SCALE_RAD, size=kin.n_arm)
        q = kin.home.copy()
        q[kin.left_arm] += d
        q[kin.right_arm] += mirror * d
        if np.any(q < lo) or np.any(q > hi):
            continue
        t = tick.compute(q)
        if min(s[-1] / s[0] for s in t.sv) < MIN_CONDITION or t.det_tv2 < MIN_COS_B**2:
            continue
        out.append(q)
        if len(out) == n:
            return out
    raise RuntimeError(f"only {len(out)} of {n} random Sec. 6.2 starts were feasible")


@dataclass(frozen=True, eq=False)
class StartJob:
    """One start under one reading of the hold, as a job of :func:`~evaluation.experiments.common.run_many`."""

    name: str
    q0: np.ndarray
    hold: str
    robot: str = "pr2"  # the worker process does not see set_robot: the job carries it

    @property
    def label(self) -> str:
        return f"start {self.name}, hold {self.hold}"


def _optimize_start(job: StartJob) -> dict:
    """One start under one reading (``(name, q0, hold)``): γ_v and Yoshikawa ratios (sums over both arms)."""
    from controller.manipulability import yoshikawa
    from controller.optimization import optimize_configuration

    name, q0, hold = job.name, job.q0, job.hold
    kin = _robot_kinematics(job.robot)
    r = optimize_configuration(kin, q0, hold=hold)
    s0, s1 = kin.compute(r.q_initial), kin.compute(r.q_final)
    y0 = -yoshikawa(s0.J_te1) - yoshikawa(s0.J_te2)
    y1 = -yoshikawa(s1.J_te1) - yoshikawa(s1.J_te2)
    g0, g1 = float(np.sum(np.abs(r.gamma_v_initial))), float(np.sum(np.abs(r.gamma_v_final)))
    return {
        "start": name,
        "hold": hold,
        "ratio": M.ratio(g1, g0),
        "yoshikawa_ratio": M.ratio(y1, y0),
        "gamma_v_before": g0,
        "gamma_v_after": g1,
        "iterations": int(r.iterations),
        "relative_drift_m": float(r.relative_drift_m),
        "tool_drift_m": float(r.tool_drift_m),
    }


def distribution(seed: int = 0, n_random: int = N_RANDOM_STARTS, jobs: int = 1, progress=True) -> dict:
    """Sec. 6.2 over home, the documented start and ``n_random`` seeded feasible starts, under both readings of
    "fixed relative pose". Returns the metrics keys (``ratio_median`` ... and ``..._relative_only``) and the
    per-start entries. Ratios are ``Σ|γ_v| after / before`` over both arms (the Yoshikawa ones likewise)."""
    from controller.optimization import fig4_start_configuration
    from evaluation.experiments.common import robot, run_many

    kin = _robot_kinematics()
    starts = [("home", kin.home.copy()), ("documented", fig4_start_configuration(kin))]
    if n_random > 0:
        starts += [(f"random_{i}", q) for i, q in enumerate(random_starts(kin, n_random, seed))]
    jobs_list = [StartJob(name, q, hold, robot()) for hold in HOLDS for name, q in starts]
    entries = run_many(jobs_list, jobs=jobs, progress=progress, desc="optimization starts", worker=_optimize_start)
    out: dict = {"n_starts": len(starts), "n_random_starts": int(n_random), "start_seed": int(seed)}
    for hold, suffix in HOLDS.items():
        es = [e for e in entries if e["hold"] == hold]
        for key in ("ratio", "yoshikawa_ratio"):
            x = np.array([e[key] for e in es])
            out[f"{key}_median{suffix}"] = float(np.median(x))
            out[f"{key}_q25{suffix}"] = float(np.percentile(x, 25))
            out[f"{key}_q75{suffix}"] = float(np.percentile(x, 75))
            out[f"{key}_min{suffix}"] = float(np.min(x))
            out[f"{key}_max{suffix}"] = float(np.max(x))
        by = {e["start"]: e for e in es}
        out[f"ratio_home{suffix}"] = by["home"]["ratio"]
        out[f"ratio_documented_start{suffix}"] = by["documented"]["ratio"]
    out["n_starts_relative_only"] = out["n_starts"]
    out["starts"] = entries
    return out


def render_configurations(q_before: np.ndarray, q_after: np.ndarray, size=IMAGE_SIZE) -> list[np.ndarray]:
    """RGB pictures of the PR2 holding the table in each configuration (MuJoCo offscreen, a fixed camera)."""
    import mujoco

    scene = _robot_scene()
    renderer = scene.make_renderer(*size)
    images = []
    try:
        for q in (q_before, q_after):
            scene.reset(q)
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.distance, cam.azimuth, cam.elevation = 2.2, 200.0, -40.0
            cam.lookat[:] = [q[0] + 0.4, q[1], 0.85]
            renderer.update_scene(scene.data, cam)
            images.append(renderer.render().copy())
    finally:
        renderer.close()
    return images


def _png(image: np.ndarray) -> bytes:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    plt.imsave(buf, image, format="png")
    return buf.getvalue()


def run(
    out: Path,
    seed: int = 0,
    render: bool = True,
    max_iterations: int | None = None,
    progress=True,
    jobs: int = 1,
    n_random: int = N_RANDOM_STARTS,
) -> dict:
    start = time.perf_counter()
    folder = Path(out) / EXPERIMENT
    kin, result = optimize(seed, max_iterations)
    g_before = np.asarray(result.gamma_v_initial, dtype=float)
    g_after = np.asarray(result.gamma_v_final, dtype=float)
    q_before = np.asarray(result.q_initial, dtype=float)
    q_after = np.asarray(result.q_final, dtype=float)
    history = np.asarray(result.history_gamma_v, dtype=float)
    # the relative pose of the hands that the optimisation had to hold
    s0, s1 = kin.compute(q_before), kin.compute(q_after)
    p0, R0 = M.relative_pose(s0.T_we1, s0.T_we2)
    p1, R1 = M.relative_pose(s1.T_we1, s1.T_we2)
    atomic_write_npz(
        folder / HISTORY_FILE,
        iteration=np.arange(history.shape[0]),
        gamma_v=history,
        q_before=q_before,
        q_after=q_after,
    )
    metrics = header(EXPERIMENT, seed, 0.0)
    metrics.update(
        {
            "gamma_v_left_before": float(g_before[0]),
            "gamma_v_right_before": float(g_before[1]),
            "gamma_v_left_after": float(g_after[0]),
            "gamma_v_right_after": float(g_after[1]),
            "gamma_v_left_ratio": M.ratio(g_after[0], g_before[0]),
            "gamma_v_right_ratio": M.ratio(g_after[1], g_before[1]),
            "relative_translation_change_m": float(np.linalg.norm(p1 - p0)),
            "relative_orientation_change": float(M.quaternion_vector_error(R0, R1)),
            "iterations": int(result.iterations),
            "max_relative_drift_m": float(result.relative_drift_m),
            "max_relative_drift_rad": float(result.relative_drift_rad),
            "max_tool_drift_m": float(result.tool_drift_m),
            "max_tool_drift_rad": float(result.tool_drift_rad),
            "q_before": q_before,
            "q_after": q_after,
            "timeseries": HISTORY_FILE,
            "images": [],
        }
    )
    metrics.update(distribution(seed, n_random, jobs=jobs, progress=progress))
    if render:
        before, after = render_configurations(q_before, q_after)
        atomic_write_bytes(folder / "fig4_before.png", _png(before))
        atomic_write_bytes(folder / "fig4_after.png", _png(after))
        metrics["images"] = ["fig4_before.png", "fig4_after.png"]
    metrics["wall_time_s"] = time.perf_counter() - start
    write_metrics(out, EXPERIMENT, metrics)
    return metrics
