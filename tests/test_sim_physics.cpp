// The simulator's physics and flight control (sim/): RK4 rigid body, relaxed hover,
// controllers, scenarios.
#include <catch2/catch.hpp>
#include <cmath>

#include "afckf/core/io.hpp"
#include "afckf/sim/lqr.hpp"
#include "afckf/sim/rigid_body.hpp"
#include "afckf/sim/simulator.hpp"
#include "afckf/sim/vehicle.hpp"

using namespace afckf;
using namespace afckf::sim;

namespace {

RigidBodyParams bebop_body() {
  const VehicleModel model{VehicleParams{}};
  return RigidBodyParams{model.params.mass_kg, model.inertia};
}

/// Largest distance of the CoM from the reference over samples with t in [from, to).
double max_position_error(const SimulationOutput& out, const FlightPlan& plan, double from, double to) {
  double worst = 0.0;
  for (std::size_t i = 0; i < out.trial.size(); ++i) {
    const double t = out.trial.samples[i].t;
    if (t < from || t >= to) continue;
    worst = std::max(worst, (out.position_m[i] - flight_reference(plan, t).position_m).norm());
  }
  return worst;
}

}  // namespace

TEST_CASE("rigid body: a torque-free tumbling body conserves angular momentum and energy", "[sim]") {
  const RigidBodyParams body = bebop_body();  // asymmetric, with a product of inertia
  RigidBodyState s;
  s.attitude = quat_from_euler(0.3, -0.2, 1.0);
  s.rate_rad_s = Vec3(1.5, -2.0, 15.5);  // a damaged-rotor spin with a large wobble
  const Vec3 momentum0 = angular_momentum_enu(s, body);
  const double energy0 = rotational_energy(s, body);
  const double dt = 1.0 / 4096.0;
  for (int k = 0; k < 10 * 4096; ++k) s = rigid_body_rk4_step(s, body, RigidBodyLoads{}, dt);
  const double momentum_drift = (angular_momentum_enu(s, body) - momentum0).norm() / momentum0.norm();
  const double energy_drift = std::abs(rotational_energy(s, body) - energy0) / energy0;
  INFO("momentum drift " << momentum_drift << ", energy drift " << energy_drift);
  CHECK(momentum_drift < 1e-6);
  CHECK(energy_drift < 1e-6);
  // The body really tumbles (the test is not trivially satisfied by a constant rate).
  CHECK((s.rate_rad_s - Vec3(1.5, -2.0, 15.5)).norm() > 0.5);
  CHECK(std::abs(s.attitude.norm() - 1.0) < 1e-12);
}

TEST_CASE("rigid body: constant force and torque give the textbook motion", "[sim]") {
  RigidBodyParams body{2.0, Vec3(0.1, 0.2, 0.3).asDiagonal()};
  RigidBodyLoads loads;
  loads.force_enu_n = Vec3(2.0, 0.0, -4.0);      // a = (1, 0, −2) m/s²
  loads.torque_body_n_m = Vec3(0.0, 0.0, 0.03);  // ω̇_z = 0.1 rad/s² about a principal axis
  RigidBodyState s;
  for (int k = 0; k < 2000; ++k) s = rigid_body_rk4_step(s, body, loads, 1e-3);
  CHECK(s.position_m.x() == Approx(0.5 * 1.0 * 4.0).epsilon(1e-9));
  CHECK(s.position_m.z() == Approx(0.5 * -2.0 * 4.0).epsilon(1e-9));
  CHECK(s.rate_rad_s.z() == Approx(0.2).epsilon(1e-9));
  CHECK(euler_from_quat(s.attitude).yaw == Approx(0.5 * 0.1 * 4.0).epsilon(1e-9));
}

