#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "afckf/core/io.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/params.hpp"
#include "io_internal.hpp"

namespace afckf {

std::string read_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
  note_input(path);  // no output of this run may replace it
  std::string text;
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw InputError(path + ": cannot read: " + std::strerror(err));
    }
    text.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return text;
}

Trial read_trial(const std::string& path) {
  note_input(path);
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".csv") return read_csv_trial(path);
  if (ext == ".hdf5" || ext == ".h5") return read_broad_hdf5(path);
  throw InputError(path + ": unknown file type '" + ext + "' (expected .csv, .hdf5 or .h5)");
}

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

std::string format_trace_csv(const Trial& trial, const std::vector<Quat>& estimates, const DiagnosticTrace& trace) {
  const std::size_t n = trial.size();
  if (estimates.size() != n || trace.rows() * trace.signals.size() != trace.values.size() ||
      (!trace.signals.empty() && trace.rows() != n))
    throw std::invalid_argument("format_trace_csv: " + trial.name + ": " + std::to_string(n) + " samples, " +
                                std::to_string(estimates.size()) + " estimates, " + std::to_string(trace.rows()) +
                                " trace rows");
  std::string out = "t,eval,q_w,q_x,q_y,q_z,roll_deg,pitch_deg,yaw_deg";
  if (trial.has_truth())
    out += ",err_roll_deg,err_pitch_deg,err_yaw_deg,err_total_deg,err_heading_deg,err_inclination_deg";
  for (const DiagnosticSignal& s : trace.signals) (out += ',') += s.name;
  out += '\n';
  out.reserve(out.size() + n * (200 + 20 * trace.signals.size()));
  auto put = [&out](double v) {
    out += ',';
    out += format_exact(v);
  };
  for (std::size_t i = 0; i < n; ++i) {
    const Quat& q = estimates[i];
    const EulerZYX e = euler_from_quat(q);
    out += format_exact(trial.samples[i].t);
    out += trial.evaluated(i) ? ",1" : ",0";
    for (double v : {q.w(), q.x(), q.y(), q.z(), e.roll * kDegPerRad, e.pitch * kDegPerRad, e.yaw * kDegPerRad}) put(v);
    if (trial.has_truth()) {
      const AxisTriple eu = euler_errors(q, trial.truth[i]);
      const BroadErrors b = broad_errors(q, trial.truth[i]);
      for (double v : {eu.roll, eu.pitch, eu.yaw, b.total, b.heading, b.inclination}) put(v * kDegPerRad);
    }
    for (std::size_t k = 0; k < trace.signals.size(); ++k) put(trace.at(i, k));
    out += '\n';
  }
  return out;
}

namespace detail {

void finish_sensor_description(Trial& trial, bool rate_given) {
  auto& s = trial.sensor;
  const auto n = trial.samples.size();
  if (!rate_given && n >= 2) {
    std::vector<double> dts;
    dts.reserve(n - 1);
    for (std::size_t i = 1; i < n; ++i) dts.push_back(trial.samples[i].t - trial.samples[i - 1].t);
    std::nth_element(dts.begin(), dts.begin() + dts.size() / 2, dts.end());
    s.imu_rate_hz = 1.0 / dts[dts.size() / 2];
  }
  if (s.has_mag && s.field_norm <= 0.0) {
    if (s.earth_field_enu.squaredNorm() > 0.0) {
      s.field_norm = s.earth_field_enu.norm();
    } else {
      // Median norm of the fresh magnetometer samples in the first second: robust to a
      // few disturbed samples, and available before any filter runs.
      std::vector<double> norms;
      const double t0 = trial.samples.front().t;
      for (const auto& m : trial.samples) {
        if (m.t - t0 > 1.0) break;
        if (m.mag_fresh && m.mag.allFinite() && m.mag.norm() > 0) norms.push_back(m.mag.norm());
      }
      if (!norms.empty()) {
        std::nth_element(norms.begin(), norms.begin() + norms.size() / 2, norms.end());
        s.field_norm = norms[norms.size() / 2];
      }
    }
  }
}

}  // namespace detail
}  // namespace afckf
