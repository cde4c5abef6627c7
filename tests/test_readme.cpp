// README.md shows the examples that the build and the tests run: each code block that
// follows a line `<!-- example: PATH -->` must be exactly the repository's file PATH.
#include <catch2/catch.hpp>
#include <string>

#include "afckf/core/io.hpp"

using namespace afckf;

TEST_CASE("README: every example block is the file it names, byte for byte", "[readme]") {
  const std::string source_dir = AFCKF_SOURCE_DIR;
  const std::string readme = read_file(source_dir + "/README.md");
  const std::string marker = "<!-- example: ";
  int checked = 0;
  for (std::size_t at = readme.find(marker); at != std::string::npos; at = readme.find(marker, at + 1)) {
    const std::size_t path_begin = at + marker.size();
    const std::string path = readme.substr(path_begin, readme.find(" -->", path_begin) - path_begin);
    INFO("README.md example " << path);
    const std::size_t fence = readme.find('\n', at) + 1;
    REQUIRE(readme.compare(fence, 3, "```") == 0);
    const std::size_t body = readme.find('\n', fence) + 1;
    const std::size_t end = readme.find("\n```\n", body - 1);
    REQUIRE(end != std::string::npos);
    CHECK(readme.substr(body, end + 1 - body) == read_file(source_dir + "/" + path));
    ++checked;
  }
  CHECK(checked >= 2);  // Use from C++, Use from Python
}
