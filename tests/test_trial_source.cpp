// Trial specs that name several files (a folder, a group of a trials.json, the BROAD folder of
// $AFCKF_BROAD_DIR: experiments/src/common/trial_source.hpp), and the progress counter's
// order (core/include/afckf/core/progress.hpp).
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "afckf/core/error.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/parallel.hpp"
#include "afckf/core/progress.hpp"
#include "afckf/core/synthetic.hpp"
#include "common/trial_source.hpp"
#include "test_support.hpp"

using namespace afckf;
namespace fs = std::filesystem;

namespace {

/// A short synthetic trial written as `dir`/`stem`.csv.
void write_trial(const fs::path& dir, const std::string& stem) {
  SyntheticOptions o;
  o.name = stem;
  o.duration_s = 1.0;
  o.rate_hz = 50.0;
  write_csv_trial(make_synthetic_trial(o), (dir / (stem + ".csv")).string());
}

std::vector<std::string> stems(const std::vector<std::string>& paths) {
  std::vector<std::string> out;
  for (const auto& p : paths) out.push_back(fs::path(p).stem().string());
  return out;
}

/// Sets an environment variable for the scope and restores what it was.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) ::setenv(name, value, 1);
    else ::unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_) ::setenv(name_, old_->c_str(), 1);
    else ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

/// A trials.json with groups "odd" (a, c), "even" (b) and "empty" (a trial not in the folder).
const char* kTrialsJson = R"({
  "groups": [{"name": "odd"}, {"name": "even"}, {"name": "empty"}],
  "trials": {"a": {"groups": ["odd"]}, "b": {"groups": ["even"]}, "c": {"groups": ["odd"]},
             "z_absent": {"groups": ["empty"]}}
})";

}  // namespace

TEST_CASE("trial specs (cli): a folder is its .csv/.hdf5/.h5 files, sorted, not recursive", "[cli][trial_source]") {
  const auto dir = test::scratch_dir("specs_folder");
  // Made out of order: the listing order of the file system is not the result's.
  for (const char* stem : {"c", "a", "b"}) write_trial(dir, stem);
  write_file_atomic((dir / "README.md").string(), "not a trial\n");
  fs::create_directories(dir / "sub");
  write_trial(dir / "sub", "nested");  // not read: the folder is not searched recursively
  CHECK(stems(cli::folder_trial_files(dir.string())) == std::vector<std::string>{"a", "b", "c"});
  const std::vector<Trial> trials = cli::load_trial_specs({dir.string()}, 2);
  REQUIRE(trials.size() == 3);
  CHECK(trials[0].name == "a");
  CHECK(trials[2].name == "c");
  CHECK(trials[1].size() == 51);  // 1 s at 50 Hz, both ends: as written
  // A folder's spec mixes with other specs, in order.
  const auto mixed = cli::load_trial_specs({(dir / "c.csv").string(), dir.string()}, 1);
  CHECK(mixed.size() == 4);
  CHECK(mixed[0].name == "c");
  CHECK(mixed[1].name == "a");
}

TEST_CASE("trial specs (cli): an empty folder, a link out of it and a non-file entry are errors naming them",
          "[cli][trial_source]") {
  const auto root = test::scratch_dir("specs_unsafe");
  const fs::path empty = root / "empty";
  fs::create_directories(empty);
  write_file_atomic((empty / "notes.txt").string(), "no trial here\n");
  CHECK_THROWS_AS(cli::load_trial_specs({empty.string()}, 1), InputError);
  CHECK_THROWS_WITH(cli::load_trial_specs({empty.string()}, 1),
                    Catch::Contains(empty.string()) && Catch::Contains("holds no trial file"));

  // A trial outside, reached by a link from inside: never read through the folder.
  const fs::path outside = root / "outside";
  fs::create_directories(outside);
  write_trial(outside, "secret");
  const fs::path linked = root / "linked";
  fs::create_directories(linked);
  write_trial(linked, "a");
  fs::create_symlink(outside / "secret.csv", linked / "b.csv");
  CHECK_THROWS_WITH(cli::folder_trial_files(linked.string()),
                    Catch::Contains((linked / "b.csv").string()) && Catch::Contains("outside"));
  // A link that stays inside the folder is read (it opens nothing the folder does not hold).
  fs::remove(linked / "b.csv");
  fs::create_symlink("a.csv", linked / "b.csv");
  CHECK(stems(cli::folder_trial_files(linked.string())) == std::vector<std::string>{"a", "b"});
  // A dangling link and a folder with a trial's extension are refused by name too.
  fs::create_symlink(root / "nowhere.csv", linked / "c.csv");
  CHECK_THROWS_WITH(cli::folder_trial_files(linked.string()), Catch::Contains((linked / "c.csv").string()));
  fs::remove(linked / "c.csv");
  fs::create_directories(linked / "d.h5");
  CHECK_THROWS_WITH(cli::folder_trial_files(linked.string()),
                    Catch::Contains((linked / "d.h5").string()) && Catch::Contains("not a regular file"));
}

