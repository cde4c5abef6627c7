"""Filter.run and metrics() against `afckf eval` on the same trial: equal bit for bit (==)."""

import numpy as np
import pytest

import afckf
from conftest import broad_file, cli_eval

FILTERS = ("madgwick", "afckf", "vqf")
SIM_SCENARIO, SIM_SEED, SIM_DURATION = "damaged-rotor", 3, 12


def run_like_eval(trial, name):
    """What `afckf eval --filter NAME --init first` runs: the default parameters, the trial's
    sensor description, the initial attitude from the first sample (q0=None)."""
    f = afckf.Filter(name, sensor=trial["sensor"])
    return f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"], trial["t"])


def check_trial(trial, data, tmp_path):
    metrics, estimates = cli_eval(data, FILTERS, tmp_path)
    for name in FILTERS:
        q = run_like_eval(trial, name)
        expected = np.array(estimates[(trial["name"], name)])
        assert q.shape == expected.shape
        # Bitwise: the CSV's shortest round-trip decimals read back to the exact doubles.
        mismatch = np.flatnonzero((q != expected).any(axis=1))
        assert mismatch.size == 0, f"{name}: first differing sample {mismatch[:1]}: {q[mismatch[:1]]} vs " \
                                   f"{expected[mismatch[:1]]}"
        assert afckf.metrics(q, trial["truth"], trial["eval"]) == metrics[(trial["name"], name)], name


@pytest.mark.broad
def test_run_and_metrics_equal_eval_bitwise_on_a_broad_trial(tmp_path):
    path = broad_file()
    check_trial(afckf.read_trial(path), path, tmp_path)


def test_run_and_metrics_equal_eval_bitwise_on_a_simulated_flight(tmp_path):
    trial = afckf.simulate(SIM_SCENARIO, SIM_SEED, duration=SIM_DURATION)
    check_trial(trial, f"sim:{SIM_SCENARIO}:{SIM_SEED}:{SIM_DURATION}", tmp_path)


def test_run_and_metrics_equal_eval_bitwise_on_a_simulated_csv_read_back(tmp_path):
    # The same flight through `afckf simulate` and read_trial: the CSV reader's path.
    csv = tmp_path / "flight.csv"
    from conftest import run_cli
    run_cli("simulate", "--scenario", "healthy", "--seed", 2, "--duration", 8, "--out", csv)
    trial = afckf.read_trial(csv)
    assert trial["name"] == "flight"
    check_trial(trial, csv, tmp_path)


def test_simulate_gives_the_flight_of_afckf_simulate(tmp_path):
    from conftest import run_cli
    csv = tmp_path / "flight.csv"
    run_cli("simulate", "--scenario", "healthy", "--seed", 2, "--duration", 8, "--set", "gust_sigma_m_s=0.5",
            "--out", csv)
    written = afckf.read_trial(csv)
    made = afckf.simulate("healthy", 2, duration=8, gust_sigma_m_s=0.5)
    for key in ("t", "gyr", "acc", "mag", "mag_fresh", "truth", "eval"):
        assert np.array_equal(written[key], made[key]), key
    assert written["sensor"] == made["sensor"]
    truth_ini = (tmp_path / "flight.truth.ini").read_text()
    constants = dict(line.split(" = ") for line in truth_ini.splitlines() if line and not line.startswith("#"))
    assert {k: float(v) for k, v in constants.items()} == made["truth_constants"]


def test_update_one_sample_at_a_time_equals_run():
    trial = afckf.simulate("damaged-rotor", 1, duration=2)
    f = afckf.Filter("afckf", sensor=trial["sensor"])
    batch = f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"], trial["t"])
    f.reset(batch[0])  # any start: then compare against run from the same q0
    q0 = f.attitude.copy()
    expected = f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"], trial["t"], q0=q0)
    f.reset(q0)
    stepped = np.array([f.update(g, a, m, bool(fr), t)
                        for g, a, m, fr, t in zip(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"],
                                                  trial["t"])])
    assert np.array_equal(stepped, expected)
    assert np.array_equal(f.attitude, expected[-1])


def test_default_time_stamps_are_sample_index_over_imu_rate():
    trial = afckf.simulate("damaged-rotor", 1, duration=2)
    rate = trial["sensor"]["imu_rate_hz"]
    f = afckf.Filter("vqf", sensor=trial["sensor"])
    implicit = f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"])
    explicit = f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"],
                     np.arange(len(trial["t"])) / rate)
    assert np.array_equal(implicit, explicit)


def test_run_accepts_lists_float32_and_non_contiguous_arrays():
    trial = afckf.simulate("damaged-rotor", 1, duration=3)
    f = afckf.Filter("madgwick", imu_rate_hz=trial["sensor"]["imu_rate_hz"])
    gyr = np.asfortranarray(trial["gyr"])
    reference = f.run(trial["gyr"], trial["acc"])
    assert np.array_equal(f.run(gyr, trial["acc"]), reference)
    assert np.array_equal(f.run(trial["gyr"].tolist(), trial["acc"].tolist()), reference)
    f32 = f.run(trial["gyr"].astype(np.float32), trial["acc"].astype(np.float32))
    assert f32.shape == reference.shape and np.allclose(f32, reference, atol=1e-3)


def test_metrics_of_no_evaluated_sample_raise():
    q = np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
    with pytest.raises(ValueError, match="no samples marked for evaluation"):
        afckf.metrics(q, q, np.zeros(3, dtype=bool))
