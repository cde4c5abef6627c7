// The afckf command line, end to end through the built binary.
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <hdf5.h>
#include <nlohmann/json.hpp>

#include "afckf/core/io.hpp"
#include "afckf/core/metrics.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/core/text.hpp"
#include "afckf/filters/builtin.hpp"
#include "afckf/io/trace.hpp"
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
    else if (line.empty()) in_commands = false;  // the table ends at a blank line (the exit codes follow)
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

TEST_CASE("cli: --version gives the project's version, the commit and the build type, CITATION.cff the same version",
          "[cli]") {
  // The version is the one CMakeLists.txt's project() declares, read here from the file (the
  // binary takes it from CMake), and CITATION.cff must cite that release.
  const std::string source_dir = AFCKF_SOURCE_DIR;
  std::smatch m;
  const std::string cmake = read_file(source_dir + "/CMakeLists.txt");
  REQUIRE(std::regex_search(cmake, m, std::regex(R"(project\(afckf VERSION ([0-9]+\.[0-9]+\.[0-9]+))")));
  const std::string version = m[1];
  const Run r = cli("--version");
  REQUIRE(r.code == 0);
  CHECK(std::regex_match(r.out, std::regex("afckf " + std::regex_replace(version, std::regex(R"(\.)"), R"(\.)") +
                                           R"( \(commit ([0-9a-f]{7,}(\+dirty)?|unknown), )"
                                           R"((Release|Debug|RelWithDebInfo|MinSizeRel|unspecified) build\)\n)")));
  const std::string citation = read_file(source_dir + "/CITATION.cff");
  CHECK(citation.rfind("cff-version: 1.2.0\n", 0) == 0);
  CHECK(citation.find("\nversion: " + version + "\n") != std::string::npos);
  // The usage names it.
  CHECK_THAT(cli("--help").out, Catch::Contains("afckf --version"));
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
    // The keys are the CSV's columns, written out here so that a renamed one fails.
    for (const std::string key : {"roll_rms_deg", "pitch_rms_deg", "yaw_rms_deg", "roll_var_deg2", "pitch_var_deg2",
                                  "yaw_var_deg2", "total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg"})
      CHECK(row.at(key).is_number_float());
  }
  // Same result whatever the thread count.
  CHECK(cli("eval --data " + path + " " + path + " --filter gyro,accmag --format csv --threads 1").out ==
        cli("eval --data " + path + " " + path + " --filter gyro,accmag --format csv --threads 2").out);
  std::filesystem::remove_all(dir);
}

TEST_CASE("cli: eval reports a filter that refuses a trial in its row, with the reason, and runs the others",
          "[cli][evaluation]") {
  // The evaluation step's failure policy (core/evaluation.hpp), seen from the command line:
  // mekf takes its gyro sigma from the recording (bounds [1e-5, 0.5] rad/s), so a recording
  // that claims 2 rad/s of gyro noise is refused by mekf alone; eval used to stop there.
  const auto dir = test::scratch_dir("cli_eval_refused");
  SyntheticOptions o;
  o.duration_s = 2;
  o.body_rate_rad_s = [](double) { return Vec3(0.2, 0.1, 0.3); };
  Trial trial = make_synthetic_trial(o);
  trial.sensor.gyro_noise_rad_s = 2.0;
  const std::string path = (dir / "noisy.csv").string();
  write_csv_trial(trial, path);
  const Run r = cli("eval --data " + path + " --filter madgwick,mekf --format csv --threads 1");
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("noisy,madgwick,ok,"));
  CHECK_THAT(r.out, Catch::Contains("noisy,mekf,filter_failed,0,0,,,"));
  CHECK_THAT(r.out, Catch::Contains("afckf eval: noisy: mekf failed: ") && Catch::Contains("gyro_sigma_rad_s"));
  const Run md = cli("eval --data " + path + " --filter mekf --threads 1");
  REQUIRE(md.code == 0);
  CHECK_THAT(md.out, Catch::Contains("failed: ") && Catch::Contains("is outside"));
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

