// The checked writer, the staging folders and the cleanup on signals (core/output.hpp).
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
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "afckf/core/io.hpp"
#include "afckf/core/output.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/io/trial.hpp"
#include "test_support.hpp"

using namespace afckf;
namespace fs = std::filesystem;
using Catch::Contains;

namespace {

void put(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

/// What is left in `dir` (not below) of this project's temporaries.
std::vector<std::string> leftovers(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".afckf-tmp-") != std::string::npos) out.push_back(e.path().string());
  return out;
}

/// The message of what `f` throws, or "(no error)".
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

/// Input tracking on for one test case (as the CLI's main has it), off and forgotten after.
struct TrackedInputs {
  TrackedInputs() { track_inputs(); }
  ~TrackedInputs() { stop_tracking_inputs(); }
  TrackedInputs(const TrackedInputs&) = delete;
  TrackedInputs& operator=(const TrackedInputs&) = delete;
};

mode_t mode_of(const fs::path& p) {
  struct stat st {};
  ::lstat(p.c_str(), &st);
  return st.st_mode;
}

}  // namespace

TEST_CASE("writer: a symbolic link planted at the old temporary name X.tmp redirects nothing", "[output]") {
  const auto dir = test::scratch_dir("writer_planted_tmp");
  const auto victim = dir / "victim.txt", target = dir / "out.txt";
  put(victim, "precious\n");
  fs::create_symlink(victim, target.string() + ".tmp");
  write_file_atomic(target.string(), "new text\n");
  CHECK(test::file_text(victim) == "precious\n");
  CHECK(fs::is_regular_file(fs::symlink_status(target)));
  CHECK(test::file_text(target) == "new text\n");
  CHECK(fs::is_symlink(fs::symlink_status(target.string() + ".tmp")));  // not ours: left as it was
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

TEST_CASE("writer: a stale read-only file or a folder at X.tmp is neither reused nor in the way", "[output]") {
  const auto dir = test::scratch_dir("writer_stale_tmp");
  const auto target = dir / "out.txt";
  const auto stale = fs::path(target.string() + ".tmp");
  put(stale, "stale\n");
  fs::permissions(stale, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  write_file_atomic(target.string(), "first\n");
  CHECK(test::file_text(target) == "first\n");
  CHECK(test::file_text(stale) == "stale\n");
  CHECK((mode_of(stale) & 0777) == 0444);
  fs::remove(stale);
  fs::create_directory(stale);
  write_file_atomic(target.string(), "second\n");
  CHECK(test::file_text(target) == "second\n");
  CHECK(fs::is_directory(stale));
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

TEST_CASE("writer: a new file's mode is 0666 less the umask, as for any new file", "[output]") {
  const auto dir = test::scratch_dir("writer_mode");
  const mode_t saved = ::umask(027);
  write_file_atomic((dir / "a.txt").string(), "a");
  ::umask(002);
  write_file_atomic((dir / "b.txt").string(), "b");
  ::umask(saved);
  CHECK((mode_of(dir / "a.txt") & 0777) == 0640);
  CHECK((mode_of(dir / "b.txt") & 0777) == 0664);
  fs::remove_all(dir);
}

TEST_CASE("writer: a target that is a symbolic link, a folder, a fifo or a device is refused and left as it was",
          "[output]") {
  const auto dir = test::scratch_dir("writer_not_regular");
  const auto victim = dir / "victim.txt";
  put(victim, "precious\n");
  const auto link = dir / "link.txt";
  fs::create_symlink(victim, link);
  // A link is not followed, and not replaced either.
  REQUIRE_THAT(error_of([&] { write_file_atomic(link.string(), "x"); }),
               Contains("refusing to write " + link.string() + ": it is a symbolic link, not a regular file"));
  CHECK(fs::is_symlink(fs::symlink_status(link)));
  CHECK(test::file_text(victim) == "precious\n");
  const auto dangling = dir / "dangling.txt";
  fs::create_symlink(dir / "nowhere.txt", dangling);
  CHECK_THAT(error_of([&] { write_file_atomic(dangling.string(), "x"); }), Contains("symbolic link"));
  CHECK_FALSE(fs::exists(dir / "nowhere.txt"));

  const auto folder = dir / "folder";
  fs::create_directory(folder);
  put(folder / "inside.txt", "kept\n");
  CHECK_THAT(error_of([&] { write_file_atomic(folder.string(), "x"); }),
             Contains("refusing to write " + folder.string() + ": it is a directory"));
  CHECK(test::file_text(folder / "inside.txt") == "kept\n");

  const auto fifo = dir / "fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
  CHECK_THAT(error_of([&] { write_file_atomic(fifo.string(), "x"); }), Contains("it is a fifo"));
  CHECK(S_ISFIFO(mode_of(fifo)));

  // A device node of our own (the null device's numbers), never a real one of /dev.
  const auto device = dir / "null";
  if (::mknod(device.c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) {
    CHECK_THAT(error_of([&] { write_file_atomic(device.string(), "x"); }), Contains("it is a character device"));
    CHECK(S_ISCHR(mode_of(device)));
  } else {
    WARN("cannot make a device node here (" << std::strerror(errno) << "): device targets not tested");
  }
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

TEST_CASE("writer: an input of the run, a hard link to it, or a trial read by read_trial is not written over",
          "[output]") {
  const auto dir = test::scratch_dir("writer_inputs");
  const TrackedInputs tracked;
  const auto input = dir / "params.ini", other = dir / "other.txt", hard = dir / "hard.ini";
  put(input, "beta = 1\n");
  CHECK(read_file(input.string()) == "beta = 1\n");
  CHECK(noted_input_at(input.string()) == input.string());
  CHECK_THAT(error_of([&] { write_file_atomic(input.string(), "x"); }),
             Catch::Equals("refusing to write over " + input.string() + ": it is an input of this run"));
  CHECK(test::file_text(input) == "beta = 1\n");
  fs::create_hard_link(input, hard);  // the same file under another name
  CHECK_THAT(error_of([&] { write_file_atomic(hard.string(), "x"); }),
             Contains("refusing to write over " + hard.string() + ": it is an input of this run (read as " +
                      input.string() + ")"));
  CHECK(test::file_text(input) == "beta = 1\n");
  write_file_atomic(other.string(), "not an input\n");  // other files are written as always
  CHECK(test::file_text(other) == "not an input\n");
  // A command's own state read back (a sweep's manifest) is no input: it may be rewritten.
  CHECK(read_file(other.string(), kMaxTextFileBytes, ReadAs::kOwnState) == "not an input\n");
  CHECK(noted_input_at(other.string()).empty());
  write_file_atomic(other.string(), "rewritten\n");
  CHECK(test::file_text(other) == "rewritten\n");

  SyntheticOptions o;
  o.duration_s = 0.5;
  const Trial trial = make_synthetic_trial(o);
  const auto csv = dir / "trial.csv";
  write_csv_trial(trial, csv.string());
  const std::string before = test::file_text(csv);
  read_trial(csv.string());
  CHECK_THAT(error_of([&] { write_csv_trial(trial, csv.string()); }), Contains("it is an input of this run"));
  CHECK(test::file_text(csv) == before);
  CHECK(leftovers(dir).empty());

  // Without tracking (a library user, not a CLI run) a file read may be rewritten.
  stop_tracking_inputs();
  read_file(other.string());
  write_file_atomic(other.string(), "rewritten\n");
  CHECK(test::file_text(other) == "rewritten\n");
  fs::remove_all(dir);
}

TEST_CASE("writer: a write that fails part-way removes its temporary, keeps the old file and names target and reason",
          "[output]") {
  const auto dir = test::scratch_dir("writer_fails");
  const auto target = dir / "big.txt";
  put(target, "old\n");
  // A file size limit makes write(2) fail with EFBIG part-way, for root too.
  struct rlimit saved {};
  REQUIRE(::getrlimit(RLIMIT_FSIZE, &saved) == 0);
  struct sigaction ignore {
  }, old_action{};
  ignore.sa_handler = SIG_IGN;
  ::sigaction(SIGXFSZ, &ignore, &old_action);
  struct rlimit small = saved;
  small.rlim_cur = 4096;
  REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
  const std::string error = error_of([&] { write_file_atomic(target.string(), std::string(100000, 'x')); });
  ::setrlimit(RLIMIT_FSIZE, &saved);
  ::sigaction(SIGXFSZ, &old_action, nullptr);
  CHECK_THAT(error, Contains(target.string()) && Contains(std::strerror(EFBIG)));
  CHECK(test::file_text(target) == "old\n");
  CHECK(leftovers(dir).empty());

  if (::geteuid() != 0) {  // permissions do not stop root
    const auto locked = dir / "locked";
    fs::create_directory(locked);
    fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
    CHECK_THAT(error_of([&] { write_file_atomic((locked / "x.txt").string(), "x"); }),
               Contains((locked / "x.txt").string()) && Contains(std::strerror(EACCES)));
    fs::permissions(locked, fs::perms::owner_all);
  }
  fs::remove_all(dir);
}

TEST_CASE("output folder: a new folder appears at commit with every file and the afckf marker, nothing else left",
          "[output]") {
  const auto dir = test::scratch_dir("outdir_new");
  const auto target = dir / "deeper" / "out";
  {
    OutputDirectory out(target.string());
    CHECK(fs::path(out.path()).parent_path() == target.parent_path());  // a sibling: same file system
    write_file_atomic(out.file("a.txt"), "A\n");
    write_file_atomic(out.file("b.txt"), "B\n");
    CHECK_FALSE(fs::exists(target));  // nothing before the commit
    CHECK(registered_temporaries() == 1);
    out.commit();
  }
  CHECK(registered_temporaries() == 0);
  CHECK(test::file_text(target / "a.txt") == "A\n");
  CHECK(test::file_text(target / "b.txt") == "B\n");
  CHECK(fs::is_regular_file(target / kOutputMarker));
  CHECK(leftovers(target.parent_path()).empty());
  fs::remove_all(dir);
}

TEST_CASE("output folder: a folder afckf wrote, or an empty one, is replaced as a whole", "[output]") {
  const auto dir = test::scratch_dir("outdir_replace");
  const auto target = dir / "out";
  {
    OutputDirectory first(target.string());
    write_file_atomic(first.file("a.txt"), "old a\n");
    write_file_atomic(first.file("b.txt"), "old b\n");
    first.commit();
  }
  {
    OutputDirectory second(target.string());
    write_file_atomic(second.file("a.txt"), "new a\n");
    second.commit();
  }
  CHECK(test::file_text(target / "a.txt") == "new a\n");
  CHECK_FALSE(fs::exists(target / "b.txt"));  // no mix of two runs
  CHECK(leftovers(dir).empty());              // the old tree is gone too

  const auto empty = dir / "empty";
  fs::create_directory(empty);
  {
    OutputDirectory out(empty.string() + "/");
    write_file_atomic(out.file("c.txt"), "c\n");
    out.commit();
  }
  CHECK(test::file_text(empty / "c.txt") == "c\n");
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

TEST_CASE("output folder: a folder afckf did not write, a symbolic link or a file is refused and left as it was",
          "[output]") {
  const auto dir = test::scratch_dir("outdir_refused");
  const auto user = dir / "notes";
  fs::create_directory(user);
  put(user / "mine.txt", "mine\n");
  CHECK_THAT(error_of([&] { OutputDirectory out(user.string()); }),
             Contains("refusing to replace " + user.string() + ": it is not empty and was not written by afckf"));
  CHECK(test::file_text(user / "mine.txt") == "mine\n");

  // Found at commit when it appears during the run.
  const auto late = dir / "late";
  CHECK_THAT(error_of([&] {
               OutputDirectory out(late.string());
               write_file_atomic(out.file("a.txt"), "a\n");
               fs::create_directory(late);
               put(late / "mine.txt", "mine\n");
               out.commit();
             }),
             Contains("refusing to replace " + late.string()));
  CHECK(test::file_text(late / "mine.txt") == "mine\n");
  CHECK_FALSE(fs::exists(late / "a.txt"));

  const auto ours = dir / "ours";
  {
    OutputDirectory out(ours.string());
    write_file_atomic(out.file("a.txt"), "a\n");
    out.commit();
  }
  const auto link = dir / "link";
  fs::create_directory_symlink(ours, link);
  CHECK_THAT(error_of([&] { OutputDirectory out(link.string()); }),
             Contains("refusing to replace " + link.string() + ": it is a symbolic link, not a directory"));
  CHECK(fs::is_symlink(fs::symlink_status(link)));
  CHECK(test::file_text(ours / "a.txt") == "a\n");
  const auto file = dir / "file.txt";
  put(file, "file\n");
  CHECK_THAT(error_of([&] { OutputDirectory out(file.string()); }), Contains("it is a regular file, not a directory"));
  CHECK(test::file_text(file) == "file\n");
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

TEST_CASE("output folder: without commit the staging folder is removed and the old output stays whole", "[output]") {
  const auto dir = test::scratch_dir("outdir_abandoned");
  const auto target = dir / "out";
  {
    OutputDirectory out(target.string());
    write_file_atomic(out.file("a.txt"), "old\n");
    out.commit();
  }
  CHECK_THAT(error_of([&] {
               OutputDirectory out(target.string());
               write_file_atomic(out.file("a.txt"), "new\n");
               write_file_atomic(out.file("b.txt"), "new\n");
               throw std::runtime_error("the run failed");
             }),
             Catch::Equals("the run failed"));
  CHECK(test::file_text(target / "a.txt") == "old\n");
  CHECK_FALSE(fs::exists(target / "b.txt"));
  CHECK(leftovers(dir).empty());
  CHECK(registered_temporaries() == 0);
  fs::remove_all(dir);
}

TEST_CASE("output folder: a folder holding an input of the run is not replaced", "[output]") {
  const auto dir = test::scratch_dir("outdir_input");
  const TrackedInputs tracked;
  const auto target = dir / "tuned";
  {
    OutputDirectory out(target.string());
    write_file_atomic(out.file("gyro.ini"), "beta = 1\n");
    out.commit();
  }
  read_file((target / "gyro.ini").string());  // e.g. --params-dir tuned --estimates tuned
  CHECK_THAT(error_of([&] { OutputDirectory out(target.string()); }),
             Contains("refusing to replace " + target.string() + ": it holds " + (target / "gyro.ini").string() +
                      ", an input of this run"));
  CHECK(test::file_text(target / "gyro.ini") == "beta = 1\n");
  CHECK(leftovers(dir).empty());
  fs::remove_all(dir);
}

namespace {

/// Runs `child` in a forked process; returns its wait status. (The test process itself never
/// installs the handlers: each child starts without them.)
int in_child(const std::function<void()>& child) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    child();
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

}  // namespace

TEST_CASE("cleanup: SIGINT, SIGTERM and SIGHUP remove staging folders and end the process by that signal",
          "[output][signal]") {
  const auto dir = test::scratch_dir("cleanup_signal");
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    INFO("signal " << sig);
    const auto target = dir / "out";
    const int status = in_child([&] {
      install_output_cleanup_handlers();
      OutputDirectory out(target.string());
      write_file_atomic(out.file("a.txt"), "a\n");
      ::raise(sig);
      ::_exit(99);  // not reached: the handler re-raises with the default action
    });
    CHECK(WIFSIGNALED(status));
    CHECK((WIFSIGNALED(status) && WTERMSIG(status) == sig));
    CHECK(leftovers(dir).empty());
    CHECK_FALSE(fs::exists(target));
  }
  // A signal ignored when the handlers are installed (nohup) stays ignored.
  const int status = in_child([&] {
    ::signal(SIGHUP, SIG_IGN);
    install_output_cleanup_handlers();
    OutputDirectory out((dir / "kept").string());
    ::raise(SIGHUP);
    out.commit();
  });
  CHECK(WIFEXITED(status));
  CHECK(fs::exists(dir / "kept" / kOutputMarker));
  fs::remove_all(dir);
}

TEST_CASE("output folder written in place: created with its parents, kept when there, refused when not a folder",
          "[output]") {
  const auto dir = test::scratch_dir("make_output_folder");
  const auto nested = dir / "a" / "b";
  make_output_folder(nested.string());
  CHECK(fs::is_directory(nested));
  put(nested / "kept.txt", "kept\n");
  make_output_folder(nested.string());
  CHECK(test::file_text(nested / "kept.txt") == "kept\n");
  put(dir / "file", "file\n");
  CHECK_THAT(error_of([&] { make_output_folder((dir / "file").string()); }), Contains("not a directory"));
  fs::create_directory_symlink(nested, dir / "link");
  CHECK_THAT(error_of([&] { make_output_folder((dir / "link").string()); }), Contains("symbolic link"));
  CHECK(test::file_text(dir / "file") == "file\n");
  fs::remove_all(dir);
}

namespace {

/// The staging folder a run killed by SIGKILL leaves for `target` (its own, made by the real
/// OutputDirectory in a child that is then killed): its path.
fs::path staging_of_killed_run(const fs::path& target) {
  const auto before = leftovers(target.parent_path());
  const int status = in_child([&] {
    OutputDirectory out(target.string());
    write_file_atomic(out.file("a.txt"), "killed\n");
    ::raise(SIGKILL);  // no handler runs, no destructor: nothing is removed
  });
  REQUIRE((WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL));
  for (const auto& p : leftovers(target.parent_path()))
    if (std::find(before.begin(), before.end(), p) == before.end()) return p;
  FAIL("the killed run left no staging folder");
  return {};
}

}  // namespace

TEST_CASE("staging folders: a later run removes those of killed runs for its target, and nothing else",
          "[output][signal]") {
  const auto dir = test::scratch_dir("stale_staging");
  const auto target = dir / "est";
  // A run that is alive: its folder is kept, by every run that starts meanwhile.
  int to_child[2], from_child[2];
  REQUIRE(::pipe(to_child) == 0);
  REQUIRE(::pipe(from_child) == 0);
  const pid_t live = ::fork();
  if (live == 0) {
    {
      OutputDirectory out(target.string());
      write_file_atomic(out.file("live.txt"), "live\n");
      char c = 'r';
      if (::write(from_child[1], &c, 1) != 1) ::_exit(2);
      if (::read(to_child[0], &c, 1) != 1) ::_exit(3);  // until the parent has run
      out.commit();
    }
    ::_exit(0);
  }
  char c = 0;
  REQUIRE(::read(from_child[0], &c, 1) == 1);
  std::vector<std::string> live_folders;
  for (const auto& p : leftovers(dir))
    if (fs::exists(fs::path(p) / "live.txt")) live_folders.push_back(p);
  REQUIRE(live_folders.size() == 1);

  // Killed runs once left one folder each (seven kills of an eval, 1.2 GB), forever. A
  // second one: a copy under another name of the pattern (a run's own constructor would
  // have removed the first).
  const fs::path stale = staging_of_killed_run(target);
  CHECK(fs::exists(stale / "a.txt"));
  CHECK(fs::exists(live_folders[0] + "/live.txt"));
  const fs::path stale_copy = dir / "est.afckf-tmp-COPY01";
  fs::copy(stale, stale_copy, fs::copy_options::recursive);
  // Another target's stale folder, reached through a link of our name pattern: the link is
  // not followed, and that folder is not this target's to remove.
  const fs::path other = staging_of_killed_run(dir / "other");
  fs::create_directory_symlink(other, dir / "est.afckf-tmp-LINKED");
  // Folders of the exact pattern that are not ours: no marker, or only the output marker
  // (what an older afckf left: no owner to check), or a file.
  fs::create_directory(dir / "est.afckf-tmp-USER01");
  put(dir / "est.afckf-tmp-USER01" / "mine.txt", "mine\n");
  fs::create_directory(dir / "est.afckf-tmp-OLDRUN");
  put(dir / "est.afckf-tmp-OLDRUN" / kOutputMarker, "This folder was written by afckf.\n");
  put(dir / "est.afckf-tmp-AFILE1", "a file\n");
  // Near misses of the pattern, with a copy of the stale owner marker in them.
  const std::vector<std::string> near_misses = {"est.afckf-tmp-SEVEN77", "est.afckf-tmp-ABC", "xest.afckf-tmp-ABCDEF",
                                                "est.afckf-tmp-AB.DEF"};
  for (const auto& name : near_misses) {
    fs::copy(stale, dir / name, fs::copy_options::recursive);
    REQUIRE(fs::exists(dir / name / ".afckf-staging"));
  }

  {
    OutputDirectory out(target.string());
    CHECK_FALSE(fs::exists(stale));
    CHECK_FALSE(fs::exists(stale_copy));
    CHECK(fs::exists(live_folders[0] + "/live.txt"));
    CHECK(fs::is_symlink(fs::symlink_status(dir / "est.afckf-tmp-LINKED")));
    CHECK(fs::exists(other / "a.txt"));
    CHECK(test::file_text(dir / "est.afckf-tmp-USER01" / "mine.txt") == "mine\n");
    CHECK(fs::exists(dir / "est.afckf-tmp-OLDRUN" / kOutputMarker));
    CHECK(test::file_text(dir / "est.afckf-tmp-AFILE1") == "a file\n");
    for (const auto& name : near_misses) CHECK(fs::exists(dir / name / "a.txt"));
    write_file_atomic(out.file("b.txt"), "B\n");
    out.commit();
  }
  // The owner marker is no part of the output.
  CHECK_FALSE(fs::exists(target / ".afckf-staging"));
  CHECK(fs::exists(target / "b.txt"));
  c = 'g';
  REQUIRE(::write(to_child[1], &c, 1) == 1);
  int status = 0;
  ::waitpid(live, &status, 0);
  CHECK((WIFEXITED(status) && WEXITSTATUS(status) == 0));  // the live run committed its own
  CHECK(fs::exists(target / "live.txt"));
  for (int fd : {to_child[0], to_child[1], from_child[0], from_child[1]}) ::close(fd);
  // The other target's own next run removes its stale folder; the link to it stays.
  { OutputDirectory out((dir / "other").string()); }
  CHECK_FALSE(fs::exists(other));
  CHECK(fs::is_symlink(fs::symlink_status(dir / "est.afckf-tmp-LINKED")));
  fs::remove_all(dir);
}
