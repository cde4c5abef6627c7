// afckf identify: sensor calibration and the AFCKF's centrifugal constants from data
// (identification/), written as an INI that `--calibration` applies anywhere.
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <boost/program_options.hpp>
#include <cmath>
#include <iostream>
#include <map>
#include <sstream>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/params.hpp"
#include "afckf/core/text.hpp"
#include "afckf/identification/identification.hpp"
#include "common/cli_common.hpp"
#include "common/commands.hpp"
#include "common/trial_source.hpp"
#include "common/usage_error.hpp"

namespace po = boost::program_options;

namespace afckf::cli {

namespace {

/// The numbers of a truth (or any INI) file by key.
std::map<std::string, double> read_key_values(const std::string& path) {
  std::map<std::string, double> out;
  for (const IniEntry& e : parse_ini(read_file(path), path)) {
    const auto v = parse_real(e.value);
    if (!v)
      throw InputError(path + ":" + std::to_string(e.line) + ": '" + excerpt(e.key) + "': " + number_error(e.value));
    out.emplace(e.key, *v);
  }
  return out;
}

/// The mean accelerometer reading over every sample of `trials` (zero without samples).
Vec3 mean_specific_force(const std::vector<Trial>& trials) {
  Vec3 mean_acc = Vec3::Zero();
  double n = 0;
  for (const auto& tr : trials)
    for (const auto& s : tr.samples) {
      mean_acc += s.acc;
      n += 1;
    }
  return mean_acc / std::max(n, 1.0);
}

std::string number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

/// Truth values comparable with what the identification estimates (documented in the
/// table's last column): gauges and in-flight effects of the simulator's error model.
struct TruthRow {
  double value;
  std::string note;
};

constexpr const char* kAxis[3] = {"x", "y", "z"};

/// Gyro: in flight the offset also holds the g-sensitivity at the mean specific force.
void add_gyro_offset_truth(const std::map<std::string, double>& t, const std::vector<Trial>& trials,
                           std::map<std::string, TruthRow>& out) {
  auto has = [&](const std::string& k) { return t.count(k) != 0; };
  Mat3 g;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const std::string k = "gyro_g_sensitivity_" + std::to_string(i) + std::to_string(j) + "_rad_s_per_m_s2";
      if (!has(k)) return;
      g(i, j) = t.at(k);
    }
  const Vec3 mean_acc = mean_specific_force(trials);
  for (int i = 0; i < 3; ++i) {
    const std::string k = std::string("gyro_offset_") + kAxis[i] + "_rad_s";
    // The calibration sweep's truth also gives the mean of the bias random walk over
    // the recording (gyro_bias_walk_mean_*): part of the bias the data carry.
    const std::string walk = std::string("gyro_bias_walk_mean_") + kAxis[i] + "_rad_s";
    if (has(k) && has(walk))
      out[k] = {t.at(k) + (g * mean_acc)[i] + t.at(walk), "offset + g-sensitivity · mean f + mean bias walk"};
    else if (has(k)) out[k] = {t.at(k) + (g * mean_acc)[i], "offset + g-sensitivity · mean f"};
  }
}

std::map<std::string, TruthRow> comparable_truth(const std::map<std::string, double>& t,
                                                 const identification::IdentifyResult& result,
                                                 const std::vector<Trial>& trials) {
  std::map<std::string, TruthRow> out;
  for (const auto& [k, v] : t) out[k] = {v, ""};
  auto has = [&](const std::string& k) { return t.count(k) != 0; };
  auto matrix = [&](const std::string& prefix, Mat3* m) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const std::string k = prefix + "_matrix_" + std::to_string(i) + std::to_string(j);
        if (!has(k)) return false;
        (*m)(i, j) = t.at(k);
      }
    return true;
  };
  add_gyro_offset_truth(t, trials, out);
  // Mag: the in-flight hard iron includes the motor-current field; without attitude M is
  // only the symmetric factor of the truth (sqrt(MᵀM)).
  for (int i = 0; i < 3; ++i) {
    const std::string k = std::string("mag_offset_") + kAxis[i] + "_uT";
    const std::string motor = std::string("mag_motor_field_") + kAxis[i] + "_uT";
    if (has(k) && has(motor) && t.at(motor) != 0.0)
      out[k] = {t.at(k) + t.at(motor), "hard iron + mean motor field (spin)"};
  }
  const bool aligned = result.calibration.earth_field_enu_uT.has_value();
  Mat3 m;
  if (!aligned && matrix("mag", &m)) {
    Eigen::SelfAdjointEigenSolver<Mat3> es(m.transpose() * m);
    const Mat3 sym = es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        out["mag_matrix_" + std::to_string(i) + std::to_string(j)] = {sym(i, j), "sqrt(MᵀM): rotation not observable"};
  }
  // Acc offsets from the flight (matrix not identified, identity): the offset then also holds
  // the true matrix's effect at the mean specific force, b + (M⁻¹ − I) f̄.
  bool acc_from_flight = false;
  for (const auto& r : result.reports)
    if (r.problem == "lever-arm")
      for (const auto& c : r.constants) acc_from_flight |= c.key.rfind("acc_offset", 0) == 0;
  for (const auto& r : result.reports) acc_from_flight &= r.problem != "acc";
  if (acc_from_flight && matrix("acc", &m)) {
    const Vec3 extra = (m.inverse() - Mat3::Identity()) * mean_specific_force(trials);
    for (int i = 0; i < 3; ++i) {
      const std::string k = std::string("acc_offset_") + kAxis[i] + "_m_s2";
      if (has(k)) out[k] = {t.at(k) + extra[i], "offset + (M⁻¹ − I) · mean f (M not fitted in flight)"};
    }
  }
  // Acc from rest: upper-triangular gauge, the R factor of the truth's QR.
  bool acc_from_rest = false;
  for (const auto& r : result.reports) acc_from_rest |= r.problem == "acc";
  if (acc_from_rest && matrix("acc", &m)) {
    Eigen::HouseholderQR<Mat3> qr(m);
    Mat3 r = qr.matrixQR().triangularView<Eigen::Upper>();
    for (int i = 0; i < 3; ++i)
      if (r(i, i) < 0) r.row(i) *= -1.0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        out["acc_matrix_" + std::to_string(i) + std::to_string(j)] = {r(i, j), "R of QR(M): upper-triangular gauge"};
  }
  return out;
}

