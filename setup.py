"""pip's build of the afckf module: CMake configures and builds the module's target alone, and
the package folder it makes (afckf/: the extension as __init__, its stubs, py.typed) is copied
into the wheel. Offline: `pip install --no-build-isolation --no-index .` (pyproject.toml).

Environment:
  AFCKF_PIP_BUILD_DIR  CMake build folder (default build-pip/ in the source folder; kept
                       between installs, so a second install rebuilds only what changed)
  AFCKF_JOBS           parallel build jobs (default: the number of CPUs)
  CMAKE_ARGS           more configure arguments, e.g. -DAFCKF_NATIVE=ON
ccache is used when installed (CMAKE_CXX_COMPILER_LAUNCHER), Ninja when installed.
"""

import os
import pathlib
import re
import shlex
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent
# The parts the module needs (python/CMakeLists.txt: core, io, filters, sim, tuning); the
# others are off so the configure needs no Ceres or Google Benchmark and builds nothing more.
PARTS_OFF = ("TESTS", "BENCH", "TOOLS", "IDENTIFICATION", "FUZZERS")


def project_version():
    """CMakeLists.txt's project(afckf VERSION x.y.z): the one place of the version."""
    text = (ROOT / "CMakeLists.txt").read_text()
    match = re.search(r"^project\(\s*afckf\s+VERSION\s+([0-9][0-9.]*)", text, re.M)
    if not match:
        sys.exit("setup.py: no 'project(afckf VERSION ...)' in CMakeLists.txt")
    return match.group(1)


BUILD_DIR = pathlib.Path(os.environ.get("AFCKF_PIP_BUILD_DIR") or ROOT / "build-pip").resolve()


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build_dir = BUILD_DIR
        configure = ["cmake", "-S", str(ROOT), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
                     f"-DPython_EXECUTABLE={sys.executable}", "-DAFCKF_BUILD_PYTHON=ON"]
        configure += [f"-DAFCKF_BUILD_{part}=OFF" for part in PARTS_OFF]
        if shutil.which("ninja") and not (build_dir / "CMakeCache.txt").exists():
            configure += ["-G", "Ninja"]  # the generator can only be chosen for a new folder
        if shutil.which("ccache"):
            configure += ["-DCMAKE_C_COMPILER_LAUNCHER=ccache", "-DCMAKE_CXX_COMPILER_LAUNCHER=ccache"]
        configure += shlex.split(os.environ.get("CMAKE_ARGS", ""))
        jobs = os.environ.get("AFCKF_JOBS") or str(os.cpu_count() or 1)
        subprocess.run(configure, check=True)
        subprocess.run(["cmake", "--build", str(build_dir), "--target", "afckf_python", "-j", jobs], check=True)

        # The package folder as CMake made it, into the wheel's tree.
        built = build_dir / "python" / "afckf"
        target = pathlib.Path(self.get_ext_fullpath(ext.name))
        if not (built / target.name).is_file():
            sys.exit(f"setup.py: CMake built no {built / target.name} (found: "
                     f"{sorted(p.name for p in built.iterdir()) if built.is_dir() else 'no folder'})")
        target.parent.mkdir(parents=True, exist_ok=True)
        for name in (target.name, "__init__.pyi", "py.typed"):
            shutil.copyfile(built / name, target.parent / name)


# setuptools' own folders (its build/ and the egg-info) below BUILD_DIR too: build/ in the
# source folder is CMake's, and the source folder stays as it was.
(BUILD_DIR / "setuptools").mkdir(parents=True, exist_ok=True)
setup(
    version=project_version(),
    options={"build": {"build_base": str(BUILD_DIR / "setuptools")},
             "egg_info": {"egg_base": str(BUILD_DIR / "setuptools")}},
    # The extension is the package's __init__ (python/CMakeLists.txt); CMake lists its sources.
    ext_modules=[Extension("afckf.__init__", sources=[])],
    packages=[],  # no Python sources: the wheel holds what build_extension copies
    py_modules=[],
    cmdclass={"build_ext": CMakeBuild},
    zip_safe=False,
)
