// The project's CSV format (README "Trial CSV format").
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>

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

/// Sensor-description keys of the `# key = value` header.
struct SensorKey {
  const char* name;
  const char* meaning;
};
constexpr SensorKey kSensorKeys[] = {
    {"imu_rate_hz", "nominal IMU rate, Hz (default: from the median time step)"},
    {"mag_rate_hz", "magnetometer rate, Hz"},
    {"gyro_noise_rad_s", "gyro white-noise sigma per sample, rad/s"},
    {"acc_noise_m_s2", "accelerometer white-noise sigma per sample, m/s^2"},
    {"mag_noise", "magnetometer white-noise sigma per sample, mag unit"},
    {"gyro_range_rad_s", "gyro full-scale range, rad/s"},
    {"gravity_m_s2", "local gravity, m/s^2"},
    {"earth_field_e", "local field, east component, mag unit"},
    {"earth_field_n", "local field, north component, mag unit"},
    {"earth_field_u", "local field, up component, mag unit"},
    {"field_norm", "local field norm, mag unit"},
    {"mag_unit", "magnetometer unit (text)"},
};

[[noreturn]] void fail(const std::string& where, std::size_t line, const std::string& what) {
  throw InputError(where + ":" + std::to_string(line) + ": " + what);
}
[[noreturn]] void fail_col(const std::string& where, std::size_t line, std::size_t col, const std::string& column,
                           const std::string& what) {
  throw InputError(where + ":" + std::to_string(line) + ":" + std::to_string(col) + ": column '" + column +
                   "': " + what);
}

void apply_sensor_key(SensorDescription& s, const std::string& key, const std::string& value, const std::string& where,
                      std::size_t line, bool& rate_given) {
  if (key == "mag_unit") {
    s.mag_unit = value;
    return;
  }
  const std::optional<double> parsed = parse_real(value);
  if (!parsed) fail(where, line, "header key '" + key + "': " + number_error(value));
  const double v = *parsed;
  if (key == "imu_rate_hz") {
    if (v <= 0) fail(where, line, "header key 'imu_rate_hz' must be positive");
    s.imu_rate_hz = v;
    rate_given = true;
  } else if (key == "mag_rate_hz") s.mag_rate_hz = v;
  else if (key == "gyro_noise_rad_s") s.gyro_noise_rad_s = v;
  else if (key == "acc_noise_m_s2") s.acc_noise_m_s2 = v;
  else if (key == "mag_noise") s.mag_noise = v;
  else if (key == "gyro_range_rad_s") s.gyro_range_rad_s = v;
  else if (key == "gravity_m_s2") s.gravity_m_s2 = v;
  else if (key == "earth_field_e") s.earth_field_enu.x() = v;
  else if (key == "earth_field_n") s.earth_field_enu.y() = v;
  else if (key == "earth_field_u") s.earth_field_enu.z() = v;
  else if (key == "field_norm") s.field_norm = v;
}

bool is_sensor_key(const std::string& key) {
  for (const auto& k : kSensorKeys)
    if (key == k.name) return true;
  return false;
}

}  // namespace

Trial read_csv_trial(const std::string& path) {
  Trial t = parse_csv_trial(read_file(path), path);
  t.name = std::filesystem::path(path).stem().string();
  return t;
}

