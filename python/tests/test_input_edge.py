"""The module's input edge: time stamps are checked as the CSV reader checks them, and a
magnetometer unit (sensor['mag_unit']) is converted to the µT every filter assumes."""

import numpy as np
import pytest

import afckf

N = 6
GYR = np.zeros((N, 3))
ACC = np.tile([0.0, 0.0, 9.81], (N, 1))

# µT per unit: 1 G = 100 µT, 1 nT = 1e-3 µT, 1 mT = 1000 µT; normalised: mag_norm_uT.
UNITS = [
    ({"mag_unit": "gauss"}, 100.0),
    ({"mag_unit": "G"}, 100.0),
    ({"mag_unit": "nT"}, 1e-3),
    ({"mag_unit": "mT"}, 1000.0),
    ({"mag_unit": "normalised", "mag_norm_uT": 48.5}, 48.5),
    ({"mag_unit": "normalized", "mag_norm_uT": 48.5}, 48.5),
]


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_update_refuses_a_stamp_that_is_not_finite(bad):
    f = afckf.Filter("madgwick")
    with pytest.raises(afckf.Error, match=r"^t \(update 0 since reset\): time stamp (nan|inf|-inf) is not finite$"):
        f.update([0, 0, 0], [0, 0, 9.81], t=bad)
    f.update([0, 0, 0], [0, 0, 9.81], t=0.0)
    with pytest.raises(ValueError, match=r"^t \(update 1 since reset\): time stamp .* is not finite$"):
        f.update([0, 0, 0], [0, 0, 9.81], t=bad)


def test_update_refuses_a_stamp_not_after_the_previous_one_since_reset():
    f = afckf.Filter("madgwick")
    f.update([0, 0, 0], [0, 0, 9.81], t=1.0)
    f.update([0, 0, 0], [0, 0, 9.81], t=1.01)
    with pytest.raises(afckf.Error, match=r"^t \(update 2 since reset\): time 1\.01 is not after the previous 1\.01 "
                                          r"\(must strictly increase\)$"):
        f.update([0, 0, 0], [0, 0, 9.81], t=1.01)
    with pytest.raises(afckf.Error, match=r"time 0\.5 is not after the previous 1\.01"):
        f.update([0, 0, 0], [0, 0, 9.81], t=0.5)
    # A refused sample is not consumed: the next good stamp follows the last accepted one.
    f.update([0, 0, 0], [0, 0, 9.81], t=1.02)
    # Default stamps (updates since reset / imu_rate_hz) are held to the same rule.
    with pytest.raises(afckf.Error, match=r"^t \(update 3 since reset, the default .*\): time 0\.03 is not after"):
        f.update([0, 0, 0], [0, 0, 9.81])
    # After reset the stamps start again; run() leaves its last stamp as the previous one.
    f.reset()
    f.update([0, 0, 0], [0, 0, 9.81], t=0.0)
    f.run(GYR, ACC, t=np.arange(N) * 0.01 + 5.0)
    with pytest.raises(afckf.Error, match=r"time 5\.05 is not after the previous 5\.05"):
        f.update([0, 0, 0], [0, 0, 9.81], t=5.05)
    f.update([0, 0, 0], [0, 0, 9.81], t=5.06)


@pytest.mark.parametrize("index,value,message", [
    (0, np.nan, r"^t\[0\]: time stamp nan is not finite$"),
    (3, np.nan, r"^t\[3\]: time stamp nan is not finite$"),
    (5, np.inf, r"^t\[5\]: time stamp inf is not finite$"),
    (2, 0.01, r"^t\[2\]: time 0\.01 is not after the previous 0\.01 \(must strictly increase\)$"),
    (4, 0.0, r"^t\[4\]: time 0 is not after the previous 0\.03"),
])
def test_run_refuses_stamps_that_are_not_finite_or_not_increasing(index, value, message):
    t = np.arange(N) * 0.01
    t[index] = value
    f = afckf.Filter("madgwick")
    with pytest.raises(afckf.Error, match=message):
        f.run(GYR, ACC, t=t)


def test_a_trial_dict_with_bad_stamps_is_refused_naming_the_trial_and_index():
    trial = {"name": "hand", "gyr": GYR, "acc": ACC, "truth": np.tile([1.0, 0, 0, 0], (N, 1)),
             "t": np.array([0, 0.01, 0.02, 0.02, 0.04, 0.05])}
    with pytest.raises(afckf.Error, match=r"^hand: t\[3\]: time 0\.02 is not after the previous 0\.02"):
        afckf.tune("madgwick", [trial], max_evals=2)


def flight():
    return afckf.simulate("healthy", 2, duration=4)


def in_unit(trial, unit_keys, factor):
    """The sensor dict and readings of `trial` (µT) in a unit of `factor` µT, and their µT twin:
    those values multiplied back by `factor`, as the module must (a double product each)."""
    s = dict(trial["sensor"])
    sensor = dict(s, mag_noise=s["mag_noise"] / factor, field_norm=s["field_norm"] / factor,
                  earth_field_enu=tuple(np.array(s["earth_field_enu"]) / factor), **unit_keys)
    mag = trial["mag"] / factor
    twin = dict(s, mag_noise=sensor["mag_noise"] * factor, field_norm=sensor["field_norm"] * factor,
                earth_field_enu=tuple(np.array(sensor["earth_field_enu"]) * factor))
    return sensor, mag, twin, mag * factor


