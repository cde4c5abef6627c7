// The second-order Butterworth low-pass filter shared by vqf and mekf
// (filters/butterworth.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>

#include "afckf/core/rotation.hpp"
#include "afckf/filters/butterworth.hpp"

using namespace afckf;

TEST_CASE("butterworth: unit DC gain, -3 dB at the cut-off, and a start at the mean of the input", "[butterworth]") {
  for (const double tau : {0.05, 0.5, 3.0}) {
    for (const double sample : {1.0 / 100.0, 1.0 / 512.0}) {
      const ButterworthCoefficients c = butterworth_coefficients(tau, sample);
      INFO("tau " << tau << " s, T " << sample << " s");
      // 1 + a1 + a2 ≈ 4C²/D is a difference of numbers near 1 and 2: relative rounding
      // ≈ 1e-16 / C², hence the tolerance.
      CHECK((c.b0 + c.b1 + c.b2) / (1.0 + c.a1 + c.a2) == Approx(1.0).epsilon(1e-7));
      // |H(e^{jωT})| at f_c = √2/(2π τ): the bilinear transform is pre-warped there.
      const double fc = std::sqrt(2.0) / (2.0 * kPi * tau);
      const std::complex<double> z = std::polar(1.0, -2.0 * kPi * fc * sample);  // z⁻¹
      const std::complex<double> h = (c.b0 + c.b1 * z + c.b2 * z * z) / (1.0 + c.a1 * z + c.a2 * z * z);
      CHECK(std::abs(h) == Approx(1.0 / std::sqrt(2.0)).epsilon(1e-9));
    }
  }
  // The first τ of input is averaged (output: the running mean), then the filter starts in
  // the steady state of that mean: a constant input comes out unchanged from the start.
  const ButterworthCoefficients c = butterworth_coefficients(0.1, 0.01);
  ButterworthLowPass<2> lp;
  CHECK(lp.step(Eigen::Vector2d(1.0, 3.0), c).isApprox(Eigen::Vector2d(1.0, 3.0)));
  CHECK(lp.step(Eigen::Vector2d(3.0, 5.0), c).isApprox(Eigen::Vector2d(2.0, 4.0)));
  ButterworthLowPass<1> constant;
  for (int i = 0; i < 100; ++i) CHECK(constant.step(Eigen::Matrix<double, 1, 1>(7.0), c)[0] == Approx(7.0));
  CHECK(constant.running);
}

TEST_CASE("butterworth: a cut-off at or above the Nyquist frequency is the identity, stable below it",
          "[butterworth][hostile]") {
  // f_c T = sqrt(2)/(2 pi tau) T. At f_c T >= 1/2 tan(pi f_c T) is infinite or negative: the
  // design's poles lay outside the unit circle (tau = 0.01 s at 28.6 Hz: f_c T = 0.79).
  for (const auto& [tau, sample] : {std::pair{0.01, 1.0 / 28.6}, {0.01, 1.0 / 40.8}, {0.02, 1.0 / 14.3},
                                    {0.05, 1.0 / 6.0}, {0.5, 2.0}, {3.0, 1e300}}) {
    INFO("tau " << tau << " s, T " << sample << " s");
    const ButterworthCoefficients c = butterworth_coefficients(tau, sample);
    CHECK(c.b0 == 1.0);
    CHECK(c.b1 == 0.0);
    CHECK(c.b2 == 0.0);
    CHECK(c.a1 == 0.0);
    CHECK(c.a2 == 0.0);
    ButterworthLowPass<1> lp;
    for (int i = 0; i < 1000; ++i) CHECK(lp.step(Eigen::Matrix<double, 1, 1>(i % 7), c)[0] == Approx(i % 7));
  }
  // Just below 1/2 the design is kept, and its poles (radius sqrt(a2) for the complex pair)
  // are inside the unit circle.
  for (const double cycles : {0.3, 0.45, 0.499}) {
    const double tau = std::sqrt(2.0) / (2.0 * kPi * cycles * 0.01);
    const ButterworthCoefficients c = butterworth_coefficients(tau, 0.01);
    INFO("f_c T " << cycles);
    CHECK(c.b0 < 1.0);
    CHECK(c.a2 > 0.0);
    CHECK(c.a2 < 1.0);
    CHECK(c.a1 * c.a1 < 4.0 * c.a2 + 1e-12);  // complex (or double) pair: |pole|^2 = a2
  }
}
