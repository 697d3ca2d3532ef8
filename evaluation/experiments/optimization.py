"""Sec. 6.2 (Fig. 4): improve the VKC-oriented manipulability γ_v (13) of both arms along its closed-form gradient
(14) while the hands' relative pose is held, and picture the configurations before and after.

The optimisation is ``controller.optimization.optimize_configuration``; this module runs it from the PR2's nominal
table-carrying posture, checks the hands' relative pose it kept, and renders both configurations in the MuJoCo
table-carrying scene (the table in the grippers).

Outputs in ``<out>/optimization/``: ``metrics.json``, ``history.npz`` (γ_v per iteration, both configurations),
``fig4_before.png``, ``fig4_after.png``, ``fig4_configurations.png`` (side by side, γ_v in the titles) and
``fig4_history.png``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from evaluation import metrics as M
from evaluation.experiments.common import header
from evaluation.io import atomic_write_bytes, atomic_write_npz, write_metrics

EXPERIMENT = "optimization"
HISTORY_FILE = "history.npz"
#: Offscreen picture size [px] of each configuration.
IMAGE_SIZE = (640, 480)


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


def _robot_kinematics():
    """The kinematics of the robot :func:`evaluation.experiments.common.set_robot` chose (default the PR2)."""
    from controller.kinematics import RobotKinematics
    from evaluation.experiments.common import robot
    from vkc_gym.robots import robot_spec

    return RobotKinematics.from_mjcf() if robot() == "pr2" else robot_spec(robot()).kinematics()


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


def run(out: Path, seed: int = 0, render: bool = True, max_iterations: int | None = None, progress=True) -> dict:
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
    if render:
        before, after = render_configurations(q_before, q_after)
        atomic_write_bytes(folder / "fig4_before.png", _png(before))
        atomic_write_bytes(folder / "fig4_after.png", _png(after))
        metrics["images"] = ["fig4_before.png", "fig4_after.png"]
    metrics["wall_time_s"] = time.perf_counter() - start
    write_metrics(out, EXPERIMENT, metrics)
    return metrics
