// The one thread pool: every index once, errors reach the caller, reuse, any thread count.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <vector>

#include "afckf/core/parallel.hpp"

using namespace afckf;

TEST_CASE("parallel_for runs every index exactly once, whatever the thread count", "[parallel]") {
  for (unsigned threads : {1u, 2u, 3u, 8u}) {
    INFO(threads << " threads");
    std::vector<std::atomic<int>> hits(1000);
    parallel_for(hits.size(), threads, [&](std::size_t i) { hits[i].fetch_add(1); });
    for (const auto& h : hits) REQUIRE(h.load() == 1);
  }
  int calls = 0;
  parallel_for(0, 4, [&](std::size_t) { ++calls; });
  CHECK(calls == 0);
  CHECK(thread_count(3) == 3);
  CHECK(thread_count(0) >= 1);
}

TEST_CASE("parallel_for rethrows the first error and hands out no more work", "[parallel]") {
  std::atomic<int> started{0};
  CHECK_THROWS_WITH(parallel_for(10000, 2,
                                 [&](std::size_t i) {
                                   started.fetch_add(1);
                                   if (i == 3) throw std::runtime_error("index 3 failed");
                                   // Work that takes time, so the other thread cannot run
                                   // through every index while index 3 unwinds (it did on a
                                   // loaded machine with an empty body).
                                   std::this_thread::sleep_for(std::chrono::microseconds(100));
                                 }),
                    "index 3 failed");
  CHECK(started.load() < 10000);
}

TEST_CASE("a thread pool is reused across loops and survives an error in one", "[parallel]") {
  ThreadPool pool(3);
  CHECK(pool.size() == 3);
  for (int loop = 0; loop < 50; ++loop) {
    std::vector<int> out(97, 0);
    pool.parallel_for(out.size(), [&](std::size_t i) { out[i] = static_cast<int>(i) * loop; });
    for (std::size_t i = 0; i < out.size(); ++i) REQUIRE(out[i] == static_cast<int>(i) * loop);
  }
  CHECK_THROWS_AS(pool.parallel_for(5, [](std::size_t) { throw std::logic_error("x"); }), std::logic_error);
  std::atomic<int> after{0};
  pool.parallel_for(20, [&](std::size_t) { after.fetch_add(1); });
  CHECK(after.load() == 20);
}

TEST_CASE("a thread pool whose k-th thread cannot start runs with those that did, and stops cleanly",
          "[parallel]") {
  // The system's refusal (EAGAIN under a process limit) made the constructor throw while the
  // workers already started waited on its members: the program hung.
  for (unsigned fail_at : {0u, 1u, 3u}) {
    INFO("start " << fail_at << " fails");
    unsigned starts = 0;
    const ThreadStarter start = [&](std::function<void()> body) {
      if (starts++ == fail_at) throw std::system_error(std::make_error_code(std::errc::resource_unavailable_try_again));
      return std::thread(std::move(body));
    };
    ThreadPool pool(8, start);
    // The caller and the fail_at workers started before the refusal; no start after it.
    CHECK(pool.size() == fail_at + 1);
    CHECK(starts == fail_at + 1);
    std::vector<std::atomic<int>> hits(500);
    pool.parallel_for(hits.size(), [&](std::size_t i) { hits[i].fetch_add(1); });
    for (const auto& h : hits) REQUIRE(h.load() == 1);
  }
}

TEST_CASE("the thread count is bounded by kMaxThreads", "[parallel]") {
  CHECK(thread_count(kMaxThreads) == kMaxThreads);
  CHECK(thread_count(kMaxThreads + 1) == kMaxThreads);
  CHECK(thread_count(100000) == kMaxThreads);
  CHECK(thread_count(0) <= kMaxThreads);
}
