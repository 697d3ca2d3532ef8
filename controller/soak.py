"""Soak test of both controllers: ``python -m controller.soak --ticks N --seed S``.

Drives :class:`~controller.vkc_controller.VKCController` and :class:`~controller.master_slave.MasterSlaveController`
(alternating episodes) through the kinematic closed loop ``q ← q + q̇ dt`` at ``dt`` = 5 ms, from random
configurations, and counts what must never happen and what should be rare. Everything is drawn from one
``numpy.random.Generator`` seeded with ``--seed``, so a run is reproducible.

Each episode (20–1000 ticks) draws:

* a start: uniform in the joint limits, the home posture, or a singular one (an elbow and/or a wrist flexed to
  within 0.05 rad of straight, or exactly straight; every arm joint at zero);
* a configuration: the default, or the default's weights, gains and damping each multiplied by ``10^U(−1, 1)``
  (what the residual policy does to them);
* a task, redrawn every 10–400 ticks: a reachable pose (``v`` moved by up to 0.3 m, 0.5 rad), a pose far out of
  reach (1–10⁵ m away, any orientation), a velocity (up to 1 m/s and 1 rad/s, or large: up to 10⁵ m/s), an
  admittance wrench (up to 200 N / 20 N·m, or large: up to 10⁵ N), a hold-still velocity;
* a loop: exact integration, or the measured ``q`` perturbed by Gaussian noise of 10⁻⁴ rad/m (an encoder).

Counted per tick: commands with a NaN/inf entry; exceptions raised by ``step``; joint position limit violations (a
finite limit crossed by more than 10⁻⁹ in the integrated ``q``); velocity limit violations (a joint or base
velocity beyond ``v_max × velocity_limit_scale``); failed ticks (``cmd.ok`` False: every attempt of a QP failed and
the command is the fallback); the longest run of consecutive failed ticks; recovered ticks (a relaxed attempt
solved, :mod:`controller.qp`); ticks whose reference was clipped. The command prints them, with the wall time, and
exits 1 if any of the first four is non-zero.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from controller.config import ControllerConfig
from controller.kinematics import RobotKinematics
from controller.master_slave import MasterSlaveController
from controller.rotations import exp_map
from controller.tasks import REFERENCE_MAGNITUDE_MAX, AdmittanceTask, PoseTask, VelocityTask
from controller.vkc_controller import VKCController

DT = 0.005
POSITION_TOLERANCE = 1e-9

_SCALED_FIELDS = (
    "gain_translation",
    "gain_orientation",
    "gain_relative_translation",
    "gain_relative_orientation",
    "base_weight",
    "vkc_weight",
    "qp1_slack_weight",
    "joint_velocity_weight",
    "vkc_slack_weight",
    "relative_slack_weight",
    "manipulability_gain",
    "admittance_damping",
)


@dataclass
class SoakReport:
    """Counts of one soak run (see the module docstring)."""

    ticks: int = 0
    episodes: int = 0
    nonfinite_commands: int = 0
    exceptions: int = 0
    position_violations: int = 0
    velocity_violations: int = 0
    failed_ticks: int = 0
    longest_failure_run: int = 0
    clipped_references: int = 0
    recovered_ticks: int = 0
    wall_time_s: float = 0.0
    first_problems: list[str] = field(default_factory=list)
    by_kind: dict[str, list[int]] = field(default_factory=dict)  # "controller / task kind" → [ticks, failed ticks]

    @property
    def hard_failures(self) -> int:
        """NaN/inf commands + exceptions + limit violations: each must be zero."""
        return self.nonfinite_commands + self.exceptions + self.position_violations + self.velocity_violations

    def note(self, text: str) -> None:
        if len(self.first_problems) < 10:
            self.first_problems.append(text)

    def lines(self) -> list[str]:
        t = max(self.ticks, 1)
        return [
            f"ticks                       {self.ticks} in {self.episodes} episodes, {self.wall_time_s:.1f} s wall",
            f"NaN/inf commands            {self.nonfinite_commands}",
            f"exceptions                  {self.exceptions}",
            f"position limit violations   {self.position_violations}",
            f"velocity limit violations   {self.velocity_violations}",
            f"failed ticks                {self.failed_ticks} ({100.0 * self.failed_ticks / t:.4f} %)",
            f"longest failed-tick run     {self.longest_failure_run}",
            f"recovered ticks             {self.recovered_ticks} (a relaxed QP attempt solved)",
            f"ticks with clipped reference {self.clipped_references}",
            "failed ticks by controller / task kind:",
            *(f"  {k:<36} {f:>7} of {n:>8}" for k, (n, f) in sorted(self.by_kind.items())),
            *(f"  first problems: {p}" for p in self.first_problems),
        ]


def _straight_at_upper_limit(kin: RobotKinematics) -> list[int]:
    """Arm joints whose range ends at 0 above, read from the model: where a flex joint straightens its arm (a
    singular arm; for the PR2 the elbow and wrist flex joints)."""
    return [j for j in range(3, kin.nq) if kin.q_upper[j] == 0.0 and kin.q_lower[j] < 0.0]


def random_start(kin: RobotKinematics, rng: np.random.Generator) -> np.ndarray:
    """A start configuration: uniform in limits (50 %), home (10 %), singular arms (40 %)."""
    r = rng.uniform()
    if r < 0.5:
        return kin.random_configuration(rng)
    if r < 0.6:
        q = kin.home.copy()
        q[:3] = rng.uniform([-2.0, -2.0, -np.pi], [2.0, 2.0, np.pi])
        return q
    if r < 0.65:
        q = np.zeros(kin.nq)
        q[:3] = rng.uniform([-2.0, -2.0, -np.pi], [2.0, 2.0, np.pi])
        return q
    q = kin.random_configuration(rng) if rng.uniform() < 0.5 else kin.home.copy()
    straight = _straight_at_upper_limit(kin)
    if not straight:  # a robot without such joints: its random or home configuration
        return q
    joints = [j for j in straight if rng.uniform() < 0.5] or [int(rng.choice(straight))]
    for j in joints:
        q[j] = 0.0 if rng.uniform() < 0.3 else -rng.uniform(0.0, 0.05)
    return q


def random_config(rng: np.random.Generator) -> ControllerConfig:
    """The default configuration (half the episodes) or its weights and gains scaled by ``10^U(−1, 1)`` each."""
    base = ControllerConfig()
    if rng.uniform() < 0.5:
        return base
    changes = {}
    for name in _SCALED_FIELDS:
        value = getattr(base, name)
        m = 10.0 ** rng.uniform(-1.0, 1.0)
        changes[name] = tuple(m * v for v in value) if isinstance(value, tuple) else m * value
    if rng.uniform() < 0.3:
        changes["vkc_posture_gain"] = 10.0 ** rng.uniform(-1.0, 1.5)
    return base.replace(**changes)


def _random_rotation(rng: np.random.Generator, angle: float) -> np.ndarray:
    axis = rng.normal(size=3)
    return exp_map(axis / np.linalg.norm(axis) * angle)


def random_task(rng: np.random.Generator, p_wv: np.ndarray, R_tv: np.ndarray):
    """``(kind, task)``: one task around the measured pose of v (see the module docstring for the mix)."""
    r = rng.uniform()
    big = REFERENCE_MAGNITUDE_MAX / 10.0
    if r < 0.25:
        dp = rng.uniform(-0.3, 0.3, 3)
        return "reachable pose", PoseTask(p_wv + dp, R_tv @ _random_rotation(rng, rng.uniform(0.0, 0.5)))
    if r < 0.35:
        direction = rng.normal(size=3)
        far = 10.0 ** rng.uniform(0.0, 5.0) * direction / np.linalg.norm(direction)
        return "far pose", PoseTask(p_wv + far, _random_rotation(rng, rng.uniform(0.0, np.pi)))
    if r < 0.5:
        return "velocity", VelocityTask(np.concatenate((rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.0, 1.0, 3))))
    if r < 0.6:
        return "large velocity", VelocityTask(rng.normal(size=6) * min(10.0 ** rng.uniform(0.0, 5.0), big))
    if r < 0.8:
        f = rng.normal(size=3)
        f *= rng.uniform(0.0, 200.0) / np.linalg.norm(f)
        tau = rng.normal(size=3)
        tau *= rng.uniform(0.0, 20.0) / np.linalg.norm(tau)
        return "wrench", AdmittanceTask(np.concatenate((f, tau)))
    if r < 0.9:
        return "large wrench", AdmittanceTask(rng.normal(size=6) * min(10.0 ** rng.uniform(2.0, 5.0), big))
    return "hold", VelocityTask(np.zeros(6))


def run_soak(ticks: int, seed: int, kin: RobotKinematics | None = None, progress=None) -> SoakReport:
    """Run ``ticks`` control ticks (see the module docstring); ``progress(report)`` is called every 10⁴ ticks."""
    kin = RobotKinematics.from_mjcf() if kin is None else kin
    rng = np.random.default_rng(seed)
    controllers = (VKCController(kin), MasterSlaveController(kin, master="left"))
    names = ("master-slave", "VKC")  # indexed by the episode count after its increment
    report = SoakReport()
    lower, upper = kin.q_lower, kin.q_upper
    finite_limits = np.isfinite(lower) | np.isfinite(upper)
    t_start = time.perf_counter()
    run = 0
    while report.ticks < ticks:
        ctrl = controllers[report.episodes % 2]
        report.episodes += 1
        config = random_config(rng)
        ctrl.set_config(config)
        v_limit = kin.v_max * config.velocity_limit_scale * (1.0 + 1e-9) + 1e-12
        q = random_start(kin, rng)
        noise = 1e-4 if rng.uniform() < 0.3 else 0.0
        inside = (q >= lower) & (q <= upper)
        ctrl.reset(q)
        length = int(rng.integers(20, 1001))
        task_left = 0
        for _ in range(min(length, ticks - report.ticks)):
            report.ticks += 1
            q_meas = q + rng.normal(scale=noise, size=kin.nq) if noise else q
            try:
                if task_left <= 0:
                    here = ctrl.tick.compute(q_meas)  # the measured pose of v, for tasks around it
                    kind, task = random_task(rng, here.p_wv, here.R_tv)
                    task_left = int(rng.integers(10, 401))
                    tally = report.by_kind.setdefault(f"{names[report.episodes % 2]} / {kind}", [0, 0])
                task_left -= 1
                cmd = ctrl.step(q_meas, task, DT)
            except Exception as exc:  # the soak counts what the controller must never do
                report.exceptions += 1
                report.note(f"tick {report.ticks}: {type(exc).__name__}: {exc}")
                break
            qdot = np.asarray(cmd.qdot)
            if not np.all(np.isfinite(qdot)):
                report.nonfinite_commands += 1
                report.note(f"tick {report.ticks}: non-finite command ({cmd.status})")
                break
            if np.any(np.abs(qdot) > v_limit):
                report.velocity_violations += 1
                j = int(np.argmax(np.abs(qdot) / v_limit))
                report.note(f"tick {report.ticks}: {kin.joint_names[j]} at {qdot[j]:.6g} ({cmd.status})")
            if "clipped" in cmd.status:
                report.clipped_references += 1
            if "recovered" in cmd.status:
                report.recovered_ticks += 1
            tally[0] += 1
            if cmd.ok:
                run = 0
            else:
                report.failed_ticks += 1
                tally[1] += 1
                run += 1
                report.longest_failure_run = max(report.longest_failure_run, run)
            q = q + qdot * DT
            out = finite_limits & inside & ((q > upper + POSITION_TOLERANCE) | (q < lower - POSITION_TOLERANCE))
            if np.any(out):
                report.position_violations += 1
                j = int(np.flatnonzero(out)[0])
                report.note(f"tick {report.ticks}: {kin.joint_names[j]} at {q[j]:.6g} outside its limits")
            inside &= ~out
            if progress is not None and report.ticks % 10_000 == 0:
                report.wall_time_s = time.perf_counter() - t_start
                progress(report)
        run = 0  # a new episode starts from reset
    report.wall_time_s = time.perf_counter() - t_start
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m controller.soak", description=__doc__.split("\n\n")[0])
    parser.add_argument("--ticks", type=int, default=100_000, help="control ticks in all (default 100000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random draw (default 0)")
    parser.add_argument("--progress", action="store_true", help="print a line every 10⁴ ticks")
    args = parser.parse_args(argv)
    if args.ticks <= 0:
        parser.error(f"--ticks must be positive, got {args.ticks}")

    def progress(r: SoakReport) -> None:
        print(
            f"{r.ticks} ticks, {r.wall_time_s:.0f} s: failed {r.failed_ticks}, longest run {r.longest_failure_run}, "
            f"hard failures {r.hard_failures}",
            flush=True,
        )

    report = run_soak(args.ticks, args.seed, progress=progress if args.progress else None)
    print(f"controller.soak --ticks {args.ticks} --seed {args.seed}")
    print("\n".join(report.lines()))
    return 1 if report.hard_failures else 0


if __name__ == "__main__":
    sys.exit(main())
