// The afckf command line, end to end through the built binary.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "afckf/core/io.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {
using Run = test::CliRun;
Run cli(const std::string& args) { return test::run_cli(args); }
}  // namespace

namespace {
/// The subcommands `afckf --help` lists: the first word of each indented line after
/// "commands:", so the list is main.cpp's table and nothing the test restates.
std::vector<std::string> listed_subcommands() {
  std::istringstream in(cli("--help").out);
  std::vector<std::string> names;
  bool in_commands = false;
  for (std::string line; std::getline(in, line);) {
    if (line == "commands:") in_commands = true;
    else if (in_commands && line.rfind("  ", 0) == 0) names.push_back(line.substr(2, line.find(' ', 2) - 2));
  }
  return names;
}
}  // namespace

TEST_CASE("cli: every subcommand has --help", "[cli]") {
  const std::vector<std::string> subcommands = listed_subcommands();
  INFO(cli("--help").out);
  REQUIRE(subcommands.size() >= 9);  // filters, eval, identify, tune, paper, broad, ablate, plot, simulate at least
  for (const std::string& sub : subcommands) {
    INFO(sub);
    const Run r = cli(sub + " --help");
    CHECK(r.code == 0);
    CHECK(r.out.find("afckf " + sub + ":") != std::string::npos);
  }
  CHECK(cli("").code == 2);
  CHECK(cli("frobnicate").code == 2);
}

TEST_CASE("cli: eval prints the documented JSON shape", "[cli]") {
  const auto dir = test::scratch_dir("cli_eval");
  SyntheticOptions o;
  o.duration_s = 3;
  o.body_rate_rad_s = [](double t) { return Vec3(0.2, 0.1 * t, 0.3); };
  const std::string path = (dir / "trial.csv").string();
  write_csv_trial(make_synthetic_trial(o), path);
  const Run r = cli("eval --data " + path + " --filter gyro,accmag --format json --threads 1");
  REQUIRE(r.code == 0);
  const auto json = nlohmann::json::parse(r.out);
  const auto& results = json.at("results");
  REQUIRE(results.size() == 2);
  CHECK(results[0].at("trial") == "trial");
  CHECK(results[0].at("filter") == "gyro");
  CHECK(results[1].at("filter") == "accmag");
  for (const auto& row : results) {
    CHECK(row.at("samples").is_number_unsigned());
    for (const std::string axis : {"roll", "pitch", "yaw"}) {
      CHECK(row.at("euler_rms_deg").at(axis).is_number_float());
      CHECK(row.at("euler_var_deg2").at(axis).is_number_float());
    }
    for (const std::string metric : {"total", "heading", "inclination"})
      CHECK(row.at("broad_rmse_deg").at(metric).is_number_float());
  }
  // Same result whatever the thread count.
  CHECK(cli("eval --data " + path + " " + path + " --filter gyro,accmag --format csv --threads 1").out ==
        cli("eval --data " + path + " " + path + " --filter gyro,accmag --format csv --threads 2").out);
  std::filesystem::remove_all(dir);
}

TEST_CASE("cli: errors name what is wrong", "[cli]") {
  const Run unknown = cli("eval --filter nosuch");
  CHECK(unknown.code != 0);
  CHECK(unknown.out.find("unknown filter 'nosuch'") != std::string::npos);
  const Run missing = cli("eval --data /nonexistent.csv --filter gyro");
  CHECK(missing.code != 0);
  CHECK(missing.out.find("/nonexistent.csv") != std::string::npos);
  const Run bad_set = cli("eval --filter gyro --set gyro.nope=1");
  CHECK(bad_set.code != 0);
  CHECK(bad_set.out.find("nope") != std::string::npos);
  const Run fmt = cli("eval --filter gyro --format xml");
  CHECK(fmt.code != 0);
  // Unsigned options do not wrap a negative number round to a huge one.
  const Run threads = cli("eval --filter gyro --threads -1");
  CHECK(threads.code != 0);
  CHECK(threads.out.find("'-1' for option '--threads' is not a whole number from 0 to 4294967295") !=
        std::string::npos);
  const auto dir = test::scratch_dir("cli_seed");
  for (const char* seed : {"-1", "9007199254740993", "1.5"}) {
    const Run run = cli(std::string("simulate --seed ") + seed + " --out " + (dir / "s.csv").string());
    CHECK(run.code != 0);
    CHECK(run.out.find("option '--seed' is not a whole number from 0 to 9007199254740992") != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(dir / "s.csv"));
  }
  std::filesystem::remove_all(dir);
  // A simulated-trial spec without seeds, or with an empty or out-of-range one, evaluates
  // nothing: an error, not an empty table and exit code 0.
  for (const char* spec : {"sim:healthy:", "sim:healthy:1,", "sim:healthy:-3", "sim:healthy:9007199254740993"}) {
    const Run run = cli(std::string("eval --filter gyro --data ") + spec);
    CHECK(run.code != 0);
    CHECK(run.out.find(std::string("trial spec '") + spec + "'") != std::string::npos);
  }
}

