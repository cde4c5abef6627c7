"""The README's Python example is python/examples/quickstart.py, verbatim, and it runs."""

import os
import pathlib
import re
import subprocess
import sys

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


def test_quickstart_example_runs_on_a_broad_trial():
    lines = run_example(broad_file())
    assert all(line.startswith(pathlib.Path(broad_file()).stem) for line in lines)
