#pragma once
// The pore space of a compressed DEM sample (issue 16; paper §5): the DEM states at the strains asked for become
// images (properties/voxelize.hpp's rule) and are measured as `demfem properties` does. What `demfem dem
// --properties` and validate's [properties] table both run.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "demfem/meshing/image.hpp"
#include "demfem/properties/measure.hpp"
#include "demfem/properties/voxelize.hpp"

namespace demfem::properties {

struct DeformedStatesRequest {
  std::string dem_dir;                          ///< demfem dem's output folder (dem.pvd and its frames)
  std::vector<double> strains;                  ///< each one with a frame; 0 is always measured
  std::optional<SampleGrid> grid;               ///< default: the strain-0 frame's sphere extent (demfem voxelize's)
  const meshing::VoxelImage* image = nullptr;   ///< the model's source image: measured too, the second normalisation
  MeasureOptions measure;
  VoxelizeOptions voxelize;                     ///< the voxel rule and the radii's growth
  double voxel_size_m = 0;                      ///< the states' voxel edge (permeability in m^2); 0: unknown
  std::string out_dir;                          ///< strain_S.mhd, properties.csv (long form), properties.json
};

struct DeformedStates {
  nlohmann::json summary;                       ///< the files, the strains and the wall time
  nlohmann::json states;                        ///< every state's descriptors, as properties.json holds them
  std::vector<double> lbm_not_converged;        ///< strains whose permeability is not a steady-state value
};

/// Reads every frame before it writes anything (a missing strain is an InputError naming the frames there are).
DeformedStates measure_deformed_states(const DeformedStatesRequest& request);

}  // namespace demfem::properties
