// `demfem fem MESH.msh|IMAGE --case CASE.toml --strains ... --points ... --out DIR` (issue 4), and
// a case's `[points]`, `[fem]` (case_table.cpp) and `[mesh]` tables, read from one CaseDocument. No deal.II header here.
#include "demfem/fem/cli.hpp"

#include <mpi.h>

#include <iostream>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "demfem/common/case_table.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/fem/case_table.hpp"
#include "demfem/fem/elasticity.hpp"
#include "demfem/fem/mpi.hpp"
#include "demfem/meshing/image_cli.hpp"
#include "demfem/meshing/image_mesher.hpp"
#include "demfem/meshing/solid_cleaning.hpp"

namespace demfem::fem {
namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

}  // namespace

void add_commands(CLI::App& app, int& exit_code) {
  struct Args {
    std::string input, case_path, out;
    meshing::ImageArgs image;
    std::vector<double> strains;
    std::vector<std::string> points;
    int degree = 0;
    std::string boundary, preconditioner;
    bool no_vtu = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("fem", kFemCommandSummary);
  cmd->add_option("INPUT", args->input, "gmsh mesh (.msh) or voxel image (cleaned and meshed with the case's [mesh])")->required();
  cmd->add_option("--case", args->case_path, "case file: [fem] (degree, boundary, young_modulus, poisson_ratio, strains, ...), [points], [mesh]");
  cmd->add_option("--strains", args->strains, "strain levels, positive in compression (default: case, else 0.01)")->delimiter(',');
  cmd->add_option("--points", args->points, "control points x,y,z (voxel units); default: the case's [points]");
  cmd->add_option("--degree", args->degree, "FE degree 1 or 2 (default: case, else 2)");
  cmd->add_option("--bc", args->boundary, "roller or clamped (default: case, else roller)");
  cmd->add_option("--preconditioner", args->preconditioner, "gamg or mumps (default: case, else gamg)");
  cmd->add_flag("--no-vtu", args->no_vtu, "skip the ParaView output");
  cmd->add_option("--out", args->out, "output directory (fem.json, fem.pvd, fem_NNN.vtu)")->required();
  cmd->add_option("--dims", args->image.dims, "NX NY NZ for a headerless .raw image")->expected(3);
  cmd->add_option("--solid", args->image.solid_values, "image values that are solid")->delimiter(',');
  cmd->add_option("--threshold", args->image.threshold, "image value >= T is solid");
  cmd->callback([args, &exit_code] {
    int argc = 1;
    char name[] = "demfem";
    char* argv_storage[] = {name, nullptr};
    char** argv = argv_storage;
    MpiSession session(argc, argv);
    const bool root = MpiSession::rank() == 0;
    const double t0 = wall_seconds();

    Problem problem;
    std::vector<CasePoint> points;
    bool vtu = true;
    const std::optional<CaseDocument> case_document =
        args->case_path.empty() ? std::nullopt : std::optional<CaseDocument>(std::in_place, args->case_path);
    if (case_document) {
      points = read_case_points(*case_document);
      read_fem_table(*case_document, problem, vtu);
    }
    if (!args->strains.empty()) problem.strains = args->strains;
    if (args->degree != 0) problem.degree = args->degree;
    if (!args->boundary.empty()) problem.loading = loading_from_name(args->boundary);
    if (!args->preconditioner.empty()) problem.solver.preconditioner = args->preconditioner;
    if (args->no_vtu) vtu = false;
    if (!args->points.empty()) {
      points.clear();
      for (std::size_t i = 0; i < args->points.size(); ++i) {
        double x, y, z;
        char tail;
        if (std::sscanf(args->points[i].c_str(), "%lf,%lf,%lf%c", &x, &y, &z, &tail) != 3)
          throw InputError(fmt::format("--points: '{}' is not x,y,z", args->points[i]));
        points.push_back({fmt::format("P{}", i + 1), {x, y, z}});
      }
    }
    for (const auto& p : points) problem.points.push_back(p.xyz);
    if (vtu) problem.vtu_directory = args->out;

    meshing::TetMesh mesh;
    nlohmann::json mesh_json;
    double mesh_s = 0;
    on_root_then_share([&] {
      const double t = wall_seconds();
      if (ends_with(args->input, ".msh")) {
        meshing::MeshCleanup cleanup;
        mesh = meshing::read_msh(args->input, meshing::FinalizeOptions{}, &cleanup);
        mesh_json = {{"source", args->input}, {"cleanup", meshing::to_json(cleanup)}};
      } else {
        args->image.path = args->input;
        const meshing::CleanedSolid cleaned = args->image.clean(args->image.read());
        meshing::ImageMeshOptions options;
        if (case_document) meshing::read_mesh_table(options, *case_document);
        meshing::ImageMeshReport report;
        mesh = meshing::mesh_image(cleaned.image, options, &report);
        mesh_json = {{"source", args->input},
                     {"solid_cleaning", meshing::to_json(cleaned.report)},
                     {"options", meshing::to_json(options)},
                     {"mesher", meshing::to_json(report)}};
      }
      mesh_s = wall_seconds() - t;
    });
    broadcast_mesh(mesh);
    on_root_then_share([&] { ensure_directory(args->out); });  // once the input has been read and meshed

    const Result result = solve(mesh, problem);
    if (root) {
      nlohmann::json json = run_info();
      json.update(to_json(result));
      json["versions"]["CGAL"] = meshing::cgal_version();
      json["mesh"] = mesh_json;
      json["mesh"]["quality"] = meshing::to_json(meshing::mesh_quality(mesh));
      json["stage_s"]["mesh_s"] = mesh_s;
      json["wall_s"] = wall_seconds() - t0;
      for (std::size_t i = 0; i < points.size(); ++i) json["points"][i]["id"] = points[i].id;
      write_json(args->out + "/fem.json", json);
      std::cout << fmt::format("fem: {} cells, {} DoFs (P{}, {}), {} ranks: {} iterations, E_eff = {:.6g} ({:.6f} E), {:.2f} s -> {}\n",
                               result.cells, result.dofs, result.degree, loading_name(result.loading), result.ranks,
                               result.iterations, result.effective_modulus,
                               result.effective_modulus / result.material.young_modulus, wall_seconds() - t0, args->out);
    }
    exit_code = kExitOk;
  });
}

}  // namespace demfem::fem