Trial parse_csv_trial(const std::string& text, const std::string& where) {
  Trial trial;
  trial.source = where;
  trial.name = std::filesystem::path(where).stem().string();
  bool rate_given = false;

  std::array<int, kColumnCount> index;
  index.fill(-1);
  std::size_t n_columns = 0;
  std::vector<std::string> header;
  bool have_header = false;

  std::size_t pos = 0, line_no = 0;
  std::vector<std::string_view> fields;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string trimmed = std::string(trim(line));
    if (trimmed.empty()) continue;
    if (trimmed[0] == '#') {
      if (have_header) fail(where, line_no, "comment lines are only allowed before the header");
      const std::string body = std::string(trim(std::string_view(trimmed).substr(1)));
      const auto eq = body.find('=');
      if (eq == std::string::npos) continue;  // a free comment
      const std::string key = std::string(trim(std::string_view(body).substr(0, eq)));
      const std::string value = std::string(trim(std::string_view(body).substr(eq + 1)));
      if (is_sensor_key(key)) apply_sensor_key(trial.sensor, key, value, where, line_no, rate_given);
      else trial.metadata.emplace_back(key, value);
      continue;
    }
    // Split on commas.
    fields.clear();
    std::size_t a = 0;
    while (true) {
      const std::size_t b = line.find(',', a);
      fields.push_back(line.substr(a, b == std::string_view::npos ? std::string_view::npos : b - a));
      if (b == std::string_view::npos) break;
      a = b + 1;
    }
    if (!have_header) {
      have_header = true;
      n_columns = fields.size();
      for (std::size_t c = 0; c < fields.size(); ++c) {
        const std::string name = std::string(trim(fields[c]));
        int found = -1;
        for (int k = 0; k < kColumnCount; ++k)
          if (name == kColumnNames[k]) found = k;
        if (found < 0) fail_col(where, line_no, c + 1, name, "unknown column; valid columns: " + all_column_names());
        if (index[found] >= 0) fail_col(where, line_no, c + 1, name, "column appears twice");
        index[found] = static_cast<int>(c);
        header.push_back(name);
      }
      for (int k : {kT, kGyrX, kGyrY, kGyrZ, kAccX, kAccY, kAccZ})
        if (index[k] < 0) fail(where, line_no, std::string("missing required column '") + kColumnNames[k] + "'");
      auto group = [&](std::initializer_list<int> ks, const char* what) {
        int present = 0;
        for (int k : ks) present += index[k] >= 0;
        if (present != 0 && present != static_cast<int>(ks.size()))
          fail(where, line_no, std::string("incomplete column group: ") + what + " must all be present");
        return present != 0;
      };
      trial.sensor.has_mag = group({kMagX, kMagY, kMagZ}, "mag_x, mag_y, mag_z");
      if (index[kMagFresh] >= 0 && !trial.sensor.has_mag)
        fail(where, line_no, "column 'mag_fresh' given without mag_x, mag_y, mag_z");
      group({kQw, kQx, kQy, kQz}, "q_w, q_x, q_y, q_z");
      continue;
    }
    if (fields.size() != n_columns)
      fail(where, line_no,
           "expected " + std::to_string(n_columns) + " columns, found " + std::to_string(fields.size()));
    std::array<double, kColumnCount> v{};
    for (int k = 0; k < kColumnCount; ++k) {
      if (index[k] < 0) continue;
      const std::size_t c = static_cast<std::size_t>(index[k]);
      const std::optional<double> parsed = parse_real(fields[c]);
      if (!parsed) fail_col(where, line_no, c + 1, kColumnNames[k], number_error(fields[c]));
      v[k] = *parsed;
    }
    auto flag = [&](int k) {
      if (v[k] != 0.0 && v[k] != 1.0) fail_col(where, line_no, index[k] + 1, kColumnNames[k], "must be 0 or 1");
      return v[k] != 0.0;
    };
    MargSample s;
    s.t = v[kT];
    if (!trial.samples.empty() && !(s.t > trial.samples.back().t))
      fail_col(where, line_no, index[kT] + 1, "t",
               "time " + format_exact(s.t) + " is not after the previous " + format_exact(trial.samples.back().t) +
                   " (must strictly increase)");
    s.gyr = {v[kGyrX], v[kGyrY], v[kGyrZ]};
    s.acc = {v[kAccX], v[kAccY], v[kAccZ]};
    if (trial.sensor.has_mag) {
      s.mag = {v[kMagX], v[kMagY], v[kMagZ]};
      s.mag_fresh = index[kMagFresh] >= 0 ? flag(kMagFresh) : true;
    }
    if (index[kQw] >= 0) {
      Quat q(v[kQw], v[kQx], v[kQy], v[kQz]);
      const double n = q.norm();
      if (std::abs(n - 1.0) > kTruthNormTolerance)
        fail_col(where, line_no, index[kQw] + 1, "q_w",
                 "truth quaternion has norm " + format_exact(n) + " (must be 1 within " +
                     format_exact(kTruthNormTolerance) + ")");
      // Unit to double precision already: keep the bits (exact round trip); else normalise.
      trial.truth.push_back(std::abs(n - 1.0) < 1e-12 ? q : Quat(q.w() / n, q.x() / n, q.y() / n, q.z() / n));
    }
    if (index[kEval] >= 0) trial.eval.push_back(flag(kEval) ? 1 : 0);
    trial.samples.push_back(s);
  }
  if (!have_header) throw InputError(where + ": empty file (no header line)");
  if (trial.samples.empty()) throw InputError(where + ": no data rows after the header");
  detail::finish_sensor_description(trial, rate_given);
  return trial;
}

std::string format_csv_trial(const Trial& trial) {
  const auto& s = trial.sensor;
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
    os << "# mag_unit = " << s.mag_unit << "\n";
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

void write_csv_trial(const Trial& trial, const std::string& path) { write_file_atomic(path, format_csv_trial(trial)); }

}  // namespace afckf
