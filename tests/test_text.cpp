// The one number parser and the text helpers every reader uses.
#include <catch2/catch.hpp>

#include <limits>

#include "afckf/core/text.hpp"

using namespace afckf;

TEST_CASE("parse_real takes decimal numbers with white space and a leading plus, nothing else", "[text]") {
  CHECK(parse_real("12") == 12.0);
  CHECK(parse_real(" -0.5\t") == -0.5);
  CHECK(parse_real("+1e-3\r\n") == 1e-3);
  CHECK(parse_real("0.1") == 0.1);
  for (const char* bad : {"", "  ", "abc", "1.5x", "0x10", "inf", "-inf", "nan", "1e999", "1,5", "++1"}) {
    INFO("'" << bad << "'");
    CHECK_FALSE(parse_real(bad).has_value());
  }
}

TEST_CASE("parse_integer takes whole decimal numbers within its range", "[text]") {
  CHECK(parse_integer("3", 0, 10) == 3);
  CHECK(parse_integer(" -7 ", -10, 10) == -7);
  CHECK(parse_integer("+4", 0, 10) == 4);
  for (const char* bad : {"3.0", "1e3", "0x10", "", "11", "-1"}) {
    INFO("'" << bad << "'");
    CHECK_FALSE(parse_integer(bad, 0, 10).has_value());
  }
}

TEST_CASE("number_error says whether a text is no number or a non-finite one, shortened", "[text]") {
  CHECK(number_error("inf") == "'inf' is not finite");
  CHECK(number_error(" nan ") == "'nan' is not finite");
  CHECK(number_error("x1") == "'x1' is not a number");
  CHECK(number_error(std::string(100, 'a')) == "'" + std::string(40, 'a') + "...' is not a number");
}

TEST_CASE("excerpt quotes binary, control characters and long fields safely, strip_bom drops a BOM", "[text]") {
  CHECK(excerpt("gyr_x") == "gyr_x");
  // A NUL no longer ends the message, and nothing reaches the terminal raw.
  CHECK(excerpt(std::string("a\0b\x1b[2J", 7)) == "a\\x00b\\x1b[2J");
  CHECK(excerpt("\xff\xfe\x80") == "\\xff\\xfe\\x80");
  // Valid UTF-8 stays readable; a C1 control character (U+009B, CSI) and an overlong or
  // truncated sequence do not pass.
  CHECK(excerpt("\xc2\xb5T") == "\xc2\xb5T");
  CHECK(excerpt("\xc2\x9b") == "\\xc2\\x9b");
  CHECK(excerpt("\xe0\x80\xaf") == "\\xe0\\x80\\xaf");
  CHECK(excerpt("\xe2\x82") == "\\xe2\\x82");
  // A 50 MB field is cut to max_chars characters.
  const std::string huge(50'000'000, 'x');
  CHECK(excerpt(huge) == std::string(40, 'x') + "...");
  CHECK(excerpt("abcdef", 3) == "abc...");
  CHECK(number_error(std::string("1\0", 2)) == "'1\\x00' is not a number");
  CHECK(strip_bom("\xef\xbb\xbft,gyr_x") == "t,gyr_x");
  CHECK(strip_bom("t,gyr_x") == "t,gyr_x");
  CHECK(strip_bom("\xef\xbb") == "\xef\xbb");
}

TEST_CASE("trim, join and format_exact", "[text]") {
  CHECK(trim(" \t a b \r\n") == "a b");
  CHECK(trim("   ").empty());
  CHECK(join({"a", "b", "c"}, ", ") == "a, b, c");
  CHECK(join({}, ", ").empty());
  for (double v : {0.1, 1.0 / 3.0, 1e-300, -2.5e17, std::numeric_limits<double>::denorm_min()})
    CHECK(parse_real(format_exact(v)) == v);
  CHECK(format_exact(std::numeric_limits<double>::quiet_NaN()) == "nan");
}
