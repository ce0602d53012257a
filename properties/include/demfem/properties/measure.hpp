#pragma once
// Every pore-space property of one image with its definition and units (what `demfem properties` writes, and
// what the validate runs' [properties] table measures on the voxelised DEM states).
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "demfem/meshing/image.hpp"
#include "demfem/properties/permeability.hpp"

namespace demfem::properties {

struct MeasureOptions {
  std::set<std::string> only;          ///< names of property_names(); empty: all
  std::size_t correlation_range = 50;  ///< largest r of S2 (voxels)
  LbmOptions lbm;
  std::string field_prefix;            ///< non-empty: the LBM velocity as PREFIX.vti, PREFIX_section.csv/.png
  bool progress = true;                ///< the LBM's progress lines on the terminal
  const LbmWarmStart* lbm_start = nullptr;  ///< the LBM starts from these populations (lbm_permeability)
  LbmWarmStart* lbm_end = nullptr;          ///< ... and leaves its final ones here
  std::vector<std::size_t> fractal_sides;   ///< box sides of the fractal dimension; empty: from the image's size
};

/// porosity, specific_surface_area, characteristic_lengths, lacunarity, fractal_dimension, succolarity, permeability.
const std::vector<std::string>& property_names();
/// The entries of measure_properties' JSON that hold one scalar `value` (what long-form tables carry).
const std::vector<std::string>& scalar_property_keys();
/// A comma-separated list of property_names() (empty: none, i.e. all); InputError naming `where` and the name.
std::set<std::string> parse_property_list(const std::string& list, const std::string& where);
/// The properties asked for as JSON, each {value, units, definition, ...}; the LBM's run under "lbm".
nlohmann::json measure_properties(const meshing::VoxelImage& image, const MeasureOptions& options);

}  // namespace demfem::properties
