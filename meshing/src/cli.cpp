// `demfem generate | convert | spheres | sweep-spheres`.
#include "demfem/meshing/cli.hpp"

#include <cstdlib>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/common/cli_checks.hpp"
#include "demfem/common/data_files.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/common/sphere_csv.hpp"
#include "demfem/meshing/generators.hpp"
#include "demfem/meshing/image_cli.hpp"
#include "demfem/meshing/solid_cleaning.hpp"
#include "demfem/meshing/solid_network.hpp"
#include "demfem/meshing/sphere_report.hpp"

namespace demfem::meshing {
namespace {

void add_generate(CLI::App& app, int& exit_code) {
  struct Args {
    std::string lattice, out, sites_csv;
    int size = 100;
    FccRadii fcc;
    BccRadii bcc;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("generate", "make the FCC or BCC validation lattice (paper §4.1, §4.2)");
  cmd->add_option("LATTICE", args->lattice, "fcc or bcc")->required()->check(CLI::IsMember({"fcc", "bcc"}));
  cmd->add_option("--size", args->size, "unit-cell edge in voxels")->capture_default_str();
  cmd->add_option("--out", args->out, "output image (.mhd, .raw or .vti)")->required();
  cmd->add_option("--sites", args->sites_csv, "also write the lattice spheres as x,y,z,r CSV");
  cmd->add_option("--fcc-corner", args->fcc.corner, "FCC corner radius / a")->capture_default_str();
  cmd->add_option("--fcc-top-bottom", args->fcc.top_bottom_face, "FCC top/bottom face-centre radius / a")->capture_default_str();
  cmd->add_option("--fcc-side", args->fcc.side_face, "FCC side face-centre radius / a")->capture_default_str();
  cmd->add_option("--bcc-corner", args->bcc.corner, "BCC corner radius / a")->capture_default_str();
  cmd->add_option("--bcc-centre", args->bcc.centre, "BCC body-centre radius / a")->capture_default_str();
  cmd->callback([args, &exit_code] {
    const bool fcc = args->lattice == "fcc";
    const std::vector<Sphere> sites = fcc ? fcc_sites(args->size, args->fcc) : bcc_sites(args->size, args->bcc);
    const std::vector<std::string> kinds = fcc ? fcc_site_kinds(args->size) : bcc_site_kinds(args->size);
    const VoxelImage image = rasterize_lattice(sites, args->size);
    write_image(args->out, image);
    if (!args->sites_csv.empty()) write_spheres_csv(args->sites_csv, sites);
    std::cout << fmt::format("{} {}^3: solid fraction {:.4f}\n", args->lattice, args->size, 1.0 - image.porosity());
    for (const SitePair& p : lattice_pairs(sites, kinds)) {
      std::cout << fmt::format("  {:4} centre distance {:8.3f}  surface gap {:8.3f}", p.kind, p.centre_distance, p.surface_gap);
      if (p.affine_contact_strain >= 0) std::cout << fmt::format("  closes at strain {:.4f} (affine estimate)", p.affine_contact_strain);
      std::cout << "\n";
    }
    exit_code = kExitOk;
  });
}

void add_convert(CLI::App& app, int& exit_code) {
  struct Args {
    ImageArgs image;
    std::string out;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("convert", "read an image, choose the solid phase, write .mhd/.raw/.vti");
  add_image_options(cmd, args->image);
  cmd->add_option("--out", args->out, "output image (.mhd, .raw or .vti)")->required();
  cmd->callback([args, &exit_code] {
    const VoxelImage image = args->image.read();
    write_image(args->out, image);
    std::cout << fmt::format("{}: {}x{}x{}, porosity {:.5f} -> {}\n", args->image.path, image.nx(), image.ny(), image.nz(),
                             image.porosity(), args->out);
    exit_code = kExitOk;
  });
}

void add_spheres(CLI::App& app, int& exit_code) {
  struct Args {
    ImageArgs image;
    SphereModelParams params;
    double r_max = 0, r_min = 0;
    bool outside_solid = false;
    bool clean = false;
    bool automatic = false;
    double budget = kAutoSpheresPerSolidVoxel;
    FidelityOptions fidelity;
    std::string out, stats, vtp, network;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("spheres", "image -> overlapping-sphere model (paper §2.2, Algorithm 1)");
  add_image_options(cmd, args->image);
  cmd->add_option("--eps", args->params.eps, "relaxation ε >= 0")->capture_default_str();
  cmd->add_option("--rmax", args->r_max, "largest sphere radius (cut to k + 0.5)");
  cmd->add_option("--rmin", args->r_min, "drop kept spheres with r < RMIN");
  cmd->add_flag("--auto", args->automatic,
                "choose eps, R_max and R_min: eps 1, R_min 1 and the finest R_max within the sphere budget (issue 13)");
  cmd->add_option("--auto-budget", args->budget, "spheres per solid voxel that --auto may use")->capture_default_str();
  cmd->add_flag("--outside-solid", args->outside_solid, "treat the region outside the image as solid");
  cmd->add_flag("--clean", args->clean,
                "keep only the solid that connects the loaded faces z = 0 and z = nz (the rule both models share)");
  cmd->add_option("--mc-samples", args->fidelity.mc_samples, "Monte Carlo points for the volume loss")
      ->check(kPositiveCount)
      ->capture_default_str();
  cmd->add_option("--seed", args->fidelity.seed, "Monte Carlo seed")->capture_default_str();
  cmd->add_option("--out", args->out, "sphere CSV (x,y,z,r in voxel units)")->required();
  cmd->add_option("--stats", args->stats, "statistics JSON");
  cmd->add_option("--vtp", args->vtp, "ParaView point set with radii");
  cmd->add_option("--network", args->network,
                  "bond network CSV: the solid's necks between the spheres and their faces on the loaded planes "
                  "(the bonds of demfem dem --network)");
  cmd->callback([args, &exit_code, cmd] {
    SphereModelParams params = args->params;
    if (cmd->count("--rmax")) params.r_max = args->r_max;
    if (cmd->count("--rmin")) params.r_min = args->r_min;
    params.outside = args->outside_solid ? OutsideIs::kSolid : OutsideIs::kVoid;
    if (args->automatic && (cmd->count("--eps") || cmd->count("--rmax") || cmd->count("--rmin")))
      throw InputError("--auto chooses eps, R_max and R_min itself: give either --auto or those");
    params.validate();
    for (const auto& [option, path] : {std::pair<const char*, const std::string&>{"--out", args->out}, {"--network", args->network},
                                       {"--stats", args->stats}, {"--vtp", args->vtp}})
      check_output_file(option, path);
    VoxelImage image = args->image.read();
    nlohmann::json cleaning;
    if (args->clean) {
      CleanedSolid cleaned = args->image.clean(image);
      cleaning = to_json(cleaned.report);
      image = std::move(cleaned.image);
    }
    nlohmann::json choice;
    if (args->automatic) {
      const AutoSphereChoice chosen = choose_sphere_model(image, args->budget, params.outside);
      params = chosen.params;
      choice = {{"spheres", chosen.spheres}, {"budget", chosen.budget}, {"within_budget", chosen.within_budget}};
      for (const auto& [r_max, count] : chosen.candidates)
        choice["candidates"].push_back({{"r_max", r_max > 0 ? nlohmann::json(r_max) : nlohmann::json(nullptr)}, {"spheres", count}});
      std::cout << fmt::format("--auto: eps {}, R_max {}, R_min {} ({} spheres; the budget {}{})\n", params.eps,
                               params.r_max ? fmt::format("{}", *params.r_max) : "none", *params.r_min, chosen.spheres,
                               chosen.budget, chosen.within_budget ? "" : " is below even the coarsest model");
    }
    const SphereRun run = run_sphere_model(image, params, args->fidelity);
    write_spheres_csv(args->out, run.spheres);
    nlohmann::json network_stats;
    if (!args->network.empty()) {
      const SolidPartition partition = partition_solid(image, run.spheres);
      const BondNetwork network = solid_network(image, partition);
      write_bond_network_csv(args->network, network);
      network_stats = network_report(image, run.spheres, partition, network);
    }
    if (!args->stats.empty()) {
      nlohmann::json stats = sphere_stats_json(image, params, args->fidelity, run);
      if (args->clean) stats["solid_cleaning"] = cleaning;
      if (!choice.is_null()) stats["auto"] = choice;
      if (!network_stats.is_null()) stats["bond_network"] = network_stats;
      write_json(args->stats, stats);
    }
    if (!args->vtp.empty()) write_spheres_vtp(args->vtp, run.spheres);
    std::cout << fmt::format(
        "{} solid voxels -> {} spheres (eps {}), volume loss {:.4f} ± {:.4f}, IoU {:.4f}, {:.3f} s model + {:.3f} s fidelity\n",
        run.model.n_initial, run.model.kept.size(), params.eps, run.volume_loss.value, run.volume_loss.standard_error,
        run.agreement.iou, run.model_wall_s, run.fidelity_wall_s);
    exit_code = kExitOk;
  });
}

void add_sweep(CLI::App& app, int& exit_code) {
  struct Args {
    ImageArgs image;
    SweepSpec spec = SweepSpec::paper_defaults();
    std::string out_dir;
    bool no_plots = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("sweep-spheres", "sphere counts, radius histograms and volume loss over ε, R_max, R_min (paper Figs 5-15)");
  add_image_options(cmd, args->image);
  cmd->add_option("--eps", args->spec.eps, "ε values")->delimiter(',')->capture_default_str();
  cmd->add_option("--rmax", args->spec.r_max, "R_max values")->delimiter(',')->capture_default_str();
  cmd->add_option("--rmin", args->spec.r_min, "R_min values (0 = none)")->delimiter(',')->capture_default_str();
  cmd->add_option("--mc-samples", args->spec.fidelity.mc_samples, "Monte Carlo points per model")
      ->check(kPositiveCount)
      ->capture_default_str();
  cmd->add_option("--seed", args->spec.fidelity.seed, "Monte Carlo seed")->capture_default_str();
  cmd->add_option("--out", args->out_dir, "output folder (sweep.csv, sweep.json, PNG plots)")->required();
  cmd->add_flag("--no-plots", args->no_plots, "write the CSV only");
  cmd->callback([args, &exit_code] {
    const VoxelImage image = args->image.read();
    ensure_directory(args->out_dir);
    const std::string csv = args->out_dir + "/sweep.csv";
    const double t0 = wall_seconds();
    run_sphere_sweep(image, args->spec, csv);
    nlohmann::json info = {{"image", args->image.path},        {"eps", args->spec.eps},
                           {"r_max", args->spec.r_max},         {"r_min", args->spec.r_min},
                           {"mc_samples", args->spec.fidelity.mc_samples}, {"seed", args->spec.fidelity.seed},
                           {"wall_s", wall_seconds() - t0},     {"run", run_info()}};
    write_json(args->out_dir + "/sweep.json", info);
    if (!args->no_plots) draw_plot("plot_sweep.py", {csv, args->out_dir});
    std::cout << "sweep written to " << args->out_dir << "\n";
    exit_code = kExitOk;
  });
}

}  // namespace

void add_commands(CLI::App& app, int& exit_code) {
  add_generate(app, exit_code);
  add_convert(app, exit_code);
  add_spheres(app, exit_code);
  add_sweep(app, exit_code);
}

}  // namespace demfem::meshing
