#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "afckf/core/inputs.hpp"
#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/params.hpp"
#include "afckf/core/text.hpp"
#include "io_internal.hpp"

namespace afckf {

namespace detail {

InputFile::InputFile(const std::string& path, bool note_as_input) {
  // Opened without waiting (O_NONBLOCK: a FIFO's open would wait for a writer) and checked
  // on that descriptor, so what is checked is what is read: the stream then opens the same
  // open file through /proc/self/fd, not the path, which may have been replaced meanwhile.
  fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd_ < 0) throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd_, &st) != 0) {
    const int err = errno;
    ::close(fd_);
    throw InputError(path + ": cannot stat: " + std::strerror(err));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd_);
    // An ifstream opens a directory and then reads nothing: a directory given for a file
    // (--params afckf=DIR) read as an empty file and ran with the defaults.
    if (S_ISDIR(st.st_mode)) throw InputError(path + ": is a directory, not a file");
    throw InputError(path + ": is " + std::string(file_kind(st.st_mode)) + ", not a regular file");
  }
  in_.open("/proc/self/fd/" + std::to_string(fd_), std::ios::binary);
  if (!in_) in_.open(path, std::ios::binary);  // no /proc: the path, checked a moment ago
  if (!in_) {
    const int err = errno;
    ::close(fd_);
    throw InputError(path + ": cannot open for reading: " + std::strerror(err));
  }
  if (note_as_input) note_input(path);  // no output of this run may replace it
}

InputFile::~InputFile() {
  if (fd_ >= 0) ::close(fd_);
}

LineReader::LineReader(std::istream& in, const std::string& where) : in_(&in), where_(where) {}
LineReader::LineReader(std::string_view text, const std::string& where) : text_(text), where_(where), eof_(true) {}

bool LineReader::refill() {
  if (eof_) return false;
  in_->read(chunk_.data(), static_cast<std::streamsize>(chunk_.size()));
  const auto got = static_cast<std::size_t>(in_->gcount());
  if (in_->bad()) throw InputError(where_ + ": read error after line " + std::to_string(line_number_));
  if (got < chunk_.size()) eof_ = true;
  text_ = std::string_view(chunk_.data(), got);
  return got > 0;
}

void LineReader::too_long() const {
  // A text file with CR-only line endings (classic Mac OS) is one line to a reader that ends
  // lines at LF: say so rather than suggest it is no text file.
  const bool has_cr = pending_.find('\r') != std::string::npos || text_.find('\r') != std::string_view::npos;
  throw InputError(where_ + ":" + std::to_string(line_number_ + 1) + ": line longer than " +
                   std::to_string(kMaxLineBytes) + " bytes " +
                   (has_cr ? "(it holds carriage returns: CR-only line endings are not read, lines must end with LF "
                             "or CRLF)"
                           : "(not a text file of this kind?)"));
}

bool LineReader::next(std::string_view& line) {
  pending_.clear();
  bool spans = false;  // the line started in an earlier chunk and is in pending_
  while (true) {
    const std::size_t end = text_.find('\n');
    if (end != std::string_view::npos) {
      if (end > kMaxLineBytes || pending_.size() + end > kMaxLineBytes) too_long();
      if (spans) {
        pending_.append(text_.substr(0, end));
        line = pending_;
      } else {
        line = text_.substr(0, end);
      }
      text_.remove_prefix(end + 1);
      break;
    }
    if (text_.size() > kMaxLineBytes || pending_.size() + text_.size() > kMaxLineBytes) too_long();
    pending_.append(text_);
    spans = true;
    text_ = {};
    if (!refill()) {
      if (pending_.empty()) return false;  // the text ended with a line ending
      line = pending_;
      break;
    }
  }
  ++line_number_;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line_number_ == 1) line = strip_bom(line);
  return true;
}

