#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>

#include <fmt/format.h>

#include "demfem/common/data_files.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/fem/mpi.hpp"
#include "pipeline.hpp"
#include "stages.hpp"

namespace demfem::validation {
namespace {

/// One model of the sweep and how far it lies from the reference.
struct SweepRow {
  std::string model;  // "DEM" or "FEM"
  std::string label;
  meshing::SphereModelParams spheres;  // DEM
  double mesh_scale = 0;               // FEM
  meshing::ImageMeshOptions mesh;      // FEM
  int degree = 0;                      // FEM
  std::size_t size = 0;                // spheres or DoFs
  std::size_t elements = 0;            // bonds or cells
  double wall_s = 0;
  Metrics metrics;
  bool reference = false;
};

std::string sphere_label(const meshing::SphereModelParams& s) {
  return fmt::format("eps {} r_max {} r_min {}", s.eps, s.r_max ? fmt::format("{}", *s.r_max) : "none",
                     s.r_min ? fmt::format("{}", *s.r_min) : "none");
}

/// The cheapest row of a model kind within `limit` (the case tolerance; a tenth of it for the FEM, which
/// must be converged to serve as a reference), if any.
std::optional<std::size_t> cheapest_within(const std::vector<SweepRow>& rows, const std::string& model, double limit) {
  std::optional<std::size_t> best;
  if (limit < 0) return best;
  for (std::size_t k = 0; k < rows.size(); ++k)
    if (rows[k].model == model && !rows[k].reference && rows[k].metrics.rel_rms_uz <= limit &&
        (!best || rows[k].wall_s < rows[*best].wall_s))
      best = k;
  return best;
}

void write_sweep_csv(const std::string& path, const std::vector<SweepRow>& rows, double dem_limit, double fem_limit) {
  std::ofstream out(path);
  if (!out) throw RunError("cannot write " + path);
  out << "model,label,eps,r_max,r_min,mesh_scale,facet_size,facet_distance,cell_size,degree,size,elements,wall_s,"
         "rel_rms_uz,pre_contact_rel_rms_uz,max_abs_uz,limit,meets_limit,reference\n";
  for (const SweepRow& r : rows) {
    const bool dem = r.model == "DEM";
    const double limit = dem ? dem_limit : fem_limit;
    auto optional = [](const std::optional<double>& v) { return v ? fmt::format("{}", *v) : std::string(); };
    out << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{:.3f},{},{},{},{},{},{}\n", r.model, r.label,
                       dem ? fmt::format("{}", r.spheres.eps) : "", dem ? optional(r.spheres.r_max) : "",
                       dem ? optional(r.spheres.r_min) : "", dem ? "" : fmt::format("{}", r.mesh_scale),
                       dem ? "" : fmt::format("{}", r.mesh.facet_size), dem ? "" : fmt::format("{}", r.mesh.facet_distance),
                       dem ? "" : fmt::format("{}", r.mesh.cell_size), dem ? "" : fmt::format("{}", r.degree), r.size, r.elements,
                       r.wall_s, r.metrics.rel_rms_uz, r.metrics.pre_contact_rel_rms_uz, r.metrics.max_abs_uz,
                       limit < 0 ? "" : fmt::format("{}", limit),
                       limit < 0 || r.reference ? "" : (r.metrics.rel_rms_uz <= limit ? "true" : "false"), r.reference ? "true" : "false");
  }
}

nlohmann::json row_json(const SweepRow& r) {
  return {{"model", r.model}, {"label", r.label}, {"size", r.size}, {"elements", r.elements}, {"wall_s", r.wall_s},
          {"rel_rms_uz", r.metrics.rel_rms_uz}};
}

}  // namespace

