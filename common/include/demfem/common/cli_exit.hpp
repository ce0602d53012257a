#pragma once
// How a demfem program ends on a command line CLI11 cannot parse: --help and --version print and exit 0; any
// other error is one line naming the option (CLI11's own exit adds a second, "Run with --help"), exit status 2.
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "demfem/common/error.hpp"

namespace demfem {

inline int exit_on_parse_error(const CLI::App& app, const CLI::ParseError& e, const std::string& program) {
  if (e.get_exit_code() == 0) return app.exit(e) == 0 ? kExitOk : kExitBadInput;
  std::cerr << program << ": " << e.what() << "\n";
  return kExitBadInput;
}

}  // namespace demfem
