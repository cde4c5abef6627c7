#pragma once
// The numbers some tests compare with, kept in one file with their sources:
// tests/data/regression_numbers.json (each block says what it holds, the command or
// publication it comes from, the date, and for measured ones the tolerance and why).
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "afckf/core/error.hpp"

namespace afckf::test {

/// tests/data/regression_numbers.json, read once; throws afckf::Error naming the file when
/// it is missing or not JSON.
inline const nlohmann::json& regression_numbers() {
  static const nlohmann::json numbers = [] {
    const auto path = std::filesystem::path(AFCKF_SOURCE_DIR) / "tests" / "data" / "regression_numbers.json";
    std::ifstream in(path);
    if (!in) throw Error(path.string() + ": cannot open the tests' regression numbers");
    try {
      return nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      throw Error(path.string() + ": not JSON: " + e.what());
    }
  }();
  return numbers;
}

}  // namespace afckf::test
