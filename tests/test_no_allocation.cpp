// The estimator contract (core/estimator.hpp): `update` performs no heap allocation, for every
// registered filter, on MARG and 6D input.
//
// How: this file replaces the global allocation functions of the test binary — every form
// of operator new/delete (plain, array, nothrow, aligned, sized) and, with glibc, the C
// allocator too (malloc, calloc, realloc, free, memalign, posix_memalign, aligned_alloc,
// valloc): Eigen's dynamic-size matrices allocate with std::malloc, not operator new, and a
// filter could call malloc directly. The replacements forward to glibc's allocator and
// count calls only while a thread_local flag is set, so every other test (and every other
// thread) is unaffected.
//
// Under AddressSanitizer (AFCKF_SANITIZE) nothing is replaced: ASan owns malloc and operator
// new, and memory from glibc's allocator handed to its free aborts the run. There the same
// counts come from its allocation hooks (__sanitizer_install_malloc_and_free_hooks), which
// see every allocation of its allocator, C and C++ alike, but cannot tell them apart: all are
// counted as c_alloc / c_free.
#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <memory>
#include <new>
#include <vector>

#include "afckf/core/estimator.hpp"
#include "afckf/core/synthetic.hpp"
#include "afckf/filters/builtin.hpp"

#if defined(__SANITIZE_ADDRESS__)  // GCC
#define AFCKF_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)  // clang
#define AFCKF_TEST_ASAN 1
#endif
#endif
#ifndef AFCKF_TEST_ASAN
#define AFCKF_TEST_ASAN 0
#endif

#if AFCKF_TEST_ASAN
#if __has_include(<sanitizer/allocator_interface.h>)
#include <sanitizer/allocator_interface.h>
#else
// GCC installs no header for it, but its libasan (LLVM's compiler-rt) exports the function.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
#endif
#endif

// ---- counting allocation functions ------------------------------------------------------

namespace {

struct AllocationCounts {
  std::size_t operator_new = 0;     ///< operator new / new[] in any form
  std::size_t operator_delete = 0;  ///< operator delete / delete[] in any form (non-null)
  std::size_t c_alloc = 0;          ///< malloc, calloc, realloc, memalign, ... (glibc only)
  std::size_t c_free = 0;           ///< free of a non-null pointer (glibc only)
  std::size_t allocations() const { return operator_new + c_alloc; }
  std::size_t deallocations() const { return operator_delete + c_free; }
};

// Plain thread_local data (constant-initialised, no TLS wrapper): safe to touch from inside
// the allocator, before main and from any thread.
constinit thread_local bool t_counting = false;
constinit thread_local AllocationCounts t_counts{};

/// Counts this thread's allocations while alive (not nestable).
class CountingScope {
 public:
  CountingScope() {
    t_counts = AllocationCounts{};
    t_counting = true;
  }
  ~CountingScope() { t_counting = false; }
  CountingScope(const CountingScope&) = delete;
  CountingScope& operator=(const CountingScope&) = delete;
  /// Counts so far; read them after the scope, since building an assertion allocates.
  static AllocationCounts counts() { return t_counts; }
};

/// operator new is counted apart from the C allocator (not under ASan, whose hooks see one
/// kind of allocation).
constexpr bool kCountsOperatorNewApart = !AFCKF_TEST_ASAN;
#if AFCKF_TEST_ASAN || defined(__GLIBC__)
/// malloc and friends are counted (with glibc's allocator, or through ASan's hooks).
constexpr bool kCountsCAllocator = true;
#else
constexpr bool kCountsCAllocator = false;
#endif

}  // namespace

#if AFCKF_TEST_ASAN
namespace {
// Called by ASan's allocator on every allocation and every free of a non-null pointer, in the
// calling thread, hence the thread_local flag as in the replacements below.
void on_asan_malloc(const volatile void*, std::size_t) {
  if (t_counting) ++t_counts.c_alloc;
}
void on_asan_free(const volatile void* ptr) {
  if (ptr != nullptr && t_counting) ++t_counts.c_free;
}
/// Installed before main (the runtime keeps a few hook slots; nonzero: installed).
const bool g_asan_hooks_installed = __sanitizer_install_malloc_and_free_hooks(on_asan_malloc, on_asan_free) != 0;
}  // namespace
#elif defined(__GLIBC__)
// glibc exports its allocator under these names, so the C allocation functions can be
// replaced by forwarding wrappers (what tcmalloc-style interposers rely on).
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* ptr);
}
namespace {
void* raw_malloc(std::size_t size) { return __libc_malloc(size); }
void* raw_aligned(std::size_t alignment, std::size_t size) { return __libc_memalign(alignment, size); }
void raw_free(void* ptr) { __libc_free(ptr); }
void count_c_alloc() {
  if (t_counting) ++t_counts.c_alloc;
}
bool valid_alignment(std::size_t alignment) { return alignment != 0 && (alignment & (alignment - 1)) == 0; }
}  // namespace

