// The one INI reader (core/io.hpp parse_ini) of parameter, calibration and truth files.
#include <catch2/catch.hpp>

#include "afckf/core/error.hpp"
#include "afckf/core/io.hpp"

using namespace afckf;
using Catch::Contains;

TEST_CASE("ini: key = value lines in order, with BOM, CRLF, comments and sections allowed", "[io]") {
  const auto entries =
      parse_ini("\xEF\xBB\xBF# comment\r\n[section]\r\n beta = 0.5 \r\n; other\r\n\r\nname=a b\n", "p.ini");
  REQUIRE(entries.size() == 2);
  CHECK(entries[0].key == "beta");
  CHECK(entries[0].value == "0.5");
  CHECK(entries[0].line == 3);
  CHECK(entries[1].key == "name");
  CHECK(entries[1].value == "a b");
  CHECK(entries[1].line == 6);
  CHECK(parse_ini("", "p.ini").empty());
  CHECK(parse_ini("k = \n", "p.ini").at(0).value.empty());  // what an empty value means is the caller's
}

TEST_CASE("ini: a line without '=', an empty key and a key given twice name file and line", "[io]") {
  CHECK_THROWS_AS(parse_ini("beta\n", "p.ini"), InputError);
  CHECK_THROWS_WITH(parse_ini("a = 1\nbeta 0.5\n", "p.ini"), Contains("p.ini:2") && Contains("expected 'key = value'"));
  CHECK_THROWS_WITH(parse_ini(" = 3\n", "p.ini"), Contains("p.ini:1") && Contains("no key"));
  CHECK_THROWS_WITH(parse_ini("a = 1\n# x\na = 2\n", "p.ini"),
                    Contains("p.ini:3") && Contains("'a' given twice (first on line 1)"));
  CHECK_THROWS_WITH(parse_ini(std::string(2u << 20, 'x'), "big.ini"), Contains("big.ini:1") && Contains("longer than"));
}
