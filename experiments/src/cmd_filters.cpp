// afckf filters: the registry with each filter's parameters.
#include <boost/program_options.hpp>
#include <iostream>

#include "afckf/core/params.hpp"
#include "afckf/filters/builtin.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

namespace po = boost::program_options;

namespace afckf::cli {

int cmd_filters(int argc, char** argv) {
  po::options_description opts("afckf filters: list registered filters, their parameters, defaults, bounds and units");
  opts.add_options()("help,h", "show this help")("names", "print only the names, one per line")(
      "ini", po::value<std::string>(), "print the default parameters of filter NAME as INI (a template for --params)");
  po::variables_map vm;
  if (!parse_options(argc, argv, opts, vm)) return 0;  // --help printed
  const Registry& registry = builtin_registry();
  if (vm.count("ini")) {
    const auto& info = registry.get(vm["ini"].as<std::string>());
    std::cout << info.defaults().to_ini(info.name + ": " + info.description);
    return 0;
  }
  for (const auto& f : registry.all()) {
    if (vm.count("names")) {
      std::cout << f.name << "\n";
      continue;
    }
    std::cout << f.name << " — " << f.description << "\n  reference: " << f.reference
              << "\n  magnetometer: " << (f.uses_magnetometer() ? "yes" : "no") << "\n";
    if (f.schema.empty()) std::cout << "  (no parameters)\n";
    for (const auto& p : f.schema) {
      std::cout << "  " << p.name << " = " << p.format(p.default_value);
      if (!p.unit.empty()) std::cout << " [" << p.unit << "]";
      if (p.kind == ParamKind::kBoolean) {
        std::cout << "  boolean";
      } else if (p.kind == ParamKind::kChoice) {
        std::cout << "  one of " << join(p.choices, ", ");
      } else {
        std::cout << "  range [" << format_exact(p.lower) << ", " << format_exact(p.upper) << "]"
                  << (p.scale == ParamScale::kLog ? " log" : "") << (p.kind == ParamKind::kInteger ? " integer" : "");
      }
      std::cout << (p.tunable ? "" : " fixed");
      for (const auto& input : f.inputs)
        if (input.param == p.name)
          std::cout << " (from the " << (from_calibration(input.quantity) ? "calibration" : "sensor description")
                    << "'s " << to_string(input.quantity) << " when given)";
      std::cout << "\n      " << p.meaning << "\n";
    }
    // The signals `eval --trace` records (an instance on a MARG sensor lists them).
    SensorDescription marg;
    marg.has_mag = true;
    const auto estimator = f.make(f.defaults(), marg);
    const auto signals = estimator->diagnostic_signals();
    std::cout << "  diagnostics (eval --trace):" << (signals.empty() ? " none" : "") << "\n";
    for (const DiagnosticSignal& s : signals)
      std::cout << "  " << s.name << " [" << s.unit << "]  " << s.meaning << "\n";
    std::cout << "\n";
  }
  return 0;
}

}  // namespace afckf::cli
