// Fuzz target: the calibration-file parser, afckf::parse_calibration_ini. A calibration it
// accepts must survive the documented exact round trip through format_calibration_ini.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>

#include "afckf/core/calibration.hpp"
#include "fuzz_support.hpp"

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <class Derived>
bool same_bits(const Eigen::MatrixBase<Derived>& a, const Eigen::MatrixBase<Derived>& b) {
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (!same_bits(a(i), b(i))) return false;
  return true;
}

bool same(const std::optional<afckf::AxisCalibration>& a, const std::optional<afckf::AxisCalibration>& b) {
  if (a.has_value() != b.has_value()) return false;
  return !a || (same_bits(a->matrix, b->matrix) && same_bits(a->offset, b->offset));
}
bool same(const std::optional<double>& a, const std::optional<double>& b) {
  return a.has_value() == b.has_value() && (!a || same_bits(*a, *b));
}
bool same(const std::optional<afckf::Vec3>& a, const std::optional<afckf::Vec3>& b) {
  return a.has_value() == b.has_value() && (!a || same_bits(*a, *b));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  afckf::fuzz::run_refusing_documented([&] {
    const afckf::Calibration c = afckf::parse_calibration_ini(afckf::fuzz::as_text(data, size), "fuzz.ini");
    afckf::Calibration again;
    try {
      again = afckf::parse_calibration_ini(afckf::format_calibration_ini(c, "round trip"), "again.ini");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fuzz: re-reading the written calibration failed: %s\n", e.what());
      afckf::fuzz::broken("format_calibration_ini output is not readable");
    }
    if (!same(c.gyro, again.gyro) || !same(c.acc, again.acc) || !same(c.mag, again.mag) ||
        !same(c.field_norm_uT, again.field_norm_uT) || !same(c.earth_field_enu_uT, again.earth_field_enu_uT) ||
        !same(c.omega1_m, again.omega1_m) || !same(c.omega2_m, again.omega2_m) ||
        !same(c.lever_arm_m, again.lever_arm_m) || !same(c.gyro_noise_rad_s, again.gyro_noise_rad_s) ||
        !same(c.acc_noise_m_s2, again.acc_noise_m_s2) || !same(c.mag_noise_uT, again.mag_noise_uT))
      afckf::fuzz::broken("round trip changed a calibration constant");
    if (c.statistics.size() != again.statistics.size()) afckf::fuzz::broken("round trip changed the statistics");
    for (const auto& [name, value] : c.statistics) {
      const auto other = again.statistic(name);
      if (!other || !same_bits(value, *other)) afckf::fuzz::broken("round trip changed a statistic");
    }
  });
  return 0;
}
