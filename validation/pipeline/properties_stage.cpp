#include "properties_stage.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/properties/descriptors.hpp"
#include "demfem/properties/measure.hpp"
#include "demfem/properties/voxelize.hpp"

namespace demfem::validation {
namespace {

double scalar(const nlohmann::json& props, const std::string& key) {
  if (!props.contains(key) || !props[key]["value"].is_number()) return std::nan("");
  return props[key]["value"].get<double>();
}

}  // namespace

nlohmann::json measure_deformed_states(const RunCase& c, const Sample& sample, const std::string& out) {
  const double t0 = wall_seconds();
  const PropertiesSpec& spec = c.properties;
  properties::MeasureOptions options;
  options.only = properties::parse_property_list(spec.measure, "properties.measure");
  const std::string dir = out + "/properties";
  std::filesystem::create_directories(dir);
  // The states at the table's strains, on the image box the plates load (z = 0 to nz).
  const std::vector<properties::DemState> dem_states = properties::read_dem_states(out + "/dem", spec.strains);
  properties::SampleGrid grid;
  grid.dims = sample.solid.dims;
  std::vector<double> strains;

  nlohmann::json states = nlohmann::json::array();
  std::cout << "properties: the case's image\n" << std::flush;
  const nlohmann::json image_props = properties::measure_properties(sample.solid, options);
  states.push_back({{"state", "image"}, {"properties", image_props}});
  nlohmann::json rest_props;
  for (const properties::DemState& dem_state : dem_states) {
    const double strain = dem_state.strain;
    strains.push_back(strain);
    const meshing::VoxelImage image = properties::voxelize(dem_state.frame, grid, strain, spec.sphere_growth);
    const std::string name = properties::state_image_name(strain);
    meshing::write_mhd(dir + "/" + name, image);
    std::cout << fmt::format("properties: DEM state at strain {:.4f} ({} x {} x {})\n", strain, image.nx(), image.ny(), image.nz())
              << std::flush;
    nlohmann::json props = properties::measure_properties(image, options);
    if (strain == 0.0) rest_props = props;
    states.push_back({{"state", "dem"}, {"strain", strain}, {"image", name}, {"dims", image.dims}, {"properties", props}});
  }
  // Long form: every scalar of every state, normalised by the model's strain-0 image and by the case's image.
  std::ofstream csv(dir + "/properties.csv");
  csv << "state,strain,property,value,normalised_by_model_rest,normalised_by_image\n";
  for (const nlohmann::json& state : states)
    for (const std::string& key : properties::scalar_property_keys()) {
      const double value = scalar(state["properties"], key);
      if (std::isnan(value)) continue;
      const double by_rest = value / scalar(rest_props, key), by_image = value / scalar(image_props, key);
      csv << fmt::format("{},{},{},{:.9g},{:.9g},{:.9g}\n", state["state"].get<std::string>(),
                         state.contains("strain") ? fmt::format("{}", state["strain"].get<double>()) : std::string(), key, value,
                         by_rest, by_image);
    }
  if (!csv) throw InputError(fmt::format("cannot write {}/properties.csv", dir));
  nlohmann::json json = {{"states", states},
                         {"sphere_growth", spec.sphere_growth},
                         {"voxelisation", "voxel centre in a sphere of the frame (radius + sphere_growth), image box; under strain the "
                                          "layers whose centres lie below the top plate"},
                         {"normalisation", "normalised_by_model_rest: by the DEM model's strain-0 image (its volume loss is not a "
                                           "strain effect); normalised_by_image: by the case's image"},
                         {"wall_s", wall_seconds() - t0}};
  write_json(dir + "/properties.json", json);
  return {{"csv", "properties/properties.csv"}, {"json", "properties/properties.json"}, {"strains", strains},
          {"wall_s", wall_seconds() - t0}};
}

}  // namespace demfem::validation
