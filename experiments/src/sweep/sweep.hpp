#pragma once
// Failure maps (`afckf sweep`, `afckf merge`): simulated flights over a grid or a Latin
// hypercube of simulator keys, × seeds, × filters, and where each filter breaks.
//
// A sweep is a SweepDefinition. Its points are the full grid of its axes (last axis fastest),
// or, with Latin-hypercube sampling, `lhs_samples` draws over its range axes crossed with
// its value lists. Its units of work are (point, seed) pairs, u = point × seeds + seed index:
// each is one simulated flight on which every filter runs. Shard K of N owns the units with
// u mod N = K − 1, so N shards together hold each unit exactly once, and each shard's share
// of every axis is the same.
//
// A sweep folder holds `sweep.json` (the definition, the shard and the report settings),
// `units/uNNNNNNN.csv` (one file per finished unit: what lets an interrupted sweep resume),
// and, once every unit is done, `results.csv` (the long table, one row per unit and filter).
// An unsharded sweep, and `afckf merge` of all N shards, then write the report from the
// rows: results.csv, results.json, points.csv (statistics over seeds per point and filter),
// breaks_at.csv, summary.md and figures/. The report is a function of the rows alone, and a
// row's text is fixed when its unit runs, so merged shards give byte for byte the files of
// the unsharded sweep.
//
// Implemented in three parts: the definition and its manifest (sweep_definition.cpp), the
// units and their rows (sweep_units.cpp), the report (sweep_report.cpp).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "afckf/core/calibration.hpp"
#include "afckf/core/params.hpp"
#include "afckf/core/registry.hpp"
#include "afckf/core/runner.hpp"
#include "common/metadata.hpp"

namespace afckf::cli {

/// The most flights one sweep may hold: 10⁷ (a day on a 100-node cluster); a larger one is
/// split into several sweeps.
inline constexpr std::size_t kMaxSweepFlights = 10000000;

/// One swept simulator key.
struct SweepAxis {
  std::string key;
  /// `--grid KEY=LO:HI:N` (N values from LO to HI, evenly spaced) or, with Latin-hypercube
  /// sampling, the range `KEY=LO:HI`; false for `--values KEY=a,b,c`.
  bool range = false;
  double lo = 0.0, hi = 0.0;
  std::size_t count = 0;            ///< grid points of a range axis (0 when sampled)
  std::vector<std::string> values;  ///< the values as given to the simulator (grid and lists)
  bool numeric = true;              ///< every value is a number (a list may hold on/off or names)
};

/// Parses `KEY=LO:HI:N` (or `KEY=LO:HI` when `sampled`). Throws afckf::Error naming the spec.
SweepAxis parse_grid_axis(const std::string& spec, bool sampled);
/// Parses `KEY=a,b,c`. Throws afckf::Error naming the spec.
SweepAxis parse_values_axis(const std::string& spec);

/// Everything that decides a sweep's rows. The report takes each axis in its order: a grid
/// ascending, a list of values as given (so list them from benign to severe). Two folders whose definitions differ hold
/// different sweeps: a resume and a merge refuse them.
struct SweepDefinition {
  std::string scenario = "damaged-rotor";
  std::vector<SweepAxis> axes;
  std::size_t lhs_samples = 0;  ///< 0: the full grid; else this many Latin-hypercube draws
  std::uint64_t lhs_seed = 1;
  std::vector<std::uint64_t> seeds;
  /// Simulator keys fixed for every flight (`--set KEY=VALUE`, `--duration`), in order.
  std::vector<std::pair<std::string, std::string>> sim_settings;
  std::vector<std::string> filters;
  std::map<std::string, ParamSet> params;  ///< per filter, before any per-flight input
  std::optional<Calibration> calibration;  ///< `--calibration`, applied to every flight
  /// What sweep.json shows of `params` and `calibration` (record() makes them): a
  /// definition read back from a sweep.json has these, not the objects, and that is all a
  /// merge needs.
  nlohmann::ordered_json parameters_record = nlohmann::ordered_json::object();
  nlohmann::ordered_json calibration_record = nullptr;
  /// Each filter gets, per flight, the calibration constants it declares as inputs (the
  /// AFCKF's ω₁, ω₂) from the simulator's truth; the readings are not corrected.
  bool truth_inputs = false;
  InitMode init = InitMode::kFirstSample;
  /// A flight whose position leaves the planned path by more than this is lost (the vehicle
  /// lost control: past ρ ≈ 0.16 the damaged one tumbles), m. Its attitude is no case for a
  /// filter, so none runs on it. The flights of the scenarios stay within 0.3 m.
  double lost_position_error_m = 1.0;

