"""What a filter is given from Python means what it means from the command line: a
magnetometer reading given is used (has_mag describes, use_magnetometer switches), and a q0
given is the attitude at the first sample, held by every filter."""

import numpy as np
import pytest

import afckf
from conftest import broad_file


def heading_deg(q_est, q_ref):
    """BROAD heading error per row, degrees: the rotation about the vertical between them."""
    w1, x1, y1, z1 = q_est.T
    w2, x2, y2, z2 = (q_ref * np.array([1, -1, -1, -1])).T
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    z = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    return np.degrees(2 * np.arctan(np.abs(z) / np.abs(w)))


@pytest.mark.broad
def test_vqf_given_a_magnetometer_uses_it_whatever_the_sensor_says():
    # Before, Filter("vqf", imu_rate_hz=fs).run(gyr, acc, mag) ran as 6D (heading 3.53 deg on
    # trial 15 against 2.26 with the trial's sensor), since has_mag defaults to False.
    trial = afckf.read_trial(str(broad_file("15_undisturbed_fast_translation_A")))
    fs = trial["sensor"]["imu_rate_hz"]
    args = (trial["gyr"], trial["acc"], trial["mag"])
    by_rate = afckf.Filter("vqf", imu_rate_hz=fs).run(*args, mag_fresh=trial["mag_fresh"])
    by_sensor = afckf.Filter("vqf", sensor=trial["sensor"]).run(*args, mag_fresh=trial["mag_fresh"])
    # The magnetometer at the IMU rate (BROAD's) is what a sensor without mag_rate_hz assumes,
    # and vqf reads nothing else of the sensor description: bitwise the same estimates.
    assert np.array_equal(by_rate, by_sensor)
    six_d = afckf.Filter("vqf", imu_rate_hz=fs, params={"use_magnetometer": False}).run(*args)
    assert not np.array_equal(six_d, by_sensor)


def test_every_filter_uses_a_magnetometer_given_without_has_mag():
    sim = afckf.simulate("handheld", seed=2, duration=20)
    for name in [f["name"] for f in afckf.filters()]:
        described = afckf.Filter(name, sensor=sim["sensor"])
        bare = dict(sim["sensor"], has_mag=False)
        undescribed = afckf.Filter(name, sensor=bare)
        args = (sim["gyr"], sim["acc"], sim["mag"])
        a = described.run(*args, mag_fresh=sim["mag_fresh"], t=sim["t"])
        b = undescribed.run(*args, mag_fresh=sim["mag_fresh"], t=sim["t"])
        assert np.array_equal(a, b), name


def test_every_filter_holds_a_given_start_on_a_static_recording():
    # A tilted, headed body at rest with a quiet sensor: one sample's measurement is 0.06 deg
    # off, which is where a filter that re-started from its first samples landed at once
    # (roetenberg 0.11, vqf and mekf 0.06 before). Every filter given q0 is within 0.01 deg at
    # the first sample (accmag has no state: its estimate is the measurement), and within
    # 0.1 deg over the first 20 samples, except madgwick: its gradient step has the fixed
    # length 2 beta dt (0.057 deg at 200 Hz) whatever the error, so at rest it wanders by that
    # much per sample from the second sample on (0.13 deg within these 20): its floor, not its
    # start.
    rng = np.random.default_rng(5)
    n, fs = 200, 200.0
    half = np.radians([20.0, -10.0, 35.0]) / 2  # roll, pitch, yaw (Z-Y-X)
    cr, cp, cy = np.cos(half)
    sr, sp, sy = np.sin(half)
    q = np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                  cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])
    w, x, y, z = q
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])  # body -> ENU
    acc = r.T @ np.array([0.0, 0.0, 9.80665]) + rng.normal(0, 0.005, (n, 3))
    mag = r.T @ np.array([0.0, 19.06, -45.13]) + rng.normal(0, 0.05, (n, 3))
    gyr = rng.normal(0, np.radians(0.05), (n, 3))
    truth = np.tile(q, (n, 1))
    for name in [f["name"] for f in afckf.filters()]:
        if name == "accmag":
            continue
        est = afckf.Filter(name, imu_rate_hz=fs).run(gyr, acc, mag, q0=q)
        total = np.degrees(2 * np.arccos(np.minimum(1.0, np.abs(np.sum(est * truth, axis=1)))))
        assert total[0] <= 0.01, name
        if name != "madgwick":
            assert total[:20].max() <= 0.1, name
            assert heading_deg(est[:20], truth[:20]).max() <= 0.1, name
