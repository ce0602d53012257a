#pragma once
// Checks of command-line values with one short message (CLI11's own range checks print the whole double range,
// and read "-5" into an unsigned option as 2^64 - 5).
#include <cmath>
#include <cstdlib>
#include <string>

#include <CLI/CLI.hpp>

namespace demfem {

namespace cli_detail {
inline bool parse_number(const std::string& text, double& value) {
  char* end = nullptr;
  value = std::strtod(text.c_str(), &end);
  return !text.empty() && end == text.c_str() + text.size() && std::isfinite(value);
}
}  // namespace cli_detail

/// A finite number above 0.
inline const CLI::Validator kPositiveNumber(
    [](const std::string& text) {
      double v = 0;
      return cli_detail::parse_number(text, v) && v > 0 ? std::string() : "must be a positive number, not " + text;
    },
    "POSITIVE");

/// A finite number of at least 0.
inline const CLI::Validator kNonNegativeNumber(
    [](const std::string& text) {
      double v = 0;
      return cli_detail::parse_number(text, v) && v >= 0 ? std::string() : "must be a number >= 0, not " + text;
    },
    "NONNEGATIVE");

/// A positive whole number written as digits only.
inline const CLI::Validator kPositiveCount(
    [](const std::string& text) {
      const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
      return digits && text.find_first_not_of('0') != std::string::npos ? std::string() : "must be a positive whole number, not " + text;
    },
    "COUNT");

}  // namespace demfem
