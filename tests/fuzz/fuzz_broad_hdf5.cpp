// Fuzz target: the BROAD HDF5 reader on an in-memory image (read_broad_hdf5_image, the same
// code as read_broad_hdf5 on a file). libhdf5 parses the image, so a finding's stack tells
// whether it is ours (core/io/src/broad.cpp) or the library's (frames in libhdf5.so only).
#include <cstddef>
#include <cstdint>

#include "afckf/io/trial.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  afckf::fuzz::run_refusing_documented([&] {
    const afckf::Trial trial = afckf::read_broad_hdf5_image(data, size, "fuzz.hdf5");
    if (trial.samples.empty() || trial.truth.size() != trial.samples.size() ||
        trial.eval.size() != trial.samples.size())
      afckf::fuzz::broken("an accepted BROAD trial has inconsistent sizes");
    for (const afckf::Quat& q : trial.truth)
      if (!q.coeffs().allFinite()) afckf::fuzz::broken("an accepted BROAD trial has a non-finite reference");
  });
  return 0;
}