  /// How many points there are, computed without making them, saturating at
  /// kMaxSweepFlights + 1 (so a grid of too many points is refused, not allocated).
  std::size_t point_count() const;
  /// point_count() × seeds, saturating the same way.
  std::size_t unit_count() const;
  /// Every point: one value text per axis, in axis order. Call it only when unit_count()
  /// is at most kMaxSweepFlights.
  std::vector<std::vector<std::string>> points() const;
  /// Fills parameters_record and calibration_record from params and calibration.
  void record();
  /// The definition as sweep.json holds it (keys in a fixed order).
  nlohmann::ordered_json to_json() const;
  /// The definition of a sweep.json (without the ParamSets and Calibration: their records).
  /// Throws afckf::InputError naming `where` and the member when it is malformed.
  static SweepDefinition from_json(const nlohmann::ordered_json& json, const std::string& where);
};

/// What the report makes of the rows: which metric, which statistic over seeds, and the
/// error above which a filter counts as broken.
struct SweepReport {
  std::string metric = "total_rmse_deg";  ///< a metric column of results.csv
  std::string stat = "median";            ///< median | mean | max over the seeds of a point
  /// A heading error of 20° turns a position controller's correction a third of the way
  /// sideways (sin 20° ≈ 0.34); the paper's failed filters are at 143–165°, the AFCKF at 9.9°.
  double fail_deg = 20.0;

  std::string validate() const;
  nlohmann::ordered_json to_json() const;
};

/// The metric columns of results.csv, in order.
const std::vector<std::string>& sweep_metric_names();

struct SweepShard {
  std::size_t index = 1;  ///< K, 1-based
  std::size_t count = 1;  ///< N
  bool owns(std::size_t unit) const { return unit % count == index - 1; }
};
/// Parses "K/N" (1 ≤ K ≤ N). Throws afckf::Error.
SweepShard parse_shard(const std::string& text);

/// One row of results.csv: one filter on one unit's flight.
struct SweepRow {
  std::size_t unit = 0;
  std::string filter;
  /// "ok"; "no_flight" (the flight could not be simulated, or the vehicle left its path by
  /// more than SweepDefinition::lost_position_error_m: no filter ran); "filter_failed".
  std::string status = "ok";
  std::size_t samples = 0;
  std::vector<double> metrics;       ///< sweep_metric_names() order (empty unless ok)
  double mean_yaw_rate_rad_s = 0.0;  ///< of the flight (NaN when not simulated)
  std::string text;                  ///< the row as results.csv holds it, without newline
};

/// The header line of results.csv, with newline.
std::string sweep_csv_header(const SweepDefinition& definition);

/// Runs one unit: simulates its flight and runs every filter on it. A flight that cannot be
/// simulated and a filter that throws give rows with that status (and `log` says why); the
/// rows are in filter order.
std::vector<SweepRow> run_sweep_unit(const SweepDefinition& definition, const Registry& registry,
                                     const std::vector<std::vector<std::string>>& points, std::size_t unit,
                                     std::string& log);

/// Reads the rows of a unit file or of a results.csv (`where` names it): checks the header
/// and that the rows are exactly `units` × filters in order. Throws afckf::InputError naming
/// file and line.
std::vector<SweepRow> parse_sweep_rows(const SweepDefinition& definition,
                                       const std::vector<std::vector<std::string>>& points,
                                       const std::vector<std::size_t>& units, const std::string& text,
                                       const std::string& where);

/// sweep.json's text: schema_version and `meta` (metadata.hpp), the definition, the shard
/// (null when unsharded) and the report.
std::string sweep_manifest(const SweepDefinition& definition, const std::optional<SweepShard>& shard,
                           const SweepReport& report, const RunMetadata& meta);

/// A sweep folder's sweep.json, read back.
struct SweepManifest {
  SweepDefinition definition;
  nlohmann::ordered_json definition_json;
  std::optional<SweepShard> shard;
  SweepReport report;
  /// The filters' full parameter sets: the metadata's "parameters" (parameters_json), or the
  /// definition's filter_parameters (their text) in a sweep.json without metadata.
  nlohmann::ordered_json parameters;
};
/// Parses a sweep.json's text (`where` names it). Throws afckf::InputError naming `where`
/// and what is wrong, also when the sweep would hold more than kMaxSweepFlights flights.
SweepManifest parse_sweep_manifest(const std::string& text, const std::string& where);

/// Reads FOLDER/sweep.json. Throws afckf::InputError naming the file and what is wrong.
/// `own`: the folder is this run's output (a resume), whose manifest it rewrites; otherwise
/// (a merge) the file is noted as an input of the run, which no output may replace.
SweepManifest read_sweep_manifest(const std::string& folder, bool own = false);

/// Name of a unit's file in a sweep folder's units/.
std::string sweep_unit_file(std::size_t unit);

/// The first member of the definition in which `a` and `b` differ (a sweep.json's
/// "definition"), or "" when they are the same sweep.
std::string first_difference(const nlohmann::ordered_json& a, const nlohmann::ordered_json& b);

/// Writes the report of a complete sweep into `folder`: results.csv, results.json,
/// points.csv, breaks_at.csv, summary.md, and figures/ (when gnuplot is installed; `log`
/// says what was drawn). `rows` are all the rows, in unit order; results.json starts with
/// `meta` (metadata.hpp). Returns summary.md's text.
std::string write_sweep_report(const std::string& folder, const SweepDefinition& definition, const SweepReport& report,
                               const std::vector<SweepRow>& rows, const RunMetadata& meta, std::ostream& log);

}  // namespace afckf::cli
