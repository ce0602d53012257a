// `demfem mesh IMAGE ... --out mesh.msh [--vtu mesh.vtu] [--stats mesh.json]` (issue 4), and the
// `[mesh]` table of case files.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "demfem/common/case_table.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/meshing/image_cli.hpp"
#include "demfem/meshing/image_mesher.hpp"
#include "demfem/meshing/solid_cleaning.hpp"
#include "demfem/meshing/tets_cli.hpp"

namespace demfem::meshing {

void read_mesh_table(ImageMeshOptions& options, const CaseDocument& document) {
  const toml::table* table = document.table("mesh");
  if (!table) return;
  try {
    TableReader r(*table, "mesh");
    using Options = ImageMeshOptions;
    for (const auto& [key, field] : {std::pair{"facet_size", &Options::facet_size},
                                     {"facet_distance", &Options::facet_distance},
                                     {"facet_angle", &Options::facet_angle_deg},
                                     {"cell_size", &Options::cell_size},
                                     {"cell_radius_edge_ratio", &Options::cell_radius_edge_ratio},
                                     {"edge_size", &Options::edge_size},
                                     {"smoothing_sigma", &Options::smoothing_sigma},
                                     {"sliver_bound", &Options::sliver_bound_deg},
                                     {"optimiser_time_limit", &Options::optimiser_time_limit_s}})
      options.*field = r.number(key, options.*field);
    for (const auto& [key, field] : {std::pair{"protect_box_features", &Options::protect_box_features},
                                     {"perturb", &Options::perturb},
                                     {"exude", &Options::exude}})
      options.*field = r.boolean(key, options.*field);
    options.seed = static_cast<unsigned>(r.integer("seed", options.seed, 0, 4294967295LL));
    options.plane_tolerance = require_positive("mesh.plane_tolerance", r.number("plane_tolerance", options.plane_tolerance));
    r.reject_unknown();
  } catch (const InputError& e) {
    throw InputError(fmt::format("case {}: {}", document.path(), e.what()));
  }
}

void load_mesh_options(ImageMeshOptions& options, const std::string& case_path) {
  read_mesh_table(options, CaseDocument(case_path));
}

void add_tets_commands(CLI::App& app, int& exit_code) {
  struct Args {
    ImageArgs image;
    std::string case_path, out, vtu, stats;
    ImageMeshOptions options;
    double msh_version = 4.1;
    bool msh_ascii = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("mesh", kMeshCommandSummary);
  add_image_options(cmd, args->image);
  cmd->add_option("--case", args->case_path, "case file whose [mesh] table sets the defaults below");
  cmd->add_option("--out", args->out, "gmsh mesh (.msh)")->required();
  cmd->add_option("--vtu", args->vtu, "also write the mesh for ParaView");
  cmd->add_option("--stats", args->stats, "mesh statistics JSON");
  cmd->add_option("--msh-version", args->msh_version, "MSH format version (4.1 or 2.2)")->capture_default_str();
  cmd->add_flag("--msh-ascii", args->msh_ascii, "write ASCII .msh (for readers without binary support; 5x slower to read)");
  // Explicit options override the case file, so they are applied after it in the callback.
  struct Overrides {
    double facet_size = 0, facet_distance = 0, cell_size = 0, smoothing_sigma = 0;
    unsigned seed = 0;
  };
  auto over = std::make_shared<Overrides>();
  auto* facet_size = cmd->add_option("--facet-size", over->facet_size, "surface facet size (voxels)");
  auto* facet_distance = cmd->add_option("--facet-distance", over->facet_distance, "surface approximation distance (voxels)");
  auto* cell_size = cmd->add_option("--cell-size", over->cell_size, "tetrahedron size (voxels)");
  auto* smoothing = cmd->add_option("--smoothing-sigma", over->smoothing_sigma, "Gaussian smoothing of the solid indicator (voxels)");
  auto* seed = cmd->add_option("--seed", over->seed, "random seed of the mesher");
  auto* no_features = cmd->add_flag("--no-box-features", "do not protect the box edges and face contours");
  cmd->callback([args, over, &exit_code, facet_size, facet_distance, cell_size, smoothing, seed, no_features] {
    const double t0 = wall_seconds();
    if (!args->case_path.empty()) load_mesh_options(args->options, args->case_path);
    ImageMeshOptions& o = args->options;
    if (facet_size->count()) o.facet_size = over->facet_size;
    if (facet_distance->count()) o.facet_distance = over->facet_distance;
    if (cell_size->count()) o.cell_size = over->cell_size;
    if (smoothing->count()) o.smoothing_sigma = over->smoothing_sigma;
    if (seed->count()) o.seed = over->seed;
    if (no_features->count()) o.protect_box_features = false;
    if (args->msh_version != 4.1 && args->msh_version != 2.2) throw InputError("--msh-version must be 4.1 or 2.2");

    const VoxelImage image = args->image.read();
    const CleanedSolid cleaned = args->image.clean(image);
    ImageMeshReport report;
    const TetMesh mesh = mesh_image(cleaned.image, o, &report);
    write_msh(args->out, mesh, args->msh_version, !args->msh_ascii);
    if (!args->vtu.empty()) write_mesh_vtu(args->vtu, mesh);
    const auto& q = report.quality;
    std::cout << fmt::format(
        "{}: {}x{}x{} -> {} vertices, {} tets, dihedral min {:.2f} mean {:.1f} deg, volume {:.1f} ({:.4f} of the voxel "
        "volume), top area {:.1f}, {:.2f} s -> {}\n",
        args->image.path, image.nx(), image.ny(), image.nz(), q.vertices, q.tets, q.min_dihedral_deg, q.mean_dihedral_deg,
        q.volume, report.volume_ratio, q.top_area, report.wall_s, args->out);
    if (!args->stats.empty()) {
      nlohmann::json json = run_info();
      json["CGAL"] = cgal_version();
      json["image"] = {{"path", args->image.path}, {"dims", image.dims}, {"solid_voxels", image.count_solid()}};
      json["solid_cleaning"] = to_json(cleaned.report);
      json["options"] = to_json(o);
      json["mesh"] = to_json(report);
      json["box"] = {{"lo", mesh.box.lo}, {"hi", mesh.box.hi}};
      json["wall_s"] = wall_seconds() - t0;
      write_json(args->stats, json);
    }
    exit_code = kExitOk;
  });
}

}  // namespace demfem::meshing
