// The project's CSV format (docs/cli.md, "Trial CSV format").
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "afckf/core/estimator.hpp"
#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/params.hpp"
#include "afckf/core/text.hpp"
#include "io_internal.hpp"

namespace afckf {

namespace {

enum Column : int {
  kT,
  kGyrX,
  kGyrY,
  kGyrZ,
  kAccX,
  kAccY,
  kAccZ,
  kMagX,
  kMagY,
  kMagZ,
  kMagFresh,
  kQw,
  kQx,
  kQy,
  kQz,
  kEval,
  kColumnCount
};
constexpr std::array<const char*, kColumnCount> kColumnNames = {
    "t",     "gyr_x", "gyr_y",     "gyr_z", "acc_x", "acc_y", "acc_z", "mag_x",
    "mag_y", "mag_z", "mag_fresh", "q_w",   "q_x",   "q_y",   "q_z",   "eval"};

std::string all_column_names() {
  std::string s;
  for (auto* n : kColumnNames) s += (s.empty() ? "" : ", ") + std::string(n);
  return s;
}

/// Sensor-description keys of the `# key = value` header, with the values each accepts.
struct SensorKey {
  const char* name;
  const char* meaning;
  double minimum;       ///< smallest value allowed (or just above it, when `exclusive`)
  bool exclusive;       ///< the minimum itself is not allowed
  bool numeric = true;  ///< false: free text
};
constexpr double kAny = -std::numeric_limits<double>::max();
constexpr SensorKey kSensorKeys[] = {
    {"imu_rate_hz", "nominal IMU rate, Hz (default: from the median time step)", 0.0, true},
    {"mag_rate_hz", "magnetometer rate, Hz (0: unknown)", 0.0, false},
    {"gyro_noise_rad_s", "gyro white-noise sigma per sample, rad/s (0: unknown)", 0.0, false},
    {"acc_noise_m_s2", "accelerometer white-noise sigma per sample, m/s^2 (0: unknown)", 0.0, false},
    {"mag_noise", "magnetometer white-noise sigma per sample, mag_unit (0: unknown)", 0.0, false},
    {"gyro_range_rad_s", "gyro full-scale range, rad/s (0: unknown)", 0.0, false},
    {"gravity_m_s2", "local gravity, m/s^2", 0.0, true},
    {"earth_field_e", "local field, east component, mag_unit", kAny, false},
    {"earth_field_n", "local field, north component, mag_unit", kAny, false},
    {"earth_field_u", "local field, up component, mag_unit", kAny, false},
    {"field_norm", "local field norm, mag_unit (0: unknown)", 0.0, false},
    {"mag_unit", "magnetometer unit (text: magnetometer_scale_to_uT's table)", 0.0, false, false},
    {"mag_norm_uT", "the uT that a norm of 1 means, for mag_unit = normalised", 0.0, true},
};

/// The magnetometer unit of the file, as its header gives it: applied once the header is
/// complete (magnetometer_scale_to_uT), since the keys may come in any order.
struct MagUnitKeys {
  std::string unit = "uT";
  std::optional<double> norm_uT;
};

/// How far a stated imu_rate_hz may lie from the rate of the time stamps, relative. A real
/// clock is within 0.1 % of its nominal rate, a rounded rate (286 Hz for 285.7 Hz) within
/// 1 %, and the median step shrugs off a host's jitter and dropped samples; a wrong rate
/// (another stream's, a unit slip, a decimated file with the original header) is off by a
/// factor of 1.5 or more.
constexpr double kRateTolerance = 0.05;

/// Header lines that are no sensor key are kept as metadata; a file with more is no trial.
constexpr std::size_t kMaxMetadataLines = 1000;

[[noreturn]] void fail(const std::string& where, std::size_t line, const std::string& what) {
  throw InputError(where + ":" + std::to_string(line) + ": " + what);
}
[[noreturn]] void fail_col(const std::string& where, std::size_t line, std::size_t col, const std::string& column,
                           const std::string& what) {
  throw InputError(where + ":" + std::to_string(line) + ":" + std::to_string(col) + ": column '" + column +
                   "': " + what);
}

const SensorKey* find_sensor_key(std::string_view key) {
  for (const auto& k : kSensorKeys)
    if (key == k.name) return &k;
  return nullptr;
}

void apply_sensor_key(SensorDescription& s, MagUnitKeys& unit, const SensorKey& key, const std::string& value,
                      const std::string& where, std::size_t line, bool& rate_given) {
  const std::string name = key.name;
  if (!key.numeric) {
    unit.unit = value;
    return;
  }
  const std::optional<double> parsed = parse_real(value);
  if (!parsed) fail(where, line, "header key '" + name + "': " + number_error(value));
  const double v = *parsed;
  if (key.exclusive ? !(v > key.minimum) : !(v >= key.minimum))
    fail(where, line,
         "header key '" + name + "' = " + format_exact(v) + " must be " + (key.exclusive ? "> " : ">= ") +
             format_exact(key.minimum) + " (" + key.meaning + ")");
  if (name == "imu_rate_hz") {
    s.imu_rate_hz = v;
    rate_given = true;
  } else if (name == "mag_rate_hz") s.mag_rate_hz = v;
  else if (name == "gyro_noise_rad_s") s.gyro_noise_rad_s = v;
  else if (name == "acc_noise_m_s2") s.acc_noise_m_s2 = v;
  else if (name == "mag_noise") s.mag_noise = v;
  else if (name == "gyro_range_rad_s") s.gyro_range_rad_s = v;
  else if (name == "gravity_m_s2") s.gravity_m_s2 = v;
  else if (name == "earth_field_e") s.earth_field_enu.x() = v;
  else if (name == "earth_field_n") s.earth_field_enu.y() = v;
  else if (name == "earth_field_u") s.earth_field_enu.z() = v;
  else if (name == "field_norm") s.field_norm = v;
  else if (name == "mag_norm_uT") unit.norm_uT = v;
}

/// Builds a trial from the lines of the project's CSV, one at a time, so that a file is
/// never held whole: a reader keeps only the samples (and fails on the first bad line).
class CsvTrialBuilder {
 public:
  explicit CsvTrialBuilder(const std::string& where) : where_(where) {
    trial_.source = where;
    trial_.name = std::filesystem::path(where).stem().string();
    index_.fill(-1);
  }

