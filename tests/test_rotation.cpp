// Conventions of core/rotation.hpp (docs/conventions.md), including the singular cases.
#include <catch2/catch.hpp>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "afckf/core/rotation.hpp"
#include "afckf/core/synthetic.hpp"

using namespace afckf;
using Catch::Matchers::WithinAbs;

namespace {
bool same_rotation(const Quat& a, const Quat& b, double tol = 1e-12) {
  return std::abs(std::abs(a.dot(b)) - 1.0) < tol;
}
Quat random_quat(NormalSource& n) {
  Quat q(n(), n(), n(), n());
  return q.normalized();
}
}  // namespace

TEST_CASE("Hamilton product matches the textbook table and Eigen", "[rotation]") {
  const Quat i(0, 1, 0, 0), j(0, 0, 1, 0), k(0, 0, 0, 1);
  CHECK(quat_multiply(i, j).isApprox(k));                  // ij = k
  CHECK(quat_multiply(j, k).isApprox(i));                  // jk = i
  CHECK(quat_multiply(k, i).isApprox(j));                  // ki = j
  CHECK(quat_multiply(j, i).isApprox(Quat(0, 0, 0, -1)));  // ji = −k
  NormalSource n(3);
  for (int t = 0; t < 100; ++t) {
    const Quat p = random_quat(n), r = random_quat(n);
    CHECK(quat_multiply(p, r).isApprox(p * r, 1e-14));
    CHECK(quat_multiply(p, quat_conjugate(p)).isApprox(Quat::Identity(), 1e-14));
  }
}

TEST_CASE("q rotates body vectors into the earth frame", "[rotation]") {
  const Quat yaw90 = quat_from_euler(0, 0, kPi / 2);
  // Body x (forward) points north (ENU y) after a +90° yaw.
  CHECK(rotate_body_to_earth(yaw90, Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-14));
  CHECK(rotate_earth_to_body(yaw90, Vec3::UnitY()).isApprox(Vec3::UnitX(), 1e-14));
  NormalSource n(4);
  for (int t = 0; t < 100; ++t) {
    const Quat q = random_quat(n);
    const Vec3 v = n.vec3(1.0);
    CHECK(rotate_body_to_earth(q, v).isApprox(to_rotation_matrix(q) * v, 1e-13));
    CHECK(rotate_earth_to_body(q, rotate_body_to_earth(q, v)).isApprox(v, 1e-13));
  }
}

TEST_CASE("rotation matrix round trip, including pi rotations", "[rotation]") {
  NormalSource n(5);
  std::vector<Quat> cases = {Quat::Identity(), Quat(0, 1, 0, 0), Quat(0, 0, 1, 0), Quat(0, 0, 0, 1),
                             Quat(0, std::sqrt(0.5), std::sqrt(0.5), 0)};
  for (int t = 0; t < 50; ++t) cases.push_back(random_quat(n));
  for (const auto& q : cases) {
    const Quat back = from_rotation_matrix(to_rotation_matrix(q));
    CHECK(same_rotation(back, q));
    CHECK(back.w() >= 0.0);
  }
}

TEST_CASE("exp and log are exact inverses, from zero to pi", "[rotation]") {
  CHECK(quat_exp(Vec3::Zero()).isApprox(Quat::Identity()));
  CHECK(quat_log(Quat::Identity()).norm() == 0.0);
  // Tiny rotations keep full relative precision.
  const Vec3 tiny(1e-9, -2e-9, 3e-9);
  CHECK((quat_log(quat_exp(tiny)) - tiny).norm() < 1e-22);
  // π about z: log returns angle π, and q and −q agree.
  const Vec3 pi_z(0, 0, kPi);
  CHECK_THAT(quat_log(quat_exp(pi_z)).norm(), WithinAbs(kPi, 1e-12));
  CHECK(quat_log(Quat(0, 0, 0, 1)).isApprox(pi_z, 1e-12));
  // At exactly π the sign of the axis is a free choice (±π about z is one rotation).
  CHECK(quat_log(Quat(0, 0, 0, -1)).cwiseAbs().isApprox(pi_z, 1e-12));
  CHECK(std::abs(quat_exp(quat_log(Quat(0, 0, 0, -1))).dot(Quat(0, 0, 0, 1))) == Approx(1.0));
  NormalSource n(6);
  for (int t = 0; t < 200; ++t) {
    Vec3 v = n.vec3(1.0);
    v *= (n.uniform01() * kPi * 0.999) / v.norm();
    CHECK((quat_log(quat_exp(v)) - v).norm() < 1e-12);
    const Quat q = random_quat(n);
    CHECK(same_rotation(quat_exp(quat_log(q)), q));
    CHECK(quat_log(q).isApprox(quat_log(Quat(-q.w(), -q.x(), -q.y(), -q.z())), 1e-12));
  }
  CHECK_THAT(rotation_angle(quat_exp(Vec3(0.3, 0, 0))), WithinAbs(0.3, 1e-15));
}

TEST_CASE("Z-Y-X Euler angles both ways, q and minus q", "[rotation]") {
  const Quat q = quat_from_euler(0.1, -0.2, 0.3);
  // R = Rz(ψ) Ry(θ) Rx(φ).
  const Mat3 r = (Eigen::AngleAxisd(0.3, Vec3::UnitZ()) * Eigen::AngleAxisd(-0.2, Vec3::UnitY()) *
                  Eigen::AngleAxisd(0.1, Vec3::UnitX()))
                     .toRotationMatrix();
  CHECK(to_rotation_matrix(q).isApprox(r, 1e-14));
  NormalSource n(7);
  for (int t = 0; t < 200; ++t) {
    const double roll = (2 * n.uniform01() - 1) * kPi * 0.999;
    const double pitch = (2 * n.uniform01() - 1) * kPi / 2 * 0.999;
    const double yaw = (2 * n.uniform01() - 1) * kPi * 0.999;
    const Quat qq = quat_from_euler(roll, pitch, yaw);
    for (const Quat& variant : {qq, Quat(-qq.w(), -qq.x(), -qq.y(), -qq.z())}) {
      const EulerZYX e = euler_from_quat(variant);
      CHECK_THAT(e.roll, WithinAbs(roll, 1e-9));
      CHECK_THAT(e.pitch, WithinAbs(pitch, 1e-9));
      CHECK_THAT(e.yaw, WithinAbs(yaw, 1e-9));
    }
  }
}

