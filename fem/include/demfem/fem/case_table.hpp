#pragma once
// The `[fem]` table of a case file (issue 4): degree, boundary, material, solver, strains, vtu.
#include <string>

#include "demfem/fem/elasticity.hpp"

namespace demfem::fem {

/// Applies the `[fem]` table of the TOML case file to problem (an absent table changes nothing);
/// vtu is set from `fem.vtu`. Unknown keys and wrongly typed values are InputErrors naming the key.
void load_fem_table(const std::string& path, Problem& problem, bool& vtu);

}  // namespace demfem::fem
