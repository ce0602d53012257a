#pragma once
// The top-level entries a case file may hold (validation/case.hpp reads most of them; dem, fem and mesh read
// their own table). A module that reads only its table checks the names of the others with this, so that a
// typo such as [demm] is an error rather than a table silently ignored.
#include <string>
#include <vector>

namespace demfem {

/// Throws InputError naming the file and the first entry that is no table (or key) of a case file.
void check_case_entries(const std::vector<std::string>& entries, const std::string& case_path);

}  // namespace demfem