int validate_sweep(const ValidateOptions& options) {
  const bool root = fem::MpiSession::rank() == 0;
  const double t_start = wall_seconds();
  const std::string& out = options.out_dir;
  const RunCase c = resolve_case(options);
  refuse_fracture_case(c, "--sweep");
  const SweepSpec& sweep = c.sweep;
  if (root && !sweep.from_table) {
    std::vector<double> eps;
    for (const auto& s : sweep.spheres) eps.push_back(s.eps);
    std::cout << fmt::format("note: the case has no [sweep] table: the default sweep runs (eps {}, mesh scales {}, degrees {})\n",
                             fmt::join(eps, ", "), fmt::join(sweep.mesh_scales, ", "), fmt::join(sweep.degrees, ", "));
  }
  Sample sample;
  fem::on_root_then_share([&] { sample = prepare_sample(c); });
  std::vector<std::array<double, 3>> control_xyz;
  for (const ResolvedPoint& p : sample.control_points) control_xyz.push_back(p.point.xyz);

  // FEM, coarsest first; the finest mesh at the highest degree is the reference.
  std::vector<double> scales = sweep.mesh_scales;
  std::sort(scales.begin(), scales.end(), std::greater<>());
  std::vector<int> degrees = sweep.degrees;
  std::sort(degrees.begin(), degrees.end());
  std::vector<SweepRow> rows;
  std::vector<PointSeries> fem_u;
  const std::size_t runs = scales.size() * degrees.size() + sweep.spheres.size();
  for (double scale : scales) {
    // One mesh for every degree; each run's wall time still counts the meshing it needs.
    const SampleMesh mesh = mesh_sample(sample, scaled_mesh_options(c, scale));
    for (int degree : degrees) {
      if (root) std::cout << fmt::format("sweep {}/{}: FEM P{} at mesh scale {}", rows.size() + 1, runs, degree, scale) << std::endl;
      const FemModelRun fem = solve_fem_model(c, mesh, degree, control_xyz, "");
      SweepRow row;
      row.model = "FEM";
      row.label = fmt::format("P{} mesh x{}", degree, scale);
      row.mesh_scale = scale;
      row.mesh = fem.mesh_options;
      row.degree = degree;
      row.size = fem.result.dofs;
      row.elements = fem.result.cells;
      row.wall_s = fem.wall_s();
      rows.push_back(row);
      fem_u.push_back(fem.u);
    }
  }
  const std::size_t reference = rows.size() - 1;
  rows[reference].reference = true;
  if (!root) return kExitOk;

  const PointDisplacements reference_u = control_point_displacements(c, sample, fem_u[reference]);
  // The reference's own error (issue 13 item 2): Richardson between the two finest meshes at its degree. No
  // model is judged against a reference above a tenth of the tolerance.
  const double dem_limit = c.tolerances.rel_rms_uz;
  const double fem_limit = dem_limit < 0 ? -1 : 0.1 * dem_limit;
  nlohmann::json reference_error = nullptr;
  bool reference_converged = true;
  if (scales.size() >= 2) {
    const std::size_t second = reference - degrees.size();
    const PairError e = pair_error(control_point_displacements(c, sample, fem_u[second]), reference_u,
                                   rows[reference].mesh_scale / rows[second].mesh_scale, c.reference_check.order);
    reference_converged = fem_limit < 0 || e.fine_rel_rms_uz <= fem_limit;
    reference_error = {{"rel_rms_uz", e.fine_rel_rms_uz},
                       {"from", fmt::format("{} against {}", rows[second].label, rows[reference].label)},
                       {"limit", fem_limit < 0 ? nlohmann::json(nullptr) : nlohmann::json(fem_limit)},
                       {"converged", reference_converged}};
  }
  const double predicted_window = pre_contact_window_end(c, -1);
  for (std::size_t k = 0; k < rows.size(); ++k)
    rows[k].metrics = compare(control_point_displacements(c, sample, fem_u[k]), reference_u, predicted_window);
  for (const meshing::SphereModelParams& spheres : sweep.spheres) {
    std::cout << fmt::format("sweep {}/{}: DEM {}", rows.size() + 1, runs, sphere_label(spheres)) << std::endl;
    const DemModelRun dem = run_dem_model(c, spheres, sample, "", predicted_window < 0 ? c.loading.strains.back() : predicted_window);
    SweepRow row;
    row.model = "DEM";
    row.label = sphere_label(spheres);
    row.spheres = spheres;
    row.size = dem.spheres;
    row.elements = dem.bonds;
    row.wall_s = dem.wall_s();
    row.metrics = compare(control_point_displacements(c, sample, dem.u), reference_u,
                          pre_contact_window_end(c, dem.pore_closing_strain));
    rows.push_back(row);
  }

  write_sweep_csv(out + "/sweep.csv", rows, reference_converged ? dem_limit : -1, reference_converged ? fem_limit : -1);
  nlohmann::json summary;
  summary["case"] = c.name;
  summary["quick"] = options.quick;
  summary["reference"] = row_json(rows[reference]);
  summary["reference"]["discretisation_error"] = reference_error;
  summary["verdict"] = reference_converged ? "judged against the reference" : "not judged: reference not converged";
  summary["dem_limit_rel_rms_uz"] = dem_limit < 0 ? nlohmann::json(nullptr) : nlohmann::json(dem_limit);
  summary["fem_limit_rel_rms_uz"] = fem_limit < 0 ? nlohmann::json(nullptr) : nlohmann::json(fem_limit);
  for (const auto& [model, limit] : {std::pair{"DEM", dem_limit}, std::pair{"FEM", fem_limit}}) {
    const std::optional<std::size_t> best = reference_converged ? cheapest_within(rows, model, limit) : std::nullopt;
    summary[std::string("cheapest_") + model] = best ? row_json(rows[*best]) : nlohmann::json(nullptr);
  }
  summary["runs"] = nlohmann::json::array();
  for (const SweepRow& r : rows) summary["runs"].push_back(row_json(r));
  summary["wall_s"] = wall_seconds() - t_start;
  nlohmann::json run = validate_run_info(options, c.resolved_path);
  summary["run"] = run;
  write_json(out + "/sweep.json", summary);

  draw_plot("plot_pareto.py", {out});

  std::cout << fmt::format("\n{} sweep against the reference {} ({} DoFs):\n", c.name, rows[reference].label, rows[reference].size);
  std::cout << fmt::format("{:>5} {:<30} {:>10} {:>9} {:>11}\n", "model", "variant", "size", "wall s", "rel RMS u_z");
  for (const SweepRow& r : rows)
    std::cout << fmt::format("{:>5} {:<30} {:>10} {:>9.1f} {:>11.4f}{}\n", r.model, r.label, r.size, r.wall_s, r.metrics.rel_rms_uz,
                             r.reference ? "  (reference)" : "");
  for (const char* model : {"DEM", "FEM"}) {
    const nlohmann::json& best = summary[std::string("cheapest_") + model];
    std::cout << fmt::format("cheapest {} within {}: {}\n", model, summary[std::string(model) == "DEM" ? "dem_limit_rel_rms_uz" : "fem_limit_rel_rms_uz"].dump(),
                             best.is_null() ? std::string("none") : best["label"].get<std::string>());
  }
  if (!reference_converged) {
    std::cout << fmt::format("NOT JUDGED: the reference's own error, {:.4f}, is above a tenth of the tolerance ({:.4f}); add a "
                             "finer mesh to sweep.mesh_scales\n",
                             reference_error["rel_rms_uz"].get<double>(), fem_limit);
    std::cout << "-> " << out << "/sweep.csv, pareto.png\n";
    return kExitNotJudged;
  }
  std::cout << "-> " << out << "/sweep.csv, pareto.png\n";
  return kExitOk;
}

}  // namespace demfem::validation
