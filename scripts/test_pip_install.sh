#!/usr/bin/env bash
# The Python module as a user installs it, offline: a fresh virtual environment that sees
# Debian's packages (NumPy, setuptools' wheel), `pip install --no-build-isolation --no-index .`
# from the source folder, then, from outside the source folder, the module is imported from
# the environment, its version must be CMakeLists.txt's project version, and one filter runs
# on a simulated flight.
#
#   scripts/test_pip_install.sh     (AFCKF_PYTHON: the interpreter, default /usr/bin/python3;
#                                    AFCKF_JOBS: build jobs, default nproc)
#
# The CMake build folder is a new one each time (nothing of an earlier install is reused but
# ccache's objects): build-pip-test.XXXXXX in the source folder, at the depth of build/, so
# that ccache (base_dir) finds the objects of build/'s compilations. It is removed at the end.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
python=${AFCKF_PYTHON:-/usr/bin/python3}
export AFCKF_JOBS=${AFCKF_JOBS:-$(nproc)}
export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1
version=$(sed -nE 's/^project\(afckf VERSION ([0-9.]+).*/\1/p' "$here/CMakeLists.txt")
[[ -n $version ]] || { echo "test_pip_install: no project(afckf VERSION ...) in CMakeLists.txt" >&2; exit 1; }

scratch=$(mktemp -d "${TMPDIR:-/tmp}/afckf-pip.XXXXXX")
export AFCKF_PIP_BUILD_DIR
AFCKF_PIP_BUILD_DIR=$(mktemp -d "$here/build-pip-test.XXXXXX")
trap 'rm -rf "$scratch" "$AFCKF_PIP_BUILD_DIR"' EXIT
start=$(date +%s)

"$python" -m venv --system-site-packages "$scratch/venv"
# Offline: no index (--no-index) and the build's setuptools the environment's own
# (--no-build-isolation); a build with isolation would fetch setuptools from the index.
(cd "$here" && "$scratch/venv/bin/python" -m pip install --no-build-isolation --no-index . >"$scratch/pip.log" 2>&1) || {
  echo "test_pip_install: pip install failed:" >&2
  tail -n 60 "$scratch/pip.log" >&2
  exit 1
}
built=$(date +%s)

# From outside the source folder, with nothing on PYTHONPATH: the installed module or none.
cd "$scratch"
env -u PYTHONPATH "$scratch/venv/bin/python" - "$version" "$scratch/venv" <<'EOF'
import pathlib
import sys

import numpy as np

import afckf

version, venv = sys.argv[1], pathlib.Path(sys.argv[2]).resolve()
package = pathlib.Path(afckf.__file__).resolve().parent
assert venv in package.parents, f"afckf imported from {package}, not from the environment {venv}"
assert afckf.__version__ == version, f"afckf.__version__ {afckf.__version__!r}, CMakeLists.txt says {version!r}"
for name in ("__init__.pyi", "py.typed"):
    assert (package / name).is_file(), f"{name} not installed beside the module"
trial = afckf.simulate("damaged-rotor", seed=1, duration=5)
q = afckf.Filter("afckf", sensor=trial["sensor"]).run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"],
                                                      trial["t"])
assert q.shape == (len(trial["t"]), 4) and np.isfinite(q).all()
m = afckf.metrics(q, trial["truth"], trial["eval"])
assert m["status"] == "ok" and m["samples"] > 0, m
print(f"afckf {afckf.__version__} (commit {afckf.__commit__}) from {package}: {m['samples']} samples scored")
EOF
# The source folder keeps no egg-info (setup.py puts setuptools' folders below the build folder).
if compgen -G "$here/*.egg-info" >/dev/null; then
  echo "test_pip_install: pip left $(echo "$here"/*.egg-info) in the source folder" >&2
  exit 1
fi
echo "pip install: $((built - start)) s (venv, configure, build of the module's target with $AFCKF_JOBS jobs," \
     "install); import and check: $(($(date +%s) - built)) s"
