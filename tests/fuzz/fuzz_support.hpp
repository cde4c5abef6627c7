#pragma once
// What every fuzz target of this folder shares: the input as text, and the rule that an
// exception of the project's documented kinds is a normal outcome (the reader refused the
// input and said why), while anything else escaping — another exception type, a crash, a
// sanitizer report, a hang — is a finding.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

#include "afckf/core/error.hpp"

namespace afckf::fuzz {

inline std::string as_text(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

/// A property the documentation promises failed: abort, so libFuzzer keeps the input.
[[noreturn]] inline void broken(const char* what) {
  std::fprintf(stderr, "fuzz: broken property: %s\n", what);
  std::abort();
}

/// Runs `body`; the documented refusals (afckf::Error and its InputError,
/// std::runtime_error, std::invalid_argument) return normally, any other exception aborts.
template <class Body>
void run_refusing_documented(Body&& body) {
  try {
    body();
  } catch (const afckf::Error&) {
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: undocumented exception: %s\n", e.what());
    std::abort();
  }
}

}  // namespace afckf::fuzz