TEST_CASE("relaxed hover: the simple model reproduces the drag balance of sim/README.md", "[sim]") {
  // Without propeller momentum and product of inertia, ρ = 0 gives a level spin with
  // c_z r² = (k_τ/k_f) m g: 19.2 rad/s for c_z = 1e-4 (Sun's model), sim/README.md.
  VehicleParams p;
  p.body_drag_yaw = 1e-4;
  p.propeller_inertia_kg_m2 = 0.0;
  p.inertia_xz_kg_m2 = 0.0;
  const VehicleModel model(p);
  const RelaxedHover eq = solve_relaxed_hover(model, 2, 0.0);
  REQUIRE(eq.converged);
  const double expected =
      std::sqrt(p.torque_coefficient / p.thrust_coefficient * p.mass_kg * p.gravity_m_s2 / p.body_drag_yaw);
  CHECK(expected == Approx(19.2).margin(0.05));
  CHECK(eq.yaw_rate_rad_s == Approx(expected).epsilon(1e-6));
  CHECK(eq.tilt_rad < 1e-6);
  // The default vehicle (yaw drag 1.5e-4, propellers, rotor 1 lost, ρ = 0.05) spins at the
  // paper's ~15.5 rad/s.
  const VehicleModel bebop{VehicleParams{}};
  const RelaxedHover damaged = solve_relaxed_hover(bebop, 0, FaultTolerantControllerParams{}.rho);
  REQUIRE(damaged.converged);
  CHECK(damaged.yaw_rate_rad_s == Approx(15.5).margin(0.3));
  CHECK(damaged.tilt_rad * kDegPerRad < 10.0);
}

TEST_CASE("discrete LQR: the scalar Riccati equation has its closed-form solution", "[sim]") {
  // x+ = a x + b u, cost q x² + r u²: p = q + a² p − a² b² p² / (r + b² p).
  const double a = 1.05, b = 0.1, q = 2.0, r = 0.5;
  Eigen::MatrixXd p;
  REQUIRE(solve_dare(Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Constant(1, 1, b),
                     Eigen::MatrixXd::Constant(1, 1, q), Eigen::MatrixXd::Constant(1, 1, r), &p));
  // b² p² + (r − a² r − q b²) p − q r = 0 (positive root).
  const double qa = b * b, qb = r - a * a * r - q * b * b, qc = -q * r;
  const double expected = (-qb + std::sqrt(qb * qb - 4 * qa * qc)) / (2 * qa);
  CHECK(p(0, 0) == Approx(expected).epsilon(1e-10));
  // Zero-order hold of ẋ = −x + u over 0.1 s.
  Eigen::MatrixXd ad, bd;
  discretize_zoh(Eigen::MatrixXd::Constant(1, 1, -1.0), Eigen::MatrixXd::Constant(1, 1, 1.0), 0.1, &ad, &bd);
  CHECK(ad(0, 0) == Approx(std::exp(-0.1)).epsilon(1e-12));
  CHECK(bd(0, 0) == Approx(1.0 - std::exp(-0.1)).epsilon(1e-12));
}

TEST_CASE("flight reference: quintic legs start and end at rest", "[sim]") {
  const FlightPlan plan = make_config("healthy", {}).plan;
  const double start = plan.first_move_s, end = start + plan.move_duration_s;
  CHECK(flight_reference(plan, start).velocity_m_s.norm() < 1e-12);
  CHECK(flight_reference(plan, end - 1e-9).velocity_m_s.norm() < 1e-6);
  CHECK((flight_reference(plan, end).position_m - Vec3(plan.move_distance_m, 0.0, plan.hover_altitude_m)).norm() <
        1e-12);
  CHECK(flight_reference(plan, 0.5 * (start + end)).velocity_m_s.x() ==
        Approx(1.875 * plan.move_distance_m / plan.move_duration_s));  // peak of the quintic
  CHECK(flight_reference(plan, end).yaw_rad ==
        Approx(wrap_pi((plan.initial_yaw_deg + plan.yaw_step_deg) * kRadPerDeg)));
}