  void add_line(std::string_view line, std::size_t line_no) {
    // Lines end with LF or CRLF (the LineReader removes both). A CR left inside a line is a
    // file with CR-only line endings (classic Mac OS), read as one long line: refused by name,
    // not as an "empty file" (all of it one comment) or an unknown column "acc_z\r0".
    if (line.find('\r') != std::string_view::npos)
      fail(where_, line_no,
           "carriage return (CR) inside the line: lines must end with LF or CRLF; CR-only line endings (classic "
           "Mac OS) are not read (convert them, e.g. tr '\\r' '\\n')");
    const std::string_view trimmed = trim(line);
    if (trimmed.empty()) return;
    if (trimmed[0] == '#') return add_comment(trimmed.substr(1), line_no);
    split(line);
    if (!have_header_) return add_header(line_no);
    add_row(line_no);
  }

  Trial finish() {
    if (!have_header_) throw InputError(where_ + ": empty file (no header line)");
    if (trial_.samples.empty()) throw InputError(where_ + ": no data rows after the header");
    if (rate_given_) check_rate_against_time_stamps();
    finish_sensor_description(trial_, rate_given_);
    return std::move(trial_);
  }

 private:
  /// A stated imu_rate_hz must be the rate of the time stamps (their median step), within
  /// kRateTolerance: every filter takes its nominal step, and its filter constants, from the
  /// stated rate, so a wrong one (0.5 for 512 Hz stamps) silently detunes them all.
  void check_rate_against_time_stamps() const {
    if (trial_.samples.size() < 2) return;  // no step to compare with
    const double step_s = detail::median_time_step_s(trial_.samples);
    const double stamps_hz = 1.0 / step_s;
    const double stated_hz = trial_.sensor.imu_rate_hz;
    if (std::abs(stated_hz - stamps_hz) <= kRateTolerance * stamps_hz) return;
    fail(where_, key_lines_.at("imu_rate_hz"),
         "header key 'imu_rate_hz' = " + format_exact(stated_hz) + " Hz disagrees with the time stamps (median step " +
             format_exact(step_s) + " s, " + format_exact(stamps_hz) + " Hz; they must agree within " +
             format_exact(100.0 * kRateTolerance) + " %): correct it, or remove it to take the rate from the stamps");
  }

