#include "pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>

#include <fmt/format.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/dem/compression.hpp"
#include "demfem/dem/parameters.hpp"
#include "demfem/fem/case_table.hpp"
#include "demfem/fem/elasticity.hpp"
#include "demfem/fem/mpi.hpp"
#include "demfem/meshing/image_mesher.hpp"
#include "demfem/meshing/solid_cleaning.hpp"
#include "demfem/meshing/sphere_report.hpp"
#include "demfem/validation/case.hpp"
#include "demfem/validation/compare.hpp"
#include "demfem/validation/resolved_case.hpp"

namespace demfem::validation {
namespace {

/// Monte Carlo volume loss of the sphere model in validation runs: 1e6 points (s.e. ~1e-4 here).
const meshing::FidelityOptions kFidelity{1'000'000, 1};

/// Voxel centres of the solid on the section plane, subsampled to about 120 x 120 points.
std::vector<std::array<double, 3>> section_samples(const meshing::VoxelImage& solid, const SectionSpec& section) {
  const int a = section.axis, u = (a + 1) % 3, v = (a + 2) % 3;
  const double position = section.position >= 0 ? section.position : 0.5 * double(solid.dims[a]);
  const std::int64_t layer = std::min<std::int64_t>(solid.dims[a] - 1, std::int64_t(std::floor(position)));
  const std::int64_t stride = std::max<std::int64_t>(1, (std::max(solid.dims[u], solid.dims[v]) + 119) / 120);
  std::vector<std::array<double, 3>> out;
  for (std::int64_t j = 0; j < solid.dims[v]; j += stride)
    for (std::int64_t i = 0; i < solid.dims[u]; i += stride) {
      std::int64_t c[3];
      c[a] = layer, c[u] = i, c[v] = j;
      if (solid.solid(c[0], c[1], c[2])) out.push_back({c[0] + 0.5, c[1] + 0.5, c[2] + 0.5});
    }
  return out;
}

/// The strains drawn in section_uz.png: the paper's 0.02, 0.04, 0.1 when present, else the last three.
std::vector<std::size_t> section_strains(const std::vector<double>& strains) {
  std::vector<std::size_t> picked;
  for (double wanted : {0.02, 0.04, 0.1})
    for (std::size_t s = 0; s < strains.size(); ++s)
      if (std::abs(strains[s] - wanted) < 1e-12) picked.push_back(s);
  if (picked.size() == 3) return picked;
  picked.clear();
  for (std::size_t s = strains.size() > 3 ? strains.size() - 3 : 0; s < strains.size(); ++s)
    if (strains[s] > 0) picked.push_back(s);
  return picked;
}

struct DemOutcome {
  std::vector<std::vector<std::array<double, 3>>> u;  // [point][strain]
  double contact_onset_strain = -1;
  nlohmann::json summary;
};

DemOutcome run_dem(const Case& c, const std::string& resolved, const std::vector<Sphere>& spheres,
                   const std::vector<std::array<double, 3>>& points, const meshing::Dims& dims, const std::string& out_dir) {
  dem::CompressionRequest request;
  request.spheres = spheres;
  dem::load_case_parameters(request.params, resolved);
  // Both models are loaded between the planes z = 0 and z = nz of the image box (DESIGN.md §2, §5);
  // wall contacts present at the start carry no force, so this does not preload the sample.
  request.params.compression.bottom_wall = 0.0;
  request.params.compression.top_wall = double(dims[2]);
  request.target_strain = c.loading.strains.back();
  for (double s : c.loading.strains)
    if (s > 0) request.record_strains.push_back(s);
  for (const auto& p : points) request.control_points.push_back({p[0], p[1], p[2]});
  request.out_dir = out_dir;
  request.progress = true;
  dem::CompressionRun run(request);
  run.run();
  run.write_outputs();

  DemOutcome outcome;
  outcome.u.assign(points.size(), std::vector<std::array<double, 3>>(c.loading.strains.size(), {0, 0, 0}));
  for (const dem::PointRecord& record : run.point_records()) {
    const auto& strains = c.loading.strains;
    const auto it = std::find_if(strains.begin(), strains.end(), [&](double s) { return std::abs(s - record.strain) < 1e-9; });
    if (it == strains.end()) continue;
    outcome.u[std::size_t(record.point)][std::size_t(it - strains.begin())] = {record.displacement.x, record.displacement.y,
                                                                               record.displacement.z};
  }
  // DEM contact onset: the first recorded state with a contact that is not an initial bond.
  for (const dem::StressStrainRow& row : run.rows())
    if (row.contacts > 0) {
      outcome.contact_onset_strain = row.strain;
      break;
    }
  outcome.summary = run.summary();
  return outcome;
}

}  // namespace

int validate_case(const ValidateOptions& options) {
  const bool root = fem::MpiSession::rank() == 0;
  const double t_start = wall_seconds();
#ifdef _OPENMP
  if (options.threads > 0) omp_set_num_threads(options.threads);
#endif
  const std::string out = options.out_dir;
  const std::string resolved = out + "/case.resolved.toml";
  nlohmann::json stage_s;
  if (root) {
    ensure_directory(out);
    write_resolved_case(options.case_path, options.quick, options.overrides, resolved);
  }
  fem::on_root_then_share([] {});  // the resolved case exists before any rank reads it
  const Case c = load_case(resolved);
  const std::vector<double>& strains = c.loading.strains;
  // The FEM has clamped plates; the DEM's walls are frictionless planes only, so a clamped
  // comparison would set two different boundary conditions against each other.
  if (c.loading.boundary != "roller")
    throw InputError("loading.boundary = \"" + c.loading.boundary + "\": the DEM has roller (frictionless) plates only so far");

  // One cleaned solid for both models (DESIGN.md §5).
  meshing::VoxelImage solid;
  meshing::SolidCleaningReport cleaning;
  std::vector<ResolvedPoint> resolved_points;
  std::vector<std::array<double, 3>> samples;
  meshing::SphereRun spheres;
  DemOutcome dem_outcome;
  meshing::TetMesh mesh;
  meshing::ImageMeshReport mesh_report;
  meshing::ImageMeshOptions mesh_options;
  fem::on_root_then_share([&] {
    double t = wall_seconds();
    meshing::CleanedSolid cleaned = meshing::clean_solid(case_image(c));
    solid = std::move(cleaned.image);
    cleaning = cleaned.report;
    resolved_points = resolve_points(c.points, solid);
    samples = section_samples(solid, c.section);
    for (const ResolvedPoint& p : resolved_points)
      if (p.moved)
        std::cout << fmt::format("note: point {} ({}, {}, {}) lies in pore; moved {:.2f} voxels to the nearest solid voxel\n",
                                 p.point.id, p.requested[0], p.requested[1], p.requested[2], p.moved_by);
    stage_s["image"] = wall_seconds() - t;

    t = wall_seconds();
    spheres = meshing::run_sphere_model(solid, c.spheres, kFidelity);
    stage_s["spheres"] = wall_seconds() - t;
    std::cout << fmt::format("spheres: {} from {} solid voxels, volume loss {:.4f}\n", spheres.spheres.size(),
                             solid.count_solid(), spheres.volume_loss.value);

    std::vector<std::array<double, 3>> all_points;
    for (const ResolvedPoint& p : resolved_points) all_points.push_back(p.point.xyz);
    all_points.insert(all_points.end(), samples.begin(), samples.end());
    t = wall_seconds();
    dem_outcome = run_dem(c, resolved, spheres.spheres, all_points, solid.dims, out + "/dem");
    stage_s["dem"] = wall_seconds() - t;

    t = wall_seconds();
    meshing::load_mesh_options(mesh_options, resolved);
    mesh = meshing::mesh_image(solid, mesh_options, &mesh_report);
    stage_s["mesh"] = wall_seconds() - t;
  });
  fem::broadcast_mesh(mesh);

  // FEM at the same strains and points (every rank).
  double t = wall_seconds();
  fem::Problem problem;
  bool vtu = true;
  fem::load_fem_table(resolved, problem, vtu);
  problem.loading = fem::loading_from_name(c.loading.boundary);
  problem.strains.clear();
  for (double s : strains)
    if (s > 0) problem.strains.push_back(s);
  if (problem.strains.empty()) throw InputError("loading.strains needs at least one strain above 0");
  for (const ResolvedPoint& p : resolved_points) problem.points.push_back(p.point.xyz);
  problem.points.insert(problem.points.end(), samples.begin(), samples.end());
  fem::broadcast_points(problem.points);
  if (vtu) problem.vtu_directory = out + "/fem";
  const fem::Result fem_result = fem::solve(mesh, problem);
  stage_s["fem"] = wall_seconds() - t;
  if (!root) return kExitOk;

  // Compare at the control points.
  PointDisplacements dem_u, fem_u;
  for (PointDisplacements* d : {&dem_u, &fem_u}) {
    d->strains = strains;
    for (const ResolvedPoint& p : resolved_points) {
      d->ids.push_back(p.point.id);
      d->xyz.push_back(p.point.xyz);
    }
  }
  const std::size_t n_points = resolved_points.size();
  // FEM displacements per point (control points, then section samples) at every strain; the FEM
  // solved only the strains above 0, and strain 0 is the undeformed state.
  std::vector<std::vector<std::array<double, 3>>> fem_all(fem_result.points.size(),
                                                          std::vector<std::array<double, 3>>(strains.size(), {0, 0, 0}));
  for (std::size_t point = 0; point < fem_all.size(); ++point)
    for (std::size_t s = 0, k = 0; s < strains.size(); ++s)
      if (strains[s] > 0) fem_all[point][s] = fem_result.points[point].displacement[k++];
  dem_u.u.assign(dem_outcome.u.begin(), dem_outcome.u.begin() + std::ptrdiff_t(n_points));
  fem_u.u.assign(fem_all.begin(), fem_all.begin() + std::ptrdiff_t(n_points));
  // The pre-contact window ends at the geometry's predicted contact strain where the case has one
  // (the lattices): the DEM's first new contact is often a pair of neighbouring spheres of the same
  // body whose gap is just above the bonding gap, which says nothing about the designed gaps.
  double window_end = dem_outcome.contact_onset_strain;
  if (!c.geometry.predicted_contact_strain.empty()) {
    window_end = std::numeric_limits<double>::infinity();
    for (const auto& [pair, strain] : c.geometry.predicted_contact_strain) window_end = std::min(window_end, strain);
  }
  Metrics metrics = compare(dem_u, fem_u, window_end);
  metrics.contact_onset_strain = dem_outcome.contact_onset_strain;
  write_displacements_csv(out + "/displacements.csv", dem_u, fem_u);

  // Cross-section of u_z, DEM above FEM.
  {
    std::ofstream section(out + "/section_uz.csv");
    section << "model,strain,x,y,z,uz\n";
    for (std::size_t s : section_strains(strains)) {
      for (std::size_t q = 0; q < samples.size(); ++q) {
        const auto& x = samples[q];
        section << fmt::format("DEM,{},{},{},{},{}\n", strains[s], x[0], x[1], x[2], dem_outcome.u[n_points + q][s][2]);
      }
      for (std::size_t q = 0; q < samples.size(); ++q) {
        const auto& x = samples[q];
        section << fmt::format("FEM,{},{},{},{},{}\n", strains[s], x[0], x[1], x[2], fem_all[n_points + q][s][2]);
      }
    }
  }

  const Tolerances& tol = c.tolerances;
  const bool judged_any = tol.pre_contact_rel_rms_uz >= 0 || tol.rel_rms_uz >= 0 || tol.max_abs_uz >= 0;
  bool pass = true;
  nlohmann::json judged = nlohmann::json::object();
  auto judge = [&](const char* name, double value, double limit) {
    if (limit < 0) return;
    judged[name] = {{"value", value}, {"limit", limit}, {"pass", value <= limit}};
    pass = pass && value <= limit;
  };
  judge("pre_contact_rel_rms_uz", metrics.pre_contact_rel_rms_uz, tol.pre_contact_rel_rms_uz);
  judge("rel_rms_uz", metrics.rel_rms_uz, tol.rel_rms_uz);
  judge("max_abs_uz", metrics.max_abs_uz, tol.max_abs_uz);

  nlohmann::json moved = nlohmann::json::array();
  for (const ResolvedPoint& p : resolved_points)
    if (p.moved) moved.push_back({{"id", p.point.id}, {"requested", p.requested}, {"used", p.point.xyz}, {"moved_by", p.moved_by}});
  const nlohmann::json fem_json = fem::to_json(fem_result);
  nlohmann::json summary;
  summary["case"] = c.name;
  summary["pass"] = judged_any ? nlohmann::json(pass) : nlohmann::json(nullptr);
  summary["pre_contact_window_end"] = window_end;
  summary["quick"] = options.quick;
  summary["dem"] = {{"spheres", spheres.spheres.size()},
                    {"bonds", dem_outcome.summary["bonds"]},
                    {"steps", dem_outcome.summary["steps"]},
                    {"wall_s", dem_outcome.summary["wall_s"]},
                    {"volume_loss", spheres.volume_loss.value},
                    {"quasi_static_index", dem_outcome.summary["quasi_static_index"]}};
  summary["fem"] = {{"cells", fem_result.cells},
                    {"dofs", fem_result.dofs},
                    {"degree", fem_result.degree},
                    {"iterations", fem_result.iterations},
                    {"effective_modulus", fem_result.effective_modulus},
                    {"wall_s", fem_result.wall_s}};
  summary["metrics"] = to_json(metrics);
  summary["predicted_contact_strain"] = c.geometry.predicted_contact_strain;
  summary["points"] = points_json(dem_u, fem_u);
  summary["points_moved_from_pore"] = moved;
  summary["tolerances"] = judged;
  summary["solid_cleaning"] = meshing::to_json(cleaning);
  summary["mesh"] = meshing::to_json(mesh_report);
  summary["versions"] = fem_json.value("versions", nlohmann::json::object());
  summary["versions"]["demfem"] = demfem_version();
  summary["stage_wall_s"] = stage_s;
  summary["wall_s"] = wall_seconds() - t_start;
  write_json(out + "/summary.json", summary);
  nlohmann::json run = run_info();
  run["case_file"] = options.case_path;
  run["resolved_case"] = resolved;
  run["overrides"] = options.overrides;
  run["dem"] = dem_outcome.summary;
  run["fem"] = fem_json;
  run["spheres"] = meshing::sphere_stats_json(solid, c.spheres, kFidelity, spheres);
  run["mesh_options"] = meshing::to_json(mesh_options);
  run["stage_wall_s"] = stage_s;
  write_json(out + "/run.json", run);

  const std::string plot = fmt::format("/usr/bin/python3 '{}/plot_validation.py' '{}'", DEMFEM_SCRIPTS_DIR, out);
  if (std::system(plot.c_str()) != 0) throw RunError("plotting failed: " + plot);

  std::cout << fmt::format("\n{}: DEM {} spheres, {} steps | FEM {} cells, {} DoFs (P{})\n", c.name, spheres.spheres.size(),
                           dem_outcome.summary["steps"].get<long long>(), fem_result.cells, fem_result.dofs, fem_result.degree);
  std::cout << fmt::format("{:>6} {:>8} {:>10} {:>10}\n", "point", "strain", "DEM u_z", "FEM u_z");
  for (std::size_t p = 0; p < n_points; ++p)
    std::cout << fmt::format("{:>6} {:>8.4f} {:>10.4f} {:>10.4f}\n", dem_u.ids[p], strains.back(), dem_u.u[p].back()[2],
                             fem_u.u[p].back()[2]);
  std::cout << fmt::format("rel. RMS u_z {:.4f} (pre-contact {:.4f} over {} strains), max |diff| {:.4f} voxels, DEM contact onset {}\n",
                           metrics.rel_rms_uz, metrics.pre_contact_rel_rms_uz, metrics.pre_contact_strains, metrics.max_abs_uz,
                           metrics.contact_onset_strain < 0 ? std::string("none") : fmt::format("{:.4f}", metrics.contact_onset_strain));
  std::cout << (!judged_any ? "NOT JUDGED (the case has no [tolerances])" : pass ? "PASS" : "OUTSIDE TOLERANCE") << " -> " << out
            << "\n";
  return pass ? kExitOk : kExitOutsideTolerance;
}

}  // namespace demfem::validation
