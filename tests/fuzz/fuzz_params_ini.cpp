// Fuzz target: the parameter-file parser, ParamSet::apply_ini, on the ParamSet of every
// registered filter (real schemas: reals, integers, booleans, choices). Values it accepts
// must survive the documented round trip: what to_ini writes, apply_ini reads back.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "afckf/core/params.hpp"
#include "afckf/core/registry.hpp"
#include "afckf/filters/builtin.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text = afckf::fuzz::as_text(data, size);
  for (const afckf::FilterInfo& info : afckf::builtin_registry().all()) {
    afckf::fuzz::run_refusing_documented([&] {
      afckf::ParamSet params = info.defaults();
      params.apply_ini(text, "fuzz.ini", afckf::ParamSource::kFile);
      for (const afckf::ParamSpec& spec : params.schema())
        if (!spec.check(params.get(spec.name)).empty()) afckf::fuzz::broken("apply_ini accepted a value out of schema");
      afckf::ParamSet again = info.defaults();
      try {
        again.apply_ini(params.to_ini("round trip"), "again.ini", afckf::ParamSource::kFile);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "fuzz: re-reading the written parameters failed: %s\n", e.what());
        afckf::fuzz::broken("to_ini output is not readable");
      }
      const auto a = params.values(), b = again.values();
      if (a.size() != b.size() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) != 0)
        afckf::fuzz::broken("round trip changed a parameter value");
    });
  }
  return 0;
}