/// What each problem found: constants with their standard deviation, notes, skips.
void print_reports(const identification::IdentifyResult& result, std::ostream& os) {
  for (const auto& r : result.reports) {
    os << "== " << r.problem << " ==\n";
    for (const auto& b : r.brief_reports) os << "  " << b << "\n";
    os << "  samples " << r.samples;
    if (r.problem != "noise") os << ", residual RMS " << number(r.residual_rms) << " " << r.residual_unit;
    os << "\n";
    for (const auto& c : r.constants)
      os << "  " << c.key << " = " << number(c.value) << " ± " << number(c.std) << (c.weak ? "  (WEAK)" : "") << "\n";
    for (const auto& n : r.notes) os << "  note: " << n << "\n";
  }
  for (const auto& s : result.skipped) os << "== skipped ==\n  " << s << "\n";
}

/// The identified constants against the truth `table` (comparable_truth), as Markdown.
void print_truth_comparison(const std::map<std::string, TruthRow>& table, const identification::IdentifyResult& result,
                            std::ostream& os) {
  os << "\n| constant | identified | std | truth | error | error/std | truth is |\n"
        "|---|---:|---:|---:|---:|---:|---|\n";
  for (const auto& r : result.reports)
    for (const auto& c : r.constants) {
      if (r.problem == "lever-arm" && c.key.rfind("acc_offset", 0) == 0 && result.calibration.statistic("acc_samples"))
        continue;  // residual offsets after a rest calibration: no truth to compare
      const auto it = table.find(c.key);
      if (it == table.end()) continue;
      const double err = c.value - it->second.value;
      os << "| " << c.key << (r.problem == "centrifugal" ? " (direct eq. 13 fit)" : "") << " | " << number(c.value)
         << " | " << number(c.std) << " | " << number(it->second.value) << " | " << number(err) << " | "
         << (c.std > 0 ? number(err / c.std) : std::string("-")) << " | "
         << (it->second.note.empty() ? "as simulated" : it->second.note) << " |\n";
    }
  // What the calibration file holds for eq. 13 (−r_x, −r_y when the lever arm was fitted).
  const auto& cal = result.calibration;
  for (const auto& [key, value] : {std::pair{"omega1_m", cal.omega1_m}, std::pair{"omega2_m", cal.omega2_m}}) {
    const auto it = table.find(key);
    if (!value || it == table.end()) continue;
    const double std = cal.statistic(std::string(key) + "_std").value_or(0.0);
    const double err = *value - it->second.value;
    os << "| " << key << " (calibration file) | " << number(*value) << " | " << number(std) << " | "
       << number(it->second.value) << " | " << number(err) << " | " << (std > 0 ? number(err / std) : std::string("-"))
       << " | as simulated |\n";
  }
}

}  // namespace