  void add_comment(std::string_view text, std::size_t line_no) {
    if (have_header_) fail(where_, line_no, "comment lines are only allowed before the header");
    const std::string_view body = trim(text);
    const auto eq = body.find('=');
    if (eq == std::string_view::npos) return;  // a free comment
    const std::string key(trim(body.substr(0, eq)));
    const std::string value(trim(body.substr(eq + 1)));
    if (const auto first = key_lines_.find(key); first != key_lines_.end())
      fail(where_, line_no,
           "header key '" + excerpt(key) + "' given twice (first on line " + std::to_string(first->second) + ")");
    key_lines_.emplace(key, line_no);
    if (const SensorKey* sensor_key = find_sensor_key(key)) {
      apply_sensor_key(trial_.sensor, mag_unit_, *sensor_key, value, where_, line_no, rate_given_);
      return;
    }
    if (trial_.metadata.size() >= kMaxMetadataLines)
      fail(where_, line_no, "more than " + std::to_string(kMaxMetadataLines) + " 'key = value' header lines");
    trial_.metadata.emplace_back(key, value);
  }

  void split(std::string_view line) {
    fields_.clear();
    std::size_t a = 0;
    while (true) {
      const std::size_t b = line.find(',', a);
      fields_.push_back(line.substr(a, b == std::string_view::npos ? std::string_view::npos : b - a));
      if (b == std::string_view::npos) break;
      a = b + 1;
    }
  }

  void add_header(std::size_t line_no) {
    have_header_ = true;
    n_columns_ = fields_.size();
    for (std::size_t c = 0; c < fields_.size(); ++c) {
      const std::string_view name = trim(fields_[c]);
      int found = -1;
      for (int k = 0; k < kColumnCount; ++k)
        if (name == kColumnNames[k]) found = k;
      if (found < 0)
        fail_col(where_, line_no, c + 1, excerpt(name), "unknown column; valid columns: " + all_column_names());
      if (index_[found] >= 0) fail_col(where_, line_no, c + 1, std::string(name), "column appears twice");
      index_[found] = static_cast<int>(c);
    }
    for (int k : {kT, kGyrX, kGyrY, kGyrZ, kAccX, kAccY, kAccZ})
      if (index_[k] < 0) fail(where_, line_no, std::string("missing required column '") + kColumnNames[k] + "'");
    auto group = [&](std::initializer_list<int> ks, const char* what) {
      int present = 0;
      for (int k : ks) present += index_[k] >= 0;
      if (present != 0 && present != static_cast<int>(ks.size()))
        fail(where_, line_no, std::string("incomplete column group: ") + what + " must all be present");
      return present != 0;
    };
    trial_.sensor.has_mag = group({kMagX, kMagY, kMagZ}, "mag_x, mag_y, mag_z");
    if (index_[kMagFresh] >= 0 && !trial_.sensor.has_mag)
      fail(where_, line_no, "column 'mag_fresh' given without mag_x, mag_y, mag_z");
    group({kQw, kQx, kQy, kQz}, "q_w, q_x, q_y, q_z");
    set_magnetometer_unit(line_no);
  }

