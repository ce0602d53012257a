#pragma once
// The [properties] stage of `validate` (issue 16; paper §5): after both models ran, the DEM states at the
// table's strains become images (demfem voxelize's rule on the image box) and are measured as `demfem
// properties` does, beside the case's own image.
#include <string>

#include <nlohmann/json.hpp>

#include "stages.hpp"

namespace demfem::validation {

/// Writes OUT/properties/strain_S.mhd, properties.csv (long form) and properties.json; returns the summary's
/// `properties` entry. Rank 0, after the DEM wrote its frames to OUT/dem.
nlohmann::json measure_deformed_states(const RunCase& c, const Sample& sample, const std::string& out);

}  // namespace demfem::validation