TEST_CASE("cli: bad input of every kind exits 1, names the file and the line, and leaves the output untouched",
          "[cli]") {
  const auto dir = test::scratch_dir("cli_bad_input");
  SyntheticOptions o;
  o.duration_s = 1;
  const std::string good = format_csv_trial(make_synthetic_trial(o));
  const auto header_end = good.find("\nt,") + 1;
  const std::string header = good.substr(0, header_end);
  const std::string rows = good.substr(good.find('\n', header_end) + 1);  // the data rows
  const auto file = [&](const std::string& name, const std::string& text) {
    const std::string path = (dir / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  };
  const std::string good_csv = file("good.csv", good);
  std::filesystem::create_directories(dir / "params_dir");
  // Each line of the header is `# key = value`: replace one key's line.
  const auto with_header_line = [&](const std::string& key, const std::string& line) {
    std::string text = good;
    const auto at = text.find("# " + key + " = ");
    REQUIRE(at != std::string::npos);
    return text.replace(at, text.find('\n', at) - at, line);
  };
  struct Case {
    std::string what, args, file_and_line, message;
  };
  const std::vector<Case> cases = {
      {"gravity 0", "eval --data " + file("g0.csv", with_header_line("gravity_m_s2", "# gravity_m_s2 = 0")),
       "g0.csv:", "'gravity_m_s2' = 0 must be > 0"},
      {"negative sigma",
       "eval --data " + file("neg.csv", with_header_line("gyro_noise_rad_s", "# gyro_noise_rad_s = -1")),
       "neg.csv:", "must be >= 0"},
      {"duplicate header key", "eval --data " + file("dup.csv", "# imu_rate_hz = 100\n" + good),
       "dup.csv:", "given twice"},
      {"gap of 1e6 s",
       "eval --data " +
           file("gap.csv", good + "1000000" + rows.substr(rows.find(','), rows.find('\n') - rows.find(',')) + "\n"),
       "gap.csv:", "steps longer than 1 s"},
      {"binary garbage",
       "eval --data " + file("bin.csv", std::string("\x7f"
                                                    "ELF\x02\x01\x01\0\0\x1b[2J\n",
                                                    14)),
       "bin.csv:1:1", "\\x7fELF\\x02\\x01\\x01\\x00\\x00\\x1b[2J"},
      {"a 2 MB field", "eval --data " + file("wide.csv", header + "t," + std::string(2'000'000, 'g') + "\n"),
       "wide.csv:", "line longer than"},
      {"a directory for a parameter file",
       "eval --data " + good_csv + " --params madgwick=" + (dir / "params_dir").string(), "params_dir",
       "is a directory"},
      {"a parameter given twice",
       "eval --data " + good_csv + " --params madgwick=" + file("twice.ini", "beta = 0.1\nbeta = 0.2\n"), "twice.ini:2",
       "given twice"},
      {"a calibration entry of 1e300",
       "eval --data " + good_csv + " --calibration " +
           file("cal.ini", "acc_offset_x_m_s2 = 0\nacc_offset_y_m_s2 = 0\nacc_offset_z_m_s2 = 1e300\n"),
       "cal.ini:3", "outside"},
      {"a non-finite --set", "eval --data " + good_csv + " --set madgwick.beta=nan", "madgwick", "not finite"},
      {"a non-finite option", "simulate --duration inf", "--duration", "not finite"},
      {"a negative field norm", "identify --data " + good_csv + " --field-norm -5", "reference_field_norm", ">= 0"},
  };
  const std::string out = (dir / "out.md").string();
  for (const Case& c : cases) {
    INFO(c.what << ": afckf " << c.args);
    file("out.md", "old results\n");
    const bool eval = c.args.rfind("eval", 0) == 0;
    const Run plain = cli(c.args + (eval ? " --filter madgwick" : "") + " --out " + out);
    INFO(plain.out);
    CHECK(plain.code == 1);
    CHECK(plain.out.find(c.file_and_line) != std::string::npos);
    CHECK(plain.out.find(c.message) != std::string::npos);
    CHECK(plain.out.size() < 1000);
    CHECK(plain.out.find('\0') == std::string::npos);
    CHECK(read_file(out) == "old results\n");
  }
  // What is no error: a byte order mark and CRLF line endings.
  std::string crlf;
  for (char ch : good) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
  const Run bom =
      cli("eval --filter madgwick --format csv --data " + file("bom.csv", "\xef\xbb\xbf" + crlf) + " " + good_csv);
  INFO(bom.out);
  CHECK(bom.code == 0);
  std::filesystem::remove_all(dir);
}

TEST_CASE("cli: eval --show-params says where each value came from, in priority order", "[cli]") {
  // The built-in trial declares its noise sigmas; a calibration gives omega_1_m; --set wins
  // over both, and a parameter file over the calibration.
  const auto dir = std::filesystem::temp_directory_path() / "afckf_test_show_params";
  std::filesystem::create_directories(dir);
  const auto calibration = dir / "cal.ini";
  const auto params = dir / "afckf.ini";
  std::ofstream(calibration) << "omega1_m = 0.01\nomega2_m = -0.02\n";
  std::ofstream(params) << "omega_2_m = 0.005\n";
  const Run r = cli("eval --filter afckf --show-params --set afckf.gyro_sigma_rad_s=0.01 --calibration " +
                    calibration.string() + " --params afckf=" + params.string());
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("gyro_sigma_rad_s = 0.01  (command line: --set afckf.gyro_sigma_rad_s=0.01)"));
  CHECK_THAT(r.out, Catch::Contains("acc_sigma_m_s2 = 0.03  (sensor: sensor description acc_noise_m_s2)"));
  CHECK_THAT(r.out, Catch::Contains("omega_1_m = 0.01  (calibration: " + calibration.string() + ")"));
  CHECK_THAT(r.out, Catch::Contains("omega_2_m = 0.005  (file: " + params.string() + ":1)"));
  CHECK_THAT(r.out, Catch::Contains("beta = 1.5  (default)"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("cli: filters lists parameters and writes an INI template that eval reads back", "[cli]") {
  const Run r = cli("filters");
  CHECK(r.code == 0);
  CHECK(r.out.find("gyro_bias_x_rad_s") != std::string::npos);
  const auto dir = test::scratch_dir("cli_ini");
  const std::string ini = (dir / "gyro.ini").string();
  const Run t = cli("filters --ini gyro > " + ini);
  CHECK(t.code == 0);
  const Run e = cli("eval --filter gyro --params gyro=" + ini);
  CHECK(e.code == 0);
  std::filesystem::remove_all(dir);
}

namespace {

/// Header fields and data rows of a CSV file (no quoting: the trace and ablation files
/// quote nothing but labels, which these tests do not split).
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};
std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string f; std::getline(ss, f, ',');) out.push_back(f);
  return out;
}
Csv read_csv(const std::filesystem::path& path) {
  std::ifstream in(path);
  Csv csv;
  std::string line;
  if (std::getline(in, line)) csv.header = split_commas(line);
  while (std::getline(in, line)) csv.rows.push_back(split_commas(line));
  return csv;
}

}  // namespace