  /// The header is complete: the magnetometer's unit is known, and what the header gave in
  /// it is converted to µT, as every row will be (the Trial holds µT only).
  void set_magnetometer_unit(std::size_t header_line) {
    const auto line_of = [&](const char* key) {
      const auto it = key_lines_.find(key);
      return it != key_lines_.end() ? it->second : header_line;
    };
    try {
      mag_scale_ = magnetometer_scale_to_uT(mag_unit_.unit, mag_unit_.norm_uT);
    } catch (const Error& e) {
      fail(where_, key_lines_.count("mag_unit") ? line_of("mag_unit") : line_of("mag_norm_uT"),
           std::string("header key ") + e.what());
    }
    scale_magnetometer_to_uT(trial_.sensor, mag_scale_);
  }

  void add_row(std::size_t line_no) {
    if (fields_.size() != n_columns_)
      fail(where_, line_no,
           "expected " + std::to_string(n_columns_) + " columns, found " + std::to_string(fields_.size()));
    std::array<double, kColumnCount> v{};
    for (int k = 0; k < kColumnCount; ++k) {
      if (index_[k] < 0) continue;
      const std::size_t c = static_cast<std::size_t>(index_[k]);
      const std::optional<double> parsed = parse_real(fields_[c]);
      if (!parsed) fail_col(where_, line_no, c + 1, kColumnNames[k], number_error(fields_[c]));
      v[k] = *parsed;
    }
    auto flag = [&](int k) {
      if (v[k] != 0.0 && v[k] != 1.0) fail_col(where_, line_no, index_[k] + 1, kColumnNames[k], "must be 0 or 1");
      return v[k] != 0.0;
    };
    MargSample s;
    s.t = v[kT];
    // Every row's stamp, the first too (parse_real has refused NaN and infinities already;
    // this is the rule the other edges share).
    const double t_prev = trial_.samples.empty() ? std::numeric_limits<double>::quiet_NaN() : trial_.samples.back().t;
    if (const std::string why = time_stamp_problem(s.t, t_prev); !why.empty())
      fail_col(where_, line_no, index_[kT] + 1, "t", why);
    if (!trial_.samples.empty()) {
      // A filter integrates at most kLongestStepSeconds at once (step_seconds): a longer gap
      // would be bridged by one nominal step, which no recording means.
      if (!(s.t - t_prev <= kLongestStepSeconds))
        fail_col(where_, line_no, index_[kT] + 1, "t",
                 "time " + format_exact(s.t) + " is " + format_exact(s.t - t_prev) + " s after the previous " +
                     format_exact(t_prev) + "; steps longer than " + format_exact(kLongestStepSeconds) +
                     " s are not allowed (split the recording at the gap)");
    }
    s.gyr = {v[kGyrX], v[kGyrY], v[kGyrZ]};
    s.acc = {v[kAccX], v[kAccY], v[kAccZ]};
    if (trial_.sensor.has_mag) {
      s.mag = Vec3(v[kMagX], v[kMagY], v[kMagZ]) * mag_scale_;  // µT (× 1 exactly for a µT file)
      s.mag_fresh = index_[kMagFresh] >= 0 ? flag(kMagFresh) : true;
    }
    if (index_[kQw] >= 0) {
      Quat q(v[kQw], v[kQx], v[kQy], v[kQz]);
      const double n = q.norm();
      if (std::abs(n - 1.0) > kTruthNormTolerance)
        fail_col(where_, line_no, index_[kQw] + 1, "q_w",
                 "truth quaternion has norm " + format_exact(n) + " (must be 1 within " +
                     format_exact(kTruthNormTolerance) + ")");
      // Unit to double precision already: keep the bits (exact round trip); else normalise.
      trial_.truth.push_back(std::abs(n - 1.0) < 1e-12 ? q : Quat(q.w() / n, q.x() / n, q.y() / n, q.z() / n));
    }
    if (index_[kEval] >= 0) trial_.eval.push_back(flag(kEval) ? 1 : 0);
    trial_.samples.push_back(s);
  }

