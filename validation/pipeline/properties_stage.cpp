#include "properties_stage.hpp"

#include <iostream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "demfem/properties/deformed_states.hpp"

namespace demfem::validation {

nlohmann::json measure_deformed_states(const RunCase& c, const Sample& sample, const std::string& out) {
  properties::DeformedStatesRequest request;
  request.dem_dir = out + "/dem";
  request.strains = c.properties.strains;
  request.grid = properties::SampleGrid{{0, 0, 0}, sample.solid.dims};  // the image box the plates load (z = 0 to nz)
  request.image = &sample.solid;
  request.voxel_size_m = sample.solid.voxel_size_m;
  request.measure.only = properties::parse_property_list(c.properties.measure, "properties.measure");
  request.voxelize = c.properties.voxelize;
  request.out_dir = out + "/properties";
  const properties::DeformedStates states = properties::measure_deformed_states(request);
  if (!states.lbm_not_converged.empty())
    std::cout << fmt::format("properties: the LBM did not converge at strain(s) {}: their permeability is not a steady-state "
                             "value (properties.json says so)\n",
                             fmt::join(states.lbm_not_converged, ", "));
  return states.summary;
}

}  // namespace demfem::validation
