"""controller.soak: a short soak of both controllers (the 10⁶-tick run is a row of docs/benchmarks.md)."""

from __future__ import annotations

import dataclasses

import numpy as np

from controller.soak import main, random_start, random_task, run_soak


def test_short_soak_has_no_nan_no_exception_no_limit_violation_and_rare_short_failures(kin):
    report = run_soak(3000, seed=3, kin=kin)
    assert report.ticks == 3000 and report.episodes >= 3
    assert report.nonfinite_commands == 0 and report.exceptions == 0, report.first_problems
    assert report.position_violations == 0 and report.velocity_violations == 0, report.first_problems
    assert report.failed_ticks <= 3 and report.longest_failure_run <= 5
    assert report.clipped_references > 0  # the absurd references really reached the controllers


def test_task_mix_covers_every_kind_and_stays_constructible():
    rng = np.random.default_rng(0)
    kinds = {random_task(rng, np.zeros(3), np.eye(3))[0] for _ in range(300)}
    expected = {"reachable pose", "far pose", "velocity", "large velocity", "wrench", "large wrench", "hold"}
    assert kinds == expected


def test_soak_is_reproducible_from_its_seed(kin):
    def counts(r):
        return {k: v for k, v in dataclasses.asdict(r).items() if k != "wall_time_s"}

    assert counts(run_soak(300, seed=7, kin=kin)) == counts(run_soak(300, seed=7, kin=kin))


def test_starts_include_singular_arms(kin):
    rng = np.random.default_rng(0)
    starts = np.array([random_start(kin, rng) for _ in range(200)])
    assert np.any(np.all(starts[:, 3:] == 0.0, axis=1))  # every arm joint straight
    assert np.any(starts[:, 6] == 0.0) and np.any(starts[:, 15] == 0.0)  # an elbow, a wrist exactly straight
    finite = np.isfinite(kin.q_lower)
    assert np.all(starts[:, finite] >= kin.q_lower[finite]) and np.all(starts[:, finite] <= kin.q_upper[finite])


def test_command_prints_every_count_and_exits_0(capsys):
    assert main(["--ticks", "50", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    for label in (
        "NaN/inf commands",
        "exceptions",
        "position limit violations",
        "velocity limit violations",
        "failed ticks",
        "longest failed-tick run",
    ):
        assert label in out
