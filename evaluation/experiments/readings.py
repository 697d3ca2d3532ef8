"""Sec. 6.1 readings: the VKC-vs-master-slave verdict under the choices the paper leaves open (issue 12).

The paper's Sec. 6.1 gives a 6-D wave of "1N, 2N, 3N" without units, frame, weights or start pose, and runs one
experiment that switches from the VKC to master-slave half-way (Fig. 3). Each :class:`Reading` fixes one such choice
and runs both controllers at the three amplitudes in the **kinematic loop** (the controller alone at 200 Hz,
``q ← q + q̇ dt``: a robot that realises every command exactly, no table dynamics, about 20× faster than the MuJoCo
environment), scoring the same two numbers as the MuJoCo runs (:func:`evaluation.experiments.comparison.score`):
the arm-measure gap and the dual-arm measure's coefficient of variation. ``claim_holds``: VKC smaller on both at
all three amplitudes.

The wave of a reading (level ``a`` = 1, 2, 3; ``ω`` = :data:`vkc_gym.envs.velocity_wave.WAVE_FREQUENCY`):

* ``velocity``: the desired twist ``a · A ⊙ sin(ω t)`` with ``A`` = :data:`~vkc_gym.envs.velocity_wave.
  WAVE_UNIT_AMPLITUDE` (0.05, 0.05, 0.02 m/s; 0.02, 0.02, 0.02 rad/s), in base axes (the environment's), world axes
  or v's own axes, realised as :class:`~controller.tasks.VelocityTask`;
* ``wrench``: the paper's units taken literally, a wrench ``a · (1 N, 1 N, 1 N, 0.2 N·m ×3) ⊙ sin(ω t)`` at v in v's
  frame, realised through the admittance law (19) (:class:`~controller.tasks.AdmittanceTask`; with the default
  damping 40 N·s/m and 10 N·m·s/rad: 0.025 m/s and 0.02 rad/s per level).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Controller period of the kinematic loop [s] (the environments' 200 Hz).
DT = 0.005
#: The measures are sampled every this many ticks (20 Hz, as the environments' agent steps record them).
SAMPLE_EVERY = 10
#: Wrench of level 1 for the ``wrench`` wave [N ×3, N·m ×3].
WRENCH_UNIT_AMPLITUDE = np.array([1.0, 1.0, 1.0, 0.2, 0.2, 0.2])
#: Self-motion of the left arm for the ``asymmetric`` start: iterations of the configuration optimisation run
#: backwards (towards a worse γ_v) from home, tool frames held, the right arm left at home (so the grasp holds).
ASYMMETRIC_ITERATIONS = 60


@dataclass(frozen=True)
class Reading:
    """One way to read Sec. 6.1.

    Attributes:
        name: short key (``reading`` in the metrics file); description: what it changes, in words.
        config: ControllerConfig field changes applied to both controllers.
        wave: ``"velocity"`` or ``"wrench"``; frame: axes of the velocity wave, ``"base"``, ``"world"`` or ``"v"``.
        start: ``"home"`` or ``"asymmetric"``; switch: one run, VKC for the first half then master-slave from where
            the VKC left the robot (the wave restarted), as in the paper's Fig. 3.
    """

    name: str
    description: str
    config: dict[str, Any] = field(default_factory=dict)
    wave: str = "velocity"
    frame: str = "base"
    start: str = "home"
    switch: bool = False


PAPER_LAMBDA = {"manipulability_gain": 1.0, "manipulability_gain_scaling": "paper"}

READINGS: tuple[Reading, ...] = (
    Reading("default", "this repository's defaults (λ = 0.1 scaled at reset, Q_χ = 1, velocity wave in base axes)"),
    Reading("switch_midpoint", "the paper's layout: one run, VKC then master-slave from where it left", switch=True),
    Reading("lambda_0", "no manipulability term in either controller (λ = 0)", {"manipulability_gain": 0.0}),
    Reading("lambda_paper", "the paper's literal term λ∇γ_v / λ∇γ with λ = 1", PAPER_LAMBDA),
    Reading("lambda_reset_1", "λ = 1 scaled at reset (10× the default)", {"manipulability_gain": 1.0}),
    Reading("q_chi_10", "Q_χ = 10: VKC's χ̇ costs as much as master-slave's base use", {"vkc_weight": 10.0}),
    Reading("q_chi_10_lambda_0", "Q_χ = 10 and λ = 0", {"vkc_weight": 10.0, "manipulability_gain": 0.0}),
    Reading("q_chi_10_lambda_paper", "Q_χ = 10 and the paper's literal λ = 1", {"vkc_weight": 10.0, **PAPER_LAMBDA}),
    Reading("wave_world", "the velocity wave in world axes", frame="world"),
    Reading("wave_v", "the velocity wave in v's own axes", frame="v"),
    Reading(
        "start_asymmetric",
        "start with the left arm moved along its self motion (tool frames as at home)",
        start="asymmetric",
    ),
    Reading(
        "wrench_wave", "the wave as a wrench of 1 N (0.2 N·m) per level through the admittance law (19)", wave="wrench"
    ),
)


def select(names) -> tuple[Reading, ...]:
    """The readings named (all for ``None``; none for ``["none"]``), or :class:`EvaluationError` naming a bad one."""
    from evaluation.io import EvaluationError

    if names is None:
        return READINGS
    names = list(names)
    if names == ["none"]:
        return ()
    known = {r.name: r for r in READINGS}
    for n in names:
        if n not in known:
            raise EvaluationError(f"unknown reading {n!r}; choose from {', '.join(known)} or none")
    return tuple(known[n] for n in names)


def start_configuration(kin, start: str) -> np.ndarray:
    """``home`` or the ``asymmetric`` start (see :data:`ASYMMETRIC_ITERATIONS`)."""
    if start == "home":
        return kin.home.copy()
    if start == "asymmetric":
        from controller.optimization import optimize_configuration

        moved = optimize_configuration(kin, kin.home, iterations=ASYMMETRIC_ITERATIONS, improve=False).q_final
        q = kin.home.copy()
        q[kin.left_arm] = moved[kin.left_arm]
        return q
    raise ValueError(f"unknown start {start!r}")


def _task(reading: Reading, level: int, t: float, q: np.ndarray, R_wv: np.ndarray | None):
    from controller.tasks import trusted_admittance_task, trusted_velocity_task
    from vkc_gym.envs.velocity_wave import WAVE_FREQUENCY, WAVE_UNIT_AMPLITUDE

    s = np.sin(WAVE_FREQUENCY * t)
    if reading.wave == "wrench":
        return trusted_admittance_task(level * WRENCH_UNIT_AMPLITUDE * s)
    V = level * WAVE_UNIT_AMPLITUDE * s
    if reading.frame == "base":
        return trusted_velocity_task(V)
    c, sn = math.cos(q[2]), math.sin(q[2])
    R_bw = np.array([[c, sn, 0.0], [-sn, c, 0.0], [0.0, 0.0, 1.0]])
    R = R_bw if reading.frame == "world" else R_bw @ R_wv
    return trusted_velocity_task(np.concatenate((R @ V[:3], R @ V[3:])))


def _controller(kin, name: str, config):
    from controller import MasterSlaveController, VKCController

    return VKCController(kin, config) if name == "vkc" else MasterSlaveController(kin, config, master="left")


def _drive(kin, reading: Reading, name: str, level: int, q: np.ndarray, duration_s: float, config):
    """One controller for ``duration_s`` from ``q``: (series of the three measures, final q, failed ticks)."""
    ctrl = _controller(kin, name, config)
    ctrl.reset(q)
    n = round(duration_s / DT)
    out = []
    failed = 0
    R_wv = ctrl.tick.compute(q).R_wv if reading.frame == "v" else None
    q = q.copy()
    for k in range(n):
        cmd = ctrl.step(q, _task(reading, level, k * DT, q, R_wv), DT)
        failed += not cmd.ok
        q = q + cmd.qdot * DT
        if reading.frame == "v":
            R_wv = cmd.R_wv
        if k % SAMPLE_EVERY == SAMPLE_EVERY - 1:
            out.append((cmd.manipulability_left, cmd.manipulability_right, cmd.dual_arm_manipulability))
    return np.array(out), q, failed


def run_reading(reading: Reading, duration_s: float, amplitudes=(1, 2, 3)) -> dict:
    """Both controllers at every amplitude under ``reading``: the sensitivity-table entry (see module doc)."""
    from controller import ControllerConfig
    from controller.kinematics import RobotKinematics
    from evaluation.experiments.comparison import score

    kin = RobotKinematics.from_mjcf()
    config = ControllerConfig().replace(**reading.config)
    q0 = start_configuration(kin, reading.start)
    per: dict[str, list] = {k: [] for k in ("gap_vkc", "gap_master_slave", "cv_vkc", "cv_master_slave")}
    failed = 0
    for level in amplitudes:
        s_vkc, q_end, f1 = _drive(kin, reading, "vkc", level, q0, duration_s, config)
        q_ms = q_end if reading.switch else q0
        s_ms, _, f2 = _drive(kin, reading, "master_slave", level, q_ms, duration_s, config)
        failed += f1 + f2
        for name, s in (("vkc", s_vkc), ("master_slave", s_ms)):
            m = score(
                {"manipulability_left": s[:, 0], "manipulability_right": s[:, 1], "dual_arm_manipulability": s[:, 2]},
                skip_first=False,
            )
            per[f"gap_{name}"].append(m["arm_measure_gap"])
            per[f"cv_{name}"].append(m["dual_arm_cv"])
    return entry(reading.name, reading.description, per, loop="kinematic", failed_ticks=failed)


def entry(name: str, description: str, per: dict, loop: str, failed_ticks: int = 0) -> dict:
    """A ``sensitivity`` list entry: the four lists (one value per amplitude), the wins and the verdict."""
    gap_wins = sum(v < m for v, m in zip(per["gap_vkc"], per["gap_master_slave"], strict=True))
    cv_wins = sum(v < m for v, m in zip(per["cv_vkc"], per["cv_master_slave"], strict=True))
    n = len(per["gap_vkc"])
    return {
        "reading": name,
        "description": description,
        "loop": loop,
        **{k: [float(x) for x in v] for k, v in per.items()},
        "amplitudes_gap_smaller": int(gap_wins),
        "amplitudes_cv_smaller": int(cv_wins),
        "claim_holds": bool(gap_wins == n and cv_wins == n),
        "failed_ticks": int(failed_ticks),
    }
