#pragma once
// A test-only estimator whose estimates fail: the tilt_complementary example
// (docs/examples/tilt_complementary.hpp) under another name, whose attitude is NaN from
// estimate `nan_from` on whenever its k_acc is below `fails_below_k_acc`. It stands for a
// filter that breaks at some settings (a filter in filters/ must not), so the metrics, the
// tuner and the commands can be shown to treat such a run as failed, never as a score.

#include <cstddef>
#include <limits>
#include <memory>
#include <string>
#include <utility>

#include "afckf/core/registry.hpp"
#include "tilt_complementary.hpp"

namespace afckf::test {

class NanFrom final : public Estimator {
 public:
  NanFrom(std::unique_ptr<Estimator> inner, std::size_t nan_from) : inner_(std::move(inner)), nan_from_(nan_from) {}
  void reset(const Quat& q0, Start start) override {
    inner_->reset(q0, start);
    updates_ = 0;
  }
  void update(const MargSample& sample) override {
    inner_->update(sample);
    ++updates_;
  }
  /// Estimate i (after update i + 1) is NaN for i >= nan_from.
  Quat attitude() const override {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    return updates_ > nan_from_ ? Quat(nan, nan, nan, nan) : inner_->attitude();
  }

 private:
  std::unique_ptr<Estimator> inner_;
  std::size_t nan_from_;
  std::size_t updates_ = 0;
};

/// tilt_complementary as `name`, NaN from estimate `nan_from` on when k_acc < fails_below_k_acc
/// (its default k_acc is 1, its bounds [1e-3, 20]).
inline FilterInfo failing_filter_info(const std::string& name, double fails_below_k_acc, std::size_t nan_from = 0) {
  FilterInfo info = tilt_complementary_info();
  info.name = name;
  info.description = "test only: tilt_complementary whose estimates are NaN when k_acc < " +
                     std::to_string(fails_below_k_acc);
  info.build = [build = info.build, fails_below_k_acc, nan_from](
                   const ParamSet& values, const SensorDescription& sensor) -> std::unique_ptr<Estimator> {
    std::unique_ptr<Estimator> inner = build(values, sensor);
    if (values.get("k_acc") >= fails_below_k_acc) return inner;
    return std::make_unique<NanFrom>(std::move(inner), nan_from);
  };
  return info;
}

}  // namespace afckf::test