TEST_CASE("cli: eval --trace writes the estimates, the errors and each filter's signals", "[cli]") {
  const auto dir = test::scratch_dir("cli_trace");
  SyntheticOptions o;
  o.duration_s = 3;
  o.body_rate_rad_s = [](double t) { return Vec3(0.2, 0.1 * t, 0.3); };
  const Trial trial = make_synthetic_trial(o);
  const std::string path = (dir / "trial.csv").string();
  write_csv_trial(trial, path);
  const Run r =
      cli("eval --data " + path + " --filter afckf,madgwick,gyro --trace " + (dir / "trace").string() + " --threads 1");
  REQUIRE(r.code == 0);
  const std::vector<std::string> fixed = {"t",
                                          "eval",
                                          "q_w",
                                          "q_x",
                                          "q_y",
                                          "q_z",
                                          "roll_deg",
                                          "pitch_deg",
                                          "yaw_deg",
                                          "err_roll_deg",
                                          "err_pitch_deg",
                                          "err_yaw_deg",
                                          "err_total_deg",
                                          "err_heading_deg",
                                          "err_inclination_deg"};
  for (const std::string filter : {"afckf", "madgwick", "gyro"}) {
    INFO(filter);
    const Csv csv = read_csv(dir / "trace" / ("trial." + filter + ".trace.csv"));
    REQUIRE(csv.header.size() >= fixed.size());
    CHECK(std::vector<std::string>(csv.header.begin(), csv.header.begin() + fixed.size()) == fixed);
    CHECK(csv.rows.size() == trial.size());
    for (const auto& row : csv.rows) REQUIRE(row.size() == csv.header.size());
    // The signal columns are the filter's, in its order.
    const auto& info = builtin_registry().get(filter);
    const auto signals = info.make(info.defaults(), trial.sensor)->diagnostic_signals();
    REQUIRE(csv.header.size() == fixed.size() + signals.size());
    for (std::size_t k = 0; k < signals.size(); ++k) CHECK(csv.header[fixed.size() + k] == signals[k].name);
  }
  // The AFCKF's flags are 0/1, its window at least 1, and it did use the accelerometer.
  const Csv a = read_csv(dir / "trace" / "trial.afckf.trace.csv");
  auto column = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(a.header.begin(), a.header.end(), name) - a.header.begin());
  };
  std::size_t used = 0;
  for (const auto& row : a.rows) {
    const double flag = std::stod(row[column("accelerometer_used")]);
    CHECK((flag == 0.0 || flag == 1.0));
    CHECK(std::stod(row[column("window")]) >= 1.0);
    used += flag == 1.0;
  }
  CHECK(used > a.rows.size() / 2);
  // The errors in the trace are those eval reports: the RMS of err_total_deg over the rows.
  double sum2 = 0.0;
  for (const auto& row : a.rows) sum2 += std::pow(std::stod(row[column("err_total_deg")]), 2);
  const Run json = cli("eval --data " + path + " --filter afckf --format json --threads 1");
  REQUIRE(json.code == 0);
  const double total = nlohmann::json::parse(json.out).at("results").at(0).at("broad_rmse_deg").at("total");
  CHECK(std::sqrt(sum2 / a.rows.size()) == Approx(total).epsilon(1e-9));
  // --plot without --trace is an error that says so.
  const Run bad = cli("eval --data " + path + " --filter afckf --plot");
  CHECK(bad.code == 1);
  CHECK(bad.out.find("--plot needs --trace") != std::string::npos);
}

