#include "common/figure_style.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>

namespace afckf::cli {

namespace {

struct Known {
  const char* name;
  SeriesStyle style;
};

// Okabe-Ito's eight colours (yellow left out: it vanishes on white) for the emphasised
// filters, Paul Tol's muted olive and purple and a mid grey, dashed and thin, for the rest.
// Ten colours, no two alike for the common kinds of colour blindness.
const Known kKnown[] = {
    {"afckf", {"#D55E00", 1, 2.8, 7, true}},        // vermillion
    {"afckf_paper", {"#882255", 1, 2.4, 5, true}},  // wine (Tol)
    {"madgwick", {"#0072B2", 1, 2.4, 9, true}},     // blue
    {"valenti", {"#009E73", 1, 2.4, 13, true}},     // bluish green
    {"roetenberg", {"#E69F00", 1, 2.4, 11, true}},  // orange
    {"vqf", {"#000000", 1, 2.4, 15, true}},         // black
    {"mekf", {"#56B4E9", 1, 2.4, 3, true}},         // sky blue
    {"mahony", {"#AA4499", 2, 1.3, 6, false}},      // purple (Tol), dashed
    {"gyro", {"#999933", 4, 1.3, 4, false}},        // olive (Tol), dash-dot
    {"accmag", {"#888888", 3, 1.3, 8, false}},      // grey, dotted
};

// Spare colours for filters outside the table (Tol's muted scheme, the ones not used above).
const char* const kSpareColours[] = {"#332288", "#44AA99", "#CC6677", "#117733", "#DDCC77"};
constexpr int kSpareDashes[] = {2, 4, 5, 3};

// A trace's signals: Okabe-Ito in order, then the spares.
const char* const kSignalColours[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9",
                                      "#000000", "#332288", "#44AA99", "#CC6677", "#117733", "#999933"};

/// The i-th spare combination: every spare colour with the first dash, then with the next.
SeriesStyle spare(std::size_t i) {
  constexpr std::size_t colours = std::size(kSpareColours), dashes = std::size(kSpareDashes);
  return SeriesStyle{kSpareColours[i % colours], kSpareDashes[(i / colours) % dashes], 1.5,
                     static_cast<int>(4 + 2 * (i % 4)), false};
}
constexpr std::size_t kSpares = std::size(kSpareColours) * std::size(kSpareDashes);

/// FNV-1a: a hash that is the same on every platform and run (std::hash need not be).
std::uint64_t stable_hash(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  return h;
}

double quantile(const std::vector<double>& sorted, double q) {
  const double at = q * static_cast<double>(sorted.size() - 1);
  return sorted[static_cast<std::size_t>(q < 0.5 ? std::floor(at) : std::ceil(at))];
}

std::string number(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

}  // namespace

bool emphasised_filter(const std::string& name) { return filter_style(name).emphasised; }

SeriesStyle filter_style(const std::string& name) {
  for (const Known& k : kKnown)
    if (name == k.name) return k.style;
  return spare(stable_hash(name) % kSpares);
}

std::vector<SeriesStyle> series_styles(const std::vector<std::string>& names, bool filters) {
  std::vector<SeriesStyle> out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (!filters) {
      const std::size_t n = std::size(kSignalColours);
      out.push_back(SeriesStyle{kSignalColours[i % n], static_cast<int>(1 + (i / n) % 5), 1.3, 7, false});
      continue;
    }
    SeriesStyle s = filter_style(names[i]);
    auto taken = [&out](const SeriesStyle& c) {
      return std::any_of(out.begin(), out.end(),
                         [&c](const SeriesStyle& o) { return o.colour == c.colour && o.dash == c.dash; });
    };
    // A clash (two unknown names hashing alike): the next free spare, from the name's own.
    for (std::size_t k = 0, from = stable_hash(names[i]) % kSpares; taken(s) && k < kSpares; ++k)
      s = spare((from + k + 1) % kSpares);
    out.push_back(s);
  }
  return out;
}

std::vector<std::size_t> draw_order(const std::vector<SeriesStyle>& styles) {
  std::vector<std::size_t> order;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t i = 0; i < styles.size(); ++i)
      if (styles[i].emphasised == (pass == 1)) order.push_back(i);
  return order;
}

std::string line_spec(const SeriesStyle& s) {
  return "lw " + number(s.width) + " lc rgb '" + s.colour + "' dt " + std::to_string(s.dash);
}