double median_time_step_s(const std::vector<MargSample>& samples) {
  std::vector<double> dts;
  dts.reserve(samples.size() - 1);
  for (std::size_t i = 1; i < samples.size(); ++i) dts.push_back(samples[i].t - samples[i - 1].t);
  std::nth_element(dts.begin(), dts.begin() + dts.size() / 2, dts.end());
  return dts[dts.size() / 2];
}

}  // namespace detail

std::vector<IniEntry> parse_ini(std::string_view text, const std::string& where) {
  std::vector<IniEntry> entries;
  std::map<std::string, std::size_t, std::less<>> first_line;
  detail::LineReader lines(text, where);
  for (std::string_view raw; lines.next(raw);) {
    const std::string_view t = trim(raw);
    if (t.empty() || t.front() == '#' || t.front() == ';') continue;
    if (t.front() == '[' && t.back() == ']') continue;  // sections are allowed and ignored
    const std::string at = where + ":" + std::to_string(lines.line_number());
    const auto eq = t.find('=');
    if (eq == std::string_view::npos) throw InputError(at + ": expected 'key = value', got '" + excerpt(t) + "'");
    IniEntry e{std::string(trim(t.substr(0, eq))), std::string(trim(t.substr(eq + 1))), lines.line_number()};
    if (e.key.empty()) throw InputError(at + ": no key before '='");
    const auto [it, fresh] = first_line.emplace(e.key, e.line);
    if (!fresh)
      throw InputError(at + ": '" + excerpt(e.key) + "' given twice (first on line " + std::to_string(it->second) +
                       ")");
    entries.push_back(std::move(e));
  }
  return entries;
}

std::string read_file(const std::string& path, std::size_t max_bytes, ReadAs as) {
  detail::InputFile file(path, as == ReadAs::kInput);
  std::string text;
  std::array<char, 1 << 16> chunk;
  while (file.stream()) {
    file.stream().read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    const auto got = static_cast<std::size_t>(file.stream().gcount());
    if (text.size() + got > max_bytes)
      throw InputError(path + ": larger than " + std::to_string(max_bytes) + " bytes (not a file of this kind?)");
    text.append(chunk.data(), got);
  }
  if (file.stream().bad()) throw InputError(path + ": read error");
  return text;
}

TraceTable trace_table(const Trial& trial, const std::vector<Quat>& estimates, const DiagnosticTrace& trace) {
  // truth[i] and eval[i] are read for every sample: a hand-built trial with shorter arrays
  // was read past their end.
  if (const std::string why = trial.size_problem(); !why.empty())
    throw Error("format_trace_csv: " + why);
  const std::size_t n = trial.size();
  if (estimates.size() != n || trace.rows() * trace.signals.size() != trace.values.size() ||
      (!trace.signals.empty() && trace.rows() != n))
    throw Error("format_trace_csv: " + trial.name + ": " + std::to_string(n) + " samples, " +
                                std::to_string(estimates.size()) + " estimates, " + std::to_string(trace.rows()) +
                                " trace rows");
  TraceTable table;
  table.names = {"t", "eval", "q_w", "q_x", "q_y", "q_z", "roll_deg", "pitch_deg", "yaw_deg"};
  if (trial.has_truth())
    for (const char* name :
         {"err_roll_deg", "err_pitch_deg", "err_yaw_deg", "err_total_deg", "err_heading_deg", "err_inclination_deg"})
      table.names.emplace_back(name);
  for (const DiagnosticSignal& s : trace.signals) table.names.push_back(s.name);
  table.values.reserve(n * table.names.size());
  for (std::size_t i = 0; i < n; ++i) {
    const Quat& q = estimates[i];
    const EulerZYX e = euler_from_quat(q);
    for (double v : {trial.samples[i].t, trial.evaluated(i) ? 1.0 : 0.0, q.w(), q.x(), q.y(), q.z(),
                     e.roll * kDegPerRad, e.pitch * kDegPerRad, e.yaw * kDegPerRad})
      table.values.push_back(v);
    if (trial.has_truth()) {
      const AxisTriple eu = euler_errors(q, trial.truth[i]);
      const BroadErrors b = broad_errors(q, trial.truth[i]);
      for (double v : {eu.roll, eu.pitch, eu.yaw, b.total, b.heading, b.inclination})
        table.values.push_back(v * kDegPerRad);
    }
    for (std::size_t k = 0; k < trace.signals.size(); ++k) table.values.push_back(trace.at(i, k));
  }
  return table;
}

