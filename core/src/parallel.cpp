#include "afckf/core/parallel.hpp"

#include <algorithm>
#include <new>
#include <system_error>

namespace afckf {

unsigned thread_count(unsigned requested) {
  if (requested > 0) return std::min(requested, kMaxThreads);
  const unsigned hardware = std::thread::hardware_concurrency();
  return hardware == 0 ? 1 : std::min(hardware, kMaxThreads);
}

ThreadPool::ThreadPool(unsigned threads)
    : ThreadPool(threads, [](std::function<void()> body) { return std::thread(std::move(body)); }) {}

ThreadPool::ThreadPool(unsigned threads, const ThreadStarter& start) {
  const unsigned total = thread_count(threads);
  workers_.reserve(total - 1);
  for (unsigned k = 1; k < total; ++k) {
    // A thread that cannot start (a process limit, no memory for its stack) must not escape
    // the constructor: the members would be destroyed under the workers already waiting on
    // them, and the destructor that stops them would never run. Run with those instead.
    try {
      workers_.push_back(start([this] { worker_main(); }));
    } catch (const std::system_error&) {
      break;
    } catch (const std::bad_alloc&) {
      break;
    }
  }
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  start_.notify_all();
  for (auto& worker : workers_) worker.join();
}

void ThreadPool::work() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (next_ < count_) {
    const std::size_t index = next_++;
    const auto* body = body_;
    lock.unlock();
    try {
      (*body)(index);
    } catch (...) {
      lock.lock();
      if (!error_) error_ = std::current_exception();
      next_ = count_;  // hand out no more work
      continue;
    }
    lock.lock();
  }
}

void ThreadPool::worker_main() {
  std::size_t seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    start_.wait(lock, [&] { return stopping_ || generation_ != seen; });
    if (stopping_) return;
    seen = generation_;
    ++busy_;
    lock.unlock();
    work();
    lock.lock();
    if (--busy_ == 0) finished_.notify_all();
  }
}

void ThreadPool::parallel_for(std::size_t n, const std::function<void(std::size_t)>& body) {
  if (n == 0) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    body_ = &body;
    count_ = n;
    next_ = 0;
    error_ = nullptr;
    ++generation_;
  }
  if (!workers_.empty() && n > 1) start_.notify_all();
  work();
  std::unique_lock<std::mutex> lock(mutex_);
  // Workers that woke for this loop finish their current index before the loop returns.
  finished_.wait(lock, [&] { return busy_ == 0; });
  body_ = nullptr;
  count_ = 0;
  next_ = 0;
  if (error_) {
    const std::exception_ptr error = error_;
    error_ = nullptr;
    std::rethrow_exception(error);
  }
}

void parallel_for(std::size_t n, unsigned threads, const std::function<void(std::size_t)>& body) {
  if (n == 0) return;
  const unsigned requested = thread_count(threads);
  const unsigned used = n < requested ? static_cast<unsigned>(n) : requested;
  if (used <= 1) {
    for (std::size_t i = 0; i < n; ++i) body(i);
    return;
  }
  ThreadPool pool(used);
  pool.parallel_for(n, body);
}

}  // namespace afckf
