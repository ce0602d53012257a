// `demfem dem`: uniaxial compression of a sphere model (issue 3, DESIGN.md §4).
#include "demfem/dem/cli.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "demfem/common/bond_network.hpp"
#include "demfem/common/case_table.hpp"
#include "demfem/common/cli_checks.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/common/sphere_csv.hpp"
#include "demfem/dem/compression.hpp"
#include "demfem/dem/parameters.hpp"
#include "demfem/properties/cli.hpp"
#include "demfem/properties/deformed_states.hpp"

namespace demfem::dem {
namespace {

struct DemOptions {
  std::string spheres, network, case_file, points, out, restart;
  std::vector<std::string> overrides;
  double strain_to = 0;
  std::vector<double> record_strains;
  std::vector<double> property_strains;  // --properties: the states whose pore space is measured after the run
  std::string property_list;
  properties::VoxelizeOptions voxelize;
  long long checkpoint_every = 0;
  int threads = 0;
  bool quiet = false;
};

int run_dem(const DemOptions& o) {
#ifdef _OPENMP
  if (o.threads > 0) omp_set_num_threads(cap_threads(o.threads));
#endif
  CompressionRequest request;
  request.spheres = read_spheres_csv(o.spheres);
  if (!o.network.empty()) request.network = read_bond_network_csv(o.network, request.spheres.size());
  const std::optional<CaseDocument> case_document =
      o.case_file.empty() ? std::nullopt : std::optional<CaseDocument>(std::in_place, o.case_file);
  if (case_document) read_dem_table(request.params, *case_document);
  apply_overrides(request.params, o.overrides);
  request.target_strain = o.strain_to;
  request.record_strains = o.record_strains;
  // The measured states are recorded states: every check of --properties before the first step.
  properties::DeformedStatesRequest pore_space;
  pore_space.measure.only = properties::parse_property_list(o.property_list, "--properties-only");
  pore_space.measure.lbm.validate();
  pore_space.voxelize = o.voxelize;
  pore_space.voxelize.validate();
  for (const double s : o.property_strains) {
    if (!std::isfinite(s) || s < 0 || s > o.strain_to)
      throw InputError(fmt::format("--properties strain {} is not a strain from 0 to --strain-to {}", s, o.strain_to));
    request.record_strains.push_back(s);
  }
  if (!o.points.empty()) {
    request.control_points = read_control_points(o.points);
  } else if (case_document) {  // the case's [points] table (DESIGN.md §2)
    for (const CasePoint& p : read_case_points(*case_document)) {
      request.control_points.push_back({p.xyz[0], p.xyz[1], p.xyz[2]});
      request.control_point_names.push_back(p.id);
    }
  }
  request.out_dir = o.out;
  request.progress = !o.quiet;

  CompressionRun run(request);
  if (!o.restart.empty()) run.restore(o.restart);
  const std::string checkpoint = o.out + "/checkpoint.bin";
  try {
    while (!run.run(o.checkpoint_every > 0 ? o.checkpoint_every : -1)) run.save_checkpoint(checkpoint);
  } catch (const RunError&) {
    run.discard_new_frames();  // a blow-up: no frame of it is left to read as a result
    throw;
  }
  if (o.checkpoint_every > 0) run.save_checkpoint(checkpoint);
  run.write_outputs();
  std::vector<double> lbm_not_converged;
  if (!o.property_strains.empty()) {
    pore_space.dem_dir = o.out;
    pore_space.strains = o.property_strains;
    pore_space.out_dir = o.out + "/properties";
    lbm_not_converged = properties::measure_deformed_states(pore_space).lbm_not_converged;
  }
  const auto summary = run.summary();
  fmt::print(
      "dem: {} spheres, {} bonds, {} steps (dt {:.4g}), strain {:.4g}, stress {:.6g}, modulus {}, "
      "quasi-static index {}; wrote {}\n",
      summary["spheres"].get<std::size_t>(), summary["bonds"].get<std::size_t>(), summary["steps"].get<long long>(),
      run.system().time_step(), run.strain(), run.rows().back().stress_zz, summary["modulus"]["value"].dump(),
      summary["quasi_static_index"]["max_in_modulus_window"].dump(), o.out);
  if (!lbm_not_converged.empty()) {
    // The DEM and the other descriptors stand; those permeabilities do not (as `demfem properties` says it).
    std::cerr << fmt::format("demfem dem: the LBM did not converge at strain(s) {}: their permeability_voxel2 is not a "
                             "steady-state value (properties/properties.json)\n",
                             fmt::join(lbm_not_converged, ", "));
    return kExitRunFailed;
  }
  return kExitOk;
}

}  // namespace

void add_commands(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<DemOptions>();
  CLI::App* dem =
      app.add_subcommand("dem", "Bonded-particle DEM: compress a sphere model between walls (DESIGN.md §4)");
  dem->add_option("spheres", options->spheres, "sphere model CSV (x,y,z,r; voxel units)")->required();
  dem->add_option("--network", options->network,
                  "the solid's bonds and plate faces for this sphere model (written by demfem spheres --network); "
                  "needed unless --set bond_rule=surface_gap");
  dem->add_option("--case", options->case_file, "case TOML; DEM parameters come from its [dem] table");
  std::string keys;
  for (const std::string& k : parameter_keys()) keys += (keys.empty() ? "" : ", ") + k;
  dem->add_option("--set", options->overrides, "override a DEM parameter, key=value (keys: " + keys + ")")
      ->allow_extra_args(false);  // one assignment per --set, so a following positional is never taken for one
  dem->add_option("--strain-to", options->strain_to, "target axial strain (compression positive)")->required();
  dem->add_option("--record-strains", options->record_strains,
                  "strains at which control points and frames are recorded")
      ->delimiter(',');
  dem->add_option("--properties", options->property_strains,
                  "after the run, voxelise the states at these strains (and 0) and measure their pore space as demfem "
                  "properties does: OUT/properties/ (issue 16)")
      ->delimiter(',');
  dem->add_option("--properties-only", options->property_list,
                  "with --properties: a comma-separated subset of porosity, specific_surface_area, characteristic_lengths, "
                  "lacunarity, fractal_dimension, succolarity, permeability");
  properties::add_voxelize_options(dem, options->voxelize);
  dem->add_option("--lbm-walls", options->voxelize.walls_at_spheres,
                  "with --properties: halfway (the LBM's walls between voxels, the paper's) or spheres (at the states' sphere "
                  "surfaces; needs --voxel-rule centre)")
      ->transform(CLI::CheckedTransformer(std::map<std::string, bool>{{"halfway", false}, {"spheres", true}}))
      ->default_str("halfway");
  dem->add_option("--points", options->points,
                  "control points CSV (x,y,z; voxel coordinates); default: the case's [points]");
  dem->add_option("--out", options->out, "output directory")->required();
  dem->add_option("--checkpoint-every", options->checkpoint_every, "write OUT/checkpoint.bin every N steps");
  dem->add_option("--restart", options->restart, "continue from a checkpoint written by the same command");
  dem->add_option("--threads", options->threads, "OpenMP threads (default: OMP_NUM_THREADS; at most the processors)")
      ->check(kPositiveCount);
  dem->add_flag("--quiet", options->quiet, "no progress on the terminal");
  dem->callback([options, &exit_code] { exit_code = run_dem(*options); });
}

}  // namespace demfem::dem
