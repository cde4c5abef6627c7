#pragma once
// The second-order Butterworth low-pass filter of Laidig & Seel's VQF (Information Fusion 91,
// 2023, Sec. 3.2), with its start from the mean of the first τ of input: used by `vqf`
// everywhere and by `mekf` to prefilter the specific force.

#include <Eigen/Core>

namespace afckf {

/// Coefficients of a second-order Butterworth low-pass filter (bilinear transform, cut-off f_c = √2 / (2π τ): τ is the
/// time constant of the non-oscillating part of the step response), a₀ = 1.
struct ButterworthCoefficients {
  double b0 = 0.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;
  double tau_s = 0.0;     ///< time constant τ, s
  double sample_s = 0.0;  ///< sampling time, s
};
/// The coefficients for time constant `tau_s` at sampling time `sample_s` (both > 0). Where the
/// cut-off reaches the Nyquist frequency (f_c T ≥ ½, beyond the design's range) they are those of
/// the identity, b₀ = 1 and the rest 0: the design's limit there, and stable at every τ and T.
ButterworthCoefficients butterworth_coefficients(double tau_s, double sample_s);

/// The state of one such filter on N channels (direct form II transposed). Before it runs,
/// it averages its input for τ (its output is the running mean), then starts in the steady
/// state of that mean, so the result does not hang on the first sample.
template <int N>
struct ButterworthLowPass {
  using Vec = Eigen::Matrix<double, N, 1>;
  Vec z1 = Vec::Zero();   ///< first delay element
  Vec z2 = Vec::Zero();   ///< second delay element
  Vec sum = Vec::Zero();  ///< sum of the inputs while averaging
  int count = 0;          ///< inputs averaged so far
  bool running = false;   ///< false while averaging

  /// Filters one input vector and returns the output. Forced inline: at 12 channels GCC kept
  /// it out of line, and the call, with its 12-vectors passed through memory, cost vqf's bias
  /// update about 30 instructions a step.
  [[gnu::always_inline]] Vec step(const Vec& x, const ButterworthCoefficients& c) {
    if (!running) {
      sum += x;
      ++count;
      const Vec mean = sum / static_cast<double>(count);
      if (count * c.sample_s >= c.tau_s) {
        // Steady state for a constant input x₀: y = x = x₀ in the difference equations.
        z1 = mean * (1.0 - c.b0);
        z2 = mean * (c.b2 - c.a2);
        running = true;
      }
      return mean;
    }
    const Vec y = c.b0 * x + z1;
    z1 = c.b1 * x - c.a1 * y + z2;
    z2 = c.b2 * x - c.a2 * y;
    return y;
  }
  /// A 3-vector filtered as four channels, the fourth zero: an even length runs on SIMD pairs.
  Eigen::Vector3d step3(const Eigen::Vector3d& x, const ButterworthCoefficients& c) requires(N == 4) {
    return step(Vec(x.x(), x.y(), x.z(), 0.0), c).template head<3>();
  }
};

}  // namespace afckf
