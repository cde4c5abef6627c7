"""afckf.__version__ is CMakeLists.txt's project version, as `afckf --version` reports it;
afckf.__commit__ is a commit of this repository (or "unknown" outside git)."""

import re
import shutil
import subprocess

import afckf
from conftest import SOURCE_DIR, run_cli


def project_version():
    text = (SOURCE_DIR / "CMakeLists.txt").read_text()
    (version,) = re.findall(r"^project\(\s*afckf\s+VERSION\s+([0-9.]+)", text, re.M)
    return version


def test_version_is_the_cmake_project_version_and_the_command_line_s():
    assert afckf.__version__ == project_version()
    assert run_cli("--version").stdout.split()[:2] == ["afckf", afckf.__version__]


def test_commit_names_a_commit_of_the_source():
    match = re.fullmatch(r"([0-9a-f]{7,40})(\+dirty)?|unknown", afckf.__commit__)
    assert match, afckf.__commit__
    if match.group(1) and shutil.which("git"):
        found = subprocess.run(["git", "-C", str(SOURCE_DIR), "cat-file", "-e", f"{match.group(1)}^{{commit}}"],
                               capture_output=True)
        assert found.returncode == 0, f"{afckf.__commit__} is no commit of {SOURCE_DIR}"
