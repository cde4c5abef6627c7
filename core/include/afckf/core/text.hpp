#pragma once
// Text helpers shared by every reader and writer: one number parser (one set of rules for
// parameter files, CSV headers, calibration files, simulator keys and command-line values),
// trimming, joining and exact formatting.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace afckf {

/// `text` without leading and trailing spaces, tabs, carriage returns and newlines.
std::string_view trim(std::string_view text);

/// The number `text` holds, or nullopt. The rules, the same everywhere: surrounding white
/// space is ignored, an optional leading '+', then a decimal number (std::from_chars, general
/// format: "12", "-0.5", "1e-3"); the whole text must be used; the value must be finite
/// ("inf", "nan", hexadecimal and an empty text are not numbers).
std::optional<double> parse_real(std::string_view text);

/// Why parse_real rejected `text`, for a message: "'<text>' is not finite" when it reads as
/// an infinity or a NaN, "'<text>' is out of range (...)" when it is a number beyond double's
/// range (1e400, 1e-400), otherwise "'<text>' is not a number" (the text as an excerpt).
std::string number_error(std::string_view text);

/// 2⁵³: every integer up to it is exact as a double, so counts and seeds that result files
/// write as numbers stay below it.
inline constexpr std::int64_t kLargestExactInteger = std::int64_t{1} << 53;

/// A whole number in [minimum, maximum] written in decimal digits (optional sign, white space
/// around allowed), or nullopt: "3" is, "3.0", "1e3", "0x10" and out-of-range values are not.
std::optional<std::int64_t> parse_integer(std::string_view text, std::int64_t minimum, std::int64_t maximum);

/// `text` fit to quote in a message on a terminal: at most `max_chars` characters (then
/// "..."), valid UTF-8 kept, every other byte and every control character written as \xNN.
/// Input files can hold anything (binary, a NUL, a 50 MB field); a message quotes them only
/// through this.
std::string excerpt(std::string_view text, std::size_t max_chars = 40);

/// `text` without a leading UTF-8 byte order mark (some editors write one into CSV and INI
/// files).
std::string_view strip_bom(std::string_view text);

/// The items separated by `separator`.
std::string join(const std::vector<std::string>& items, std::string_view separator);

/// The candidate `word` is probably a misspelling of: the nearest by edit distance (letters
/// inserted, deleted, replaced or two neighbours swapped), when that is at most 2 edits and
/// under a third of `word`'s length, and no other candidate is as near; else "". For "did
/// you mean" hints; long words are not compared (cost grows with the product of lengths).
std::string closest_match(std::string_view word, const std::vector<std::string>& candidates);

/// Shortest decimal form that reads back to the same bits ("nan" for NaN).
std::string format_exact(double value);

}  // namespace afckf
