// Fuzz target: the CSV trial reader, afckf::parse_csv_trial (docs/cli.md, "Trial CSV format").
// A trial it accepts must survive the documented round trip: format_csv_trial writes
// numbers so that reading them back gives the same doubles.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "afckf/core/io.hpp"
#include "fuzz_support.hpp"

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_vec(const afckf::Vec3& a, const afckf::Vec3& b) {
  return same_bits(a.x(), b.x()) && same_bits(a.y(), b.y()) && same_bits(a.z(), b.z());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  afckf::fuzz::run_refusing_documented([&] {
    const afckf::Trial trial = afckf::parse_csv_trial(afckf::fuzz::as_text(data, size), "fuzz.csv");
    if (trial.samples.empty()) afckf::fuzz::broken("a trial without samples was accepted");
    afckf::Trial again;
    try {
      again = afckf::parse_csv_trial(afckf::format_csv_trial(trial), "fuzz.csv");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fuzz: re-reading the written trial failed: %s\n", e.what());
      afckf::fuzz::broken("format_csv_trial output is not readable");
    }
    if (again.samples.size() != trial.samples.size() || again.truth.size() != trial.truth.size() ||
        again.eval != trial.eval || again.sensor.has_mag != trial.sensor.has_mag)
      afckf::fuzz::broken("round trip changed the shape of the trial");
    for (std::size_t i = 0; i < trial.samples.size(); ++i) {
      const afckf::MargSample &a = trial.samples[i], &b = again.samples[i];
      if (!same_bits(a.t, b.t) || !same_vec(a.gyr, b.gyr) || !same_vec(a.acc, b.acc) ||
          (trial.sensor.has_mag && (!same_vec(a.mag, b.mag) || a.mag_fresh != b.mag_fresh)))
        afckf::fuzz::broken("round trip changed a sample");
    }
    for (std::size_t i = 0; i < trial.truth.size(); ++i)
      if (!(trial.truth[i].coeffs().array() == again.truth[i].coeffs().array()).all())
        afckf::fuzz::broken("round trip changed a truth quaternion");
  });
  return 0;
}
