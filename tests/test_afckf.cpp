// The assembled AFCKF (filters/afckf.hpp) on real data; its five parts have their own files
// (test_afckf_accel_correction, _gradient_step, _ekf, _bias, _yaw).
#include <catch2/catch.hpp>

#include "broad_regression.hpp"

using namespace afckf;

TEST_CASE("afckf: BROAD regression with default parameters", "[afckf][broad]") {
  // Measured with the defaults of commit 53e69a1 (rule gains kappa_4 = 0.002 ...): a slow
  // rotation, a fast rotation (the tilt compensation of eq. 44 under fast motion) and a
  // magnet attached 2 cm from the sensor (the field-norm membership of eq. 47 and kappa_2).
  test::check_broad_regression("afckf", {{"02_undisturbed_slow_rotation_B", 1.30, 0.97, 0.86},
                                         {"07_undisturbed_fast_rotation_B", 7.66, 6.59, 3.92},
                                         {"33_disturbed_attached_magnet_2cm", 11.23, 11.04, 2.06}});
}
