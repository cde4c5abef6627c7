// afckf.__version__ and afckf.__commit__, compiled in: an installed module knows what it was
// built from without the source folder (the command line asks git at run time instead).
#include "afckf_commit.hpp"  // AFCKF_COMMIT, written at build time (python/cmake/write_commit.cmake)
#include "bindings.hpp"

#ifndef AFCKF_VERSION
#error "AFCKF_VERSION (the project's version) is set by python/CMakeLists.txt"
#endif

namespace afckf::python {

void add_version(py::module_& m) {
  m.attr("__version__") = AFCKF_VERSION;
  m.attr("__commit__") = AFCKF_COMMIT;
}

}  // namespace afckf::python
