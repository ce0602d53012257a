#include "demfem/properties/cli.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "demfem/common/cli_exit.hpp"
#include "demfem/common/data_files.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/vtk_writer.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/meshing/image_cli.hpp"
#include "demfem/properties/descriptors.hpp"
#include "demfem/properties/measure.hpp"
#include "demfem/properties/permeability.hpp"
#include "demfem/properties/voxelize.hpp"

namespace demfem::properties {
namespace {

/// `demfem voxelize`: the DEM frames at the strains asked for, as images; every strain is checked against the
/// frames before anything is written.
void add_voxelize_command(CLI::App& app, int& exit_code) {
  struct Args {
    std::string dem_dir, out;
    std::vector<double> strains;
    VoxelizeOptions voxelize;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("voxelize", "deformed DEM states as binary images (a voxel is solid when its centre lies "
                                                 "in a sphere, or --voxel-rule), for demfem properties (issue 16)");
  cmd->add_option("dem_dir", args->dem_dir, "output folder of demfem dem (dem.pvd and frames/)")->required();
  cmd->add_option("--strains", args->strains, "strains to voxelise, comma-separated; each must have a frame "
                                              "(demfem dem --record-strains); 0 is always written")
      ->delimiter(',')
      ->required();
  cmd->add_option("--out", args->out, "folder for strain_S.mhd/.raw and voxelize.json")->required();
  add_voxelize_options(cmd, args->voxelize);
  cmd->callback([args, &exit_code] {
    const double t0 = wall_seconds();
    // Every frame is read before the first image is written: a damaged one leaves nothing behind.
    const std::vector<DemState> states = read_dem_states(args->dem_dir, args->strains);
    const SampleGrid grid = sample_grid(states.front().frame);
    std::filesystem::create_directories(args->out);
    nlohmann::json json = run_info();
    json["source"] = args->dem_dir;
    json["grid"] = {{"lower", grid.lower}, {"dims", grid.dims}, {"voxel", "1 model unit (the input image's voxel)"}};
    json["region"] = "the strain-0 frame's sphere extent rounded out to whole voxels (for a model made from an image: its box)";
    json["compressed_height"] = kCompressedHeightText;
    json["voxel_rule"] = to_string(args->voxelize.rule);
    json["solid"] = voxel_rule_text(args->voxelize.rule);
    json["sphere_growth"] = args->voxelize.growth;
    json["porosity_of_sphere_union"] = kUnionPorosityText;
    json["normalised_by"] = "the strain-0 image of the sphere model (the model's own volume loss is not a strain effect)";
    json["images"] = nlohmann::json::array();
    double rest_porosity = 0;
    for (const DemState& state : states) {
      const double s = state.strain;
      const VoxelizedState voxelized = voxelize(state.frame, grid, s, args->voxelize);
      const meshing::VoxelImage& image = voxelized.image;
      const std::string name = state_image_name(s);
      meshing::write_mhd((std::filesystem::path(args->out) / name).string(), image);
      const double phi = porosity(image);
      if (s == 0.0) rest_porosity = phi;
      json["images"].push_back({{"strain", s}, {"file", name}, {"dims", image.dims}, {"porosity", phi},
                                {"porosity_normalised", rest_porosity > 0 ? nlohmann::json(phi / rest_porosity) : nlohmann::json(nullptr)},
                                {"porosity_of_sphere_union", voxelized.union_porosity}});
      std::cout << fmt::format("voxelize: strain {:.4f}: {} x {} x {}, porosity {:.4f} (the spheres' union {:.4f}) -> {}\n", s,
                               image.nx(), image.ny(), image.nz(), phi, voxelized.union_porosity, name)
                << std::flush;
    }
    json["wall_s"] = wall_seconds() - t0;
    write_json((std::filesystem::path(args->out) / "voxelize.json").string(), json);
    exit_code = kExitOk;
  });
}

}  // namespace

void add_voxelize_options(CLI::App* command, VoxelizeOptions& options) {
  command->add_option("--voxel-rule", options.rule,
                      "when a voxel of a DEM state is solid: centre (its centre in a sphere: an image model's rest frame "
                      "gives its image) or half_volume (more than half of it in the spheres); the spheres' union porosity "
                      "is reported beside either")
      ->transform(CLI::CheckedTransformer(std::map<std::string, VoxelRule>{{"half_volume", VoxelRule::half_volume},
                                                                            {"centre", VoxelRule::centre}}))
      ->default_str("centre");
  command->add_option("--sphere-growth", options.growth, "voxels added to every radius when voxelising (0 to 0.49)")
      ->check(CLI::Range(0.0, 0.49))
      ->capture_default_str();
}

void add_commands(CLI::App& app, int& exit_code) {
  add_voxelize_command(app, exit_code);
  struct Args {
    meshing::ImageArgs image;
    std::string out, only;
    std::size_t correlation_range = 50;
    std::string precision = "single", field, wall_spheres;
    LbmOptions lbm;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "properties", "pore-space descriptors of a binary image: porosity, specific surface, S2 lengths, lacunarity, "
                    "fractal dimension, succolarity, LBM permeability and tortuosity (issue 16)");
  meshing::add_image_options(cmd, args->image);
  cmd->add_option("--out", args->out, "the descriptors as JSON")->required();
  cmd->add_option("--only", args->only, "comma-separated subset of: porosity, specific_surface_area, characteristic_lengths, "
                                        "lacunarity, fractal_dimension, succolarity, permeability");
  cmd->add_option("--lbm-tau", args->lbm.tau,
                  "LBM relaxation time (k hardly depends on it; it sets how fast the flow settles); 0: chosen from the "
                  "pore space")
      ->capture_default_str();
  cmd->add_option("--lbm-tolerance", args->lbm.tolerance, "LBM stops when k changes by less than this per 100 steps")
      ->capture_default_str();
  cmd->add_option("--lbm-flux-tolerance", args->lbm.flux_tolerance,
                  "... and when the flux through every x plane is within this of their mean")
      ->capture_default_str();
  cmd->add_option("--lbm-max-steps", args->lbm.max_steps, "LBM step limit")->capture_default_str();
  cmd->add_option("--lbm-field", args->field,
                  "write the steady velocity field: PREFIX.vti (ParaView), PREFIX_section.csv and .png (section z = nz/2)");
  cmd->add_flag("--lbm-periodic-sides", args->lbm.periodic_sides,
               "LBM: y and z periodic too (a periodic sample, e.g. a sphere array); default: bounce-back walls there");
  cmd->add_option("--lbm-wall-spheres", args->wall_spheres,
                  "sphere CSV (x,y,z,r in the image's voxel box) whose union is the image's solid: the LBM bounces back at "
                  "their surfaces (interpolated, Bouzidi et al. 2001) instead of halfway between voxels");
  cmd->add_option("--lbm-precision", args->precision, "LBM populations: single (stored as deviations from rest) or double")
      ->check(CLI::IsMember({"single", "double"}))
      ->capture_default_str();
  cmd->add_option("--correlation-range", args->correlation_range, "largest r of S2 (voxels)")->capture_default_str()->check(CLI::Range(1, 100000));
  cmd->callback([args, &exit_code] {
    const double t0 = wall_seconds();
    const std::set<std::string> only = parse_property_list(args->only, "--only");
    args->lbm.single_precision = args->precision == "single";
    if (!args->wall_spheres.empty()) args->lbm.wall_spheres = read_spheres_csv(args->wall_spheres);
    args->lbm.validate();
    const meshing::VoxelImage image = args->image.read();
    if (porosity(image) == 0.0)
      throw InputError(fmt::format("{}: image has no pore voxels: there is no pore space to measure", args->image.path));
    nlohmann::json json = run_info();
    json["image"] = {{"path", args->image.path}, {"dims", image.dims}, {"voxel_size_m", image.voxel_size_m},
                     {"pore", "every voxel that is not solid"}};
    MeasureOptions measure;
    measure.only = only;
    measure.correlation_range = args->correlation_range;
    measure.lbm = args->lbm;
    measure.field_prefix = args->field;
    json["properties"] = measure_properties(image, measure);
    json["wall_s"] = wall_seconds() - t0;
    write_json(args->out, json);
    std::cout << fmt::format("{}: {} x {} x {}, descriptors in {:.2f} s -> {}\n", args->image.path, image.nx(), image.ny(),
                             image.nz(), wall_seconds() - t0, args->out);
    exit_code = kExitOk;
    const nlohmann::json& lbm = json["properties"].value("lbm", nlohmann::json::object());
    if (lbm.contains("converged") && !lbm["converged"].get<bool>()) {
      // The other descriptors stand; the permeability does not: said on the terminal, in the JSON and by the exit.
      std::cerr << fmt::format("demfem properties: the LBM did not converge in {} steps (k changed by {:.2e} per {} steps, "
                               "plane fluxes differ by {:.2e}): permeability_voxel2 is not a steady-state value; "
                               "raise --lbm-max-steps\n",
                               lbm["steps"].get<std::size_t>(), lbm["relative_change"].get<double>(),
                               lbm["check_every"].get<std::size_t>(), lbm["flux_nonuniformity"].get<double>());
      exit_code = kExitRunFailed;
    }
  });
}

}  // namespace demfem::properties