TEST_CASE("healthy scenario: the vehicle hovers within 5 cm and flies its manoeuvres", "[sim]") {
  SECTION("hover") {
    const auto cfg = make_config("healthy", {{"first_move_s", "1000"}, {"duration_s", "20"}});
    const SimulationOutput out = simulate(cfg, 3);
    CHECK(max_position_error(out, cfg.plan, 0.0, 20.0) < 0.05);
    for (std::size_t i = 0; i < out.trial.size(); i += 64) {
      const EulerZYX e = euler_from_quat(out.trial.truth[i]);
      CHECK(std::abs(e.roll) < 1.0 * kRadPerDeg);
      CHECK(std::abs(e.pitch) < 1.0 * kRadPerDeg);
      CHECK(std::abs(wrap_pi(e.yaw - cfg.plan.initial_yaw_deg * kRadPerDeg)) < 1.0 * kRadPerDeg);
    }
  }
  SECTION("manoeuvres with heading changes") {
    const auto cfg = make_config("healthy", {});
    const SimulationOutput out = simulate(cfg, 3);
    CHECK(max_position_error(out, cfg.plan, 0.0, 60.0) < 0.2);
    // It does turn: the heading follows the reference within a few degrees.
    double worst_yaw = 0.0, yaw_span = 0.0;
    for (std::size_t i = 0; i < out.trial.size(); ++i) {
      const double ref = flight_reference(cfg.plan, out.trial.samples[i].t).yaw_rad;
      worst_yaw = std::max(worst_yaw, std::abs(wrap_pi(euler_from_quat(out.trial.truth[i]).yaw - ref)));
      yaw_span = std::max(yaw_span, std::abs(wrap_pi(ref - cfg.plan.initial_yaw_deg * kRadPerDeg)));
    }
    CHECK(worst_yaw < 5.0 * kRadPerDeg);
    CHECK(yaw_span > 170.0 * kRadPerDeg);
  }
}

TEST_CASE("damaged-rotor scenario: spin of 14-20 rad/s, primary axis within 10 deg, position within 0.5 m", "[sim]") {
  const auto cfg = make_config("damaged-rotor", {});
  REQUIRE(cfg.plan.duration_s == 60.0);
  const SimulationOutput out = simulate(cfg, 1);
  const Vec3 axis(truth_value(out, "primary_axis_x"), truth_value(out, "primary_axis_y"),
                  truth_value(out, "primary_axis_z"));
  const double settled = cfg.plan.failure_time_s + cfg.plan.settle_time_s;
  double worst_tilt = 0.0, slowest = 1e9, fastest = 0.0;
  for (std::size_t i = 0; i < out.trial.size(); ++i) {
    if (out.trial.samples[i].t < settled) continue;
    const double spin = out.angular_rate_rad_s[i].dot(axis);
    slowest = std::min(slowest, spin);
    fastest = std::max(fastest, spin);
    worst_tilt = std::max(worst_tilt, std::acos(rotate_body_to_earth(out.trial.truth[i], axis).z()));
  }
  INFO("spin " << slowest << " .. " << fastest << " rad/s, worst tilt " << worst_tilt * kDegPerRad << " deg");
  CHECK(slowest > 14.0);
  CHECK(fastest < 20.0);
  CHECK(truth_value(out, "mean_yaw_rate_rad_s") == Approx(15.5).margin(0.5));
  CHECK(worst_tilt < 10.0 * kRadPerDeg);
  // Position within 0.5 m of the reference over the whole flight, spin-up included.
  CHECK(max_position_error(out, cfg.plan, 0.0, 60.0) < 0.5);
  CHECK(truth_value(out, "max_position_error_m") == Approx(max_position_error(out, cfg.plan, 0.0, 60.0)));
  // It did translate (the slow square of the scenario).
  double x_max = 0.0;
  for (const Vec3& p : out.position_m) x_max = std::max(x_max, p.x());
  CHECK(x_max > 0.9 * cfg.plan.move_distance_m);
}

