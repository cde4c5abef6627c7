#pragma once
// The one way work is spread over threads. Results never depend on the thread count: the
// body receives an index and writes into a slot of its own, and every reduction happens
// afterwards in index order.

#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace afckf {

/// The most threads a loop runs on. More would only cost memory (a stack each) and thread
/// starts: no loop here has more independent parts worth running at once, and results do
/// not depend on the thread count. The command line refuses a larger --threads.
inline constexpr unsigned kMaxThreads = 1024;

/// `requested`, or the number of hardware threads when it is 0 (at least 1), never more than
/// kMaxThreads.
unsigned thread_count(unsigned requested);

/// Starts a thread running `body`, as std::thread's constructor does: throws
/// std::system_error when the system cannot start one (a process or memory limit). A pool
/// takes one so that a test can make a start fail; everything else uses the default.
using ThreadStarter = std::function<std::thread(std::function<void()>)>;

/// A fixed set of worker threads, kept for repeated parallel loops (the tuner evaluates its
/// objective thousands of times; starting threads each time would cost more than a small
/// evaluation). The calling thread works too, so a pool of `threads` uses `threads − 1`
/// workers. When the system refuses to start a thread (std::system_error, or std::bad_alloc
/// for its state), the pool runs with the workers already started, down to the caller alone:
/// the results are the same, only slower.
class ThreadPool {
 public:
  /// `threads` as for thread_count (0: all hardware threads).
  explicit ThreadPool(unsigned threads = 0);
  /// The same, each worker started by `start`.
  ThreadPool(unsigned threads, const ThreadStarter& start);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  /// Threads that run a loop, the caller included: fewer than asked for when some could not
  /// be started.
  unsigned size() const { return static_cast<unsigned>(workers_.size()) + 1; }

  /// Runs body(i) for every i in [0, n), each exactly once, and returns when all are done.
  /// The first exception a body throws stops further indices from being handed out and is
  /// rethrown here. Not reentrant: one loop at a time per pool.
  void parallel_for(std::size_t n, const std::function<void(std::size_t)>& body);

 private:
  void work();  // takes indices of the current loop until none is left
  void worker_main();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_;
  std::condition_variable finished_;
  const std::function<void(std::size_t)>* body_ = nullptr;  // the current loop, under mutex_
  std::size_t count_ = 0;
  std::size_t next_ = 0;
  std::size_t generation_ = 0;  // counts loops, so a worker joins each loop once
  unsigned busy_ = 0;           // workers inside the current loop
  std::exception_ptr error_;
  bool stopping_ = false;
};

/// Runs body(i) for i in [0, n) on up to `threads` threads (0: all hardware threads, never
/// more than n) with a pool that lives for this call.
void parallel_for(std::size_t n, unsigned threads, const std::function<void(std::size_t)>& body);

}  // namespace afckf
