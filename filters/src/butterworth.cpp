#include "afckf/filters/butterworth.hpp"

#include <cmath>
#include <numbers>

namespace afckf {

ButterworthCoefficients butterworth_coefficients(double tau_s, double sample_s) {
  // Second-order Butterworth by the bilinear transform (pre-warped cut-off f_c).
  const double cutoff_hz = std::numbers::sqrt2 / (2.0 * std::numbers::pi * tau_s);
  const double c = std::tan(std::numbers::pi * cutoff_hz * sample_s);
  ButterworthCoefficients k;
  k.tau_s = tau_s;
  k.sample_s = sample_s;
  if (!(cutoff_hz * sample_s < 0.5) || !(c > 0.0) || !std::isfinite(c)) {
    // A cut-off at or above the Nyquist frequency (f_c T ≥ ½): tan(π f_c T) is infinite or
    // negative there and the design's poles leave the unit circle, so its output grows
    // without bound (τ = 0.01 s at 28.6 Hz, a 0.05 s filter on a 6 Hz magnetometer, any τ
    // at a rate near zero). The design's own limit as f_c T → ½ is H(z) = 1 (its double
    // zero at z = −1 cancels the double pole that forms there): a low-pass whose cut-off
    // lies above every frequency the samples can hold passes them unchanged. Below ½ the
    // design is the reference implementation's, unchanged (that one has no such case).
    k.b0 = 1.0;
    return k;
  }
  const double d = c * c + std::numbers::sqrt2 * c + 1.0;
  k.b0 = c * c / d;
  k.b1 = 2.0 * k.b0;
  k.b2 = k.b0;
  k.a1 = 2.0 * (c * c - 1.0) / d;
  k.a2 = (1.0 - std::numbers::sqrt2 * c + c * c) / d;
  return k;
}

}  // namespace afckf
