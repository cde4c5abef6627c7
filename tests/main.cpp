#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

namespace afckf::test {

namespace {
int g_skip_code = 0;  // 0: no skip requested by the running test case
std::string g_skip_why;

/// Ends the process with the code skip_test_case_at_end asked for once the test case that
/// asked has ended without a failure (CTest's SKIP_RETURN_CODE then reports it skipped).
struct SkipListener : Catch::TestEventListenerBase {
  using TestEventListenerBase::TestEventListenerBase;
  void testCaseStarting(Catch::TestCaseInfo const& info) override {
    TestEventListenerBase::testCaseStarting(info);
    g_skip_code = 0;
  }
  void testCaseEnded(Catch::TestCaseStats const& stats) override {
    TestEventListenerBase::testCaseEnded(stats);
    if (g_skip_code == 0 || stats.totals.assertions.failed > 0) return;
    std::cout << "Skipped: " << stats.testInfo.name << ": " << g_skip_why << std::endl;
    std::cerr.flush();
    std::fflush(nullptr);
    std::_Exit(g_skip_code);
  }
};
}  // namespace

void skip_test_case_at_end(int code, const std::string& why) {
  g_skip_code = code;
  g_skip_why = why;
}

}  // namespace afckf::test

using afckf::test::SkipListener;
CATCH_REGISTER_LISTENER(SkipListener)
