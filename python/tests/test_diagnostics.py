"""Filter.run(..., diagnostics=True) and afckf.errors against `afckf eval --trace` on the same
trial: the same estimates, per-sample errors and diagnostic signals, bit for bit (==)."""

import csv

import numpy as np
import pytest

import afckf
from conftest import run_cli

SCENARIO, SEED, DURATION = "damaged-rotor", 3, 12
ERROR_COLUMNS = {"err_roll_deg": "roll", "err_pitch_deg": "pitch", "err_yaw_deg": "yaw", "err_total_deg": "total",
                 "err_heading_deg": "heading", "err_inclination_deg": "inclination"}
FIXED_COLUMNS = ["t", "eval", "q_w", "q_x", "q_y", "q_z", "roll_deg", "pitch_deg", "yaw_deg", *ERROR_COLUMNS]


def cli_trace(name, out_dir):
    """The columns of `afckf eval --trace` for filter NAME on the simulated flight, as float
    arrays (shortest round-trip decimals: float() gives back the exact doubles)."""
    run_cli("eval", "--data", f"sim:{SCENARIO}:{SEED}:{DURATION}", "--filter", name, "--trace", out_dir)
    (path,) = out_dir.glob(f"*.{name}.trace.csv")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {column: np.array([float(row[k]) for row in rows[1:]]) for k, column in enumerate(rows[0])}


@pytest.mark.parametrize("name", ["afckf", "vqf", "madgwick", "mekf"])
def test_diagnostics_and_errors_equal_the_trace_of_afckf_eval_bitwise(name, tmp_path):
    trace = cli_trace(name, tmp_path / "trace")
    trial = afckf.simulate(SCENARIO, SEED, duration=DURATION)
    f = afckf.Filter(name, sensor=trial["sensor"])
    q, diagnostics = f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"], trial["t"], diagnostics=True)
    assert np.array_equal(q, np.column_stack([trace[c] for c in ("q_w", "q_x", "q_y", "q_z")]))
    # The signals: the trace's columns after the fixed ones, in the same order, each equal.
    signals = [c for c in trace if c not in FIXED_COLUMNS]
    assert signals, f"{name} publishes diagnostics, so its trace has signal columns"
    assert list(diagnostics) == signals == [s["name"] for s in f.diagnostic_signals]
    for signal in signals:
        assert diagnostics[signal].shape == q[:, 0].shape
        assert np.array_equal(diagnostics[signal], trace[signal], equal_nan=True), signal
    errors = afckf.errors(q, trial["truth"])
    for column, key in ERROR_COLUMNS.items():
        assert np.array_equal(errors[key], trace[column]), key
    # Asking for diagnostics changes no estimate.
    assert np.array_equal(f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"], trial["t"]), q)


def test_diagnostic_signals_describe_each_signal_with_a_unit_and_meaning():
    signals = afckf.Filter("afckf").diagnostic_signals
    assert signals and all(set(s) == {"name", "unit", "meaning"} and s["unit"] and s["meaning"] for s in signals)


def test_a_filter_without_diagnostics_gives_an_empty_dict():
    trial = afckf.simulate(SCENARIO, SEED, duration=2)
    f = afckf.Filter("mahony", sensor=trial["sensor"])
    assert f.diagnostic_signals == []
    q, diagnostics = f.run(trial["gyr"], trial["acc"], trial["mag"], diagnostics=True)
    assert diagnostics == {} and q.shape == (len(trial["t"]), 4)


def test_diagnostics_of_an_empty_run_are_empty_arrays():
    q, diagnostics = afckf.Filter("afckf").run(np.zeros((0, 3)), np.zeros((0, 3)), diagnostics=True)
    assert q.shape == (0, 4)
    assert diagnostics and all(v.shape == (0,) for v in diagnostics.values())


def test_diagnostics_is_keyword_only():
    f = afckf.Filter("afckf")
    with pytest.raises(TypeError):
        f.run(np.zeros((2, 3)), np.zeros((2, 3)), None, None, None, None, True)
