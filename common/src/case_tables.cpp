#include "demfem/common/case_tables.hpp"

#include <algorithm>
#include <array>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem {

void check_case_entries(const std::vector<std::string>& entries, const std::string& case_path) {
  static constexpr std::array<const char*, 15> kEntries = {"name",   "description", "geometry",   "spheres", "points",
                                                           "loading", "tolerances",  "section",    "reference_check",
                                                           "sweep",  "crops",       "quick",      "dem",     "fem",
                                                           "mesh"};
  for (const std::string& e : entries)
    if (std::none_of(kEntries.begin(), kEntries.end(), [&](const char* k) { return e == k; }))
      throw InputError(fmt::format("{}: unknown table or key [{}] (a case file holds {})", case_path, e,
                                   fmt::join(kEntries.begin(), kEntries.end(), ", ")));
}

}  // namespace demfem