TEST_CASE("trial specs (cli): group:GROUP:DIR reads the group from DIR/trials.json, an unknown group lists the groups",
          "[cli][trial_source]") {
  const auto dir = test::scratch_dir("specs_group");
  for (const char* stem : {"a", "b", "c"}) write_trial(dir, stem);
  write_file_atomic((dir / "trials.json").string(), kTrialsJson);
  CHECK(stems(cli::expand_file_spec("group:odd:" + dir.string())) == std::vector<std::string>{"a", "c"});
  CHECK(stems(cli::expand_file_spec("group:even:" + (dir / "trials.json").string())) == std::vector<std::string>{"b"});
  const auto trials = cli::load_trial_specs({"group:odd:" + dir.string()}, 1);
  REQUIRE(trials.size() == 2);
  CHECK(trials[1].name == "c");
  // "empty" lists only a trial the folder lacks: as unknown as "nope", and both messages
  // name the groups that do hold trials here.
  for (const std::string group : {"nope", "empty"})
    CHECK_THROWS_WITH(
        cli::expand_file_spec("group:" + group + ":" + dir.string()),
        Catch::Contains("group '" + group + "'") && Catch::Contains("groups with trials there: odd, even"));
  CHECK_THROWS_WITH(cli::expand_file_spec("group::" + dir.string()), Catch::Contains("no group name"));
  CHECK_THROWS_WITH(cli::expand_file_spec("group:odd"), Catch::Contains("expected group:GROUP:DIR"));
  const auto bare = test::scratch_dir("specs_group_bare");
  write_trial(bare, "a");
  CHECK_THROWS_WITH(cli::expand_file_spec("group:odd:" + bare.string()), Catch::Contains("no trials.json"));
  write_file_atomic((bare / "trials.json").string(), "{\"groups\": 3}");
  CHECK_THROWS_AS(cli::expand_file_spec("group:odd:" + bare.string()), InputError);
  // A file whose name looks like a spec is still reachable as ./NAME; a path is a path.
  CHECK(cli::expand_file_spec("./group:odd:x.csv") == std::vector<std::string>{"./group:odd:x.csv"});
  CHECK(cli::expand_file_spec("data/a:b.csv") == std::vector<std::string>{"data/a:b.csv"});
}

TEST_CASE("trial specs (cli): broad and broad:GROUP read $AFCKF_BROAD_DIR, and say so when it is not set",
          "[cli][trial_source]") {
  const auto dir = test::scratch_dir("specs_broad_env");
  for (const char* stem : {"a", "b", "c"}) write_trial(dir, stem);
  write_file_atomic((dir / "trials.json").string(), kTrialsJson);
  {
    ScopedEnv unset(cli::kBroadDirVariable, nullptr);
    CHECK(cli::broad_dir_setting().empty());
    CHECK_THROWS_WITH(cli::expand_file_spec("broad"), Catch::Contains("AFCKF_BROAD_DIR is not set"));
    CHECK_THROWS_WITH(cli::expand_file_spec("broad:odd"), Catch::Contains("AFCKF_BROAD_DIR is not set"));
  }
  ScopedEnv set(cli::kBroadDirVariable, dir.c_str());
  CHECK(cli::broad_dir_setting() == dir.string());
  CHECK(stems(cli::expand_file_spec("broad")) == std::vector<std::string>{"a", "b", "c"});
  CHECK(stems(cli::expand_file_spec("broad:even")) == std::vector<std::string>{"b"});
  CHECK_THROWS_WITH(cli::expand_file_spec("broad:"), Catch::Contains("no group name"));
}

