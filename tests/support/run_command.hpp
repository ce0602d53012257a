#pragma once
// Runs a program as a user would, for the end-to-end tests: exit status and everything it printed.
#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace demfem::testing {

struct CommandResult {
  int status = -1;     // exit status; -1 if the program did not exit normally
  std::string output;  // stdout and stderr, interleaved
};

inline CommandResult run_command(const std::string& command) {
  CommandResult result;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return result;
  char buffer[4096];
  while (std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) result.output.append(buffer, n);
  const int raw = pclose(pipe);
  result.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return result;
}

}  // namespace demfem::testing
