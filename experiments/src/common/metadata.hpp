#pragma once
// The block every JSON result file of afckf starts with: the schema version of the file's
// shape, what made it (release, source commit, build type, command), the command's settings
// and the full parameter set of every filter it ran. One helper for every command, so that a
// results.json found on a disk says how to make it again.
#include <boost/program_options/variables_map.hpp>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "afckf/core/params.hpp"

namespace afckf::cli {

/// The version of the shape of afckf's JSON result files (the top-level "schema_version" of
/// each). It goes up by one when a reader of the previous shape could misread a file: a key
/// removed or renamed, a value of another type, unit or meaning. A key added keeps it.
/// 1: the first versioned shape (flat metric keys, the "metadata" block).
inline constexpr int kSchemaVersion = 1;

/// The options of a command as parsed into `vm`: every option given or defaulted (--help
/// and switches left off excluded), name → value (text, number, boolean or list), in name
/// order. Options stored without a value (presence flags such as tune's --all) are true.
nlohmann::ordered_json settings_json(const boost::program_options::variables_map& vm);

/// Per name (a filter, or an ablation variant) every parameter of its set, name → value in
/// schema order: a number for reals and integers, true/false for booleans, the label for
/// choices.
nlohmann::ordered_json parameters_json(const std::map<std::string, ParamSet>& params);

/// What a command records of its run (to_json makes the block).
struct RunMetadata {
  std::string command;                                                   ///< "eval", "broad", ...
  nlohmann::ordered_json settings = nlohmann::ordered_json::object();    ///< settings_json
  nlohmann::ordered_json parameters = nlohmann::ordered_json::object();  ///< parameters_json

  /// {"command", "afckf_version", "commit", "build_type", "settings", "parameters", "note"}.
  nlohmann::ordered_json to_json() const;
};

/// `doc` (a JSON object) with "schema_version" and "metadata" (meta.to_json()) in front of
/// its own members.
nlohmann::ordered_json with_metadata(const RunMetadata& meta, const nlohmann::ordered_json& doc);

}  // namespace afckf::cli