TEST_CASE("cli: bad data of every kind exits 1, names the file and the line, and leaves the output untouched",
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
  std::filesystem::create_directories(dir / "no_trials");
  // Each line of the header is `# key = value`: replace one key's line.
  const auto with_header_line = [&](const std::string& key, const std::string& line) {
    std::string text = good;
    const auto at = text.find("# " + key + " = ");
    REQUIRE(at != std::string::npos);
    return text.replace(at, text.find('\n', at) - at, line);
  };
  const std::string g0 = file("g0.csv", with_header_line("gravity_m_s2", "# gravity_m_s2 = 0"));
  const std::string bad_cal =
      file("cal.ini", "acc_offset_x_m_s2 = 0\nacc_offset_y_m_s2 = 0\nacc_offset_z_m_s2 = 1e300\n");
  struct Case {
    std::string what, args, file_and_line, message;
  };
  // eval's cases write the table to `out` (it must stay as it was); the other commands' to a
  // folder `folder` that must not appear.
  const std::string out = (dir / "out.md").string(), folder = (dir / "folder").string();
  const std::vector<Case> cases = {
      {"eval: gravity 0", "eval --data " + g0, "g0.csv:", "'gravity_m_s2' = 0 must be > 0"},
      {"eval: negative sigma",
       "eval --data " + file("neg.csv", with_header_line("gyro_noise_rad_s", "# gyro_noise_rad_s = -1")),
       "neg.csv:", "must be >= 0"},
      {"eval: duplicate header key", "eval --data " + file("dup.csv", "# imu_rate_hz = 100\n" + good), "dup.csv:",
       "given twice"},
      {"eval: gap of 1e6 s",
       "eval --data " +
           file("gap.csv", good + "1000000" + rows.substr(rows.find(','), rows.find('\n') - rows.find(',')) + "\n"),
       "gap.csv:", "steps longer than 1 s"},
      {"eval: binary garbage",
       "eval --data " + file("bin.csv", std::string("\x7f"
                                                    "ELF\x02\x01\x01\0\0\x1b[2J\n",
                                                    14)),
       "bin.csv:1:1", "\\x7fELF\\x02\\x01\\x01\\x00\\x00\\x1b[2J"},
      {"eval: a 2 MB field", "eval --data " + file("wide.csv", header + "t," + std::string(2'000'000, 'g') + "\n"),
       "wide.csv:", "line longer than"},
      {"eval: a missing file", "eval --data " + (dir / "nonexistent.csv").string(), "nonexistent.csv", ""},
      {"eval: a directory for a parameter file",
       "eval --data " + good_csv + " --params madgwick=" + (dir / "params_dir").string(), "params_dir",
       "is a directory"},
      {"eval: a parameter given twice",
       "eval --data " + good_csv + " --params madgwick=" + file("twice.ini", "beta = 0.1\nbeta = 0.2\n"),
       "twice.ini:2", "given twice"},
      {"eval: a calibration entry of 1e300", "eval --data " + good_csv + " --calibration " + bad_cal, "cal.ini:3",
       "outside"},
      {"identify: a malformed trial", "identify --data " + g0 + " --out " + folder, "g0.csv:", "must be > 0"},
      {"tune: a malformed training trial", "tune --filter madgwick --train " + g0 + " --out " + folder, "g0.csv:",
       "must be > 0"},
      {"broad: a folder without trials", "broad --dir " + (dir / "no_trials").string() + " --out " + folder,
       "no_trials", "no .hdf5 trials found"},
      {"ablate: a BROAD folder without trials",
       "ablate --broad " + (dir / "no_trials").string() + " --seeds 0 --out " + folder, "no_trials", "no .hdf5"},
      {"paper: a calibration file that is not there",
       "paper --seeds 1 --duration 1 --calibration " + (dir / "none_{seed}.ini").string() + " --out " + folder,
       "none_1.ini", ""},
      {"sweep: a calibration entry of 1e300",
       "sweep --values mag_noise_uT=0.5 --seeds 1 --duration 1 --filter gyro --calibration " + bad_cal + " --out " +
           folder,
       "cal.ini:3", "outside"},
      {"merge: a folder that is no shard", "merge " + (dir / "no_trials").string() + " --out " + folder, "no_trials",
       "no sweep.json"},
      {"plot: a recording that is no trace", "plot " + good_csv + " --out " + folder, "good.csv", "not a trace"},
      {"simulate: a file where its folder should be",
       "simulate --scenario healthy --duration 1 --out " + (dir / "good.csv" / "s.csv").string(), "good.csv/s.csv",
       ""},
  };
  for (const Case& c : cases) {
    INFO(c.what << ": afckf " << c.args);
    file("out.md", "old results\n");
    const bool eval = c.args.rfind("eval", 0) == 0;
    const Run plain = cli(c.args + (eval ? " --filter madgwick --out " + out : std::string()));
    INFO(plain.out);
    CHECK(plain.code == 1);
    const std::string command = c.args.substr(0, c.args.find(' '));
    CHECK_THAT(plain.out, Catch::StartsWith("afckf " + command + ": error: ") || Catch::Contains("\nafckf " + command + ": error: "));
    CHECK(plain.out.find(c.file_and_line) != std::string::npos);
    CHECK(plain.out.find(c.message) != std::string::npos);
    // A data error is no usage error: it does not send the user to --help.
    CHECK(plain.out.find("--help)") == std::string::npos);
    CHECK(plain.out.size() < 1000);
    CHECK(plain.out.find('\0') == std::string::npos);
    CHECK(read_file(out) == "old results\n");
    CHECK_FALSE(std::filesystem::exists(folder));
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

TEST_CASE("cli: a usage error of every command exits 2, names the option and points to --help, before any work",
          "[cli]") {
  const auto dir = test::scratch_dir("cli_usage_errors");
  const std::string folder = (dir / "out").string();
  const std::string trial = (dir / "trial.csv").string();
  SyntheticOptions o;
  o.duration_s = 1;
  write_csv_trial(make_synthetic_trial(o), trial);
  struct Case {
    std::string what, args, message;
  };
  const std::vector<Case> cases = {
      {"filters: an unknown option", "filters --nosuch", "unrecognised option '--nosuch'"},
      {"filters: an unknown filter", "filters --ini nosuch", "unknown filter 'nosuch'"},
      {"eval: an unknown format", "eval --data " + trial + " --format xml", "--format must be md, csv, json or long"},
      {"eval: an unknown filter", "eval --data " + trial + " --filter nosuch", "unknown filter 'nosuch'"},
      {"eval: a negative count", "eval --data " + trial + " --threads -1",
       "'-1' for option '--threads' is not a whole number from 0 to 4294967295"},
      {"eval: a --set that is not finite", "eval --data " + trial + " --set madgwick.beta=nan", "not finite"},
      {"eval: a --set of no parameter", "eval --data " + trial + " --set madgwick.nope=1", "nope"},
      {"eval: a --set of a filter not run", "eval --data " + trial + " --filter gyro --set madgwick.beta=0.1",
       "is not among --filter"},
      {"eval: a --params without a file", "eval --data " + trial + " --params madgwick", "expected NAME=FILE.ini"},
      {"eval: --plot without --trace", "eval --data " + trial + " --plot", "--plot needs --trace"},
      {"eval: an unknown --init", "eval --data " + trial + " --init sideways", "sideways"},
      {"eval: a sim: spec without seeds", "eval --data sim:healthy:", "trial spec 'sim:healthy:'"},
      {"eval: nested output folders",
       "eval --data " + trial + " --estimates " + folder + " --trace " + folder + "/trace", "one folder is inside"},
      {"eval: an empty value", "eval --data " + trial + " --filter ''", "option '--filter' has an empty value"},
      {"identify: no --data", "identify --out " + folder, "--data is required"},
      {"identify: a negative field norm", "identify --data " + trial + " --field-norm -5 --out " + folder,
       "reference_field_norm"},
      {"identify: an unknown problem", "identify --data " + trial + " --what nosuch --out " + folder, "nosuch"},
      {"tune: no filter", "tune --train " + trial + " --out " + folder, "--filter NAME or --all is required"},
      {"tune: --all and --filter", "tune --all --filter gyro --train " + trial + " --out " + folder,
       "either --all or --filter"},
      {"tune: one fold", "tune --filter gyro --folds 1 --train " + trial + " --out " + folder, "--folds must be"},
      {"tune: an unknown metric", "tune --filter gyro --metric nosuch --train " + trial + " --out " + folder,
       "nosuch"},
      {"tune: a missing value", "tune --filter gyro --train " + trial + " --out", "--out"},
      {"paper: no seeds", "paper --seeds 0 --out " + folder, "--seeds must be at least 1"},
      {"paper: an unknown --init", "paper --seeds 1 --init sideways --out " + folder, "sideways"},
      {"paper: a --sim without a value", "paper --seeds 1 --sim duration_s --out " + folder, "expected key=value"},
      {"broad: no --dir", "broad --out " + folder, "--dir is required"},
      {"broad: an unknown filter", "broad --dir " + dir.string() + " --filter nosuch --out " + folder,
       "unknown filter 'nosuch'"},
      {"ablate: a filter without ablations", "ablate --filter madgwick --out " + folder, "lists no ablations"},
      {"ablate: a negative duration", "ablate --duration -1 --out " + folder, "--duration must be >= 0"},
      {"ablate: nothing to run", "ablate --seeds 0 --out " + folder, "nothing to run"},
      {"sweep: no --out", "sweep --values mag_noise_uT=0.5", "--out DIR is required"},
      {"sweep: no axis", "sweep --out " + folder, "nothing to sweep"},
      {"sweep: a grid upside down", "sweep --grid mag_noise_uT=1:0:3 --out " + folder, "LO must be below HI"},
      {"sweep: a shard past the count", "sweep --values mag_noise_uT=0.5 --shard 3/2 --out " + folder, "--shard"},
      {"sweep: an unknown statistic", "sweep --values mag_noise_uT=0.5 --stat nosuch --out " + folder, "nosuch"},
      {"merge: no shards", "merge --out " + folder, "no shard folders given"},
      {"merge: no --out", "merge " + dir.string(), "--out DIR is required"},
      {"plot: no trace", "plot", "no trace file given"},
      {"plot: a window backwards", "plot " + trial + " --from 2 --to 1", "--from must be before --to"},
      {"simulate: an infinite duration", "simulate --duration inf --out " + folder, "not finite"},
      {"simulate: no --out", "simulate --duration 1", "--out FILE.csv is required"},
      {"simulate: an unknown scenario", "simulate --scenario nosuch --out " + folder + ".csv", "nosuch"},
      {"simulate: a key out of its bounds", "simulate --set duration_s=-1 --out " + folder + ".csv", "duration_s"},
      {"simulate: a negative seed", "simulate --seed -1 --out " + folder + ".csv", "'--seed' is not a whole number"},
  };
  std::set<std::string> commands;
  for (const Case& c : cases) {
    INFO(c.what << ": afckf " << c.args);
    const Run r = cli(c.args);
    INFO(r.out);
    CHECK(r.code == 2);
    const std::string command = c.args.substr(0, c.args.find(' '));
    commands.insert(command);
    CHECK_THAT(r.out, Catch::Contains("afckf " + command + ": error: ") && Catch::Contains(c.message) &&
                          Catch::Contains("(see afckf " + command + " --help)"));
    // Refused before any work: nothing written, nothing run.
    CHECK_FALSE(std::filesystem::exists(folder));
    CHECK_FALSE(std::filesystem::exists(folder + ".csv"));
    CHECK_THAT(r.out, !Catch::Contains("RMSE") && !Catch::Contains("afckf " + command + ": wrote"));
  }
  // Every command listed by `afckf --help` has at least one case.
  for (const std::string& sub : listed_subcommands()) CHECK(commands.count(sub) == 1);
  // Without a command, or with an unknown one: the usage, exit 2.
  CHECK(cli("").code == 2);
  const Run unknown = cli("frobnicate");
  CHECK(unknown.code == 2);
  CHECK_THAT(unknown.out, Catch::Contains("unknown command 'frobnicate'"));
  // The exit codes are documented where the user looks: `afckf --help` and each command's.
  CHECK_THAT(cli("--help").out, Catch::Contains("Exit codes:\n  0  success\n  1  a data or run error") &&
                                    Catch::Contains("\n  2  a usage error"));
  for (const std::string& sub : listed_subcommands())
    CHECK_THAT(cli(sub + " --help").out, Catch::Contains("Exit codes:\n  0  success\n"));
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
  const double total = nlohmann::json::parse(json.out).at("results").at(0).at("total_rmse_deg");
  CHECK(std::sqrt(sum2 / a.rows.size()) == Approx(total).epsilon(1e-9));
  // --plot without --trace is an error that says so.
  const Run bad = cli("eval --data " + path + " --filter afckf --plot");
  CHECK(bad.code == 2);  // a usage error
  CHECK(bad.out.find("--plot needs --trace") != std::string::npos);
}

TEST_CASE("cli: plot renders a trace, and names the columns when asked for one it lacks", "[cli]") {
  const auto dir = test::scratch_dir("cli_plot");
  SyntheticOptions o;
  o.duration_s = 2;
  const std::string path = (dir / "trial.csv").string();
  write_csv_trial(make_synthetic_trial(o), path);
  REQUIRE(cli("eval --data " + path + " --filter afckf --trace " + (dir / "trace").string() + " --threads 1").code ==
          0);
  const std::string trace = (dir / "trace" / "trial.afckf.trace.csv").string();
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
  // GROUP_METRIC, the metric as every output names it (metric_fields).
  CHECK(csv.header == std::vector<std::string>{"variant", "damaged_roll_rms_deg", "damaged_pitch_rms_deg",
                                               "damaged_yaw_rms_deg", "healthy_roll_rms_deg", "healthy_pitch_rms_deg",
                                               "healthy_yaw_rms_deg"});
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
  const Csv trials = read_csv(dir / "ablation_trials.csv");
  CHECK(trials.rows.size() == 2 * (1 + info.ablations.size()));
  std::vector<std::string> trial_columns = {"variant", "group", "trial", "status"};
  for (const MetricField& f : metric_fields()) trial_columns.push_back(f.name);
  CHECK(trials.header == trial_columns);
  // A filter that lists no ablations is an error that says so.
  const Run none = cli("ablate --filter madgwick --seeds 1 --duration 2 --out " + dir.string());
  CHECK(none.code == 2);  // a usage error: --filter names a filter outside the option's choices
  CHECK(none.out.find("lists no ablations") != std::string::npos);
}

// Outputs: never clobber, never half-write, never succeed silently (docs/cli.md, "Output files").

namespace {

/// A short synthetic trial with truth at `path`.
void write_small_trial(const std::filesystem::path& path) {
  SyntheticOptions o;
  o.duration_s = 1;
  o.body_rate_rad_s = [](double t) { return Vec3(0.2, 0.1 * t, 0.3); };
  std::filesystem::create_directories(path.parent_path());
  write_csv_trial(make_synthetic_trial(o), path.string());
}

/// Temporaries of this project left in `dir` (not below).
std::vector<std::string> leftovers(const std::filesystem::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().find(".afckf-tmp-") != std::string::npos) out.push_back(e.path().string());
  return out;
}

/// Starts `afckf eval` on forty simulated flights (a long job) writing estimates into `est`,
/// its output to /dev/null and SIGINT/SIGTERM/SIGHUP at their defaults whatever the test
/// runner set, and returns once its staging folder in `dir` holds the marker: it is mid-run.
pid_t start_long_eval_mid_run(const std::filesystem::path& dir, const std::filesystem::path& est) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    for (int s : {SIGINT, SIGTERM, SIGHUP}) ::signal(s, SIG_DFL);
    ::execl(AFCKF_CLI_PATH, AFCKF_CLI_PATH, "eval", "--data", "sim:damaged-rotor:1-40", "--filter", "afckf",
            "--threads", "1", "--estimates", est.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  REQUIRE(pid > 0);
  namespace fs = std::filesystem;
  bool staged = false;
  for (int i = 0; i < 3000 && !staged; ++i) {
    for (const auto& name : leftovers(dir)) staged = staged || fs::exists(fs::path(name) / ".afckf-output");
    if (!staged) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  CHECK(staged);
  return pid;
}

/// The names in `dir`, sorted.
std::vector<std::string> listing(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

/// Runs the CLI with its standard output on /dev/full; returns the exit code and stderr.
Run cli_to_full_stdout(const std::string& args) {
  const std::string cmd = std::string(AFCKF_CLI_PATH) + " " + args + " 2>&1 >/dev/full";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {};
  Run run;
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) run.out.append(buf, n);
  const int status = pclose(p);
  run.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

}  // namespace

TEST_CASE("cli: a failed write to standard output exits 1 and says why, for every kind of command", "[cli][output]") {
  const std::string full = std::string("writing standard output: ") + std::strerror(ENOSPC);
  for (const std::string args :
       {"filters", "filters --ini gyro", "eval --filter gyro", "eval --filter gyro --format json", "eval --help"}) {
    INFO(args);
    const Run r = cli_to_full_stdout(args);
    CHECK(r.code == 1);
    const std::string command = args.substr(0, args.find(' '));
    CHECK_THAT(r.out, Catch::Contains("afckf " + command + ": error: " + full));
  }
  const Run usage = cli_to_full_stdout("--help");
  CHECK(usage.code == 1);
  CHECK_THAT(usage.out, Catch::Contains("afckf: error: " + full));
  // The same commands with a working standard output succeed.
  CHECK(cli("filters >/dev/null").code == 0);
  CHECK(cli("eval --filter gyro >/dev/null").code == 0);
}

TEST_CASE("cli: --out refuses an input of the run, a hard link to it, a symbolic link and a device, and leaves them",
          "[cli][output]") {
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("cli_out_refused");
  const auto trial = dir / "trial.csv";
  write_small_trial(trial);
  const std::string trial_text = test::file_text(trial);
  const std::string data = " --filter gyro --data " + trial.string();

  const Run same = cli("eval" + data + " --out " + trial.string());
  CHECK(same.code == 1);
  CHECK_THAT(same.out, Catch::Contains("refusing to write over " + trial.string() + ": it is an input of this run"));
  fs::create_hard_link(trial, dir / "alias.csv");
  const Run alias = cli("eval" + data + " --out " + (dir / "alias.csv").string());
  CHECK(alias.code == 1);
  CHECK_THAT(alias.out, Catch::Contains("it is an input of this run (read as " + trial.string() + ")"));
  CHECK(test::file_text(trial) == trial_text);

  // Parameter and calibration files are inputs too.
  const auto params = dir / "gyro.ini", calibration = dir / "cal.ini";
  std::ofstream(params) << "gyro_bias_x_rad_s = 0\n";
  std::ofstream(calibration) << "omega1_m = 0.01\n";
  for (const auto& [option, file] : {std::pair{" --params gyro=", params}, std::pair{" --calibration ", calibration}}) {
    const std::string before = test::file_text(file);
    const Run r = cli("eval" + data + option + file.string() + " --out " + file.string());
    CHECK(r.code == 1);
    CHECK_THAT(r.out, Catch::Contains("refusing to write over " + file.string()));
    CHECK(test::file_text(file) == before);
  }

  const auto victim = dir / "victim.md", link = dir / "link.md";
  std::ofstream(victim) << "precious\n";
  fs::create_symlink(victim, link);
  const Run linked = cli("eval" + data + " --out " + link.string());
  CHECK(linked.code == 1);
  CHECK_THAT(linked.out, Catch::Contains("refusing to write " + link.string() + ": it is a symbolic link"));
  CHECK(fs::is_symlink(fs::symlink_status(link)));
  CHECK(test::file_text(victim) == "precious\n");

  // A device node of our own (the numbers of /dev/null), so that no real device is at stake.
  const auto device = dir / "null";
  if (::mknod(device.c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) {
    const Run dev = cli("eval" + data + " --out " + device.string());
    CHECK(dev.code == 1);
    CHECK_THAT(dev.out, Catch::Contains("refusing to write " + device.string() + ": it is a character device"));
    struct stat st {};
    CHECK((::lstat(device.c_str(), &st) == 0 && S_ISCHR(st.st_mode)));
  } else {
    WARN("cannot make a device node here (" << std::strerror(errno) << "): device targets not tested");
  }
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

TEST_CASE("cli: eval --estimates and --trace refuse two trials of one name before running, naming both files",
          "[cli][output]") {
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("cli_same_names");
  const auto a = dir / "a" / "x.csv", b = dir / "b" / "x.csv";
  write_small_trial(a);
  write_small_trial(b);
  for (const std::string option : {" --estimates ", " --trace "}) {
    INFO(option);
    const Run r = cli("eval --filter gyro --data " + a.string() + " " + b.string() + option + (dir / "out").string());
    CHECK(r.code == 1);
    CHECK_THAT(r.out,
               Catch::Contains(a.string()) && Catch::Contains(b.string()) && Catch::Contains("have the same name 'x'"));
    CHECK_FALSE(fs::exists(dir / "out"));
    CHECK(leftovers(dir).empty());
  }
  // Without per-trial files the names do not matter.
  CHECK(cli("eval --filter gyro --data " + a.string() + " " + b.string()).code == 0);
  fs::remove_all(dir);
}

TEST_CASE("cli: an output folder is replaced as a whole, and only when it is empty or afckf wrote it",
          "[cli][output]") {
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("cli_out_folder");
  const auto trial = dir / "in" / "trial.csv";
  write_small_trial(trial);
  const std::string data = " --data " + trial.string() + " --threads 1";
  const auto est = dir / "est";
  REQUIRE(cli("eval --filter gyro,accmag" + data + " --estimates " + est.string()).code == 0);
  CHECK(listing(est) == std::vector<std::string>{".afckf-output", "trial.accmag.csv", "trial.gyro.csv"});
  // A second run replaces the folder: no file of the first run is left beside the new ones.
  REQUIRE(cli("eval --filter gyro" + data + " --estimates " + est.string()).code == 0);
  CHECK(listing(est) == std::vector<std::string>{".afckf-output", "trial.gyro.csv"});
  // --estimates and --trace may share a folder.
  REQUIRE(cli("eval --filter gyro" + data + " --estimates " + est.string() + " --trace " + est.string()).code == 0);
  CHECK(listing(est) == std::vector<std::string>{".afckf-output", "trial.gyro.csv", "trial.gyro.trace.csv"});
  // ... but not one inside the other: replacing the outer one would lose the inner one.
  const Run nested =
      cli("eval --filter gyro" + data + " --estimates " + est.string() + " --trace " + (est / "trace").string());
  CHECK(nested.code == 2);  // conflicting options: a usage error
  CHECK_THAT(nested.out, Catch::Contains("one folder is inside the other"));
  CHECK(listing(est) == std::vector<std::string>{".afckf-output", "trial.gyro.csv", "trial.gyro.trace.csv"});

  // A folder of the user's, a link to a folder, or a file: refused by every command that writes a folder.
  const auto notes = dir / "notes";
  fs::create_directory(notes);
  std::ofstream(notes / "mine.txt") << "mine\n";
  fs::create_directory_symlink(est, dir / "link");
  std::ofstream(dir / "file.txt") << "file\n";
  const std::vector<std::pair<std::string, std::string>> refusals = {
      {notes.string(), "it is not empty and was not written by afckf"},
      {(dir / "link").string(), "it is a symbolic link, not a directory"},
      {(dir / "file.txt").string(), "it is a regular file, not a directory"}};
  for (const auto& [target, why] : refusals) {
    for (const std::string& command :
         {"eval --filter gyro" + data + " --estimates ", "eval --filter gyro" + data + " --trace ",
          std::string("paper --seeds 1 --duration 1 --filter gyro --out "),
          std::string("ablate --seeds 1 --duration 1 --out "),
          std::string("tune --filter gyro --train sim:healthy:1:1 --max-evals 2 --out ")}) {
      INFO(command << target);
      const Run r = cli(command + target);
      CHECK(r.code == 1);
      CHECK_THAT(r.out, Catch::Contains("refusing to replace " + target + ": " + why));
    }
  }
  if (!test::shared_data_dir().empty()) {
    const Run r = cli("broad --dir " + test::shared_data_dir().string() +
                      " --trials 02_undisturbed_slow_rotation_B --filter gyro --out " + notes.string());
    CHECK(r.code == 1);
    CHECK_THAT(r.out, Catch::Contains("refusing to replace " + notes.string()));
  }
  CHECK(listing(notes) == std::vector<std::string>{"mine.txt"});
  CHECK(test::file_text(notes / "mine.txt") == "mine\n");
  CHECK(fs::is_symlink(fs::symlink_status(dir / "link")));
  CHECK(test::file_text(dir / "file.txt") == "file\n");
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

TEST_CASE("cli: a run killed by SIGINT, SIGTERM or SIGHUP leaves no temporary and the previous output whole",
          "[cli][output][signal]") {
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("cli_killed");
  const auto trial = dir / "trial.csv";
  write_small_trial(trial);
  const auto est = dir / "est";
  REQUIRE(cli("eval --filter gyro --threads 1 --data " + trial.string() + " --estimates " + est.string()).code == 0);
  const std::vector<std::string> before = listing(est);
  const std::string before_text = test::file_text(est / "trial.gyro.csv");
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    INFO("signal " << sig);
    // A long job, signalled mid-run.
    const pid_t pid = start_long_eval_mid_run(dir, est);
    ::kill(pid, sig);
    int status = 0;
    ::waitpid(pid, &status, 0);
    CHECK((WIFSIGNALED(status) && WTERMSIG(status) == sig));
    CHECK(leftovers(dir).empty());
    CHECK(listing(est) == before);
    CHECK(test::file_text(est / "trial.gyro.csv") == before_text);
  }
  fs::remove_all(dir);
}

TEST_CASE("cli: eval --trace --plot renders in place, with scripts that name their files relative to their folder",
          "[cli][output]") {
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("cli_plot_relative");
  const auto trial = dir / "trial.csv";
  write_small_trial(trial);
  const auto trace = dir / "trace";
  const Run r =
      cli("eval --filter gyro --threads 1 --data " + trial.string() + " --trace " + trace.string() + " --plot");
  if (r.out.find("gnuplot is not installed") != std::string::npos) {
    WARN("gnuplot is absent: plots not tested");
    return;
  }
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(fs::file_size(trace / "trial.gyro.trace.png") > 1000);
  const std::string script = test::file_text(trace / "trial.gyro.trace.gp");
  CHECK(script.find(".afckf-tmp-") == std::string::npos);
  CHECK(script.find(dir.string()) == std::string::npos);  // no path outside the folder
  CHECK_THAT(script, Catch::Contains("set output 'trial.gyro.trace.png'"));
  CHECK_THAT(script, Catch::Contains("'trial.gyro.trace.csv' using 1:"));
  // The script renders again where it is, once its folder is moved into place.
  fs::remove(trace / "trial.gyro.trace.png");
  CHECK(std::system(("cd '" + trace.string() + "' && gnuplot trial.gyro.trace.gp 2>/dev/null").c_str()) == 0);
  CHECK(fs::exists(trace / "trial.gyro.trace.png"));

  // afckf plot stages its files too: a refused target stops it before gnuplot runs.
  const auto chart = dir / "chart";
  fs::create_symlink(trial, chart.string() + ".png");
  const Run refused = cli("plot " + (trace / "trial.gyro.trace.csv").string() + " --out " + chart.string());
  CHECK(refused.code == 1);
  CHECK_THAT(refused.out, Catch::Contains("refusing to write " + chart.string() + ".png: it is a symbolic link"));
  CHECK_FALSE(fs::exists(chart.string() + ".gp"));
  fs::remove(chart.string() + ".png");
  const Run ok = cli("plot " + (trace / "trial.gyro.trace.csv").string() + " --out " + chart.string());
  CHECK(ok.code == 0);
  CHECK(fs::file_size(chart.string() + ".png") > 1000);
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

namespace {

/// Runs the built afckf with `args` in a child whose file-size limit (RLIMIT_FSIZE, what
/// `ulimit -f` sets) is `limit_bytes`, SIGXFSZ at its default action as in a shell: the exit
/// code (-1 when a signal ended it) and what it printed.
Run cli_with_file_size_limit(rlim_t limit_bytes, const std::vector<std::string>& args) {
  int out[2];
  if (::pipe(out) != 0) return {};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out[1], 1);
    ::dup2(out[1], 2);
    ::close(out[0]);
    ::close(out[1]);
    ::signal(SIGXFSZ, SIG_DFL);
    const struct rlimit limit{limit_bytes, limit_bytes};
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) ::_exit(126);
    std::vector<char*> argv{const_cast<char*>(AFCKF_CLI_PATH)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(AFCKF_CLI_PATH, argv.data());
    ::_exit(127);
  }
  ::close(out[1]);
  Run run;
  char buf[4096];
  for (ssize_t n; (n = ::read(out[0], buf, sizeof buf)) > 0;) run.out.append(buf, static_cast<std::size_t>(n));
  ::close(out[0]);
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) != pid) return run;
  run.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (WIFSIGNALED(status)) run.out += "[killed by signal " + std::to_string(WTERMSIG(status)) + "]";
  return run;
}

}  // namespace

TEST_CASE("cli: a file-size limit is reported like a full disk: message, exit 1, no temporary",
          "[cli][output][signal]") {
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("cli_file_size_limit");
  // 16 KiB: the marker file fits, five seconds of samples (2560 rows) do not. SIGXFSZ once
  // ended both commands with status 153 (128 + 25), no message and the temporaries left.
  const rlim_t limit = 16 * 1024;
  const std::string csv = (dir / "flight.csv").string();
  const Run simulated = cli_with_file_size_limit(limit, {"simulate", "--scenario", "healthy", "--duration", "5",
                                                         "--out", csv});
  INFO(simulated.out);
  CHECK(simulated.code == 1);
  CHECK_THAT(simulated.out, Catch::Contains("afckf simulate: error: " + csv) && Catch::Contains("File too large"));
  CHECK_FALSE(fs::exists(csv));

  const std::string est = (dir / "est").string();
  const Run evaluated = cli_with_file_size_limit(
      limit, {"eval", "--data", "sim:healthy:1:5", "--filter", "gyro", "--threads", "1", "--estimates", est});
  INFO(evaluated.out);
  CHECK(evaluated.code == 1);
  CHECK_THAT(evaluated.out, Catch::Contains("afckf eval: error: ") && Catch::Contains("File too large"));
  CHECK_FALSE(fs::exists(est));
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

TEST_CASE("cli: --threads over the maximum is refused at once, and a sim: total too large before simulating",
          "[cli]") {
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("cli_threads_bound");
  // --threads 100000 once tried to start a thread per job: under a process or memory limit
  // the pool deadlocked. `timeout` turns a hang into exit 124, so this test cannot hang.
  const std::string timeout = "timeout 120 ";
  for (const std::string& command :
       {std::string("eval --filter gyro --data sim:healthy:1:1"),
        "tune --filter gyro --train sim:healthy:1:1 --max-evals 2 --out " + (dir / "tuned").string()}) {
    INFO(command);
    const Run r = test::run_shell(timeout + AFCKF_CLI_PATH + " " + command + " --threads 100000");
    CHECK(r.code == 2);  // a usage error: out of the option's range
    CHECK_THAT(r.out, Catch::Contains("--threads 100000: at most 1024"));
  }
  // The bound itself is accepted: the work caps the threads actually started.
  CHECK(cli("eval --filter gyro --data sim:healthy:1:1 --threads 1024").code == 0);
  // tune's training and test trials count together: each half is under 10⁷ samples.
  const Run tune = cli("tune --filter gyro --train sim:healthy:1-60:200 --test sim:healthy:61-100:200 --out " +
                       (dir / "tuned").string());
  CHECK(tune.code == 2);  // the specs ask for more than the documented bound: a usage error
  CHECK_THAT(tune.out, Catch::Contains("10240000 simulated samples in all; at most 10000000"));
  CHECK_FALSE(fs::exists(dir / "tuned"));
  fs::remove_all(dir);
}

TEST_CASE("cli: the keys a calibration file gives that are not constants are named, a misspelling with its fix",
          "[cli]") {
  const auto dir = test::scratch_dir("cli_ignored_keys");
  const auto trial = dir / "trial.csv";
  write_small_trial(trial);
  const auto calibration = dir / "cal.ini";
  std::ofstream(calibration) << "omega1_m = -0.01\nomega2_m = 0.006\ngyro_ofset_x_rad_s = 0.1\n";
  const Run r = cli("eval --filter gyro --threads 1 --data " + trial.string() + " --calibration " + calibration.string());
  CHECK(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("(1 key ignored, not calibration constants: gyro_ofset_x_rad_s (did you mean "
                                    "gyro_offset_x_rad_s?))"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("cli: the staging folder of a run killed by SIGKILL is removed by the next run for that folder",
          "[cli][output][signal]") {
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("cli_sigkill");
  const auto trial = dir / "trial.csv";
  write_small_trial(trial);
  const auto est = dir / "est";
  for (int kill = 0; kill < 2; ++kill) {
    const pid_t pid = start_long_eval_mid_run(dir, est);
    ::kill(pid, SIGKILL);  // no handler runs: the staging folder stays
    int status = 0;
    ::waitpid(pid, &status, 0);
    CHECK((WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL));
    // Each kill left one folder; the second run removed the first's when it started.
    CHECK(leftovers(dir).size() == 1);
  }
  REQUIRE(cli("eval --filter gyro --threads 1 --data " + trial.string() + " --estimates " + est.string()).code == 0);
  CHECK(leftovers(dir).empty());
  CHECK(listing(est) == std::vector<std::string>{".afckf-output", "trial.gyro.csv"});
  fs::remove_all(dir);
}

namespace {
/// The options of `command --help` that take a value: "--name" of each "  --name arg" line.
std::vector<std::string> value_options(const std::string& command) {
  std::istringstream in(cli(command + " --help").out);
  std::vector<std::string> names;
  for (std::string line; std::getline(in, line);) {
    const auto at = line.find("--");
    if (at == std::string::npos || line.find_first_not_of(' ') != at) continue;
    const auto end = line.find(' ', at);
    if (end != std::string::npos && line.compare(end, 4, " arg") == 0 && (end + 4 == line.size() || line[end + 4] == ' '))
      names.push_back(line.substr(at, end - at));
  }
  return names;
}
}  // namespace

TEST_CASE("cli: an empty option value is an error naming the option, for every option of every command", "[cli]") {
  std::size_t checked = 0;
  for (const std::string& command : listed_subcommands()) {
    for (const std::string& option : value_options(command)) {
      // ("--option=" Boost refuses itself: "should follow immediately after the equal sign".)
      const Run r = cli(command + " " + option + " ''");
      INFO(command << " " << option << " ''\n" << r.out);
      CHECK(r.code == 2);
      CHECK_THAT(r.out, Catch::Contains("afckf " + command + ": error: option '" + option + "' has an empty value"));
      ++checked;
    }
  }
  // eval alone has --data, --estimates, --trace, --filter, --params-dir...: the help was read.
  CHECK(checked > 40);
  // The reported cases, with everything else valid: each ran as if the option were absent.
  const auto dir = test::scratch_dir("cli_empty_values");
  const auto trial = dir / "trial.csv";
  write_small_trial(trial);
  for (const std::string bad : {"--estimates ''", "--trace ''", "--params-dir ''", "--filter ''", "--filter ,",
                                 "--filter gyro ''"}) {
    const Run r = cli("eval --data " + trial.string() + " --threads 1 " + bad);
    INFO(bad << "\n" << r.out);
    CHECK(r.code == 2);
    CHECK_THAT(r.out, Catch::Contains("--filter") || Catch::Contains("--estimates") || Catch::Contains("--trace") ||
                          Catch::Contains("--params-dir"));
    CHECK_THAT(r.out, !Catch::Contains("total RMSE"));
  }
  // A positional argument given empty names its option too.
  const Run plot = cli("plot ''");
  CHECK(plot.code == 2);
  CHECK_THAT(plot.out, Catch::Contains("has an empty value"));
  std::filesystem::remove_all(dir);
}

namespace {
/// The significant digits of a decimal number's text ("0.59999999999999998" → 17, "480" → 3,
/// "1e-05" → 1): the digits of its mantissa without leading zeros.
std::size_t significant_digits(const std::string& number) {
  std::string digits;
  for (char c : number.substr(0, number.find_first_of("eE"))) if (std::isdigit(static_cast<unsigned char>(c))) digits += c;
  const auto first = digits.find_first_not_of('0');
  return first == std::string::npos ? 1 : digits.size() - first;
}
}  // namespace

TEST_CASE("cli: --help shows real defaults as their shortest exact decimal", "[cli]") {
  // The reference: significant_digits of known texts.
  CHECK(significant_digits("0.59999999999999998") == 17);
  CHECK(significant_digits("0.6") == 1);
  CHECK(significant_digits("480") == 3);
  CHECK(significant_digits("1e-05") == 1);
  std::size_t defaults = 0;
  for (const std::string& command : listed_subcommands()) {
    const std::string help = cli(command + " --help").out;
    for (std::size_t at = help.find("(="); at != std::string::npos; at = help.find("(=", at + 2)) {
      const std::string value = help.substr(at + 2, help.find(')', at) - at - 2);
      INFO(command << " --help: (=" << value << ")");
      // lexical_cast writes a double with 17 significant digits ("(=0.59999999999999998)" for
      // 0.6); no default of any command is given with more than 12.
      if (parse_real(value)) CHECK(significant_digits(value) <= 12);
      ++defaults;
    }
    // Nor any other number of the help (a bound or a range written from a double).
    const std::regex number(R"([0-9]+\.[0-9]+(e[-+]?[0-9]+)?)");
    for (auto it = std::sregex_iterator(help.begin(), help.end(), number); it != std::sregex_iterator(); ++it) {
      INFO(command << " --help: " << it->str());
      CHECK(significant_digits(it->str()) <= 12);
    }
  }
  CHECK(defaults > 10);
  const std::string tune = cli("tune --help").out;
  CHECK_THAT(tune, Catch::Contains("--global-fraction arg (=0.6)"));
  CHECK_THAT(tune, Catch::Contains("--max-time arg (=480)"));
  CHECK_THAT(cli("paper --help").out, Catch::Contains("--timing-min-time arg (=0.2)"));
}

TEST_CASE("cli: simulate --scenario handheld writes a 286 Hz recording that eval reads, as a file and as sim:handheld",
          "[cli][handheld]") {
  const auto dir = test::scratch_dir("cli_handheld");
  const std::string path = (dir / "h.csv").string();
  const Run sim = cli("simulate --scenario handheld --seed 2 --duration 5 --out " + path);
  REQUIRE(sim.code == 0);
  const Trial trial = read_csv_trial(path);
  CHECK(trial.size() == 5 * 286);
  CHECK(trial.sensor.imu_rate_hz == 286.0);
  CHECK(std::filesystem::exists(dir / "h.truth.ini"));
  const Run from_file = cli("eval --data " + path + " --filter vqf --format json --threads 1");
  const Run from_spec = cli("eval --data sim:handheld:2:5 --filter vqf --format json --threads 1");
  REQUIRE(from_file.code == 0);
  REQUIRE(from_spec.code == 0);
  const auto a = nlohmann::json::parse(from_file.out).at("results").at(0);
  const auto b = nlohmann::json::parse(from_spec.out).at("results").at(0);
  CHECK(a.at("samples") == 5 * 286);
  // The CSV round trip is exact (sim/README.md), so the file and the spec give the same errors.
  for (const std::string key : {"total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg"})
    CHECK(a.at(key) == b.at(key));
  CHECK(a.at("total_rmse_deg").get<double>() > 0.0);
  std::filesystem::remove_all(dir);
}

namespace {
/// `afckf filters --ini NAME`: the defaults as the listing gives them, name → text.
std::map<std::string, std::string> listed_defaults(const std::string& filter) {
  std::map<std::string, std::string> out;
  std::istringstream in(test::run_cli("filters --ini " + filter).out);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#' || line[0] == ';') continue;
    const auto eq = line.find(" = ");
    if (eq != std::string::npos) out[line.substr(0, eq)] = line.substr(eq + 3);
  }
  return out;
}
/// A parameter of the metadata as the INI writes it.
std::string parameter_text(const nlohmann::json& v) {
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  return format_exact(v.get<double>());
}
}  // namespace

TEST_CASE("cli: eval --format json starts with the schema version and the metadata of the run", "[cli][metadata]") {
  const auto dir = test::scratch_dir("cli_metadata");
  const auto trial = dir / "trial.csv";
  write_small_trial(trial);
  const Run r = cli("eval --data " + trial.string() + " --filter madgwick,afckf --format json --threads 1");
  REQUIRE(r.code == 0);
  const auto doc = nlohmann::ordered_json::parse(r.out);
  // The first keys, in this order: a reader checks the version before anything else.
  REQUIRE(doc.size() == 3);
  CHECK(doc.begin().key() == "schema_version");
  CHECK(doc.at("schema_version") == 1);
  const auto& meta = doc.at("metadata");
  CHECK(meta.at("command") == "eval");
  // The same release, commit and build type as --version says.
  const std::string version = cli("--version").out;
  CHECK(version == "afckf " + meta.at("afckf_version").get<std::string>() + " (commit " +
                       meta.at("commit").get<std::string>() + ", " + meta.at("build_type").get<std::string>() +
                       " build)\n");
  // The settings: given (format, threads, filter) and defaulted (init).
  const auto& settings = meta.at("settings");
  CHECK(settings.at("format") == "json");
  CHECK(settings.at("threads") == 1);
  CHECK(settings.at("init") == "first");
  CHECK(settings.at("filter") == nlohmann::json::array({"madgwick,afckf"}));
  CHECK(settings.at("data") == nlohmann::json::array({trial.string()}));
  CHECK_FALSE(settings.contains("help"));
  // The parameters: every one of each filter run, equal to `afckf filters --ini`'s defaults.
  const auto& params = meta.at("parameters");
  REQUIRE(params.size() == 2);
  for (const std::string filter : {"madgwick", "afckf"}) {
    INFO(filter);
    const auto listed = listed_defaults(filter);
    REQUIRE(listed.size() > 0);
    CHECK(params.at(filter).size() == listed.size());
    for (const auto& [name, text] : listed) {
      INFO(name);
      REQUIRE(params.at(filter).contains(name));
      CHECK(parameter_text(params.at(filter).at(name)) == text);
    }
  }
  // --set and a parameter file show in the parameters; the rest stays at the defaults.
  const std::string ini = (dir / "m.ini").string();
  std::ofstream(ini) << "beta = 0.25\n";
  const Run set = cli("eval --data " + trial.string() + " --filter madgwick --format json --threads 2 --params madgwick=" +
                      ini + " --set madgwick.beta=0.125");
  REQUIRE(set.code == 0);
  const auto changed = nlohmann::json::parse(set.out).at("metadata");
  CHECK(changed.at("parameters").at("madgwick").at("beta") == 0.125);  // --set wins over the file
  for (const auto& [name, text] : listed_defaults("madgwick"))
    if (name != "beta") CHECK(parameter_text(changed.at("parameters").at("madgwick").at(name)) == text);
  CHECK(changed.at("settings").at("set") == nlohmann::json::array({"madgwick.beta=0.125"}));
  // The results do not depend on the thread count; the metadata records it.
  CHECK(changed.at("settings").at("threads") == 2);
  std::filesystem::remove_all(dir);
}

namespace {
/// The lines of a text file.
std::vector<std::string> text_lines(const std::filesystem::path& p) {
  std::istringstream in(test::file_text(p));
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}
}  // namespace

TEST_CASE(
    "cli: eval of a recording without truth writes the estimates, rows say no_truth, without --estimates it is "
    "an error",
    "[cli][no_truth]") {
  const auto dir = test::scratch_dir("cli_no_truth");
  namespace fs = std::filesystem;
  SyntheticOptions o;
  o.name = "rec";
  o.duration_s = 3;
  o.body_rate_rad_s = [](double t) { return Vec3(0.2, 0.1 * t, 0.3); };
  Trial with_truth = make_synthetic_trial(o);
  Trial without = with_truth;
  without.truth.clear();
  fs::create_directories(dir / "a");
  fs::create_directories(dir / "b");
  write_csv_trial(with_truth, (dir / "a" / "rec.csv").string());
  write_csv_trial(without, (dir / "b" / "rec.csv").string());
  REQUIRE_FALSE(read_csv_trial((dir / "b" / "rec.csv").string()).has_truth());  // the reader sees no truth columns

  const std::string b = (dir / "b" / "rec.csv").string();
  const Run refused = cli("eval --data " + b + " --filter madgwick");
  CHECK(refused.code == 1);
  CHECK_THAT(refused.out, Catch::Contains("has no ground truth") && Catch::Contains("give --estimates DIR"));

  const Run r =
      cli("eval --data " + b + " --filter madgwick,afckf --estimates " + (dir / "est_b").string() + " --trace " +
          (dir / "trace_b").string() + " --format csv --out " + (dir / "b.csv").string() + " --threads 2");
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("has no ground truth: its estimates are written, no metrics (status no_truth)"));
  const auto rows = text_lines(dir / "b.csv");
  REQUIRE(rows.size() == 3);
  // Every sample is evaluated (no eval column): 3 s at 200 Hz, both ends; the 9 metric cells are empty.
  CHECK(rows[1] == "rec,madgwick,no_truth,601,0,,,,,,,,,");
  CHECK(rows[2] == "rec,afckf,no_truth,601,0,,,,,,,,,");
  // The estimates are those of the same recording with its truth: truth only scores.
  const Run scored = cli("eval --data " + (dir / "a" / "rec.csv").string() + " --filter madgwick,afckf --estimates " +
                         (dir / "est_a").string() + " --threads 1");
  REQUIRE(scored.code == 0);
  for (const char* f : {"rec.madgwick.csv", "rec.afckf.csv"}) {
    const std::string est = test::file_text(dir / "est_b" / f);
    CHECK(est.size() > 600 * 8);
    CHECK(est == test::file_text(dir / "est_a" / f));
  }
  // The trace has no error columns (they need truth), the estimates and signals only.
  const auto trace = text_lines(dir / "trace_b" / "rec.afckf.trace.csv");
  REQUIRE(trace.size() == 602);
  CHECK(trace[0].rfind("t,eval,q_w,q_x,q_y,q_z,roll_deg,pitch_deg,yaw_deg,", 0) == 0);
  CHECK(trace[0].find("err_") == std::string::npos);

  const Run json = cli("eval --data " + b + " --filter madgwick --estimates " + (dir / "est_j").string() +
                       " --format json --out " + (dir / "b.json").string());
  REQUIRE(json.code == 0);
  const auto row = nlohmann::json::parse(test::file_text(dir / "b.json")).at("results").at(0);
  CHECK(row.at("status") == "no_truth");
  CHECK(row.at("samples") == 601);
  CHECK(row.at("total_rmse_deg").is_null());
  CHECK(row.at("yaw_rms_deg").is_null());
  // Markdown: the row says it, and the mean over trials leaves it out (a scored trial beside it).
  const Run md = cli("eval --data " + b + " " + (dir / "a" / "rec.csv").string() + " --filter madgwick --estimates " +
                     (dir / "est_m").string());
  // Two trials named rec: the estimates would overwrite each other, which eval refuses.
  CHECK(md.code == 1);
  fs::copy_file(dir / "a" / "rec.csv", dir / "scored.csv");
  const Run md2 = cli("eval --data " + b + " " + (dir / "scored.csv").string() + " --filter madgwick --estimates " +
                      (dir / "est_m").string() + " --out " + (dir / "b.md").string());
  REQUIRE(md2.code == 0);
  const std::string table = test::file_text(dir / "b.md");
  CHECK_THAT(table, Catch::Contains("| rec | madgwick | 601 | no ground truth: not scored |"));
  CHECK_THAT(table, Catch::Contains("| mean | madgwick | 1 |"));
  fs::remove_all(dir);
}

namespace {
/// A string attribute of the root group of an open HDF5 file, "" when absent.
std::string h5_string_attribute(hid_t file, const char* name) {
  if (H5Aexists(file, name) <= 0) return {};
  const hid_t attr = H5Aopen(file, name, H5P_DEFAULT);
  const hid_t type = H5Aget_type(attr);
  std::string value(H5Tget_size(type), '\0');
  H5Aread(attr, type, value.data());
  H5Tclose(type);
  H5Aclose(attr);
  return value.substr(0, value.find('\0'));
}
}  // namespace

TEST_CASE(
    "cli: eval --trace-format hdf5 writes the CSV trace's columns as float32, the same bytes for any thread count",
    "[cli][trace_hdf5]") {
  const auto dir = test::scratch_dir("cli_trace_hdf5");
  namespace fs = std::filesystem;
  SyntheticOptions o;
  o.name = "tr";
  o.duration_s = 4;
  o.body_rate_rad_s = [](double t) { return Vec3(0.4 * std::sin(t), 0.2, 0.5 * std::cos(0.5 * t)); };
  const std::string path = (dir / "tr.csv").string();
  write_csv_trial(make_synthetic_trial(o), path);
  const std::string run = "eval --data " + path + " --filter afckf,madgwick --trace ";
  REQUIRE(cli(run + (dir / "csv").string() + " --threads 1").code == 0);
  const Run h1 = cli(run + (dir / "h1").string() + " --trace-format hdf5 --threads 1");
  INFO(h1.out);
  REQUIRE(h1.code == 0);
  // HDF5's object time stamps count whole seconds: the second run starts in another one, so
  // equal bytes mean the file holds none.
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  REQUIRE(cli(run + (dir / "h2").string() + " --trace-format hdf5 --threads 2").code == 0);
  for (const char* f : {"tr.afckf.trace.h5", "tr.madgwick.trace.h5"}) {
    CHECK(fs::exists(dir / "h1" / f));
    // No time stamps in the file: the same run gives the same bytes.
    CHECK(test::file_text(dir / "h1" / f) == test::file_text(dir / "h2" / f));
  }

  // The reference: the CSV trace of the same run, each value rounded to float32.
  const auto csv = text_lines(dir / "csv" / "tr.afckf.trace.csv");
  REQUIRE(csv.size() == 802);  // 4 s at 200 Hz, both ends, and the header
  std::vector<std::string> names;
  {
    std::istringstream header(csv[0]);
    for (std::string n; std::getline(header, n, ',');) names.push_back(n);
  }
  REQUIRE(names.size() > 15);  // t .. yaw_deg, six err_ columns, the AFCKF's signals
  std::vector<std::vector<double>> expected(names.size());
  for (std::size_t i = 1; i < csv.size(); ++i) {
    std::istringstream cells(csv[i]);
    std::size_t c = 0;
    for (std::string cell; std::getline(cells, cell, ','); ++c)
      expected.at(c).push_back(std::strtod(cell.c_str(), nullptr));
    REQUIRE(c == names.size());
  }

  const std::string h5 = (dir / "h1" / "tr.afckf.trace.h5").string();
  const hid_t file = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(file >= 0);
  CHECK(h5_string_attribute(file, "filter") == "afckf");
  CHECK(h5_string_attribute(file, "trial") == "tr");
  CHECK(h5_string_attribute(file, "format") == "afckf-trace");
  CHECK_FALSE(h5_string_attribute(file, "afckf_version").empty());
  int version = 0;
  const hid_t va = H5Aopen(file, "format_version", H5P_DEFAULT);
  H5Aread(va, H5T_NATIVE_INT, &version);
  H5Aclose(va);
  CHECK(version == 1);
  {
    // The columns attribute: the CSV's header, in its order.
    const hid_t attr = H5Aopen(file, "columns", H5P_DEFAULT);
    const hid_t type = H5Aget_type(attr), space = H5Aget_space(attr);
    const std::size_t width = H5Tget_size(type);
    const auto count = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
    std::string packed(width * count, '\0');
    H5Aread(attr, type, packed.data());
    std::vector<std::string> listed;
    for (std::size_t i = 0; i < count; ++i) {
      const std::string cell = packed.substr(i * width, width);
      listed.push_back(cell.substr(0, cell.find('\0')));
    }
    CHECK(listed == names);
    H5Sclose(space);
    H5Tclose(type);
    H5Aclose(attr);
  }
  std::size_t mismatches = 0;
  for (std::size_t c = 0; c < names.size(); ++c) {
    const hid_t ds = H5Dopen2(file, names[c].c_str(), H5P_DEFAULT);
    REQUIRE(ds >= 0);
    const hid_t type = H5Dget_type(ds);
    CHECK(H5Tget_class(type) == H5T_FLOAT);
    CHECK(H5Tget_size(type) == 4);
    std::vector<float> values(expected[c].size() + 1, -1.0f);
    const hid_t space = H5Dget_space(ds);
    CHECK(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)) == expected[c].size());
    H5Dread(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    for (std::size_t i = 0; i < expected[c].size(); ++i) {
      const float want = static_cast<float>(expected[c][i]);
      // Bitwise: NaN as NaN, else the same float (the CSV's 17 digits give back the double).
      const bool same = std::isnan(want) ? std::isnan(values[i]) : values[i] == want;
      mismatches += same ? 0 : 1;
    }
    H5Sclose(space);
    H5Tclose(type);
    H5Dclose(ds);
  }
  CHECK(mismatches == 0);
  H5Fclose(file);

  // At most half the CSV: 4 bytes a value (before compression) against the CSV's 10 to 25
  // characters; at least one byte a value (shuffle + deflate do not get noisy signals below).
  const auto h5_bytes = fs::file_size(h5), csv_bytes = fs::file_size(dir / "csv" / "tr.afckf.trace.csv");
  CHECK(h5_bytes < csv_bytes / 2);
  CHECK(h5_bytes > 800 * names.size());

  // afckf plot's check (afckf/io/trace.hpp): an HDF5 trace is named, whatever its extension.
  CHECK_THROWS_WITH(require_csv_trace(h5),
                    Catch::Contains("afckf plot reads CSV traces; write them with --trace-format csv"));
  fs::copy_file(h5, dir / "renamed.csv");
  CHECK_THROWS_AS(require_csv_trace((dir / "renamed.csv").string()), InputError);
  CHECK_NOTHROW(require_csv_trace((dir / "csv" / "tr.afckf.trace.csv").string()));

  CHECK_THAT(cli(run + (dir / "x").string() + " --trace-format xml").out,
             Catch::Contains("--trace-format must be csv or hdf5, got 'xml'"));
  CHECK_THAT(cli(run + (dir / "x").string() + " --trace-format hdf5 --plot").out,
             Catch::Contains("--plot renders CSV traces"));
  fs::remove_all(dir);
}

TEST_CASE("cli: afckf broad takes its --dir from AFCKF_BROAD_DIR", "[cli][broad_dir]") {
  const std::string bin = AFCKF_CLI_PATH;
  CHECK_THAT(test::run_shell("env -u AFCKF_BROAD_DIR " + bin + " broad").out,
             Catch::Contains("--dir is required") && Catch::Contains("AFCKF_BROAD_DIR"));
  const Run r = test::run_shell("AFCKF_BROAD_DIR=/nonexistent/afckf-broad " + bin + " broad");
  CHECK(r.code == 1);
  CHECK_THAT(r.out, Catch::Contains("--dir /nonexistent/afckf-broad: not a directory"));
  CHECK_THAT(cli("broad --help").out, Catch::Contains("default: $AFCKF_BROAD_DIR"));
  CHECK_THAT(cli("eval --help").out, Catch::Contains("group:GROUP:DIR"));
}

TEST_CASE("cli: eval of several filters on several trials adds the paired comparison, one trial none",
          "[cli][comparison]") {
  const std::string spec = "sim:healthy:1-6:3";
  const Run json = cli("eval --data " + spec + " --filter gyro,madgwick --format json --threads 2");
  REQUIRE(json.code == 0);
  const auto doc = nlohmann::json::parse(json.out);
  const auto& c = doc.at("comparison");
  CHECK(c.at("metric") == "total_rmse_deg");
  CHECK(c.at("n_trials") == 6);
  REQUIRE(c.at("pairs").size() == 1);
  const auto& pair = c.at("pairs").at(0);
  CHECK(pair.at("a") == "gyro");
  CHECK(pair.at("b") == "madgwick");
  CHECK(pair.at("wins").get<int>() + pair.at("losses").get<int>() + pair.at("ties").get<int>() == 6);
  // The pair's numbers are the rows' own: the wins are counted from the results above.
  const auto& results = doc.at("results");
  int gyro_lower = 0;
  for (std::size_t t = 0; t < 6; ++t)
    gyro_lower += results.at(2 * t).at("total_rmse_deg").get<double>() < results.at(2 * t + 1).at("total_rmse_deg").get<double>();
  CHECK(pair.at("wins") == gyro_lower);
  // One sign on all six trials: the exact two-sided p is 2/2^6, and no smaller p exists at n = 6.
  if (gyro_lower == 0 || gyro_lower == 6) CHECK(pair.at("wilcoxon").at("p_value").get<double>() == 2.0 / 64.0);
  CHECK(pair.at("wilcoxon").at("p_value").get<double>() >= 2.0 / 64.0);
  const Run md = cli("eval --data " + spec + " --filter gyro,madgwick --threads 1");
  REQUIRE(md.code == 0);
  CHECK(md.out.find("every pair on the same 6 trials") != std::string::npos);
  // One trial: nothing to compare over, no comparison.
  const Run one = cli("eval --data sim:healthy:1:3 --filter gyro,madgwick --format json --threads 1");
  REQUIRE(one.code == 0);
  CHECK_FALSE(nlohmann::json::parse(one.out).contains("comparison"));
}