std::string format_trace_csv(const Trial& trial, const std::vector<Quat>& estimates, const DiagnosticTrace& trace) {
  const TraceTable table = trace_table(trial, estimates, trace);
  const std::size_t columns = table.names.size(), n = table.rows();
  std::string out;
  for (std::size_t c = 0; c < columns; ++c) (out += c ? "," : "") += table.names[c];
  out += '\n';
  out.reserve(out.size() + n * (200 + 20 * trace.signals.size()));
  for (std::size_t i = 0; i < n; ++i) {
    const double* row = table.values.data() + i * columns;
    out += format_exact(row[0]);
    out += row[1] != 0.0 ? ",1" : ",0";  // the flag as a digit, as it is read
    for (std::size_t c = 2; c < columns; ++c) {
      out += ',';
      out += format_exact(row[c]);
    }
    out += '\n';
  }
  return out;
}

double magnetometer_scale_to_uT(std::string_view unit, std::optional<double> mag_norm_uT) {
  struct Unit {
    std::string_view name;
    double uT;  // µT per 1 of the unit; 0: normalised, mag_norm_uT
  };
  // 1 G = 1e-4 T = 100 µT; 1 nT = 1e-3 µT; 1 mT = 1000 µT.
  static constexpr Unit kUnits[] = {{"uT", 1.0},    {"gauss", 100.0},    {"G", 100.0},       {"nT", 1e-3},
                                    {"mT", 1000.0}, {"normalised", 0.0}, {"normalized", 0.0}};
  const Unit* found = nullptr;
  for (const Unit& u : kUnits)
    if (unit == u.name) found = &u;
  if (found == nullptr)
    throw Error("mag_unit '" + excerpt(unit) + "' is not a magnetometer unit; accepted: " + kMagnetometerUnits);
  if (found->uT != 0.0) {
    if (mag_norm_uT)
      throw Error("mag_norm_uT = " + format_exact(*mag_norm_uT) + " is given with mag_unit '" +
                  std::string(found->name) + "'; it is only for mag_unit = normalised (remove it, or say normalised)");
    return found->uT;
  }
  if (!mag_norm_uT)
    throw Error("mag_unit '" + std::string(found->name) +
                "' needs mag_norm_uT = <the uT that a norm of 1 means> (e.g. the local field's norm)");
  if (!(std::isfinite(*mag_norm_uT) && *mag_norm_uT > 0.0))
    throw Error("mag_norm_uT = " + format_exact(*mag_norm_uT) + " must be a positive finite number of uT");
  return *mag_norm_uT;
}

void scale_magnetometer_to_uT(SensorDescription& sensor, double scale) {
  sensor.mag_noise *= scale;
  sensor.earth_field_enu *= scale;
  sensor.field_norm *= scale;
  sensor.mag_unit = "uT";
}

std::string time_stamp_problem(double t, double previous) {
  if (!std::isfinite(t)) return "time stamp " + format_exact(t) + " is not finite";
  if (!std::isnan(previous) && !(t > previous))
    return "time " + format_exact(t) + " is not after the previous " + format_exact(previous) +
           " (must strictly increase)";
  return {};
}

void finish_sensor_description(Trial& trial, bool rate_given) {
  auto& s = trial.sensor;
  const auto n = trial.samples.size();
  if (!rate_given && n >= 2) s.imu_rate_hz = 1.0 / detail::median_time_step_s(trial.samples);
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

}  // namespace afckf
