// The simulator's keys as one schema (sim/src/keys.cpp): bounds and their messages, switch
// words, and that every key is listed once and bound to its own field.
#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "afckf/core/error.hpp"
#include "afckf/core/text.hpp"
#include "afckf/sim/simulator.hpp"

using namespace afckf;
using namespace afckf::sim;

namespace {

const std::vector<std::string> kScenarios = {"damaged-rotor", "healthy", "calibration-sweep", "handheld"};

SimulationConfig config(const std::string& scenario, const std::string& key, const std::string& value) {
  return make_config(scenario, {{key, value}});
}

}  // namespace

TEST_CASE("sim keys: a value outside its bounds is refused naming key, value and bounds, the bounds pass",
          "[sim][keys]") {
  // The limits the plan and controller checks had before they became the keys' bounds:
  // ftc_delay_s in [0, 1], duration_s in (0, 3600], rho in [0, 1), failed_rotor 1..4,
  // schedule_points 2..64, max_tilt below 1.4 rad (80.21 deg).
  CHECK_THROWS_MATCHES(config("damaged-rotor", "ftc_delay_s", "2"), Error,
                       Catch::Message("simulation 'damaged-rotor': ftc_delay_s = 2 is outside [0, 1] s"));
  CHECK_THROWS_MATCHES(config("damaged-rotor", "ftc_delay_s", "-0.001"), Error,
                       Catch::Message("simulation 'damaged-rotor': ftc_delay_s = -0.001 is outside [0, 1] s"));
  CHECK(config("damaged-rotor", "ftc_delay_s", "1").plan.ftc_delay_s == 1.0);
  CHECK(config("damaged-rotor", "ftc_delay_s", "0").plan.ftc_delay_s == 0.0);

  CHECK(config("healthy", "duration_s", "3600").plan.duration_s == 3600.0);
  CHECK_THROWS_MATCHES(config("healthy", "duration_s", "3600.0000000000005"), Error,
                       Catch::Message("simulation 'healthy': duration_s = 3600.0000000000005 is outside (0, 3600] s"));
  CHECK_THROWS_MATCHES(config("healthy", "duration_s", "0"), Error,
                       Catch::Message("simulation 'healthy': duration_s = 0 is outside (0, 3600] s"));

  CHECK_THROWS_MATCHES(config("damaged-rotor", "rho", "1"), Error,
                       Catch::Message("simulation 'damaged-rotor': rho = 1 is outside [0, 1)"));
  CHECK(config("damaged-rotor", "rho", "0.9999999999999999").fault_tolerant.rho == std::nextafter(1.0, 0.0));
  CHECK(config("damaged-rotor", "rho", "0").fault_tolerant.rho == 0.0);

  CHECK_THROWS_MATCHES(config("damaged-rotor", "failed_rotor", "5"), Error,
                       Catch::Message("simulation 'damaged-rotor': failed_rotor = 5 is outside [1, 4]"));
  CHECK_THROWS_WITH(config("damaged-rotor", "failed_rotor", "2.5"),
                    Catch::Contains("failed_rotor") && Catch::Contains("'2.5' is not a whole number"));
  CHECK(config("damaged-rotor", "failed_rotor", "4").plan.failed_rotor == 4);
  CHECK(config("damaged-rotor", "failed_rotor", "3.0").plan.failed_rotor == 3);  // whole, as before

  CHECK_THROWS_WITH(config("damaged-rotor", "schedule_points", "1"),
                    Catch::Contains("schedule_points = 1 is outside [2, 64]"));
  CHECK_THROWS_WITH(config("damaged-rotor", "schedule_points", "65"),
                    Catch::Contains("schedule_points = 65 is outside [2, 64]"));
  CHECK(config("damaged-rotor", "schedule_points", "64").fault_tolerant.schedule_points == 64.0);

  CHECK(config("healthy", "max_tilt_deg", "80.2").healthy.position.max_tilt_rad < 1.4);
  CHECK_THROWS_WITH(config("healthy", "max_tilt_deg", "80.3"),
                    Catch::Contains("max_tilt_deg = 80.3 is outside (0, 80.2140913183152") && Catch::Contains(") deg"));
  // A shown-in-degrees key converts once: 30 deg is pi / 6 rad in both controllers.
  const SimulationConfig tilt = config("healthy", "max_tilt_deg", "30");
  CHECK(tilt.healthy.position.max_tilt_rad == Approx(kPi / 6.0).epsilon(1e-15));
  CHECK(tilt.fault_tolerant.position.max_tilt_rad == tilt.healthy.position.max_tilt_rad);

  // A value that follows from other keys is held to the same bounds: 24 poses of 200 s with
  // 23 turns of 1.5 s are 4834.5 s, over the hour.
  CHECK_THROWS_MATCHES(config("calibration-sweep", "hold_duration_s", "200"), Error,
                       Catch::Message("simulation 'calibration-sweep': duration_s = 4834.5 is outside (0, 3600] s"));
  // Relations between keys stay one check of their own.
  CHECK_THROWS_MATCHES(make_config("healthy", {{"rotor_failure", "on"}, {"failure_time_s", "70"}}), Error,
                       Catch::Message("simulation 'healthy': failure_time_s must be in [0, duration_s]"));
  CHECK_THROWS_WITH(config("healthy", "substeps", "3"), Catch::Contains("imu_rate_hz x substeps must be >= 2000 Hz"));
  // Unknown scenario and key: afckf::Error listing the valid ones.
  CHECK_THROWS_AS(config("healthy", "durration_s", "3"), Error);
  CHECK_THROWS_WITH(config("healthy", "durration_s", "3"),
                    Catch::StartsWith("unknown simulation key 'durration_s'; valid keys: duration_s, rotor_failure, "
                                      "failed_rotor,"));
  CHECK_THROWS_AS(make_config("crashed", {}), Error);
}

