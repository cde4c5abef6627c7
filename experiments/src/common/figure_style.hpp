#pragma once
// The one figure style of every afckf figure (docs/figures.md): a filter's colour, dash,
// width and point type, the same in every figure; the y range a figure's useful filters set,
// naming those it clips; the shading of the evaluated phase; the sequential colour map of
// the failure maps. plot.cpp's render functions take everything they draw from here.

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace afckf::cli {

/// How one series is drawn. Colours are colour-blind-safe (Okabe-Ito, then Paul Tol's muted
/// scheme): seven emphasised filters solid and thick, the others thin and dashed.
struct SeriesStyle {
  std::string colour;       ///< "#RRGGBB"
  int dash = 1;             ///< gnuplot dash type: 1 solid, 2 dashed, 3 dotted, 4 dash-dot, 5 dash-dot-dot
  double width = 1.2;       ///< line width
  int point = 6;            ///< gnuplot point type (filled for the emphasised filters)
  bool emphasised = false;  ///< one of the paper's filters or the state of the art
};

/// The paper's filters (madgwick, valenti = complementary, roetenberg = Kalman, afckf,
/// afckf_paper) and the state of the art (vqf, mekf): drawn thick and solid.
bool emphasised_filter(const std::string& name);

/// The style of filter `name`: a fixed one for each built-in filter, for any other name one
/// of the spare colour × dash combinations picked by a hash of the name (so it too is the
/// same in every figure).
SeriesStyle filter_style(const std::string& name);

/// The styles of one figure's series, all distinct in colour or dash: filter_style of each,
/// a later series whose colour and dash an earlier one already has moving to the next free
/// spare combination. `filters` false: the series are not filters (a trace's signals), and
/// take the palette in order.
std::vector<SeriesStyle> series_styles(const std::vector<std::string>& names, bool filters = true);

/// The order to draw `styles` in: the thin ones first, so the emphasised filters lie on top.
std::vector<std::size_t> draw_order(const std::vector<SeriesStyle>& styles);

/// "lw W lc rgb '#RRGGBB' dt D" for a plot command.
std::string line_spec(const SeriesStyle& style);

/// The y range a figure shows and the series it clips.
struct YRange {
  double lo = 0.0, hi = 0.0;           ///< lo < hi, or both 0 when no series has a finite value
  std::vector<std::string> off_scale;  ///< drawn, with more than 1 % of their values outside
  std::vector<std::string> hidden;     ///< not emphasised and mostly outside: not drawn
};

/// An emphasised series whose extent exceeds this many times the median extent of the
/// emphasised series (a filter that diverges) does not set the range.
inline constexpr double kOutlierFactor = 3.0;
/// A series that is not emphasised with more than this fraction of its values outside the
/// range is not drawn (its clipped line would hide the others), only named.
inline constexpr double kHiddenFraction = 0.1;

/// The range set by the emphasised series (all series when none is emphasised) but those
/// beyond kOutlierFactor: from the 0.5th to the 99.5th percentile of their values, 0
/// included, padded by 10 % of its span; `names` and `values` pair up. A series with more
/// than 1 % of its finite values outside is named off scale, or hidden (kHiddenFraction).
YRange robust_y_range(const std::vector<std::string>& names, const std::vector<std::vector<double>>& values);

/// "off scale: a, b; off scale, not drawn: c" or "" when none.
std::string off_scale_note(const std::vector<std::string>& off_scale, const std::vector<std::string>& hidden = {});

/// The [first, last] times of each run of consecutive samples `mask` marks.
std::vector<std::pair<double, double>> marked_intervals(const std::vector<double>& t,
                                                        const std::vector<bool>& mask);

/// Shading of the evaluated phase: at most this many rectangles (a mask with more runs is
/// shaded from its first to its last marked sample).
inline constexpr std::size_t kMaxShadedIntervals = 100;
inline constexpr const char* kShadeColour = "#E4E4E4";
inline constexpr const char* kShadeNote = "shaded: evaluated phase";

/// gnuplot "set object N rect ..." lines shading `intervals` behind the plot over its full
/// height (objects numbered from `first_object`), capped as kMaxShadedIntervals says.
std::string shading_objects(std::vector<std::pair<double, double>> intervals, int first_object = 1);

/// The failure maps' sequential colour map: viridis (perceptually uniform, colour-blind
/// safe, readable in grey), as "set palette defined (...)".
std::string viridis_palette();

}  // namespace afckf::cli
