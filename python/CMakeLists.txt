# The Python module `afckf` (pybind11) over the C++ libraries, and its pytest suite under ctest.
# Without its dependencies the configuration stops with what to install: a build that left the
# module out quietly would pass CI without the Python tests ever running.

# The interpreter: the first of Debian's /usr/bin/python3 and the python3 on PATH that imports
# NumPy. Debian's comes first because python3-dev, pybind11-dev, python3-numpy and python3-pytest
# are installed for it, while a python3 earlier on PATH (pyenv, a venv) may lack them.
# -DPython_EXECUTABLE=/path/to/python3 chooses another.
if(NOT Python_EXECUTABLE)
  find_program(AFCKF_PATH_PYTHON3 NAMES python3 NO_CACHE)
  foreach(candidate IN ITEMS /usr/bin/python3 ${AFCKF_PATH_PYTHON3})
    if(NOT EXISTS "${candidate}")
      continue()
    endif()
    execute_process(COMMAND "${candidate}" -c "import numpy" RESULT_VARIABLE no_numpy OUTPUT_QUIET ERROR_QUIET)
    if(no_numpy EQUAL 0)
      set(Python_EXECUTABLE "${candidate}" CACHE FILEPATH "Python interpreter of the afckf module (one with NumPy)")
      break()
    endif()
  endforeach()
  if(NOT Python_EXECUTABLE)
    message(FATAL_ERROR "AFCKF_BUILD_PYTHON: no python3 that imports NumPy (tried /usr/bin/python3 and "
                        "'${AFCKF_PATH_PYTHON3}'). Install python3-numpy python3-dev pybind11-dev python3-pytest "
                        "(scripts/setup.sh does), pass -DPython_EXECUTABLE=..., or configure with "
                        "-DAFCKF_BUILD_PYTHON=OFF.")
  endif()
endif()
# A given interpreter is held to the same test, so the failure is here and not in the tests.
execute_process(COMMAND "${Python_EXECUTABLE}" -c "import numpy" RESULT_VARIABLE no_numpy OUTPUT_QUIET ERROR_QUIET)
if(NOT no_numpy EQUAL 0)
  message(FATAL_ERROR "AFCKF_BUILD_PYTHON: ${Python_EXECUTABLE} cannot import NumPy (Debian: python3-numpy for "
                      "/usr/bin/python3), or configure with -DAFCKF_BUILD_PYTHON=OFF.")
endif()
message(STATUS "afckf Python module for ${Python_EXECUTABLE}")

find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
if(NOT Python_FOUND)
  message(FATAL_ERROR "AFCKF_BUILD_PYTHON: no Python headers for ${Python_EXECUTABLE} (Debian: python3-dev; "
                      "scripts/setup.sh installs it), or configure with -DAFCKF_BUILD_PYTHON=OFF.")
endif()
# Found after Python, pybind11 builds for that interpreter (its FindPython mode).
find_package(pybind11 2.6 CONFIG)
if(NOT pybind11_FOUND)
  message(FATAL_ERROR "AFCKF_BUILD_PYTHON: pybind11 not found (Debian: pybind11-dev; scripts/setup.sh installs "
                      "it), or configure with -DAFCKF_BUILD_PYTHON=OFF.")
endif()

# The C++ libraries the module calls, named in this one place.
set(AFCKF_PYTHON_LIBRARIES afckf_core afckf_io afckf_filters afckf_sim afckf_tuning)
# They are static and end up inside a shared object, so their code must be position
# independent (Debian's default -fPIE is not enough for a shared library).
set_property(TARGET ${AFCKF_PYTHON_LIBRARIES} PROPERTY POSITION_INDEPENDENT_CODE ON)

# NO_EXTRAS: no link-time optimisation or stripping, so the module builds as fast as the rest and
# its objects are cached like every other.
pybind11_add_module(afckf_python MODULE NO_EXTRAS
  src/afckf_module.cpp
  src/conversions.cpp
  src/filter.cpp
  src/metrics.cpp
  src/trials.cpp
  src/tune.cpp
  src/version.cpp)
