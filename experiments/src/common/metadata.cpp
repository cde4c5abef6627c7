#include "common/metadata.hpp"

#include <boost/any.hpp>
#include <cstdint>
#include <vector>

#include "common/run_info.hpp"

namespace afckf::cli {

namespace {

using Json = nlohmann::ordered_json;

/// One option's value as JSON; the types are those the commands declare.
Json any_json(const boost::any& value) {
  if (value.empty()) return true;  // a presence flag (po::value-less option) that was given
  if (const auto* s = boost::any_cast<std::string>(&value)) return *s;
  if (const auto* v = boost::any_cast<std::vector<std::string>>(&value)) return *v;
  if (const auto* b = boost::any_cast<bool>(&value)) return *b;
  if (const auto* u = boost::any_cast<unsigned>(&value)) return *u;
  if (const auto* u = boost::any_cast<std::uint64_t>(&value)) return *u;
  if (const auto* i = boost::any_cast<int>(&value)) return *i;
  if (const auto* z = boost::any_cast<std::size_t>(&value)) return *z;
  if (const auto* d = boost::any_cast<double>(&value)) return *d;
  if (const auto* v = boost::any_cast<std::vector<double>>(&value)) return *v;
  return "(unrecorded type)";
}

}  // namespace

Json settings_json(const boost::program_options::variables_map& vm) {
  Json out = Json::object();
  for (const auto& [name, value] : vm) {
    if (name == "help") continue;
    out[name] = any_json(value.value());
  }
  return out;
}

Json parameters_json(const std::map<std::string, ParamSet>& params) {
  Json out = Json::object();
  for (const auto& [name, set] : params) {
    Json values = Json::object();
    for (const ParamSpec& spec : set.schema()) {
      const double v = set.get(spec.name);
      switch (spec.kind) {
        case ParamKind::kReal: values[spec.name] = v; break;
        case ParamKind::kInteger: values[spec.name] = static_cast<std::int64_t>(v); break;
        case ParamKind::kBoolean: values[spec.name] = v != 0.0; break;
        case ParamKind::kChoice: values[spec.name] = spec.format(v); break;
      }
    }
    out[name] = std::move(values);
  }
  return out;
}

Json RunMetadata::to_json() const {
  return Json{{"command", command},
              {"afckf_version", afckf_version()},
              {"commit", source_commit()},
              {"build_type", build_type()},
              {"settings", settings},
              {"parameters", parameters},
              {"note",
               "settings: the command's options as given or defaulted; threads never changes a result. parameters: "
               "each filter's full set after --params-dir, --params, --set and --calibration, before the inputs a "
               "filter takes per trial from its sensor description"}};
}

Json with_metadata(const RunMetadata& meta, const Json& doc) {
  Json out{{"schema_version", kSchemaVersion}, {"metadata", meta.to_json()}};
  for (const auto& [key, value] : doc.items()) out[key] = value;
  return out;
}

}  // namespace afckf::cli
