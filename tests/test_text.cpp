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

TEST_CASE("trim, join and format_exact", "[text]") {
  CHECK(trim(" \t a b \r\n") == "a b");
  CHECK(trim("   ").empty());
  CHECK(join({"a", "b", "c"}, ", ") == "a, b, c");
  CHECK(join({}, ", ").empty());
  for (double v : {0.1, 1.0 / 3.0, 1e-300, -2.5e17, std::numeric_limits<double>::denorm_min()})
    CHECK(parse_real(format_exact(v)) == v);
  CHECK(format_exact(std::numeric_limits<double>::quiet_NaN()) == "nan");
}
