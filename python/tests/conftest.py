"""Shared helpers of the afckf Python tests: the command line to compare against, the BROAD
data, and readers of what the command line writes.

ctest sets PYTHONPATH (the module), AFCKF_CLI (the afckf executable) and AFCKF_SOURCE_DIR."""

import csv
import json
import os
import pathlib
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("AFCKF_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))

# The smallest BROAD trial (about 3 MB), so the comparisons stay quick.
BROAD_TRIAL = "36_disturbed_attached_magnet_5cm"


def pytest_configure(config):
    config.addinivalue_line("markers", "broad: reads the BROAD trials of the shared folder (ctest runs these apart)")


_skipped = []


def pytest_runtest_logreport(report):
    if report.skipped:
        _skipped.append(report.nodeid)


def pytest_sessionfinish(session, exitstatus):
    # As the C++ tests do under ctest (tests/CMakeLists.txt): a run whose tests passed but
    # skipped some for want of data exits with AFCKF_SKIP_EXIT_CODE, which ctest reports as
    # skipped rather than passed.
    code = os.environ.get("AFCKF_SKIP_EXIT_CODE")
    if code and _skipped and exitstatus == 0:
        session.exitstatus = int(code)


def cli_path():
    cli = os.environ.get("AFCKF_CLI")
    if not cli:
        pytest.fail("AFCKF_CLI is not set: run the tests with ctest, or set it to build/experiments/afckf")
    return cli


def run_cli(*args, check=True):
    """Runs `afckf ARGS...`; returns the CompletedProcess (text)."""
    result = subprocess.run([cli_path(), *map(str, args)], capture_output=True, text=True)
    if check and result.returncode != 0:
        pytest.fail(f"afckf {' '.join(map(str, args))} failed ({result.returncode}): {result.stderr}")
    return result


def cli_error(*args):
    """The message `afckf COMMAND ...` prints after "afckf COMMAND: error: " (it must fail),
    without the pointer to --help that the command line adds to a usage error (exit 2): Python
    has no options to point to."""
    result = run_cli(*args, check=False)
    assert result.returncode != 0, f"afckf {' '.join(map(str, args))} succeeded"
    prefix = f"afckf {args[0]}: error: "
    line = result.stderr.strip().splitlines()[-1]
    assert line.startswith(prefix), result.stderr
    suffix = f" (see afckf {args[0]} --help)"
    if result.returncode == 2:
        assert line.endswith(suffix), result.stderr
        line = line[:-len(suffix)]
    return line[len(prefix):]


def broad_file(stem=BROAD_TRIAL):
    """Path of a BROAD trial; skips the test when the data are absent, or fails with
    AFCKF_REQUIRE_BROAD_DATA=1 (CI has them), as the C++ tests do (tests/test_support.hpp)."""
    # Where the command line and the C++ tests look: $AFCKF_BROAD_DIR, else the shared folder.
    broad = os.environ.get("AFCKF_BROAD_DIR")
    shared = pathlib.Path(os.environ.get("AFCKF_SHARED_DIR", SOURCE_DIR.parent / "shared"))
    path = (pathlib.Path(broad) if broad else shared / "data" / "broad") / f"{stem}.hdf5"
    if not path.is_file():
        why = f"BROAD trial {path} is absent"
        if os.environ.get("AFCKF_REQUIRE_BROAD_DATA") == "1":
            pytest.fail(f"{why}, and AFCKF_REQUIRE_BROAD_DATA=1 requires the shared data")
        pytest.skip(why)
    return path


def read_estimates(path):
    """The (N, 4) w, x, y, z quaternions of an estimates CSV of `afckf eval --estimates`. Its
    numbers are shortest round-trip decimals, so float() gives back the exact doubles."""
    with open(path, newline="") as f:
        rows = csv.reader(f)
        header = next(rows)
        columns = [header.index(c) for c in ("q_w", "q_x", "q_y", "q_z")]
        return [[float(row[c]) for c in columns] for row in rows]


def cli_eval(data, filters, out_dir):
    """`afckf eval --format json --estimates` on DATA: ({(trial, filter): metrics dict},
    {(trial, filter): estimates as a list of [w, x, y, z]}). The estimates go to a new folder
    below OUT_DIR: eval replaces its --estimates folder as a whole, and OUT_DIR may hold DATA."""
    out_dir = pathlib.Path(out_dir) / "estimates"
    result = run_cli("eval", "--data", data, "--filter", ",".join(filters), "--format", "json", "--estimates",
                     out_dir, "--threads", "2")
    metrics, estimates = {}, {}
    for row in json.loads(result.stdout)["results"]:
        key = (row.pop("trial"), row.pop("filter"))
        metrics[key] = row
        estimates[key] = read_estimates(out_dir / f"{key[0]}.{key[1]}.csv")
    return metrics, estimates