TEST_CASE("trial specs (cli): the real BROAD folder as a folder and as groups", "[cli][trial_source][broad]") {
  if (!test::require_broad_file("trials.json")) return;
  const std::string dir = test::shared_data_dir().string();
  // The folder: its 22 .hdf5 trials (README.md and trials.json are no trials), by name.
  const std::vector<std::string> all = stems(cli::expand_file_spec(dir));
  std::vector<std::string> expected;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".hdf5") expected.push_back(e.path().stem().string());
  std::sort(expected.begin(), expected.end());
  CHECK(all == expected);
  CHECK(all.size() == 22);
  // Group "rotation": the undisturbed rotation trials at hand, by their names (the file
  // naming and trials.json agree on them).
  CHECK(stems(cli::expand_file_spec("group:rotation:" + dir)) ==
        std::vector<std::string>{"02_undisturbed_slow_rotation_B", "03_undisturbed_slow_rotation_C",
                                 "05_undisturbed_slow_rotation_with_breaks_B", "07_undisturbed_fast_rotation_B",
                                 "09_undisturbed_fast_rotation_with_breaks_B"});
  // attached_magnet: the five 3x_disturbed_attached_magnet_Ncm trials.
  ScopedEnv set(cli::kBroadDirVariable, dir.c_str());
  const auto magnet = stems(cli::expand_file_spec("broad:attached_magnet"));
  CHECK(magnet.size() == 5);
  for (const auto& s : magnet) CHECK_THAT(s, Catch::Contains("attached_magnet"));
  // BROAD's office and mixed trials are not among the 22: the group exists, has none here.
  CHECK_THROWS_WITH(cli::expand_file_spec("broad:mixed"), Catch::Contains("groups with trials there: all_trials"));
  const auto one = cli::load_trial_specs({"group:vibration:" + dir}, 1);
  REQUIRE(one.size() == 1);
  CHECK(one[0].name == "27_disturbed_phone_vibration_B");
  CHECK(one[0].has_truth());
}

namespace {

/// What `body` writes to std::cerr.
template <typename F>
std::string captured_stderr(F body) {
  std::ostringstream captured;
  std::streambuf* old = std::cerr.rdbuf(captured.rdbuf());
  try {
    body();
  } catch (...) {
    std::cerr.rdbuf(old);
    throw;
  }
  std::cerr.rdbuf(old);
  return captured.str();
}

/// The "N/M message" pairs of a progress display's output (each line starts with \r).
std::vector<std::pair<std::size_t, std::string>> shown_counts(const std::string& text) {
  std::vector<std::pair<std::size_t, std::string>> out;
  const std::regex line(R"(\[p\] (\d+)/(\d+) (job \d+) \()");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), line); it != std::sregex_iterator(); ++it)
    out.emplace_back(std::stoul((*it)[1]), (*it)[3]);
  return out;
}

}  // namespace

TEST_CASE("progress (cli): completions are shown in increasing count order, each count naming the same job",
          "[cli][progress]") {
  // Out of order by hand: job 2 ends first, then 0, 1, 4, 3.
  const std::string text = captured_stderr([] {
    Progress progress("[p] ", true);
    for (std::size_t j : {2, 0, 1, 4, 3, 4}) progress.complete(j, 5, "job " + std::to_string(j));
  });
  const auto shown = shown_counts(text);
  REQUIRE(shown.size() == 5);  // the repeated 4 is not shown again
  for (std::size_t k = 0; k < 5; ++k) {
    CHECK(shown[k].first == k + 1);
    CHECK(shown[k].second == "job " + std::to_string(k));
  }
  // On worker threads with jobs of uneven length: the same sequence for 1 and 4 threads.
  auto run = [](unsigned threads) {
    return shown_counts(captured_stderr([threads] {
      Progress progress("[p] ", true);
      parallel_for(64, threads, [&](std::size_t j) {
        if (j % 7 == 0) ::usleep(2000);  // some jobs end late, after later ones
        progress.complete(j, 64, "job " + std::to_string(j));
      });
    }));
  };
  const auto one = run(1), four = run(4);
  REQUIRE(one.size() == 64);
  CHECK(one == four);
  for (std::size_t k = 0; k < 64; ++k) CHECK(four[k].first == k + 1);
  // A second loop of the same size counts from 1 again.
  const std::string twice = captured_stderr([] {
    Progress progress("[p] ", true);
    for (int loop = 0; loop < 2; ++loop)
      for (std::size_t j = 0; j < 3; ++j) progress.complete(j, 3, "job " + std::to_string(j));
  });
  CHECK(shown_counts(twice).size() == 6);
  // Off (stderr no terminal): nothing.
  CHECK(captured_stderr([] {
          Progress progress("[p] ", false);
          progress.complete(0, 1, "job 0");
        }).empty());
}