TEST_CASE("damaged-rotor scenario: every rotor can fail, at any time", "[sim]") {
  for (const std::string rotor : {"2", "3", "4"}) {
    const auto cfg = make_config("damaged-rotor", {{"failed_rotor", rotor}, {"duration_s", "20"}});
    const SimulationOutput out = simulate(cfg, 2);
    INFO("rotor " << rotor);
    CHECK(std::abs(truth_value(out, "mean_yaw_rate_rad_s")) > 14.0);
    CHECK(std::abs(truth_value(out, "mean_yaw_rate_rad_s")) < 20.0);
    CHECK(max_position_error(out, cfg.plan, 0.0, 20.0) < 0.5);
  }
  // Lost during the healthy flight's manoeuvres (moving and turning).
  const auto cfg = make_config("healthy", {{"rotor_failure", "on"}, {"failure_time_s", "20"}, {"duration_s", "40"}});
  const SimulationOutput out = simulate(cfg, 2);
  CHECK(truth_value(out, "mean_yaw_rate_rad_s") == Approx(15.5).margin(1.0));
  CHECK(max_position_error(out, cfg.plan, 0.0, 40.0) < 0.5);
}

TEST_CASE("scenarios: unknown names and keys are rejected with the valid ones listed", "[sim]") {
  CHECK_THROWS_WITH(simulate("crashed", 1),
                    Catch::Contains("crashed") && Catch::Contains("damaged-rotor") && Catch::Contains("healthy"));
  CHECK_THROWS_WITH(simulate("healthy", 1, {{"durration_s", "3"}}),
                    Catch::Contains("durration_s") && Catch::Contains("duration_s"));
  CHECK_THROWS_WITH(simulate("healthy", 1, {{"duration_s", "fast"}}), Catch::Contains("duration_s"));
  CHECK_THROWS_WITH(simulate("healthy", 1, {{"failed_rotor", "5"}}), Catch::Contains("failed_rotor"));
  CHECK_THROWS_WITH(simulate("healthy", 1, {{"substeps", "2"}}), Catch::Contains("2000"));
  CHECK_THROWS_WITH(simulate("healthy", 1, {{"imu_rate_hz", "0.5"}}), Catch::Contains("imu_rate_hz"));
  const auto scenarios = list_scenarios();
  REQUIRE(scenarios.size() >= 2);
  bool has_duration = false;
  for (const auto& k : list_keys("healthy")) {
    CHECK_FALSE(k.unit.empty());
    CHECK_FALSE(k.meaning.empty());
    if (k.name == "duration_s") has_duration = k.default_value == "60";
  }
  CHECK(has_duration);
  // Overrides reach the flight.
  CHECK(simulate("healthy", 1, {{"duration_s", "2.5"}}).trial.size() == 1280);
}

TEST_CASE("scenarios: automatic substeps keep the step rate at 4096 Hz or more whatever the IMU rate", "[sim]") {
  FlightPlan plan;
  CHECK(rk4_substeps(plan, 512.0) == 8);
  CHECK(rk4_substeps(plan, 100.0) == 41);
  CHECK(rk4_substeps(plan, 1000.0) == 5);
  CHECK(rk4_substeps(plan, 4096.0) == 1);
  plan.substeps = 3;
  CHECK(rk4_substeps(plan, 100.0) == 3);
  // At 512 Hz the automatic choice is the 8 substeps of before, bitwise.
  const std::vector<std::pair<std::string, std::string>> o{{"duration_s", "3"}};
  auto explicit_steps = o;
  explicit_steps.emplace_back("substeps", "8");
  CHECK(format_csv_trial(simulate("damaged-rotor", 2, o).trial) ==
        format_csv_trial(simulate("damaged-rotor", 2, explicit_steps).trial));
  // A slow IMU still flies the damaged vehicle (the controllers run at the IMU rate).
  const auto slow = simulate("damaged-rotor", 2, {{"duration_s", "20"}, {"imu_rate_hz", "100"}});
  CHECK(slow.trial.size() == 2000);
  CHECK(truth_value(slow, "mean_yaw_rate_rad_s") > 14.0);
  CHECK(truth_value(slow, "max_position_error_m") < 0.5);
}