TEST_CASE("sim keys: a switch takes on/off, yes/no, true/false and 1/0", "[sim][keys]") {
  REQUIRE_FALSE(make_config("healthy", {}).plan.rotor_failure);
  for (const char* word : {"on", "yes", "true", "1"}) {
    INFO(word);
    CHECK(config("healthy", "rotor_failure", word).plan.rotor_failure);
  }
  REQUIRE(make_config("damaged-rotor", {}).plan.rotor_failure);
  for (const char* word : {"off", "no", "false", "0"}) {
    INFO(word);
    CHECK_FALSE(config("damaged-rotor", "rotor_failure", word).plan.rotor_failure);
  }
  CHECK_FALSE(config("damaged-rotor", "gyro_noise", "off").sensors.gyro.noise_on);
  CHECK_THROWS_MATCHES(config("healthy", "rotor_failure", "maybe"), Error,
                       Catch::Message("simulation 'healthy': parameter 'rotor_failure': 'maybe' is not true or false"));
  CHECK_THROWS_WITH(config("healthy", "sensor_preset", "raw"),
                    Catch::Contains("sensor_preset") && Catch::Contains("one of calibrated, uncalibrated, ideal"));
}

TEST_CASE(
    "sim keys: the schema lists every key once with a meaning and an in-bounds default, each key sets its own "
    "field and no other",
    "[sim][keys]") {
  for (const std::string& scenario : kScenarios) {
    INFO(scenario);
    const std::vector<KeyInfo> keys = list_keys(scenario);
    const ParamSet schema = key_schema(scenario);
    // 142: the keys `afckf simulate --list` printed before they became one schema (the same
    // names, defaults and meanings, in the same order: compared when they moved).
    REQUIRE(keys.size() == 142);
    REQUIRE(schema.schema().size() == keys.size());
    std::set<std::string> names;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      const KeyInfo& k = keys[i];
      INFO(k.name);
      CHECK(names.insert(k.name).second);
      CHECK(k.spec.name == k.name);
      CHECK(schema.schema()[i].name == k.name);
      CHECK(schema.schema()[i].default_value == k.spec.default_value);
      CHECK_FALSE(k.meaning.empty());
      CHECK(k.meaning == k.spec.meaning);
      CHECK_FALSE(k.unit.empty());
      CHECK(k.spec.check(k.spec.default_value).empty());
      CHECK(k.spec.lower <= k.spec.upper);
      // The listed text is the default's: on/off, the label, or the number to 10 digits.
      if (k.spec.kind == ParamKind::kBoolean) {
        CHECK(k.default_value == (k.spec.default_value != 0.0 ? "on" : "off"));
      } else if (k.spec.kind == ParamKind::kChoice) {
        CHECK(k.default_value == k.spec.choices.at(static_cast<std::size_t>(k.spec.default_value)));
      } else {
        const auto shown = parse_real(k.default_value);
        REQUIRE(shown.has_value());
        CHECK(*shown == Approx(k.spec.default_value).epsilon(1e-9).margin(1e-300));
      }
    }
  }

  // Each key, set to another value the configuration accepts, changes its own value and no
  // other key's: no key is bound to another's field, or to none.
  for (const std::string& scenario : kScenarios) {
    const SimulationConfig base = make_config(scenario, {});
    const std::vector<double> before = key_values(base).values();
    const ParamSet schema = key_schema(scenario);
    REQUIRE(before == schema.values());
    for (std::size_t i = 0; i < schema.schema().size(); ++i) {
      const ParamSpec& s = schema.schema()[i];
      if (s.name == "sensor_preset") continue;  // sets every sensor key (below)
      INFO(scenario << " " << s.name);
      const double d = s.default_value;
      std::vector<double> candidates;
      if (s.kind == ParamKind::kBoolean) candidates = {1.0 - d};
      else if (s.kind == ParamKind::kInteger) candidates = {d != s.upper && std::isfinite(s.upper) ? s.upper : d - 1.0};
      else if (d == 0.0) candidates = {0.01, 1e-6};
      else candidates = {0.9 * d, 1.1 * d};
      bool changed = false;
      for (const double v : candidates) {
        SimulationConfig c;
        try {
          c = config(scenario, s.name, format_exact(v));
        } catch (const Error&) {
          continue;  // a relation refuses this one (mag_rate_hz above imu_rate_hz): the next
        }
        const std::vector<double> after = key_values(c).values();
        for (std::size_t j = 0; j < after.size(); ++j) {
          INFO("read back " << schema.schema()[j].name);
          if (j == i) CHECK(after[j] == Approx(v).epsilon(1e-12));
          else if (!(scenario == "calibration-sweep" && schema.schema()[j].name == "duration_s"))
            CHECK(after[j] == before[j]);  // the sweep's length follows from its keys
        }
        changed = true;
        break;
      }
      CHECK(changed);
    }
  }

  // sensor_preset replaces the sensor keys (after it in the listing) and no key before it.
  const ParamSet schema = key_schema("damaged-rotor");
  const std::vector<double> before = schema.values();
  const std::vector<double> after = key_values(config("damaged-rotor", "sensor_preset", "uncalibrated")).values();
  bool past_preset = false;
  for (std::size_t j = 0; j < after.size(); ++j) {
    const std::string& name = schema.schema()[j].name;
    INFO(name);
    if (name == "sensor_preset") {
      past_preset = true;
      CHECK(after[j] == 1.0);  // "uncalibrated", the second choice
    } else if (!past_preset) {
      CHECK(after[j] == before[j]);
    } else if (name == "gyro_bias_max_deg_s") {
      CHECK(after[j] == Approx(20.0).epsilon(1e-14));  // the datasheet bound sensors.cpp sets
    }
  }
}