# `import afckf`: a package folder afckf/ whose __init__ is the extension (afckf/__init__.<abi>.so,
# initialised as PyInit_afckf), beside its type stubs __init__.pyi and the PEP 561 marker
# py.typed, which type checkers honour in a package only, not beside a single-file module.
# build/python holds that folder as site-packages will (pip install, cmake --install).
set(AFCKF_PYTHON_PACKAGE_DIR "${CMAKE_CURRENT_BINARY_DIR}/afckf")
set_target_properties(afckf_python PROPERTIES OUTPUT_NAME __init__ LIBRARY_OUTPUT_DIRECTORY "${AFCKF_PYTHON_PACKAGE_DIR}")
configure_file(afckf.pyi "${AFCKF_PYTHON_PACKAGE_DIR}/__init__.pyi" COPYONLY)
configure_file(py.typed "${AFCKF_PYTHON_PACKAGE_DIR}/py.typed" COPYONLY)
target_link_libraries(afckf_python PRIVATE ${AFCKF_PYTHON_LIBRARIES} afckf_options)

# afckf.__version__: the project's version (as `afckf --version`); afckf.__commit__: the source's
# commit, from a header the target below rewrites at every build when the commit changes (a
# value fixed at configure time would go stale with the next commit).
target_compile_definitions(afckf_python PRIVATE AFCKF_VERSION="${PROJECT_VERSION}")
add_custom_target(afckf_python_commit
  COMMAND "${CMAKE_COMMAND}" -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/generated/afckf_commit.hpp
          -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake/write_commit.cmake"
  BYPRODUCTS "${CMAKE_CURRENT_BINARY_DIR}/generated/afckf_commit.hpp"
  COMMENT "afckf Python module: source commit")
add_dependencies(afckf_python afckf_python_commit)
target_include_directories(afckf_python PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/generated")

# `cmake --install`: Debian's layout, where python3-* packages put modules, relative to the
# prefix (on sys.path for the prefix /usr). Not below CMAKE_INSTALL_LIBDIR: for /usr that is
# lib/x86_64-linux-gnu, which no interpreter searches.
set(AFCKF_PYTHON_INSTALL_DIR "lib/python3/dist-packages"
    CACHE STRING "Where `cmake --install` puts the afckf Python module (relative: below CMAKE_INSTALL_PREFIX)")
install(TARGETS afckf_python LIBRARY DESTINATION "${AFCKF_PYTHON_INSTALL_DIR}/afckf" COMPONENT python)
install(FILES "${AFCKF_PYTHON_PACKAGE_DIR}/__init__.pyi" "${AFCKF_PYTHON_PACKAGE_DIR}/py.typed"
        DESTINATION "${AFCKF_PYTHON_INSTALL_DIR}/afckf" COMPONENT python)

if(AFCKF_BUILD_TESTS)
  execute_process(COMMAND "${Python_EXECUTABLE}" -c "import pytest" RESULT_VARIABLE no_pytest OUTPUT_QUIET ERROR_QUIET)
  if(NOT no_pytest EQUAL 0)
    message(FATAL_ERROR "AFCKF_BUILD_PYTHON: ${Python_EXECUTABLE} cannot import pytest (Debian: python3-pytest; "
                        "scripts/setup.sh installs it), or configure with -DAFCKF_BUILD_TESTS=OFF.")
  endif()
  # Two ctest tests: the tests that read BROAD trials (marker `broad`) apart, so that without
  # the data ctest reports them as skipped (exit code 77, as tests/CMakeLists.txt does) while
  # the others still pass. They compare against the command line (AFCKF_CLI) and find the data
  # from the source folder (AFCKF_SOURCE_DIR); no cache or bytecode lands in the source tree.
  set(pytest_command "${Python_EXECUTABLE}" -m pytest -q -p no:cacheprovider -rs "${CMAKE_CURRENT_SOURCE_DIR}/tests")
  set(pytest_environment
      "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};AFCKF_CLI=$<TARGET_FILE:afckf>;AFCKF_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      "PYTHONDONTWRITEBYTECODE=1;AFCKF_SKIP_EXIT_CODE=77")
  add_test(NAME python_pytest COMMAND ${pytest_command} -m "not broad")
  add_test(NAME python_pytest_broad COMMAND ${pytest_command} -m broad)
  set_tests_properties(python_pytest python_pytest_broad PROPERTIES
    ENVIRONMENT "${pytest_environment}" SKIP_RETURN_CODE 77)
endif()
