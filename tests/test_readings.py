"""evaluation.experiments.readings: the Sec. 6.1 readings in the kinematic loop and the sensitivity entries."""

from __future__ import annotations

import numpy as np
import pytest

from evaluation.experiments import readings as R
from evaluation.io import EvaluationError


def test_select_names_a_bad_reading():
    assert R.select(None) == R.READINGS
    assert R.select(["none"]) == ()
    assert [r.name for r in R.select(["wave_v", "default"])] == ["wave_v", "default"]
    with pytest.raises(EvaluationError, match="'nope'"):
        R.select(["nope"])


def test_readings_cover_the_issues_list():
    names = {r.name for r in R.READINGS}
    for needed in (
        "lambda_0",
        "lambda_paper",
        "default",
        "q_chi_10",
        "wave_world",
        "wave_v",
        "start_asymmetric",
        "wrench_wave",
        "switch_midpoint",
    ):
        assert needed in names


def test_entry_verdict_needs_both_numbers_at_every_amplitude():
    per = {
        "gap_vkc": [0.1, 0.1, 0.1],
        "gap_master_slave": [0.2, 0.2, 0.2],
        "cv_vkc": [0.1, 0.3, 0.1],
        "cv_master_slave": [0.2, 0.2, 0.2],
    }
    e = R.entry("x", "d", per, loop="kinematic")
    assert (e["amplitudes_gap_smaller"], e["amplitudes_cv_smaller"], e["claim_holds"]) == (3, 2, False)
    per["cv_vkc"][1] = 0.1
    assert R.entry("x", "d", per, loop="kinematic")["claim_holds"] is True


def test_asymmetric_start_keeps_both_tool_frames(kin):
    q = R.start_configuration(kin, "asymmetric")
    s0, s1 = kin.compute(kin.home), kin.compute(q)
    assert np.abs(q[3:10] - kin.home[3:10]).max() > 0.05  # the left arm moved
    np.testing.assert_array_equal(q[10:], kin.home[10:])
    np.testing.assert_allclose(s1.T_te1, s0.T_te1, atol=1e-4)  # along its self motion: the grasp holds


@pytest.mark.parametrize("name", ["wave_v", "wrench_wave", "switch_midpoint"])
def test_a_short_reading_scores_three_amplitudes(name):
    (reading,) = R.select([name])
    e = R.run_reading(reading, duration_s=0.5)
    for key in ("gap_vkc", "gap_master_slave", "cv_vkc", "cv_master_slave"):
        assert len(e[key]) == 3 and all(np.isfinite(e[key])) and min(e[key]) >= 0
    assert e["failed_ticks"] == 0 and e["reading"] == name
