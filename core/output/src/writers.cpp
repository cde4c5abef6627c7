// The file writers of core's formats: each formats with core (io.hpp, calibration.hpp) and
// writes through write_file_atomic (output.hpp).
#include <stdexcept>
#include <string>
#include <vector>

#include "afckf/core/calibration.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/rotation.hpp"
#include "afckf/core/text.hpp"

namespace afckf {

void write_estimates_csv(const std::vector<double>& t, const std::vector<Quat>& estimates, const std::string& path) {
  if (t.size() != estimates.size())
    throw std::invalid_argument("write_estimates_csv: " + std::to_string(t.size()) + " times but " +
                                std::to_string(estimates.size()) + " estimates");
  std::string out = "t,q_w,q_x,q_y,q_z,roll_deg,pitch_deg,yaw_deg\n";
  out.reserve(out.size() + 160 * t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    const Quat& q = estimates[i];
    const EulerZYX e = euler_from_quat(q);
    out += format_exact(t[i]);
    for (double v : {q.w(), q.x(), q.y(), q.z(), e.roll * kDegPerRad, e.pitch * kDegPerRad, e.yaw * kDegPerRad}) {
      out += ',';
      out += format_exact(v);
    }
    out += '\n';
  }
  write_file_atomic(path, out);
}

void write_csv_trial(const Trial& trial, const std::string& path) { write_file_atomic(path, format_csv_trial(trial)); }

void write_calibration_ini(const Calibration& calibration, const std::string& path, const std::string& header_comment) {
  write_file_atomic(path, format_calibration_ini(calibration, header_comment));
}

}  // namespace afckf