TEST_CASE("cli: plot renders a trace, and names the columns when asked for one it lacks", "[cli]") {
  const auto dir = test::scratch_dir("cli_plot");
  SyntheticOptions o;
  o.duration_s = 2;
  const std::string path = (dir / "trial.csv").string();
  write_csv_trial(make_synthetic_trial(o), path);
  REQUIRE(cli("eval --data " + path + " --filter afckf --trace " + dir.string() + " --threads 1").code == 0);
  const std::string trace = (dir / "trial.afckf.trace.csv").string();
  const Run missing = cli("plot " + trace + " --signals no_such_signal --out " + (dir / "x").string());
  if (missing.out.find("gnuplot is not installed") != std::string::npos) {
    WARN("gnuplot is absent: plot rendering not tested");
    return;
  }
  CHECK(missing.code == 1);
  CHECK(missing.out.find("no column 'no_such_signal'") != std::string::npos);
  CHECK(missing.out.find("kappa") != std::string::npos);  // the list of what it has
  const Run ok =
      cli("plot " + trace + " --signals kappa,field_membership accelerometer_used --from 0.5 --to 1.5 --out " +
          (dir / "chart").string());
  CHECK(ok.code == 0);
  CHECK(std::filesystem::file_size(dir / "chart.png") > 1000);
  const Run not_trace = cli("plot " + path);
  CHECK(not_trace.code == 1);
  CHECK(not_trace.out.find("not a trace") != std::string::npos);
}

TEST_CASE(
    "cli: ablate writes one row per variant, and switching off the magnetometer costs yaw in the "
    "spin",
    "[cli][sim]") {
  const auto dir = test::scratch_dir("cli_ablate");
  const Run r = cli("ablate --filter afckf --seeds 1 --duration 20 --threads 2 --out " + dir.string());
  REQUIRE(r.code == 0);
  const Csv csv = read_csv(dir / "ablation.csv");
  const auto& info = builtin_registry().get("afckf");
  CHECK(csv.header == std::vector<std::string>{"variant", "damaged_roll_deg", "damaged_pitch_deg", "damaged_yaw_deg",
                                               "healthy_roll_deg", "healthy_pitch_deg", "healthy_yaw_deg"});
  REQUIRE(csv.rows.size() == 1 + info.ablations.size());
  CHECK(csv.rows[0][0] == "defaults");
  auto row_of = [&](const std::string& label) {
    for (const auto& row : csv.rows)
      if (row[0] == label) return row;
    FAIL("no row " << label);
    return std::vector<std::string>{};
  };
  // Known in sign: without the magnetometer the gyro's scale error at 15.5 rad/s integrates
  // into the heading, with no correction.
  const double with_mag = std::stod(row_of("defaults")[3]),
               gyro_only = std::stod(row_of("E: yaw from the gyro only")[3]);
  INFO("damaged-rotor yaw RMS: defaults " << with_mag << ", gyro only " << gyro_only);
  CHECK(gyro_only > 2.0 * with_mag);
  CHECK(std::filesystem::exists(dir / "ablation.md"));
  CHECK(read_csv(dir / "ablation_trials.csv").rows.size() == 2 * (1 + info.ablations.size()));
  // A filter that lists no ablations is an error that says so.
  const Run none = cli("ablate --filter madgwick --seeds 1 --duration 2 --out " + dir.string());
  CHECK(none.code == 1);
  CHECK(none.out.find("lists no ablations") != std::string::npos);
}
