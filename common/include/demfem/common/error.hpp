#pragma once
// Error kinds shared by every demfem program, and the one place that maps them to exit codes.
#include <functional>
#include <stdexcept>
#include <string>

namespace demfem {

/// Bad input from the user (file, image, case, parameter): one-line message, exit status 2.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A run that started from valid input but cannot produce a trustworthy result
/// (a solver that does not converge, a DEM blow-up): one-line message, exit status 3.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Exit codes of all demfem programs (DESIGN.md §6: 0 pass, 1 outside tolerance, 2 bad input, 3 run failed;
/// 4: `validate` ran but gives no verdict, its FEM reference not converged within the case's budget).
enum ExitCode : int { kExitOk = 0, kExitOutsideTolerance = 1, kExitBadInput = 2, kExitRunFailed = 3, kExitNotJudged = 4 };

/// Throws InputError("<name> is not a finite number") unless value is finite.
double require_finite(const std::string& name, double value);
/// Throws InputError unless value is finite and > 0.
double require_positive(const std::string& name, double value);
/// Throws InputError unless value is finite and >= 0.
double require_non_negative(const std::string& name, double value);

/// Runs body; converts demfem errors (and any std::exception) into a one-line message on stderr,
/// prefixed with program_name, and the matching exit code.
int run_guarded(const std::string& program_name, const std::function<int()>& body);

}  // namespace demfem
