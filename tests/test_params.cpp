// Parameter schema, INI round trip and registry look-ups.
#include <catch2/catch.hpp>

#include "afckf/core/params.hpp"
#include "afckf/filters/builtin.hpp"

using namespace afckf;

namespace {
std::vector<ParamSpec> schema() {
  return {{"beta", 0.1, 0.001, 10, ParamScale::kLog, "1", "gain", false, true},
          {"window", 8, 1, 64, ParamScale::kLinear, "samples", "window", true, true}};
}
}  // namespace

TEST_CASE("INI round trip gives the same bits", "[params]") {
  ParamSet p(schema());
  p.set("beta", 0.1 + 1e-17 * 3);
  p.set("window", 12);
  p.set("beta", 0.123456789012345678);
  ParamSet q(schema());
  q.apply_ini(p.to_ini("header\nsecond line"), "mem");
  CHECK(q.values() == p.values());
  CHECK(format_exact(0.1) == "0.1");
  for (double v : {1.0 / 3.0, 1e-300, 6.02214076e23, -0.0})
    CHECK(std::stod(format_exact(v)) == v);
}

TEST_CASE("unknown parameter names are rejected with the valid list", "[params]") {
  ParamSet p(schema());
  try {
    p.apply_ini("# comment\n\nbeta = 0.2\nbetta = 3\n", "f.ini");
    FAIL("no exception");
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    CHECK(msg.find("f.ini:4") != std::string::npos);
    CHECK(msg.find("betta") != std::string::npos);
    CHECK(msg.find("beta, window") != std::string::npos);
  }
  CHECK_THROWS_WITH(p.apply_ini("beta = abc\n", "g.ini"), Catch::Contains("g.ini:1") && Catch::Contains("abc"));
  CHECK_THROWS_WITH(p.apply_ini("beta 0.3\n", "h.ini"), Catch::Contains("h.ini:1"));
  CHECK_THROWS_WITH(p.apply_ini("beta = nan\n", "h.ini"), Catch::Contains("is not finite"));
  CHECK_THROWS_AS(p.get("nope"), std::invalid_argument);
}

TEST_CASE("bounds and integrality are checked", "[params]") {
  ParamSet p(schema());
  CHECK(p.check_bounds().empty());
  p.set("beta", 20);
  CHECK_THAT(p.check_bounds(), Catch::Contains("beta") && Catch::Contains("outside"));
  p.set("beta", 1);
  p.set("window", 2.5);
  CHECK_THAT(p.check_bounds(), Catch::Contains("window") && Catch::Contains("whole"));
}

TEST_CASE("registry lists filters and rejects unknown names", "[params][registry]") {
  const Registry& r = builtin_registry();
  CHECK(r.contains("gyro"));
  CHECK(r.contains("accmag"));
  CHECK_THROWS_WITH(r.get("madgwik"), Catch::Contains("registered:") && Catch::Contains("gyro"));
  Registry local;
  register_builtin_filters(local);
  CHECK_THROWS_AS(register_builtin_filters(local), std::logic_error);  // duplicates
  for (const auto& f : r.all()) {
    INFO(f.name);
    const ParamSet d = f.defaults();
    CHECK(f.validate(d).empty());  // defaults are valid
    for (const auto& s : f.schema) {
      CHECK(s.lower <= s.default_value);
      CHECK(s.default_value <= s.upper);
      if (s.scale == ParamScale::kLog) CHECK(s.lower > 0);
      CHECK_FALSE(s.unit.empty());
      CHECK_FALSE(s.meaning.empty());
    }
  }
}

TEST_CASE("a filter's factory rejects invalid parameters", "[params][registry]") {
  const auto& info = builtin_registry().get("gyro");
  ParamSet p = info.defaults();
  p.set("gyro_bias_x_rad_s", 5.0);  // outside bounds
  CHECK_FALSE(info.validate(p).empty());
  CHECK_THROWS_WITH(info.make(p, SensorDescription{}), Catch::Contains("gyro_bias_x_rad_s"));
}
