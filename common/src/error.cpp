#include "demfem/common/error.hpp"

#include <cmath>
#include <iostream>

#include <fmt/format.h>

namespace demfem {

double require_finite(const std::string& name, double value) {
  if (!std::isfinite(value)) throw InputError(fmt::format("{} is not a finite number ({})", name, value));
  return value;
}

double require_positive(const std::string& name, double value) {
  require_finite(name, value);
  if (!(value > 0.0)) throw InputError(fmt::format("{} must be positive, got {}", name, value));
  return value;
}

double require_non_negative(const std::string& name, double value) {
  require_finite(name, value);
  if (value < 0.0) throw InputError(fmt::format("{} must not be negative, got {}", name, value));
  return value;
}

int run_guarded(const std::string& program_name, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    std::cerr << program_name << ": error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const RunError& e) {
    std::cerr << program_name << ": run failed: " << e.what() << "\n";
    return kExitRunFailed;
  } catch (const std::bad_alloc&) {
    std::cerr << program_name << ": run failed: out of memory\n";
    return kExitRunFailed;
  } catch (const std::exception& e) {
    std::cerr << program_name << ": internal error: " << e.what() << "\n";
    return kExitRunFailed;
  }
}

}  // namespace demfem