@pytest.mark.parametrize("unit_keys,factor", UNITS)
def test_filter_converts_the_sensors_unit_to_uT_for_every_filter_bit_for_bit(unit_keys, factor):
    trial = flight()
    assert trial["sensor"]["mag_noise"] > 0 and trial["sensor"]["field_norm"] > 40  # all converted
    sensor, mag, twin, twin_mag = in_unit(trial, unit_keys, factor)
    for info in afckf.filters():
        name = info["name"]
        f, g = afckf.Filter(name, sensor=sensor), afckf.Filter(name, sensor=twin)
        assert f.sensor == g.sensor, name
        assert f.sensor["mag_unit"] == "uT"
        assert f.params == g.params, name  # sigmas taken from the sensor description: µT
        q = f.run(trial["gyr"], trial["acc"], mag, trial["mag_fresh"], trial["t"])
        r = g.run(trial["gyr"], trial["acc"], twin_mag, trial["mag_fresh"], trial["t"])
        assert np.array_equal(q, r), name
        # update() converts as run() does.
        f.reset(q[9]), g.reset(q[9])
        for i in range(10, 20):
            a = f.update(trial["gyr"][i], trial["acc"][i], mag[i], trial["mag_fresh"][i], trial["t"][i])
            b = g.update(trial["gyr"][i], trial["acc"][i], twin_mag[i], trial["mag_fresh"][i], trial["t"][i])
            assert np.array_equal(a, b), name


def test_the_unit_matters_so_the_comparison_above_can_fail():
    # Gauss readings taken as µT (what a label that nothing converts did): the AFCKF, whose
    # field tolerance is mag_sigma_uT, then gives other estimates than on the µT recording.
    trial = flight()
    sensor, mag, twin, twin_mag = in_unit(trial, {"mag_unit": "gauss"}, 100.0)
    unlabelled = {k: v for k, v in sensor.items() if k != "mag_unit"}
    args = (trial["gyr"], trial["acc"])
    q = afckf.Filter("afckf", sensor=unlabelled).run(*args, mag, trial["mag_fresh"], trial["t"])
    r = afckf.Filter("afckf", sensor=twin).run(*args, twin_mag, trial["mag_fresh"], trial["t"])
    assert not np.array_equal(q, r)


def test_unknown_or_incomplete_units_raise_naming_the_key_and_the_accepted_units():
    with pytest.raises(afckf.Error, match=r"^sensor key mag_unit 'furlong' is not a magnetometer unit; accepted: uT "
                                          r"\(the default\), gauss \(also G\), nT, mT, normalised"):
        afckf.Filter("madgwick", sensor={"mag_unit": "furlong"})
    with pytest.raises(afckf.Error, match=r"needs mag_norm_uT"):
        afckf.Filter("madgwick", sensor={"mag_unit": "normalised"})
    with pytest.raises(afckf.Error, match=r"mag_norm_uT = -2 must be a positive finite number"):
        afckf.Filter("madgwick", sensor={"mag_unit": "normalised", "mag_norm_uT": -2})
    with pytest.raises(afckf.Error, match=r"only for mag_unit = normalised"):
        afckf.Filter("madgwick", sensor={"mag_unit": "gauss", "mag_norm_uT": 50})
    with pytest.raises(afckf.Error, match=r"'mag_unit' must be a str"):
        afckf.Filter("madgwick", sensor={"mag_unit": 100})


def test_read_trial_converts_a_gauss_csv_to_uT(tmp_path):
    rows = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n0,0,0,0,0,0,9.8,0.1,0.2,-0.4\n" \
           "0.01,0,0,0,0,0,9.8,0.1,0.2,-0.4\n"
    path = tmp_path / "gauss.csv"
    path.write_text("# mag_unit = gauss\n# mag_noise = 0.004\n# earth_field_n = 0.2\n" + rows)
    trial = afckf.read_trial(path)
    assert trial["sensor"]["mag_unit"] == "uT"
    assert np.array_equal(trial["mag"][0], np.array([0.1, 0.2, -0.4]) * 100.0)
    assert trial["sensor"]["mag_noise"] == 0.004 * 100.0
    assert trial["sensor"]["earth_field_enu"] == (0.0, 0.2 * 100.0, 0.0)
    assert trial["sensor"]["field_norm"] == 0.2 * 100.0
    bad = tmp_path / "bad.csv"
    bad.write_text("# mag_unit = furlong\n" + rows)
    with pytest.raises(afckf.InputError, match=r"bad\.csv:1: header key mag_unit 'furlong'"):
        afckf.read_trial(bad)


def test_a_trial_dict_in_gauss_tunes_as_its_uT_twin():
    trial = flight()
    sensor, mag, twin, twin_mag = in_unit(trial, {"mag_unit": "gauss"}, 100.0)
    gauss = dict(trial, sensor=sensor, mag=mag)
    uT = dict(trial, sensor=twin, mag=twin_mag)
    a = afckf.tune("afckf", [gauss], max_evals=3, seed=1, threads=1)
    b = afckf.tune("afckf", [uT], max_evals=3, seed=1, threads=1)
    assert a["initial_train"] == b["initial_train"]
    assert [e["objective"] for e in a["trace"]] == [e["objective"] for e in b["trace"]]
    assert a["best"] == b["best"]
