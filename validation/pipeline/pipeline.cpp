#include "pipeline.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <functional>
#include <thread>
#include <utility>
#include <fstream>
#include <iostream>

#include <fmt/format.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "demfem/common/data_files.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/dem/parameters.hpp"
#include "demfem/fem/mpi.hpp"
#include "demfem/meshing/sphere_report.hpp"
#include "properties_stage.hpp"
#include "stages.hpp"

namespace demfem::validation {
namespace {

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

/// section_uz.csv: u_z on the section plane, DEM above FEM.
void write_section_csv(const std::string& path, const Case& c, const PointDisplacements& dem, const PointDisplacements& fem) {
  std::ofstream section(path);
  if (!section) throw RunError("cannot write " + path);
  section << "model,strain,x,y,z,uz\n";
  for (std::size_t s : section_strains(c.loading.strains))
    for (const auto& [model, u] : {std::pair{"DEM", &dem}, std::pair{"FEM", &fem}})
      for (std::size_t q = 0; q < u->xyz.size(); ++q) {
        const auto& x = u->xyz[q];
        section << fmt::format("{},{},{},{},{},{}\n", model, c.loading.strains[s], x[0], x[1], x[2], u->u[q][s][2]);
      }
}

/// DEM micro-moduli that reproduce the FEM's effective modulus. Scaling every DEM modulus by one factor
/// scales every force and, with the loading rate and time step both set from the stiffness and the damping
/// given as critical ratios, leaves the quasi-static displacement history unchanged: the calibration is
/// exact, and the displacement comparison does not depend on it (DESIGN.md §5 note).
nlohmann::json modulus_calibration(const DemModelRun& dem, const dem::DemParameters& dem_parameters, double fem_modulus) {
  nlohmann::json j;
  j["fem_effective_modulus"] = fem_modulus;
  if (!std::isfinite(dem.effective_modulus) || dem.effective_modulus <= 0) {
    j["dem_effective_modulus"] = nullptr;
    j["note"] = "the DEM modulus window was not covered or carried no stress; no calibration";
    return j;
  }
  const double scale = fem_modulus / dem.effective_modulus;
  j["dem_effective_modulus"] = dem.effective_modulus;
  j["stiffness_scale"] = scale;
  j["calibrated_moduli"] = nlohmann::json::object();
  const nlohmann::json parameters = dem::to_json(dem_parameters);
  for (const std::string& key : dem::modulus_keys(dem_parameters)) j["calibrated_moduli"][key] = scale * parameters[key].get<double>();
  j["note"] = "every DEM modulus times stiffness_scale gives E_eff(DEM) = E_eff(FEM) with unchanged displacements";
  return j;
}

/// The strain at which the FEM's deformed solid first penetrates itself (null: not up to the last strain).
nlohmann::json self_contact_json(const FemModelRun& fem) {
  nlohmann::json j = {{"surface_triangles", fem.surface_triangles}, {"wall_s", fem.self_contact_s}};
  if (!fem.self_contact) {
    j["strain"] = nullptr;
    return j;
  }
  const meshing::SelfContact& contact = *fem.self_contact;
  j["strain"] = contact.strain;
  j["kind"] = contact.kind == meshing::SelfContact::Kind::kVertexTriangle ? "vertex-triangle" : "edge-edge";
  j["reference_points"] = contact.reference_points;
  j["deformed_point"] = contact.deformed_point;
  j["note"] = "beyond this strain the linear FEM solution penetrates itself; the DEM forms a contact instead";
  return j;
}

/// Work on a thread of its own; wait() joins it and re-throws its exception.
class BackgroundTask {
 public:
  BackgroundTask() = default;
  BackgroundTask(const BackgroundTask&) = delete;
  BackgroundTask& operator=(const BackgroundTask&) = delete;
  ~BackgroundTask() {
    if (thread_.joinable()) thread_.join();
  }
  void start(std::function<void()> work) {
    thread_ = std::thread([this, work = std::move(work)] {
      try {
        work();
      } catch (...) {
        error_ = std::current_exception();
      }
    });
  }
  void wait() {
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  std::thread thread_;
  std::exception_ptr error_;
};


/// The models compared at the control points and on the section plane (rank 0), and the case's verdict.
struct Comparison {
  PointDisplacements dem_u, fem_u;
  Metrics metrics, section_metrics;
  double window_end = -1;
  bool has_tolerances = false;  // the case has [tolerances]
  bool judged = false;          // ... and its reference converged, so a verdict is given
  bool pass = true;
  nlohmann::json limits = nlohmann::json::object();  // each judged figure with its limit
};

/// Compares the models (rank 0: writes displacements.csv and section_uz.csv) and judges the figures the case's
/// [tolerances] name; every rank learns whether a verdict is given.
Comparison compare_models(const RunCase& c, const Sample& sample, const DemModelRun& dem, const FemModelRun& fem,
                          bool reference_converged, const std::string& out) {
  Comparison r;
  const Tolerances& tol = c.tolerances;
  r.has_tolerances = tol.pre_contact_rel_rms_uz >= 0 || tol.rel_rms_uz >= 0 || tol.max_abs_uz >= 0;
  r.judged = r.has_tolerances && reference_converged;
  if (fem::MpiSession::rank() != 0) return r;
  r.dem_u = control_point_displacements(c, sample, dem.u);
  r.fem_u = control_point_displacements(c, sample, fem.u);
  r.window_end = pre_contact_window_end(c, dem.pore_closing_strain, fem.self_contact ? fem.self_contact->strain : -1);
  r.metrics = compare(r.dem_u, r.fem_u, r.window_end);
  r.metrics.contact_onset_strain = dem.pore_closing_strain;
  const PointDisplacements dem_section = section_point_displacements(c, sample, dem.u);
  const PointDisplacements fem_section = section_point_displacements(c, sample, fem.u);
  if (!sample.section_points.empty()) {
    r.section_metrics = compare(dem_section, fem_section, r.window_end);
    r.section_metrics.contact_onset_strain = dem.pore_closing_strain;
  }
  write_displacements_csv(out + "/displacements.csv", r.dem_u, r.fem_u);
  write_section_csv(out + "/section_uz.csv", c, dem_section, fem_section);
  const auto judge = [&](const char* name, double value, double limit) {
    if (limit < 0) return;
    r.limits[name] = {{"value", value}, {"limit", limit}, {"pass", value <= limit}};
    r.pass = r.pass && value <= limit;
  };
  judge("pre_contact_rel_rms_uz", r.metrics.pre_contact_rel_rms_uz, tol.pre_contact_rel_rms_uz);
  judge("rel_rms_uz", r.metrics.rel_rms_uz, tol.rel_rms_uz);
  judge("max_abs_uz", r.metrics.max_abs_uz, tol.max_abs_uz);
  return r;
}

/// Where the DEM is outside tolerance (or --split asks), the FEM on the union of its spheres says how much of
/// the discrepancy is the sphere model's geometry and how much the bond network's mechanics (issue 13 item 3).
/// Bonds on the solid's necks take their sections and the plates' faces from the voxel solid itself, so until
/// pores close the DEM's geometry is that solid and there is nothing to split off. Collective.
nlohmann::json split_discrepancy(const ValidateOptions& options, const RunCase& c, const Sample& sample, const DemModelRun& dem,
                                 const Comparison& comparison, nlohmann::json& stage_s) {
  const bool root = fem::MpiSession::rank() == 0;
  const bool wanted = options.split || (comparison.judged && !comparison.pass);
  const bool neck_bonds = root && c.dem.engine.bond_rule == dem::BondRule::kSolidNeck;
  if (fem::broadcast_flag(wanted && !neck_bonds)) {
    const double t_split = wall_seconds();
    nlohmann::json split = sphere_union_split(c, sample, dem, comparison.dem_u, comparison.fem_u, comparison.window_end);
    stage_s["split"] = wall_seconds() - t_split;
    return split;
  }
  if (neck_bonds && wanted)
    return {{"applies", false},
            {"reason", "bond_rule = solid_neck: the bonds' sections and the plates' faces are the voxel solid's own, so the "
                       "DEM's geometry is the voxel solid and the whole discrepancy is the bond network's (its cells: "
                       "spheres.r_max, spheres.auto_spheres_per_solid_voxel)"}};
  return nullptr;
}

std::string verdict_text(const Comparison& r) {
  return !r.has_tolerances ? "not judged: the case has no [tolerances]"
         : !r.judged       ? "not judged: reference not converged"
         : r.pass          ? "pass"
                           : "outside tolerance";
}

/// summary.json (DESIGN.md §6).
nlohmann::json validation_summary(const ValidateOptions& options, const RunCase& c, const Sample& sample, const DemModelRun& dem,
                                  const nlohmann::json& sphere_model, const FemModelRun& fem, const nlohmann::json& reference_error,
                                  const Comparison& r, const nlohmann::json& split) {
  nlohmann::json moved = nlohmann::json::array();
  for (const ResolvedPoint& p : sample.control_points)
    if (p.moved)
      moved.push_back({{"id", p.point.id},
                       {"requested", p.requested},
                       {"reason", moved_reason(p)},
                       {"used", p.point.xyz},
                       {"moved_by", p.moved_by},
                       {"depth", p.depth}});
  nlohmann::json summary;
  summary["case"] = c.name;
  summary["pass"] = r.judged ? nlohmann::json(r.pass) : nlohmann::json(nullptr);
  summary["verdict"] = verdict_text(r);
  summary["pre_contact_window_end"] = r.window_end;
  summary["solid_fraction"] = double(sample.solid.count_solid()) / double(sample.solid.size());
  summary["quick"] = options.quick;
  summary["dem"] = {{"spheres", dem.spheres},
                    {"sphere_model", sphere_model},
                    {"bonds", dem.bonds},
                    {"steps", dem.steps},
                    {"wall_s", dem.summary["wall_s"]},
                    {"volume_loss", dem.volume_loss},
                    {"first_contact_strain", dem.summary["first_contact_strain"]},
                    {"pore_closing_contact_strain", dem.summary["pore_closing_contact_strain"]},
                    {"pore_closing_contact", dem.summary["pore_closing_contact"]},
                    {"quasi_static_index", dem.summary["quasi_static_index"]},
                    {"records", dem.summary["records"]},
                    {"records_not_in_equilibrium", dem.summary["records_not_in_equilibrium"]},
                    {"bond_network", dem.sphere_stats.value("bond_network", nlohmann::json(nullptr))}};
  summary["fem"] = {{"cells", fem.result.cells},
                    {"dofs", fem.result.dofs},
                    {"degree", fem.result.degree},
                    {"iterations", fem.result.iterations},
                    {"effective_modulus", fem.result.effective_modulus},
                    {"wall_s", fem.result.wall_s},
                    {"discretisation_error", reference_error},
                    {"vtu_mesh_scale", 1.0},
                    {"self_contact", self_contact_json(fem)}};
  summary["modulus"] = modulus_calibration(dem, c.dem, fem.result.effective_modulus);
  summary["metrics"] = to_json(r.metrics);
  // The same figures over the section plane's solid voxels: a field where the control points are a sample of
  // four, so a point in a thin feature does not decide what the user reads about the whole model.
  summary["section_metrics"] = sample.section_points.empty() ? nlohmann::json(nullptr) : to_json(r.section_metrics);
  if (!sample.section_points.empty()) summary["section_metrics"]["points"] = sample.section_points.size();
  summary["split"] = split;
  summary["predicted_contact_strain"] = c.geometry.predicted_contact_strain;
  summary["points"] = points_json(r.dem_u, r.fem_u);
  summary["points_moved_from_pore"] = moved;
  summary["points_clearance"] = control_point_clearance(c);
  summary["tolerances"] = r.limits;
  summary["solid_cleaning"] = meshing::to_json(sample.cleaning);
  summary["mesh"] = meshing::to_json(fem.mesh_report);
  summary["versions"] = fem::to_json(fem.result).value("versions", nlohmann::json::object());
  summary["versions"]["demfem"] = demfem_version();
  return summary;
}

/// The run's report on the terminal.
void print_report(const RunCase& c, const DemModelRun& dem, const FemModelRun& fem, const ReferenceSearch& search,
                  const nlohmann::json& reference_error, const Comparison& r, const nlohmann::json& summary,
                  std::size_t section_points, const std::string& out) {
  const Metrics& metrics = r.metrics;
  std::cout << fmt::format("\n{}: DEM {} spheres, {} steps | FEM {} cells, {} DoFs (P{})\n", c.name, dem.spheres,
                           dem.steps, fem.result.cells, fem.result.dofs, fem.result.degree);
  std::cout << fmt::format("{:>6} {:>8} {:>10} {:>10}\n", "point", "strain", "DEM u_z", "FEM u_z");
  for (std::size_t p = 0; p < r.dem_u.ids.size(); ++p)
    std::cout << fmt::format("{:>6} {:>8.4f} {:>10.4f} {:>10.4f}\n", r.dem_u.ids[p], c.loading.strains.back(),
                             r.dem_u.u[p].back()[2], r.fem_u.u[p].back()[2]);
  std::cout << fmt::format("rel. RMS u_z {:.4f} (pre-contact {:.4f} over {} strains), max |diff| {:.4f} voxels, DEM pore-closing contact {}\n",
                           metrics.rel_rms_uz, metrics.pre_contact_rel_rms_uz, metrics.pre_contact_strains, metrics.max_abs_uz,
                           metrics.contact_onset_strain < 0 ? std::string("none") : fmt::format("{:.4f}", metrics.contact_onset_strain));
  if (section_points > 0)
    std::cout << fmt::format("section plane ({} solid voxels): rel. RMS u_z {:.4f} (pre-contact {:.4f})\n", section_points,
                             r.section_metrics.rel_rms_uz, r.section_metrics.pre_contact_rel_rms_uz);
  std::cout << fmt::format("FEM self-contact (solid penetrates itself) at strain {}\n",
                           fem.self_contact ? fmt::format("{:.4f}", fem.self_contact->strain) : std::string("none up to the last strain"));
  if (!reference_error.is_null())
    std::cout << fmt::format("FEM reference (mesh sizes x{:.3g}, {} DoFs) error estimate: rel. RMS u_z {:.4f}{}{}\n",
                             reference_error["reference_mesh_scale"].get<double>(), fem.result.dofs,
                             reference_error["rel_rms_uz"].get<double>(),
                             reference_error.contains("converged")
                                 ? fmt::format(" ({} a tenth of the tolerance, {:.4f})",
                                               reference_error["converged"].get<bool>() ? "within" : "NOT within",
                                               reference_error["limit"].get<double>())
                                 : std::string(),
                             search.stopped_by.empty() ? std::string() : "; refinement stopped: " + search.stopped_by);
  const nlohmann::json& split = summary["split"];
  if (split.is_object() && split.contains("reason"))
    std::cout << "split: " << split["reason"].get<std::string>() << "\n";
  else if (split.is_object())
    std::cout << (split.contains("error") ? fmt::format("split: no FEM on the union of the spheres ({})\n", split["error"].get<std::string>())
                                          : fmt::format("split (FEM on the union of the spheres, IoU {:.3f} with the solid): geometry {:.4f} "
                                                        "(pre-contact {:.4f}), bond network {:.4f} (pre-contact {:.4f})\n",
                                                        split["union_iou"].get<double>(), split["geometry_rel_rms_uz"].get<double>(),
                                                        split["geometry_pre_contact_rel_rms_uz"].get<double>(),
                                                        split["network_rel_rms_uz"].get<double>(),
                                                        split["network_pre_contact_rel_rms_uz"].get<double>()));
  if (summary["modulus"].contains("stiffness_scale"))
    std::cout << fmt::format("E_eff: FEM {:.4g} Pa, DEM {:.4g} Pa -> DEM moduli x {:.4g} to match\n", fem.result.effective_modulus,
                             dem.effective_modulus, summary["modulus"]["stiffness_scale"].get<double>());
  std::cout << (!r.has_tolerances ? "NOT JUDGED (the case has no [tolerances])"
                : !r.judged       ? "NOT JUDGED: the FEM reference is not converged within the case's budget"
                : r.pass          ? "PASS"
                                  : "OUTSIDE TOLERANCE")
            << " -> " << out << "\n";
}

}  // namespace

int validate_case(const ValidateOptions& options) {
  const bool root = fem::MpiSession::rank() == 0;
  const double t_start = wall_seconds();
  const std::string& out = options.out_dir;
  const RunCase c = resolve_case(options);
  if (c.fracture.enabled) return validate_fracture(options, c, t_start);
  const std::vector<double>& strains = c.loading.strains;
  nlohmann::json stage_s;

  // One cleaned solid for both models (DESIGN.md §5).
  Sample sample;
  fem::on_root_then_share([&] {
    const double t = wall_seconds();
    sample = prepare_sample(c);
    stage_s["image"] = wall_seconds() - t;
  });

  // The DEM runs on rank 0 in its own thread while every rank meshes and solves the FEM: the two models
  // share nothing but the sample, so a run takes the time of the slower one, not of both. The DEM gets
  // every core but the one rank 0's FEM uses until the FEM is done, then all of them, unless --threads says otherwise.
  DemModelRun dem;
  nlohmann::json sphere_model;  // what the sphere model is and why (case_sphere_model)
  BackgroundTask dem_task;
  const double predicted_window = pre_contact_window_end(c, -1);
  const double dem_window = predicted_window < 0 ? strains.back() : predicted_window;
  std::atomic<bool> fem_done{false};
  if (root)
    dem_task.start([&] {
      DemThreads threads;
#ifdef _OPENMP
      if (options.threads > 0) {
        omp_set_num_threads(options.threads);
      } else {
        // Other ranks wait for rank 0 at its next collective call (MPI waits busily), so they keep their cores.
        const int procs = omp_get_num_procs(), others = fem::MpiSession::size() - 1;
        threads = {&fem_done, std::max(1, procs - 1 - others), std::max(1, procs - others)};
      }
#endif
      dem = run_dem_model(c, case_sphere_model(c, sample, sphere_model), sample, out + "/dem", dem_window, threads);
    });

  // FEM at the same strains and points (every rank), then the reference's own error, refined until it is
  // converged to a tenth of the tolerance or the case's budget runs out (search_reference).
  FemModelRun case_mesh_fem = solve_fem_model(c, mesh_sample(sample, scaled_mesh_options(c, 1.0)), 0,
                                              sample.evaluation_points(), out + "/fem", /*find_self_contact=*/true);
  stage_s["mesh"] = case_mesh_fem.mesh_s;
  stage_s["fem"] = case_mesh_fem.fem_s;
  const double t_search = wall_seconds();
  const ReferenceSearch search = search_reference(c, sample, std::move(case_mesh_fem));
  if (search.checked) stage_s["reference_check"] = wall_seconds() - t_search;
  const FemModelRun& fem = search.fem();
  fem_done = true;
  fem::on_root_then_share([&] { dem_task.wait(); });  // a DEM error reaches every rank
  stage_s["spheres"] = dem.spheres_s;
  stage_s["dem"] = dem.dem_s;

  const Comparison comparison = compare_models(c, sample, dem, fem, search.converged, out);
  const nlohmann::json split = split_discrepancy(options, c, sample, dem, comparison, stage_s);
  if (!root) return kExitOk;
  nlohmann::json pore_properties;
  if (c.properties.enabled) {
    const double t_properties = wall_seconds();
    pore_properties = measure_deformed_states(c, sample, out);
    stage_s["properties"] = wall_seconds() - t_properties;
  }

  // The reference must be converged to a tenth of the tolerance it judges (issue 5 §2, issue 13 item 2).
  const nlohmann::json reference_error = to_json(search, c);
  nlohmann::json summary = validation_summary(options, c, sample, dem, sphere_model, fem, reference_error, comparison, split);
  if (c.properties.enabled) summary["properties"] = pore_properties;
  summary["stage_wall_s"] = stage_s;
  summary["stages_note"] = "spheres + dem run on their own thread while mesh, fem and reference_check run";
  summary["wall_s"] = wall_seconds() - t_start;
  write_json(out + "/summary.json", summary);
  nlohmann::json run = validate_run_info(options, c.resolved_path);
  run["dem"] = dem.summary;
  run["fem"] = fem::to_json(fem.result);
  run["spheres"] = dem.sphere_stats;
  run["mesh_options"] = meshing::to_json(fem.mesh_options);
  run["stage_wall_s"] = stage_s;
  write_json(out + "/run.json", run);

  draw_plot("plot_validation.py", {out});
  print_report(c, dem, fem, search, reference_error, comparison, summary, sample.section_points.size(), out);
  if (comparison.has_tolerances && !comparison.judged) return kExitNotJudged;
  return comparison.pass ? kExitOk : kExitOutsideTolerance;
}

}  // namespace demfem::validation