  const std::string& where_;
  Trial trial_;
  bool rate_given_ = false;
  MagUnitKeys mag_unit_;
  double mag_scale_ = 1.0;  ///< µT per 1 of the file's mag_unit, once the header is read
  std::array<int, kColumnCount> index_;
  std::size_t n_columns_ = 0;
  bool have_header_ = false;
  std::vector<std::string_view> fields_;
  std::map<std::string, std::size_t> key_lines_;
};

}  // namespace

Trial read_csv_trial(const std::string& path) {
  detail::InputFile file(path);
  CsvTrialBuilder builder(path);
  detail::LineReader lines(file.stream(), path);
  std::string_view line;
  while (lines.next(line)) builder.add_line(line, lines.line_number());
  return builder.finish();
}

Trial parse_csv_trial(const std::string& text, const std::string& where) {
  CsvTrialBuilder builder(where);
  detail::LineReader lines(text, where);
  std::string_view line;
  while (lines.next(line)) builder.add_line(line, lines.line_number());
  return builder.finish();
}

std::string format_csv_trial(const Trial& trial) {
  const auto& s = trial.sensor;
  // truth[i] and eval[i] are written for every sample: a hand-built trial with shorter arrays
  // was read past their end.
  if (const std::string why = trial.size_problem(); !why.empty())
    throw Error("format_csv_trial: " + why);
  // The file says uT; values in another unit would be read back as µT, off by its factor.
  if (s.mag_unit != "uT")
    throw Error("format_csv_trial: " + trial.name + ": mag_unit is '" + s.mag_unit +
                                "'; a Trial holds uT (convert it first: scale_magnetometer_to_uT)");
  std::ostringstream os;
  os << "# afckf trial " << trial.name << "\n";
  for (const auto& [k, v] : trial.metadata) os << "# " << k << " = " << v << "\n";
  os << "# imu_rate_hz = " << format_exact(s.imu_rate_hz) << "\n";
  if (s.has_mag) os << "# mag_rate_hz = " << format_exact(s.mag_rate_hz) << "\n";
  os << "# gyro_noise_rad_s = " << format_exact(s.gyro_noise_rad_s) << "\n";
  os << "# acc_noise_m_s2 = " << format_exact(s.acc_noise_m_s2) << "\n";
  if (s.has_mag) os << "# mag_noise = " << format_exact(s.mag_noise) << "\n";
  os << "# gyro_range_rad_s = " << format_exact(s.gyro_range_rad_s) << "\n";
  os << "# gravity_m_s2 = " << format_exact(s.gravity_m_s2) << "\n";
  if (s.has_mag) {
    os << "# earth_field_e = " << format_exact(s.earth_field_enu.x()) << "\n";
    os << "# earth_field_n = " << format_exact(s.earth_field_enu.y()) << "\n";
    os << "# earth_field_u = " << format_exact(s.earth_field_enu.z()) << "\n";
    os << "# field_norm = " << format_exact(s.field_norm) << "\n";
    os << "# mag_unit = uT\n";
  }
  os << "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z";
  if (s.has_mag) os << ",mag_x,mag_y,mag_z,mag_fresh";
  if (trial.has_truth()) os << ",q_w,q_x,q_y,q_z";
  if (!trial.eval.empty()) os << ",eval";
  os << "\n";
  std::string row;
  for (std::size_t i = 0; i < trial.samples.size(); ++i) {
    const auto& m = trial.samples[i];
    row = format_exact(m.t);
    auto put = [&row](double x) {
      row += ',';
      row += format_exact(x);
    };
    for (int k = 0; k < 3; ++k) put(m.gyr[k]);
    for (int k = 0; k < 3; ++k) put(m.acc[k]);
    if (s.has_mag) {
      for (int k = 0; k < 3; ++k) put(m.mag[k]);
      row += m.mag_fresh ? ",1" : ",0";
    }
    if (trial.has_truth()) {
      const Quat& q = trial.truth[i];
      put(q.w()), put(q.x()), put(q.y()), put(q.z());
    }
    if (!trial.eval.empty()) row += trial.eval[i] ? ",1" : ",0";
    os << row << '\n';
  }
  return os.str();
}

}  // namespace afckf
