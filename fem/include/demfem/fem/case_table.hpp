#pragma once
// The `[fem]` table of a case file (issue 4): degree, boundary, material, solver, strains, vtu.
#include <string>

#include "demfem/fem/elasticity.hpp"

namespace demfem {
class CaseDocument;
}

namespace demfem::fem {

/// Applies the case's `[fem]` table to problem (an absent table changes nothing); vtu is set from `fem.vtu`.
/// Unknown keys and wrongly typed values are InputErrors naming the file and the key.
void read_fem_table(const CaseDocument& document, Problem& problem, bool& vtu);

}  // namespace demfem::fem
