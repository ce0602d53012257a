#include "demfem/properties/deformed_states.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/properties/descriptors.hpp"

namespace demfem::properties {
namespace {

double scalar(const nlohmann::json& props, const std::string& key) {
  if (!props.contains(key) || !props[key]["value"].is_number()) return std::nan("");
  return props[key]["value"].get<double>();
}

bool lbm_converged(const nlohmann::json& props) {
  return !props.contains("lbm") || !props["lbm"].contains("converged") || props["lbm"]["converged"].get<bool>();
}

std::string csv_number(double value) { return std::isfinite(value) ? fmt::format("{:.9g}", value) : std::string(); }

}  // namespace

DeformedStates measure_deformed_states(const DeformedStatesRequest& request) {
  const double t0 = wall_seconds();
  const std::vector<DemState> dem_states = read_dem_states(request.dem_dir, request.strains);
  const SampleGrid grid = request.grid ? *request.grid : sample_grid(dem_states.front().frame);
  std::filesystem::create_directories(request.out_dir);
  DeformedStates result;

  nlohmann::json states = nlohmann::json::array(), image_props;
  const bool progress = request.measure.progress;
  if (request.image) {
    if (progress) std::cout << "properties: the model's image\n" << std::flush;
    image_props = measure_properties(*request.image, request.measure);
    states.push_back({{"state", "image"}, {"properties", image_props}});
  }
  nlohmann::json rest_props;
  std::vector<double> strains;
  // Each state's LBM starts from the flow of the state before it (the steady flow does not depend on the start;
  // on a 100^3 Berea subvolume the six states under strain took 16,200 steps instead of 24,300, k equal to six
  // digits).
  LbmWarmStart previous_flow, flow;
  for (const DemState& dem_state : dem_states) {
    const double strain = dem_state.strain;
    strains.push_back(strain);
    VoxelizedState voxelized = voxelize(dem_state.frame, grid, strain, request.voxelize);
    voxelized.image.voxel_size_m = request.voxel_size_m;
    const meshing::VoxelImage& image = voxelized.image;
    const std::string name = state_image_name(strain);
    meshing::write_mhd((std::filesystem::path(request.out_dir) / name).string(), image);
    if (progress)
      std::cout << fmt::format("properties: DEM state at strain {:.4f} ({} x {} x {})\n", strain, image.nx(), image.ny(), image.nz())
                << std::flush;
    MeasureOptions measure = request.measure;
    // Every state is box-counted with the rest state's sides: sides from a compressed state's own height (99 of
    // 100) tile its 100-voxel faces with one-voxel slivers at the largest sides, which moved D by -10 %.
    if (measure.fractal_sides.empty()) measure.fractal_sides = box_counting_sides(std::min({grid.dims[0], grid.dims[1], grid.dims[2]}));
    if (request.voxelize.walls_at_spheres) measure.lbm.wall_spheres = grid_spheres(dem_state.frame, grid, request.voxelize.growth);
    measure.lbm_start = previous_flow.voxel.empty() ? nullptr : &previous_flow;
    measure.lbm_end = &flow;
    nlohmann::json props = measure_properties(image, measure);
    std::swap(previous_flow, flow);
    if (!lbm_converged(props)) result.lbm_not_converged.push_back(strain);
    if (strain == 0.0) rest_props = props;
    states.push_back({{"state", "dem"}, {"strain", strain}, {"image", name}, {"dims", image.dims},
                      {"porosity_of_sphere_union", voxelized.union_porosity}, {"properties", props}});
  }
  // Long form: every scalar of every state, normalised by the model's strain-0 image and (given one) by its source image.
  const std::string csv_path = (std::filesystem::path(request.out_dir) / "properties.csv").string();
  std::ofstream csv(csv_path);
  csv << "state,strain,property,value,normalised_by_model_rest,normalised_by_image\n";
  for (const nlohmann::json& state : states)
    for (const std::string& key : scalar_property_keys()) {
      const double value = scalar(state["properties"], key);
      if (std::isnan(value)) continue;
      const double by_image = request.image ? value / scalar(image_props, key) : std::nan("");
      csv << fmt::format("{},{},{},{:.9g},{},{}\n", state["state"].get<std::string>(),
                         state.contains("strain") ? fmt::format("{}", state["strain"].get<double>()) : std::string(), key, value,
                         csv_number(value / scalar(rest_props, key)), csv_number(by_image));
    }
  if (!csv) throw InputError(fmt::format("cannot write {}", csv_path));
  nlohmann::json json = run_info();
  json["source"] = request.dem_dir;
  json["grid"] = {{"lower", grid.lower}, {"dims", grid.dims}, {"voxel", "1 model unit (the input image's voxel)"}};
  json["states"] = states;
  result.states = states;
  json["voxel_rule"] = to_string(request.voxelize.rule);
  json["sphere_growth"] = request.voxelize.growth;
  json["voxelisation"] = voxel_rule_text(request.voxelize.rule);
  json["lbm_walls"] = request.voxelize.walls_at_spheres ? "spheres: each state's LBM bounces back at its spheres' surfaces"
                                                        : "halfway: between the states' voxels";
  json["compressed_height"] = kCompressedHeightText;
  json["fractal_box_sides"] = "every state's fractal dimension counts boxes of the sides of the rest state's grid";
  json["porosity_of_sphere_union"] = kUnionPorosityText;
  json["normalisation"] = request.image ? "normalised_by_model_rest: by the DEM model's strain-0 image (its volume loss is not a "
                                          "strain effect); normalised_by_image: by the model's source image"
                                        : "normalised_by_model_rest: by the DEM model's strain-0 image (no source image given)";
  json["lbm_not_converged_at_strains"] = result.lbm_not_converged;
  json["wall_s"] = wall_seconds() - t0;
  write_json((std::filesystem::path(request.out_dir) / "properties.json").string(), json);
  result.summary = {{"csv", "properties/properties.csv"}, {"json", "properties/properties.json"}, {"strains", strains},
                    {"lbm_not_converged_at_strains", result.lbm_not_converged}, {"wall_s", wall_seconds() - t0}};
  return result;
}

}  // namespace demfem::properties