YRange robust_y_range(const std::vector<std::string>& names, const std::vector<std::vector<double>>& values) {
  std::vector<std::vector<double>> sorted(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    for (double v : values[i])
      if (std::isfinite(v)) sorted[i].push_back(v);
    std::sort(sorted[i].begin(), sorted[i].end());
  }
  bool any_emphasised = false;
  for (std::size_t i = 0; i < names.size() && i < sorted.size(); ++i)
    any_emphasised = any_emphasised || (!sorted[i].empty() && emphasised_filter(names[i]));
  // The reference series and each one's extent: the larger magnitude of its percentiles.
  std::vector<std::size_t> reference;
  std::vector<double> extents;
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    if (sorted[i].empty() || (any_emphasised && !emphasised_filter(names.at(i)))) continue;
    reference.push_back(i);
    extents.push_back(std::max(std::abs(quantile(sorted[i], 0.005)), std::abs(quantile(sorted[i], 0.995))));
  }
  if (reference.empty()) return YRange{};
  std::vector<double> by_size = extents;
  std::sort(by_size.begin(), by_size.end());
  const double median = by_size[by_size.size() / 2];  // the upper median: of two, the larger
  YRange r;
  for (std::size_t k = 0; k < reference.size(); ++k) {
    // A reference series far beyond the others' (a filter that diverges) sets no range.
    if (median > 0.0 && extents[k] > kOutlierFactor * median) continue;
    r.lo = std::min(r.lo, quantile(sorted[reference[k]], 0.005));
    r.hi = std::max(r.hi, quantile(sorted[reference[k]], 0.995));
  }
  const double span = r.hi - r.lo > 0.0 ? r.hi - r.lo : std::max(1.0, std::abs(r.hi));
  if (r.lo < 0.0) r.lo -= 0.1 * span;
  r.hi += 0.1 * span;
  if (!(r.lo < r.hi)) r.hi = r.lo + 1.0;
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    const double outside = static_cast<double>(std::count_if(
        sorted[i].begin(), sorted[i].end(), [&r](double v) { return v < r.lo || v > r.hi; }));
    const double n = static_cast<double>(sorted[i].size());
    if (outside <= 0.01 * n) continue;
    const bool hide = !emphasised_filter(names.at(i)) && outside > kHiddenFraction * n;
    (hide ? r.hidden : r.off_scale).push_back(names.at(i));
  }
  return r;
}

std::string off_scale_note(const std::vector<std::string>& off_scale, const std::vector<std::string>& hidden) {
  std::string note;
  for (const std::string& n : off_scale) note += (note.empty() ? "off scale: " : ", ") + n;
  std::string not_drawn;
  for (const std::string& n : hidden) not_drawn += (not_drawn.empty() ? "off scale, not drawn: " : ", ") + n;
  return note + (note.empty() || not_drawn.empty() ? "" : "; ") + not_drawn;
}

std::vector<std::pair<double, double>> marked_intervals(const std::vector<double>& t,
                                                        const std::vector<bool>& mask) {
  std::vector<std::pair<double, double>> out;
  const std::size_t n = std::min(t.size(), mask.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!mask[i]) continue;
    std::size_t j = i;
    while (j + 1 < n && mask[j + 1]) ++j;
    out.emplace_back(t[i], t[j]);
    i = j;
  }
  return out;
}

std::string shading_objects(std::vector<std::pair<double, double>> intervals, int first_object) {
  if (intervals.size() > kMaxShadedIntervals) intervals = {{intervals.front().first, intervals.back().second}};
  std::string out;
  int id = first_object;
  for (const auto& [from, to] : intervals)
    out += "set object " + std::to_string(id++) + " rect from first " + number(from) + ", graph 0 to first " +
           number(to) + ", graph 1 behind fc rgb '" + kShadeColour + "' fs solid 1.0 noborder\n";
  return out;
}

std::string viridis_palette() {
  // viridis (van der Walt and Smith, matplotlib) sampled at eleven points.
  return "set palette defined (0 '#440154', 0.1 '#482475', 0.2 '#414487', 0.3 '#355F8D', 0.4 '#2A788E', "
         "0.5 '#21918C', 0.6 '#22A884', 0.7 '#44BF70', 0.8 '#7AD151', 0.9 '#BDDF26', 1 '#FDE725')\n";
}

}  // namespace afckf::cli