extern "C" {
void* malloc(std::size_t size) noexcept {
  count_c_alloc();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  count_c_alloc();
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, std::size_t size) noexcept {
  count_c_alloc();
  return __libc_realloc(ptr, size);
}
void free(void* ptr) noexcept {
  if (ptr != nullptr && t_counting) ++t_counts.c_free;
  __libc_free(ptr);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  count_c_alloc();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  count_c_alloc();
  if (!valid_alignment(alignment)) {
    errno = EINVAL;
    return nullptr;
  }
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  count_c_alloc();
  if (!valid_alignment(alignment) || alignment % sizeof(void*) != 0) return EINVAL;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
void* valloc(std::size_t size) noexcept {
  count_c_alloc();
  return __libc_memalign(4096, size);
}
}
#else
// Elsewhere only operator new/delete are counted (no portable way to wrap malloc).
namespace {
void* raw_malloc(std::size_t size) { return std::malloc(size); }
void* raw_aligned(std::size_t alignment, std::size_t size) {
  // aligned_alloc needs a size that is a multiple of the alignment.
  return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
}
void raw_free(void* ptr) { std::free(ptr); }
}  // namespace
#endif

#if !AFCKF_TEST_ASAN
namespace {

void* counted_new(std::size_t size) {
  if (t_counting) ++t_counts.operator_new;
  if (size == 0) size = 1;
  for (;;) {
    if (void* p = raw_malloc(size)) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}
void* counted_new(std::size_t size, std::align_val_t alignment) {
  if (t_counting) ++t_counts.operator_new;
  if (size == 0) size = 1;
  const auto a = std::max(static_cast<std::size_t>(alignment), sizeof(void*));
  for (;;) {
    if (void* p = raw_aligned(a, size)) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}
void* counted_new_nothrow(std::size_t size) noexcept {
  try {
    return counted_new(size);
  } catch (...) {
    return nullptr;
  }
}
void* counted_new_nothrow(std::size_t size, std::align_val_t alignment) noexcept {
  try {
    return counted_new(size, alignment);
  } catch (...) {
    return nullptr;
  }
}
void counted_delete(void* ptr) noexcept {
  if (ptr == nullptr) return;
  if (t_counting) ++t_counts.operator_delete;
  raw_free(ptr);
}

}  // namespace

void* operator new(std::size_t size) { return counted_new(size); }
void* operator new[](std::size_t size) { return counted_new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return counted_new_nothrow(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return counted_new_nothrow(size); }
void* operator new(std::size_t size, std::align_val_t a) { return counted_new(size, a); }
void* operator new[](std::size_t size, std::align_val_t a) { return counted_new(size, a); }
void* operator new(std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  return counted_new_nothrow(size, a);
}
void* operator new[](std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  return counted_new_nothrow(size, a);
}
void operator delete(void* p) noexcept { counted_delete(p); }
void operator delete[](void* p) noexcept { counted_delete(p); }
void operator delete(void* p, std::size_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::size_t) noexcept { counted_delete(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete(void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { counted_delete(p); }
#endif  // !AFCKF_TEST_ASAN

// ---- tests ------------------------------------------------------------------------------

using namespace afckf;

namespace {

constexpr std::size_t kUpdates = 10000;

/// Keeps a pointer observable so the compiler cannot drop a new/delete pair.
void* volatile g_escape = nullptr;
volatile double g_sink = 0.0;

struct alignas(64) OverAligned {
  double values[8];
};

/// 10⁴ samples at 200 Hz of smooth motion with sensor noise and bias; a fresh
/// magnetometer sample every second step (6D: none).
Trial motion_trial(bool with_mag) {
  SyntheticOptions o;
  o.name = with_mag ? "marg" : "6d";
  o.rate_hz = 200.0;
  o.duration_s = static_cast<double>(kUpdates - 1) / o.rate_hz;
  o.mag_every = 2;
  o.with_mag = with_mag;
  o.body_rate_rad_s = [](double t) {
    return Vec3(0.8 * std::sin(1.3 * t), 0.6 * std::cos(0.9 * t), 2.0 * std::sin(0.2 * t));
  };
  o.linear_acc_enu_m_s2 = [](double t) { return Vec3(1.5 * std::sin(2.0 * t), 0.0, 0.5 * std::cos(t)); };
  o.gyro_bias_rad_s = Vec3(0.01, -0.01, 0.005);
  o.gyro_noise_rad_s = 0.003;
  o.acc_noise_m_s2 = 0.05;
  o.mag_noise_uT = 0.3;
  return make_synthetic_trial(o);
}

/// The MARG trial with invalid input mixed in (the paths that skip a sensor).
Trial adversarial_trial() {
  Trial trial = motion_trial(true);
  trial.name = "marg_adversarial";
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 1; i < trial.samples.size(); ++i) {
    MargSample& s = trial.samples[i];
    switch (i % 31) {
      case 2: s.gyr.x() = nan; break;
      case 5: s.acc.setZero(); break;
      case 8: s.acc *= 1e12; break;
      case 11:
        s.mag.y() = nan;
        s.mag_fresh = true;
        break;
      case 14:
        s.mag.setZero();
        s.mag_fresh = true;
        break;
      case 17: s.t = trial.samples[i - 1].t; break;        // repeated time stamp
      case 20: s.t = trial.samples[i - 1].t - 1.0; break;  // backwards
      case 23: s.t = nan; break;
      case 26: s.gyr *= 1e12; break;
      default: break;
    }
  }
  return trial;
}

/// Allocations while `estimator` consumes every sample of `trial` (and its attitude is read,
/// and, when `diagnostics` is given, its signals: a buffer of their count, made beforehand).
AllocationCounts count_update_allocations(Estimator& estimator, const Trial& trial,
                                          std::vector<double>* diagnostics = nullptr) {
  double checksum = 0.0;
  AllocationCounts counts;
  {
    CountingScope scope;
    for (const MargSample& s : trial.samples) {
      estimator.update(s);
      checksum += estimator.attitude().w();
      if (diagnostics != nullptr) {
        estimator.read_diagnostics(*diagnostics);
        checksum += estimator.diagnostic_signals().size();
      }
    }
    counts = CountingScope::counts();
  }
  g_sink = checksum;
  return counts;
}

/// Negative controls for the count: estimators that break the contract, one through operator
/// new (a history that grows) and one through the C allocator (an Eigen dynamic-size vector
/// per step, its pointer published so the allocation cannot be optimised away).
class GrowingHistoryEstimator final : public Estimator {
 public:
  using Estimator::reset;
  void reset(const Quat& q0, Start) override {
    attitude_ = q0;
    history_ = {};
  }
  void update(const MargSample& sample) override { history_.push_back(sample.t); }
  Quat attitude() const override { return attitude_; }

 private:
  Quat attitude_ = Quat::Identity();
  std::vector<double> history_;
};

class DynamicVectorEstimator final : public Estimator {
 public:
  using Estimator::reset;
  void reset(const Quat& q0, Start) override { attitude_ = q0; }
  void update(const MargSample& sample) override {
    const Eigen::VectorXd readings = Eigen::VectorXd::Constant(3, sample.t);
    g_escape = const_cast<double*>(readings.data());
    g_sink = readings.sum();
  }
  Quat attitude() const override { return attitude_; }

 private:
  Quat attitude_ = Quat::Identity();
};

}  // namespace

TEST_CASE("Allocation counter sees every form of operator new and only while counting", "[alloc]") {
#if AFCKF_TEST_ASAN
  REQUIRE(g_asan_hooks_installed);
#endif
  AllocationCounts outside;
  {
    // Not counting: nothing is recorded.
    t_counts = AllocationCounts{};
    g_escape = new int(1);
    delete static_cast<int*>(g_escape);
    outside = t_counts;
  }
  CHECK(outside.allocations() == 0);
  CHECK(outside.deallocations() == 0);

  AllocationCounts inside;
  bool aligned = false;
  {
    CountingScope scope;
    g_escape = new int(2);
    delete static_cast<int*>(g_escape);
    g_escape = new double[4];
    delete[] static_cast<double*>(g_escape);
    g_escape = new (std::nothrow) int(3);
    delete static_cast<int*>(g_escape);
    g_escape = new (std::nothrow) int[5];
    delete[] static_cast<int*>(g_escape);
    g_escape = new OverAligned;
    aligned = reinterpret_cast<std::uintptr_t>(g_escape) % alignof(OverAligned) == 0;
    delete static_cast<OverAligned*>(g_escape);
    g_escape = new OverAligned[2];
    delete[] static_cast<OverAligned*>(g_escape);
    g_escape = new (std::nothrow) OverAligned;
    delete static_cast<OverAligned*>(g_escape);
    g_escape = new (std::nothrow) OverAligned[3];
    delete[] static_cast<OverAligned*>(g_escape);
    inside = CountingScope::counts();
  }
  CHECK(inside.allocations() == 8);
  CHECK(inside.deallocations() == 8);
  if (kCountsOperatorNewApart) {
    CHECK(inside.operator_new == 8);
    CHECK(inside.operator_delete == 8);
  }
  CHECK(aligned);

  AllocationCounts containers;
  {
    CountingScope scope;
    std::vector<double> v(100, 1.0);
    g_sink = v[7];
    auto p = std::make_unique<Vec3>(1.0, 2.0, 3.0);
    g_sink = p->y();
    containers = CountingScope::counts();
  }
  CHECK(containers.allocations() >= 2);
}

#if defined(__GLIBC__) || AFCKF_TEST_ASAN
TEST_CASE("Allocation counter sees malloc and Eigen dynamic-size matrices", "[alloc]") {
  AllocationCounts counts;
  {
    CountingScope scope;
    void* volatile p = std::malloc(64);
    g_escape = p;
    std::free(p);
    void* q = nullptr;
    if (posix_memalign(&q, 64, 128) == 0) g_escape = q;
    std::free(q);
    {
      const Eigen::MatrixXd m = Eigen::MatrixXd::Identity(5, 5);  // Eigen's aligned_malloc
      g_sink = m(2, 2);
    }
    counts = CountingScope::counts();
  }
  CHECK(counts.c_alloc >= 3);
  CHECK(counts.c_free >= 3);
}
#endif

TEST_CASE("The update count sees an estimator whose update allocates", "[alloc]") {
  const Trial marg = motion_trial(true);
  const std::size_t n = marg.samples.size();

  GrowingHistoryEstimator growing;
  growing.reset(marg.truth.front());
  const AllocationCounts vector_growth = count_update_allocations(growing, marg);
  CHECK(vector_growth.allocations() > 0);  // once per doubling of the capacity
  CHECK(vector_growth.deallocations() > 0);
  if (kCountsOperatorNewApart) CHECK(vector_growth.operator_new > 0);

  if (kCountsCAllocator) {
    DynamicVectorEstimator dynamic;
    dynamic.reset(marg.truth.front());
    const AllocationCounts per_step = count_update_allocations(dynamic, marg);
    CHECK(per_step.c_alloc >= n);
    CHECK(per_step.c_free >= n);
  }
}

TEST_CASE("Every registered filter updates without heap allocation on MARG and 6D input", "[alloc]") {
  const Trial marg = motion_trial(true);
  const Trial six_d = motion_trial(false);
  const Trial adversarial = adversarial_trial();
  REQUIRE(marg.samples.size() == kUpdates);
  REQUIRE(six_d.samples.size() == kUpdates);
  REQUIRE_FALSE(six_d.sensor.has_mag);

  const Registry& registry = builtin_registry();
  REQUIRE_FALSE(registry.all().empty());
  for (const FilterInfo& info : registry.all()) {
    for (const Trial* trial : {&marg, &six_d, &adversarial}) {
      INFO("filter " << info.name << ", trial " << trial->name);
      // Construction and reset may allocate; only update (and attitude) is counted.
      const std::unique_ptr<Estimator> estimator = info.make(info.defaults(), trial->sensor);
      estimator->reset(trial->truth.front());
      const AllocationCounts counts = count_update_allocations(*estimator, *trial);
      CHECK(counts.operator_new == 0);
      CHECK(counts.c_alloc == 0);
      CHECK(counts.deallocations() == 0);
    }
  }
}

TEST_CASE("Every registered filter lists and reads its diagnostics without heap allocation", "[alloc]") {
  const Trial marg = motion_trial(true);
  for (const FilterInfo& info : builtin_registry().all()) {
    INFO("filter " << info.name);
    const std::unique_ptr<Estimator> estimator = info.make(info.defaults(), marg.sensor);
    estimator->reset(marg.truth.front());
    std::vector<double> diagnostics(estimator->diagnostic_signals().size());
    const AllocationCounts counts = count_update_allocations(*estimator, marg, &diagnostics);
    CHECK(counts.operator_new == 0);
    CHECK(counts.c_alloc == 0);
    CHECK(counts.deallocations() == 0);
  }
}