TEST_CASE("Euler angles at gimbal lock (pitch +-90 deg) still round-trip", "[rotation]") {
  for (double pitch : {kPi / 2, -kPi / 2}) {
    for (double roll : {0.0, 0.4, -1.0}) {
      const Quat q = quat_from_euler(roll, pitch, 0.7);
      const EulerZYX e = euler_from_quat(q);
      CHECK(std::isfinite(e.roll));
      CHECK(std::isfinite(e.yaw));
      CHECK_THAT(e.pitch, WithinAbs(pitch, 1e-6));
      CHECK(same_rotation(quat_from_euler(e), q, 1e-10));
    }
  }
}

TEST_CASE("angle wrapping to the interval from -pi exclusive to pi inclusive", "[rotation]") {
  CHECK(wrap_pi(kPi) == kPi);
  CHECK(wrap_pi(-kPi) == kPi);
  CHECK_THAT(wrap_pi(3 * kPi / 2), WithinAbs(-kPi / 2, 1e-15));
  CHECK_THAT(wrap_pi(-7.0), WithinAbs(-7.0 + 2 * kPi, 1e-15));
  CHECK(wrap_pi(0.0) == 0.0);
  CHECK_THAT(wrap_pi(359.0 * kRadPerDeg - 1.0 * kRadPerDeg), WithinAbs(-2.0 * kRadPerDeg, 1e-14));
}

TEST_CASE("angle wrapping's fast path is bitwise std::remainder's result", "[rotation]") {
  // The definition wrap_pi's comment gives, written the slow way: remainder(a, 2π) in [−π, π],
  // −π moved to π, non-finite input unchanged. Compared bit for bit (a sign of zero counts),
  // at every double within 4096 steps of each multiple of π/2 up to ±5π (the seams of the
  // fast path: ±π, ±2π where remainder's zero keeps a's sign, ±3π where it ties, ±4π where
  // a ∓ 2π stops being exact), on a uniform sample of ±10π and on the non-finite values.
  const auto reference = [](double a) {
    if (!std::isfinite(a)) return a;
    const double r = std::remainder(a, 2.0 * kPi);
    return r <= -kPi ? r + 2.0 * kPi : r;
  };
  const auto bits = [](double x) { return std::bit_cast<std::uint64_t>(x); };
  std::size_t compared = 0, differing = 0;
  const auto compare = [&](double a) {
    ++compared;
    if (bits(wrap_pi(a)) != bits(reference(a))) {
      ++differing;
      UNSCOPED_INFO("a = " << std::hexfloat << a << ": wrap_pi " << wrap_pi(a) << ", remainder " << reference(a));
    }
  };
  for (int k = -10; k <= 10; ++k) {
    double up = k * (kPi / 2), down = up;
    for (int i = 0; i < 4096; ++i, up = std::nextafter(up, 1e300), down = std::nextafter(down, -1e300)) {
      compare(up);
      compare(down);
    }
  }
  for (const double a : {2.0 * kPi, -2.0 * kPi, 3.0 * kPi, -3.0 * kPi, 4.0 * kPi, -4.0 * kPi, 0.0, -0.0})
    compare(a);
  compare(std::nextafter(-kPi, 0.0) - kPi);  // rounds to −2π: a difference of wrapped angles
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uniform(-10.0 * kPi, 10.0 * kPi);
  for (int i = 0; i < 200000; ++i) compare(uniform(rng));
  const double inf = std::numeric_limits<double>::infinity();
  CHECK(wrap_pi(inf) == inf);
  CHECK(wrap_pi(-inf) == -inf);
  CHECK(std::isnan(wrap_pi(std::numeric_limits<double>::quiet_NaN())));
  CHECK(std::signbit(wrap_pi(-2.0 * kPi)));  // remainder's zero keeps the sign of a
  CHECK(compared > 370000);
  CHECK(differing == 0);
}

TEST_CASE("frame conversions ENU, NED and NWU agree for vectors and attitudes", "[rotation]") {
  const Vec3 v(1, 2, 3);  // east 1, north 2, up 3
  CHECK(enu_to_ned(v) == Vec3(2, 1, -3));
  CHECK(enu_to_nwu(v) == Vec3(2, -1, 3));
  CHECK(ned_to_enu(enu_to_ned(v)) == v);
  CHECK(nwu_to_enu(enu_to_nwu(v)) == v);
  NormalSource n(8);
  for (int t = 0; t < 50; ++t) {
    const Quat q = random_quat(n);
    const Vec3 b = n.vec3(1.0);
    const Vec3 e_enu = rotate_body_to_earth(q, b);
    CHECK(rotate_body_to_earth(attitude_enu_to_ned(q), b).isApprox(enu_to_ned(e_enu), 1e-13));
    CHECK(rotate_body_to_earth(attitude_enu_to_nwu(q), b).isApprox(enu_to_nwu(e_enu), 1e-13));
    CHECK(same_rotation(attitude_ned_to_enu(attitude_enu_to_ned(q)), q));
    CHECK(same_rotation(attitude_nwu_to_enu(attitude_enu_to_nwu(q)), q));
  }
}
