"""afckf.errors: core's per-sample error angles, against attitudes built with a known offset
(closed-form errors), and against metrics() (their RMS and variance over the mask)."""

import math

import numpy as np
import pytest

import afckf


def qmul(a, b):
    """Hamilton product of (N, 4) w, x, y, z arrays (written here, independent of the module)."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.column_stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def axis_rotation(axis, deg):
    """(N, 4) quaternions of rotations by DEG (scalar or (N,)) about axis 0, 1 or 2 (x, y, z)."""
    half = np.radians(np.atleast_1d(deg)) / 2
    q = np.zeros((half.size, 4))
    q[:, 0] = np.cos(half)
    q[:, 1 + axis] = np.sin(half)
    return q


def euler_truth(n, seed=1, max_pitch_deg=80.0):
    """(yaw, pitch, roll) deg and the Z-Y-X attitudes qz(yaw) qy(pitch) qx(roll): yaw evenly over
    (-179, 179) deg, pitch and roll random, pitch kept off +-90 deg, where Z-Y-X is singular."""
    rng = np.random.default_rng(seed)
    yaw, pitch, roll = np.linspace(-179, 179, n), rng.uniform(-max_pitch_deg, max_pitch_deg, n), rng.uniform(-179, 179, n)
    return (yaw, pitch, roll), qmul(qmul(axis_rotation(2, yaw), axis_rotation(1, pitch)), axis_rotation(0, roll))


# Round-off bounds, deg: the angles are exact up to ~1e-13 deg, but an angle from acos of a
# value next to 1 (an inclination of 0) is only as good as sqrt(2 eps) rad, about 1e-6 deg.
TIGHT, NEAR_ZERO_ACOS = 1e-9, 1e-5


def test_keys_and_shapes():
    _, q = euler_truth(7)
    e = afckf.errors(q, q)
    assert list(e) == ["total", "heading", "inclination", "roll", "pitch", "yaw"]
    assert all(v.shape == (7,) and v.dtype == np.float64 for v in e.values())


def test_rotation_about_earth_z_is_heading_and_yaw_only():
    (yaw, _, _), truth = euler_truth(200)
    est = qmul(axis_rotation(2, np.full(200, 10.0)), truth)
    e = afckf.errors(est, truth)
    np.testing.assert_allclose(e["total"], 10, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["heading"], 10, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["inclination"], 0, atol=NEAR_ZERO_ACOS, rtol=0)
    # Z-Y-X: an earth-frame z rotation adds to the yaw alone.
    np.testing.assert_allclose(e["yaw"], 10, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["roll"], 0, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["pitch"], 0, atol=TIGHT, rtol=0)
    assert (yaw > 170).any(), "some truth yaw is wrapped past 180 by the offset"


def test_errors_are_estimate_minus_reference_wrapped():
    _, truth = euler_truth(50, seed=2)
    est = qmul(axis_rotation(2, np.full(50, -10.0)), truth)
    e = afckf.errors(est, truth)
    np.testing.assert_allclose(e["yaw"], -10, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["heading"], 10, atol=TIGHT, rtol=0)  # an angle: no sign
    # 175 deg -> 185 deg is an error of +10 deg, not -350 deg.
    ref = axis_rotation(2, [175.0, -175.0])
    e = afckf.errors(axis_rotation(2, [-175.0, 175.0]), ref)
    np.testing.assert_allclose(e["yaw"], [10, -10], atol=TIGHT, rtol=0)


def test_rotation_about_earth_x_is_inclination_only():
    _, truth = euler_truth(100, seed=3)
    e = afckf.errors(qmul(axis_rotation(0, np.full(100, 5.0)), truth), truth)
    np.testing.assert_allclose(e["total"], 5, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["inclination"], 5, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["heading"], 0, atol=TIGHT, rtol=0)


def test_body_x_rotation_at_zero_pitch_is_roll_only():
    (_, _, roll), _ = euler_truth(100, seed=4)
    yaw = np.linspace(-170, 170, 100)
    truth = qmul(axis_rotation(2, yaw), axis_rotation(0, roll))
    e = afckf.errors(qmul(truth, axis_rotation(0, np.full(100, 7.0))), truth)
    np.testing.assert_allclose(e["roll"], 7, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["pitch"], 0, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["yaw"], 0, atol=TIGHT, rtol=0)
    np.testing.assert_allclose(e["total"], 7, atol=TIGHT, rtol=0)


def test_the_sign_of_a_quaternion_does_not_matter():
    _, truth = euler_truth(30, seed=5)
    est = qmul(axis_rotation(1, np.linspace(-40, 40, 30)), truth)
    a, b = afckf.errors(est, truth), afckf.errors(-est, truth)
    for key in a:
        np.testing.assert_allclose(a[key], b[key], atol=TIGHT, rtol=0, err_msg=key)

# errors() key -> the metric (metric_fields' name, the CSV's column) that is its RMS.
RMS_OF = {"roll": "roll_rms_deg", "pitch": "pitch_rms_deg", "yaw": "yaw_rms_deg", "total": "total_rmse_deg",
          "heading": "heading_rmse_deg", "inclination": "inclination_rmse_deg"}


def test_rms_and_variance_over_the_mask_equal_metrics():
    trial = afckf.simulate("damaged-rotor", 2, duration=10)
    q = afckf.Filter("madgwick", sensor=trial["sensor"]).run(trial["gyr"], trial["acc"], trial["mag"],
                                                            trial["mag_fresh"], trial["t"])
    mask = trial["eval"].copy()
    mask[: len(mask) // 3] = False  # a mask that leaves samples out
    e = afckf.errors(q, trial["truth"])
    m = afckf.metrics(q, trial["truth"], mask)
    assert m["samples"] == mask.sum()
    # The same per-sample values summed in another order (numpy's pairwise sum against core's
    # sequential one): equal to round-off, 1e-12 relative.
    for key, metric in RMS_OF.items():
        rms = math.sqrt(np.mean(e[key][mask] ** 2))
        assert m[metric] == pytest.approx(rms, rel=1e-12, abs=0), key
    for key in ("roll", "pitch", "yaw"):
        assert m[f"{key}_var_deg2"] == pytest.approx(np.var(e[key][mask]), rel=1e-9, abs=0), key


def test_a_row_that_is_not_finite_gives_nan_and_one_not_unit_raises():
    _, q = euler_truth(4, seed=6)
    est = q.copy()
    est[1] = np.nan
    ref = q.copy()
    ref[2, 0] = np.inf
    e = afckf.errors(est, ref)
    for key, v in e.items():
        assert np.isnan(v[1]) and np.isnan(v[2]), key  # no 0 from acos(min(1, NaN))
        assert np.isfinite(v[[0, 3]]).all(), key
    bad = q.copy()
    bad[3] *= 1.1
    with pytest.raises(afckf.Error, match=r"^q_est\[3\] = .* has norm 1\.1"):
        afckf.errors(bad, q)
    with pytest.raises(afckf.Error, match=r"^q_ref\[3\] = .* has norm 1\.1"):
        afckf.errors(q, bad)
    with pytest.raises(ValueError, match=r"^q_ref: expected shape \(4, 4\), got \(3, 4\)$"):
        afckf.errors(q, q[:3])


def test_metric_fields_name_the_metrics_keys_and_the_csv_columns(tmp_path):
    names = [f["name"] for f in afckf.metric_fields()]
    q = np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
    assert list(afckf.metrics(q, q)) == ["status", "samples", "failed_samples", *names]
    assert set(RMS_OF.values()) | {f"{a}_var_deg2" for a in ("roll", "pitch", "yaw")} == set(names)
    assert all(f["unit"] == f["name"].rsplit("_", 1)[1] and f["meaning"] for f in afckf.metric_fields())
    # The command line's CSV has the same columns in the same order.
    from conftest import run_cli
    header = run_cli("eval", "--filter", "madgwick", "--format", "csv").stdout.splitlines()[0].split(",")
    assert [c for c in header if c in names] == names