int cmd_identify(int argc, char** argv) {
  po::options_description opts(
      "afckf identify: calibration constants from data with Ceres (noise, gyro, acc, centrifugal, lever arm, mag)");
  std::vector<std::string> data;
  std::string what = "all", out, truth;
  double field_norm = 0.0;
  unsigned threads = 0;
  bool verbose = false;
  opts.add_options()("help,h", "show this help")(
      "data", po::value(&data)->multitoken(),
      (std::string("trial specs, pooled (one sensor): ") + kTrialSpecHelp).c_str())(
      "what", po::value(&what)->default_value("all"),
      "problems: all or a list of noise,gyro,acc,centrifugal,lever-arm,mag (named problems that lack their data "
      "are an error; with 'all' they are skipped with a note)")("out", po::value(&out),
                                                                "write the calibration INI here (default: print it)")(
      "field-norm", real_value(&field_norm, 0.0),
      "known local magnetic field norm, trial unit (0: the trials' earth field, or det(M) = 1)")(
      "truth", po::value(&truth), "a simulator truth file (FILE.truth.ini): print identified against true")(
      "threads", po::value(&threads)->default_value(0), "threads for loading trials")(
      "verbose", po::bool_switch(&verbose), "Ceres progress per iteration");
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  if (data.empty()) throw UsageError("--data is required (the recordings to identify from)");

  identification::IdentifyOptions options;
  options.problems = as_usage([&] { return identification::parse_problems(what); });
  options.skip_missing = what == "all";
  options.mag.reference_field_norm = field_norm;
  for (auto* s : {&options.gyro.solver, &options.acc.solver, &options.spin.solver, &options.mag.solver})
    s->verbose = verbose;
  // The options are the command line's: checked before any trial is read (identify checks again).
  if (const std::string why = options.validate(); !why.empty()) throw UsageError("identify: " + why);
  as_usage([&] { check_simulated_samples(data); });  // a malformed sim: spec is the command line's
  const std::vector<Trial> trials = load_trial_specs(data, threads);
  const auto result = identification::identify(trials, options);

  print_reports(result, std::cout);
  if (!truth.empty())
    print_truth_comparison(comparable_truth(read_key_values(truth), result, trials), result, std::cout);

  std::string header = "afckf identify --what " + what;
  for (const auto& d : data) header += " --data " + d;
  if (out.empty()) {
    std::cout << "\n" << format_calibration_ini(result.calibration, header);
  } else {
    write_calibration_ini(result.calibration, out, header);
    std::cout << "\nwrote " << out << "\n";
  }
  return 0;
}

}  // namespace afckf::cli
