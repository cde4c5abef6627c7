"""A non-finite estimate is a failed estimate, never a score; flags are 0/1 or bool; the
quaternions that count are unit quaternions."""

import math

import numpy as np
import pytest

import afckf

N = 8
IDENTITY = np.tile([1.0, 0.0, 0.0, 0.0], (N, 1))
# A 10 degree rotation about z: a score that is plainly not 0.
TEN_DEG = np.tile([math.cos(math.radians(5)), 0.0, 0.0, math.sin(math.radians(5))], (N, 1))
# The CSV's metric columns, written out here (not read from the module) so a renamed key fails.
METRICS = ["roll_rms_deg", "pitch_rms_deg", "yaw_rms_deg", "roll_var_deg2", "pitch_var_deg2", "yaw_var_deg2",
           "total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg"]


def test_all_nan_estimates_fail_instead_of_scoring_zero():
    # BROAD's acos(min(1, NaN)) is acos(1) = 0: an all-NaN estimate used to score 0 degrees.
    m = afckf.metrics(np.full((N, 4), np.nan), TEN_DEG)
    assert m["status"] == "filter_failed"
    assert m["samples"] == N
    assert m["failed_samples"] == N
    for key in METRICS:
        assert m[key] is None, key


def test_partly_nan_estimates_count_the_marked_nan_rows():
    est = TEN_DEG.copy()
    est[0] = np.nan         # not marked below: does not count
    est[2, 1] = np.nan      # one component is enough
    est[5] = [np.inf, 0, 0, 0]
    mask = np.ones(N, dtype=bool)
    mask[0] = False
    m = afckf.metrics(est, IDENTITY, mask)
    assert m["status"] == "filter_failed"
    assert m["samples"] == N - 1
    assert m["failed_samples"] == 2
    assert m["total_rmse_deg"] is None


def test_finite_estimates_keep_their_numbers_and_status_ok():
    m = afckf.metrics(TEN_DEG, IDENTITY)
    assert m["status"] == "ok"
    assert m["failed_samples"] == 0
    assert m["total_rmse_deg"] == pytest.approx(10.0, abs=1e-9)
    assert m["inclination_rmse_deg"] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("value", [0.5, 2.0, -1.0, np.nan])
def test_flags_that_are_neither_0_nor_1_raise_naming_the_array_and_index(value):
    mask = np.ones(N)
    mask[3] = value
    with pytest.raises(afckf.Error, match=r"^eval_mask\[3\] = .* is not a flag: give bool, or numbers 0 and 1$"):
        afckf.metrics(TEN_DEG, IDENTITY, mask)
    f = afckf.Filter("madgwick")
    gyr, acc = np.zeros((N, 3)), np.tile([0.0, 0.0, 9.81], (N, 1))
    mag = np.tile([0.0, 20.0, -40.0], (N, 1))
    with pytest.raises(afckf.Error, match=r"^mag_fresh\[3\] = .* is not a flag"):
        f.run(gyr, acc, mag, mask)


def test_flags_of_0_and_1_and_bools_are_accepted():
    mask = np.array([0, 1, 1, 1, 1, 1, 1, 1])
    assert afckf.metrics(TEN_DEG, IDENTITY, mask)["samples"] == N - 1
    assert afckf.metrics(TEN_DEG, IDENTITY, mask.astype(float))["samples"] == N - 1
    assert afckf.metrics(TEN_DEG, IDENTITY, mask.astype(bool))["samples"] == N - 1


@pytest.mark.parametrize("row,text", [([0.0, 0.0, 0.0, 0.0], "has norm 0"), ([2.0, 0.0, 0.0, 0.0], "has norm 2")])
def test_zero_or_non_unit_quaternions_raise_naming_the_array_and_row(row, text):
    bad = IDENTITY.copy()
    bad[4] = row
    with pytest.raises(afckf.Error, match=r"^q_est\[4\] = \(.*\) " + text + ": expected a unit quaternion"):
        afckf.metrics(bad, IDENTITY)
    with pytest.raises(afckf.Error, match=r"^q_ref\[4\] = \(.*\) " + text + ": expected a unit quaternion"):
        afckf.metrics(IDENTITY, bad)
    # A reference that is not finite is an error too (an estimate that is not finite fails).
    nan_ref = IDENTITY.copy()
    nan_ref[6] = np.nan
    with pytest.raises(afckf.Error, match=r"^q_ref\[6\] = \(nan, nan, nan, nan\) is not finite"):
        afckf.metrics(IDENTITY, nan_ref)
    # Rows that are not marked are not scored, hence not checked (a trial's truth may be NaN
    # where its eval mask is false).
    mask = np.ones(N, dtype=bool)
    mask[4] = mask[6] = False
    assert afckf.metrics(bad, nan_ref, mask)["status"] == "ok"
