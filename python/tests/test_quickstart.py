"""The examples of python/examples run; the README's Python example is quickstart.py, verbatim."""

import os
import pathlib
import re
import subprocess
import sys

import pytest

from conftest import SOURCE_DIR, broad_file

EXAMPLE = SOURCE_DIR / "python" / "examples" / "quickstart.py"


def run_example(*args):
    result = subprocess.run([sys.executable, str(EXAMPLE), *map(str, args)], capture_output=True, text=True,
                            env=os.environ)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert [line.split(":")[0].split()[-1] for line in lines] == ["madgwick", "afckf"], result.stdout
    return lines


def test_readme_includes_the_quickstart_example_verbatim():
    readme = (SOURCE_DIR / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert EXAMPLE.read_text() in blocks


def test_quickstart_example_runs_on_a_simulated_flight():
    run_example()


@pytest.mark.broad
def test_quickstart_example_runs_on_a_broad_trial():
    lines = run_example(broad_file())
    assert all(line.startswith(pathlib.Path(broad_file()).stem) for line in lines)


def test_throughput_example_prints_a_row_per_filter():
    result = subprocess.run([sys.executable, str(SOURCE_DIR / "python" / "examples" / "throughput.py"), "--filters",
                             "madgwick,vqf", "--repetitions", "1", "--duration", "5"],
                            capture_output=True, text=True, env=os.environ)
    assert result.returncode == 0, result.stderr
    rows = [line for line in result.stdout.splitlines() if line.startswith("| madgwick") or line.startswith("| vqf")]
    assert len(rows) == 2, result.stdout
