// `validate CASE --stability` (issue 18): where each method stops giving the answer. Every knob that can break a
// method is swept from its safe end towards failure and each value is judged:
//   DEM  time step (a multiple of the stable estimate, up to the first blow-up), loading rate, damping ratio: the
//        control points against the knob's safe end (DESIGN.md §4: "halving the rate must not change control-point
//        displacements by more than the reported tolerance") and every record at rest;
//   DEM  eps: the control points against the FEM reference within the case's tolerance, and a bond path between
//        the plates (beyond it the network no longer spans the sample);
//   FEM  element quality (the mesh without its sliver optimisers at looser radius-edge bounds, charted by the
//        minimum dihedral angle) and degree (P1, P2) on the case's mesh against the finer P2 reference; the strain
//        where the solid first penetrates itself.
// Outputs stability.csv (one row per knob and value), stability.json (per knob the safe range and the first
// failing value with its reason) and stability.png (plot_stability.py).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <optional>

#include <fmt/format.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "demfem/common/data_files.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/fem/mpi.hpp"
#include "pipeline.hpp"
#include "stages.hpp"

namespace demfem::validation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// The largest strain the FEM's self-contact is searched to: past any strain a linear model of a rock serves.
constexpr double kSelfContactSearch = 0.3;
/// The map's DEM records rest to this fraction of its numerical tolerance (dem.hold_tolerance, when tighter).
constexpr double kHoldBelowTolerance = 5;

/// One value of one knob and what it gave.
struct StabilityRow {
  std::string setting;        // the value as a user would set it
  double value = 0;           // the chart's abscissa
  bool reference = false;     // the knob's safe end: the other values are judged against it
  bool case_setting = false;  // the case's own value
  bool fails = false;
  std::string reason;         // why it fails
  double error = kNaN;        // rel. RMS u_z of the control points against the knob's reference
  double quasi_static_index = kNaN;  // DEM: the largest at the records
  long long records_not_at_rest = -1, steps = -1, size = -1;  // size: spheres or DoFs
  double time_step = kNaN, volume_loss = kNaN, wall_s = 0;
  double min_dihedral_deg = kNaN;  // FEM: the mesh's worst tet, its tets below 5 degrees and the CG iterations
  long long slivers = -1, iterations = -1;
};

struct Knob {
  std::string method, name, unit, towards_failure;
  double limit = kNaN;  // of the error
  std::string judged_against;
  std::vector<StabilityRow> rows;  // from the safe end towards failure
};

/// The displacements over the first `count` strains (the DEM runs of the map stop at stability.strain_to).
PointDisplacements first_strains(PointDisplacements d, std::size_t count) {
  d.strains.resize(count);
  for (auto& series : d.u) series.resize(count);
  return d;
}

/// A DEM run of the map: the model run, or why it stopped (a blow-up, a model whose bonds do not reach the plates).
struct DemTrial {
  std::optional<DemModelRun> run;
  std::string error;
  bool refused = false;  // an InputError: the driver or the model refused the value (else a RunError, a blow-up)
};

void fill_dem_row(StabilityRow& row, const DemTrial& trial) {
  if (!trial.run) {
    row.fails = true;
    row.reason = (trial.refused ? "refused: " : "stopped: ") + trial.error;
    return;
  }
  const DemModelRun& d = *trial.run;
  row.quasi_static_index = d.summary["quasi_static_index"]["max_at_records"].get<double>();
  row.records_not_at_rest = d.summary["records_not_in_equilibrium"].get<long long>();
  row.steps = d.steps;
  row.time_step = d.summary["time_step"].get<double>();
  row.size = static_cast<long long>(d.spheres);
  row.volume_loss = d.volume_loss;
  row.wall_s = d.wall_s();
  if (row.records_not_at_rest > 0) {
    row.fails = true;
    row.reason = fmt::format("{} records not at rest within dem.hold_transit_times", row.records_not_at_rest);
  }
}

void fill_fem_row(StabilityRow& row, const FemModelRun& fem, const PointDisplacements& u, const PointDisplacements& reference) {
  row.error = compare(u, reference, -1).rel_rms_uz;
  row.size = static_cast<long long>(fem.result.dofs);
  row.min_dihedral_deg = fem.mesh_report.quality.min_dihedral_deg;
  row.slivers = static_cast<long long>(fem.mesh_report.quality.tets_below_5deg);
  row.iterations = fem.result.iterations;
  row.wall_s = fem.wall_s();
}

/// Judges the rows that ran by their error against the limit.
void judge_errors(Knob& knob) {
  for (StabilityRow& row : knob.rows)
    if (!row.reference && !std::isnan(row.error) && row.error > knob.limit && !row.fails) {
      row.fails = true;
      row.reason = fmt::format("control points {:.3g} (rel. RMS u_z) from {}, above {:.3g}", row.error, knob.judged_against, knob.limit);
    }
}

nlohmann::json knob_json(const Knob& knob) {
  nlohmann::json j = {{"method", knob.method}, {"knob", knob.name}, {"unit", knob.unit}, {"towards_failure", knob.towards_failure},
                      {"judged_against", knob.judged_against},
                      {"limit_rel_rms_uz", std::isnan(knob.limit) ? nlohmann::json(nullptr) : nlohmann::json(knob.limit)}};
  nlohmann::json safe = nlohmann::json::array();
  const auto failing = std::find_if(knob.rows.begin(), knob.rows.end(), [](const StabilityRow& r) { return r.fails; });
  for (auto it = knob.rows.begin(); it != failing; ++it) safe.push_back(it->value);
  j["safe_values"] = safe;
  j["safe_settings"] = nlohmann::json::array();
  for (auto it = knob.rows.begin(); it != failing; ++it) j["safe_settings"].push_back(it->setting);
  j["first_failing"] = failing == knob.rows.end() ? nlohmann::json(nullptr)
                                                   : nlohmann::json{{"value", failing->value}, {"setting", failing->setting},
                                                                    {"reason", failing->reason}};
  const auto own = std::find_if(knob.rows.begin(), knob.rows.end(), [](const StabilityRow& r) { return r.case_setting; });
  j["case_setting"] = own == knob.rows.end() ? nlohmann::json(nullptr)
                                             : nlohmann::json{{"setting", own->setting}, {"safe", own < failing}};
  return j;
}

void write_stability_csv(const std::string& path, const std::vector<Knob>& knobs) {
  std::ofstream out(path);
  if (!out) throw RunError("cannot write " + path);
  out << "method,knob,setting,value,reference,case_setting,status,reason,rel_rms_uz,limit,quasi_static_index,"
         "records_not_at_rest,steps,time_step,volume_loss,min_dihedral_deg,tets_below_5deg,cg_iterations,size,wall_s\n";
  const auto number = [](double v) { return std::isnan(v) ? std::string() : fmt::format("{}", v); };
  const auto count = [](long long v) { return v < 0 ? std::string() : fmt::format("{}", v); };
  for (const Knob& k : knobs)
    for (const StabilityRow& r : k.rows) {
      std::string reason = r.reason;
      std::replace(reason.begin(), reason.end(), '"', '\'');
      out << fmt::format("{},{},\"{}\",{},{},{},{},\"{}\",{},{},{},{},{},{},{},{},{},{},{},{:.3f}\n", k.method, k.name, r.setting,
                         r.value, r.reference, r.case_setting, r.fails ? "fails" : "safe", reason, number(r.error), number(k.limit),
                         number(r.quasi_static_index), count(r.records_not_at_rest), count(r.steps), number(r.time_step),
                         number(r.volume_loss), number(r.min_dihedral_deg), count(r.slivers), count(r.iterations), count(r.size),
                         r.wall_s);
    }
}

/// The sorted, distinct values of a list with `own` added.
std::vector<double> with_value(std::vector<double> values, double own) {
  values.push_back(own);
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  return values;
}

}  // namespace

int validate_stability(const ValidateOptions& options) {
  const bool root = fem::MpiSession::rank() == 0;
  const double t_start = wall_seconds();
  const std::string& out = options.out_dir;
  const RunCase c = resolve_case(options);
  if (c.fracture.enabled)
    throw InputError("--stability maps a DEM-FEM case; a fracture case has its own convergence check (validate it without --stability)");
  const StabilitySpec& spec = c.stability;
  if (root && !spec.from_table) std::cout << "note: the case has no [stability] table: the default knobs run (README, the stability map)\n";
  const double numerical_limit = spec.numerical_tolerance > 0      ? spec.numerical_tolerance
                                 : c.tolerances.rel_rms_uz > 0 ? 0.1 * c.tolerances.rel_rms_uz
                                                                : 0.01;

  // The DEM runs stop at strain_to: the case's strains up to it (at least its first above 0).
  RunCase short_case = c;
  std::vector<double>& strains = short_case.loading.strains;
  const auto beyond = std::find_if(strains.begin(), strains.end(), [&](double s) { return s > spec.strain_to + 1e-12; });
  strains.erase(std::max(beyond, std::find_if(strains.begin(), strains.end(), [](double s) { return s > 0; }) + 1), strains.end());
  const double strain_to = strains.back(), case_strain = c.loading.strains.back();
  // Each variant keeps a loading velocity at the short run's target: its transit times scale with the strain (dem_variant).
  const double case_transit_times = c.dem.compression.loading_transit_times;
  // The records must rest well below the tolerance the map judges: on the FCC, knobs that cannot matter (the time
  // step below its blow-up, the damping of a held record) moved the control points by up to 0.011 at
  // hold_tolerance 0.02 with the holds' dashpots, and by at most 0.003 at 0.002.
  double& hold = short_case.dem.compression.hold_tolerance;
  hold = std::min(hold, numerical_limit / kHoldBelowTolerance);
  if (root && hold < c.dem.compression.hold_tolerance)
    std::cout << fmt::format("note: the map's DEM records rest to dem.hold_tolerance {:g} (the case's: {:g}), a fifth of its tolerance\n",
                             hold, c.dem.compression.hold_tolerance);

  Sample sample;
  fem::on_root_then_share([&] { sample = prepare_sample(c); });
  sample.section_points.clear();  // the map judges the control points
  std::vector<std::array<double, 3>> control_xyz;
  for (const ResolvedPoint& p : sample.control_points) control_xyz.push_back(p.point.xyz);

  // Every variant is checked before the first model runs.
  const auto dem_variant = [&](double factor, double transit_times, double damping) {
    RunCase v = short_case;
    dem::EngineParams& e = v.dem.engine;
    e.time_step = 0;
    e.time_step_safety = factor;
    e.time_step_beyond_estimate = factor > 1;
    e.bonded_linear.normal_damping_ratio = e.bonded_linear.shear_damping_ratio = damping;
    e.contact.of<dem::LinearContactLaw>().normal_damping_ratio = e.contact.of<dem::LinearContactLaw>().shear_damping_ratio = damping;
    v.dem.compression.loading_velocity = 0;
    v.dem.compression.loading_transit_times = transit_times * strain_to / case_strain;
    v.dem.engine.validate();
    v.dem.compression.validate();
    return v;
  };
  const double case_factor = c.dem.engine.time_step > 0 ? 0 : c.dem.engine.time_step_safety;
  const double case_damping = c.dem.engine.bonded_linear.normal_damping_ratio;
  std::vector<double> factors = with_value(spec.time_step_factors, case_factor > 0 ? case_factor : spec.time_step_factors.front());
  std::vector<double> transit = spec.loading_transit_times;
  if (transit.empty())
    for (double f : {0.125, 0.25, 0.5, 1.0, 2.0, 4.0}) transit.push_back(f * case_transit_times);
  transit = with_value(transit, case_transit_times);
  std::reverse(transit.begin(), transit.end());  // slowest first
  std::vector<double> damping = with_value(spec.damping_ratios, case_damping);
  std::reverse(damping.begin(), damping.end());  // most damped first
  const double base_factor = case_factor > 0 ? case_factor : factors.front();
  const auto check = [](const char* key, double value, const std::function<void()>& make) {
    try {
      make();
    } catch (const InputError& e) {
      throw InputError(fmt::format("stability.{}: {} gives {}", key, value, e.what()));
    }
  };
  for (double f : factors) check("time_step_factors", f, [&] { dem_variant(f, case_transit_times, case_damping); });
  for (double t : transit) check("loading_transit_times", t, [&] { dem_variant(base_factor, t, case_damping); });
  for (double b : damping) check("damping_ratios", b, [&] { dem_variant(base_factor, case_transit_times, b); });
  if (c.dem.compression.loading_velocity > 0 && root)
    std::cout << "note: the map sets the loading rate by dem.loading_transit_times; the case's dem.loading_velocity is not used\n";
  if (c.dem.engine.time_step > 0 && root)
    std::cout << "note: the map sets the time step as a multiple of the stable estimate; the case's dem.time_step is not used\n";
  for (int degree : {1, 2}) {
    fem::Problem p = c.fem;
    p.degree = degree;
    fem::check_problem(p);
  }

  std::vector<Knob> knobs;
  // FEM (collective): the reference, the case's mesh at P1 and P2, the looser meshes at the case's degree.
  const std::size_t short_count = strains.size();
  const auto control = [&](const PointSeries& u) { return first_strains(control_point_displacements(c, sample, u), short_count); };
  if (root) std::cout << fmt::format("stability: FEM reference, P2 on the mesh x{}", spec.fem_reference_scale) << std::endl;
  // Linear in the strain, the FEM gives its self-contact at any strain from one solve: searched up to
  // kSelfContactSearch, beyond the case's strains (the extra strain is appended, the earlier ones unchanged).
  RunCase reference_case = c;
  if (reference_case.loading.strains.back() < kSelfContactSearch) {
    reference_case.loading.strains.push_back(kSelfContactSearch);
    reference_case.fem.strains.push_back(kSelfContactSearch);
  }
  const FemModelRun reference_fem = solve_fem_model(
      reference_case, mesh_sample(sample, scaled_mesh_options(c, spec.fem_reference_scale)), 2, control_xyz, "", true);
  const PointDisplacements reference_u = control(reference_fem.u);
  Knob degree{"FEM", "degree", "", "lower", numerical_limit, fmt::format("P2 on the mesh x{}", spec.fem_reference_scale), {}};
  Knob quality{"FEM", "min_dihedral_deg", "degrees", "lower", numerical_limit, degree.judged_against, {}};
  const SampleMesh case_mesh = mesh_sample(sample, scaled_mesh_options(c, 1.0));
  for (int p : {2, 1}) {
    if (root) std::cout << fmt::format("stability: FEM P{} on the case's mesh", p) << std::endl;
    const FemModelRun fem = solve_fem_model(c, case_mesh, p, control_xyz, "");
    StabilityRow row;
    row.setting = fmt::format("P{}", p);
    row.value = p;
    row.case_setting = p == c.fem.degree;
    fill_fem_row(row, fem, control(fem.u), reference_u);
    degree.rows.push_back(row);
    if (p == c.fem.degree) {
      StabilityRow own = row;
      own.setting = fmt::format("the case's mesh (radius-edge {}{})", c.mesh.cell_radius_edge_ratio,
                                c.mesh.perturb || c.mesh.exude ? ", sliver optimisers" : "");
      own.value = own.min_dihedral_deg;
      quality.rows.push_back(own);
    }
  }
  // Without the exuder (the perturber alone), then without either at each radius-edge bound: CGAL's refinement
  // leaves slivers (a radius-edge bound does not exclude them) that the optimisers remove.
  std::vector<std::pair<std::string, meshing::ImageMeshOptions>> meshes;
  {
    meshing::ImageMeshOptions perturbed = scaled_mesh_options(c, 1.0);
    perturbed.perturb = true;
    perturbed.exude = false;
    meshes.emplace_back(fmt::format("radius-edge {}, perturb only", perturbed.cell_radius_edge_ratio), perturbed);
  }
  for (double ratio : spec.radius_edge_ratios) {
    meshing::ImageMeshOptions loose = scaled_mesh_options(c, 1.0);
    loose.cell_radius_edge_ratio = ratio;
    loose.perturb = loose.exude = false;
    meshes.emplace_back(fmt::format("radius-edge {}, no sliver optimisers", ratio), loose);
  }
  for (const auto& [setting, loose] : meshes) {
    if (root) std::cout << fmt::format("stability: FEM P{} on the case's mesh at {}", c.fem.degree, setting) << std::endl;
    StabilityRow row;
    row.setting = setting;
    try {
      const FemModelRun fem = solve_fem_model(c, mesh_sample(sample, loose), 0, control_xyz, "");
      fill_fem_row(row, fem, control(fem.u), reference_u);
      row.value = row.min_dihedral_deg;
    } catch (const RunError& e) {
      row.fails = true;
      row.reason = e.what();
      row.value = 0;
    }
    quality.rows.push_back(row);
  }
  std::stable_sort(quality.rows.begin(), quality.rows.end(), [](const StabilityRow& a, const StabilityRow& b) { return a.value > b.value; });
  Knob contact{"FEM", "strain", "", "higher", kNaN, "the deformed surface (the FEM is linear: u = strain u1)", {}};
  {
    // Safe below the first self-contact (the case's strains up to it), failing at it.
    const std::optional<meshing::SelfContact>& touch = reference_fem.self_contact;
    StabilityRow safe;
    safe.value = touch ? touch->strain : kSelfContactSearch;
    safe.setting = touch ? fmt::format("below strain {:.4g}", safe.value) : fmt::format("up to strain {:g} (no self-contact)", safe.value);
    contact.rows.push_back(safe);
    if (touch) {
      StabilityRow row;
      row.value = touch->strain;
      row.setting = fmt::format("strain {:.4g}", row.value);
      row.fails = true;
      row.reason = "the solid penetrates itself: beyond it the linear FEM is not physical";
      contact.rows.push_back(row);
    }
  }
  if (!root) return kExitOk;

  // DEM (rank 0): the case's sphere model; runs shared between knobs are run once.
  nlohmann::json sphere_model;
  const meshing::SphereModelParams params = case_sphere_model(c, sample, sphere_model);
  const double predicted_window = pre_contact_window_end(c, -1);
  const double window = predicted_window < 0 ? strain_to : std::min(strain_to, predicted_window);
#ifdef _OPENMP
  if (options.threads > 0) omp_set_num_threads(options.threads);
#endif
  std::map<std::string, DemTrial> trials;
  // A knob's safe end that the driver refuses is bad input (the run throws it); a refusal further on is a failing value.
  const auto trial = [&](const std::string& label, const RunCase& variant, const meshing::SphereModelParams& model,
                         bool safe_end) -> const DemTrial& {
    const std::string key = fmt::format("{} {} {} {} {} {}", variant.dem.engine.time_step_safety,
                                        variant.dem.compression.loading_transit_times, variant.dem.engine.bonded_linear.normal_damping_ratio,
                                        model.eps, model.r_max.value_or(-1), model.r_min.value_or(-1));
    if (const auto it = trials.find(key); it != trials.end()) return it->second;
    std::cout << fmt::format("stability: DEM {}", label) << std::endl;
    DemTrial t;
    try {
      t.run = run_dem_model(variant, model, sample, "", window);
    } catch (const RunError& e) {
      t.error = e.what();
    } catch (const InputError& e) {
      if (safe_end) throw;
      t.error = e.what();
      t.refused = true;
    }
    if (!t.error.empty()) std::cout << "stability: " << t.error << std::endl;
    return trials.emplace(key, std::move(t)).first->second;
  };
  const auto dem_knob = [&](const std::string& name, const std::string& unit, const std::string& towards, const std::vector<double>& values,
                            double own, const std::function<RunCase(double)>& variant, const std::string& setting_format,
                            bool stop_at_failure) {
    Knob knob{"DEM", name, unit, towards, numerical_limit, "", {}};
    knob.judged_against = fmt::format("the DEM at " + setting_format, values.front());
    std::optional<PointDisplacements> reference;
    for (double v : values) {
      StabilityRow row;
      row.setting = fmt::format(setting_format, v);
      row.value = v;
      row.reference = v == values.front();
      row.case_setting = v == own;
      const DemTrial& t = trial(name + " " + row.setting, variant(v), params, row.reference);
      fill_dem_row(row, t);
      if (t.run) {
        const PointDisplacements u = control(t.run->u);
        if (row.reference) reference = u;
        if (reference) row.error = compare(u, *reference, -1).rel_rms_uz;
      }
      if (row.reference && row.fails) row.reason += " (the knob's safe end: the others are not judged)";
      knob.rows.push_back(row);
      if (row.fails && stop_at_failure) break;
    }
    judge_errors(knob);
    return knob;
  };
  knobs.push_back(dem_knob("time_step_factor", "x stable estimate", "higher", factors, case_factor,
                           [&](double f) { return dem_variant(f, case_transit_times, case_damping); }, "time step x{:g}", true));
  knobs.push_back(dem_knob("loading_transit_times", "transit times to the case's strain", "lower", transit, case_transit_times,
                           [&](double t) { return dem_variant(base_factor, t, case_damping); }, "{:g} transit times", false));
  knobs.push_back(dem_knob("damping_ratio", "", "lower", damping, case_damping,
                           [&](double b) { return dem_variant(base_factor, case_transit_times, b); }, "beta {:g}", false));
  // eps: against the FEM reference within the case's tolerance, until the bonds no longer join the plates.
  std::vector<double> eps = spec.eps;
  if (eps.empty())
    for (double f : {1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 9.0, 13.5, 20.0, 30.0}) eps.push_back(f * params.eps);
  eps = with_value(eps, params.eps);
  Knob eps_knob{"DEM", "eps", "voxels", "higher", c.tolerances.rel_rms_uz > 0 ? c.tolerances.rel_rms_uz : kNaN,
                degree.judged_against, {}};
  const RunCase base = dem_variant(base_factor, case_transit_times, case_damping);
  for (double e : eps) {
    meshing::SphereModelParams model = params;
    model.eps = e;
    StabilityRow row;
    row.setting = fmt::format("eps {:g}", e);
    row.value = e;
    row.case_setting = e == params.eps;
    const DemTrial& t = trial(row.setting, base, model, e == eps.front());
    fill_dem_row(row, t);
    const bool spans = t.run && t.run->summary.value("bonds_span_plates", true);
    if (t.run) row.error = compare(control(t.run->u), reference_u, -1).rel_rms_uz;
    if (t.run && !spans && !row.fails) {
      row.fails = true;
      row.reason = "no path of bonds joins the plates: the bond network does not span the sample";
    }
    eps_knob.rows.push_back(row);
    if (!spans) break;  // a larger eps spans still less
  }
  if (!std::isnan(eps_knob.limit)) judge_errors(eps_knob);
  knobs.push_back(eps_knob);
  judge_errors(degree);
  judge_errors(quality);
  knobs.push_back(quality);
  knobs.push_back(degree);
  knobs.push_back(contact);

  write_stability_csv(out + "/stability.csv", knobs);
  nlohmann::json summary;
  summary["case"] = c.name;
  summary["quick"] = options.quick;
  summary["strain_to"] = strain_to;
  summary["numerical_tolerance"] = numerical_limit;
  summary["dem_base"] = {{"time_step_factor", base_factor}, {"loading_transit_times", case_transit_times},
                         {"damping_ratio", case_damping}, {"hold_tolerance", hold}, {"sphere_model", sphere_model}};
  summary["fem_reference"] = {{"mesh_scale", spec.fem_reference_scale}, {"degree", 2}, {"dofs", reference_fem.result.dofs},
                              {"min_dihedral_deg", reference_fem.mesh_report.quality.min_dihedral_deg}};
  summary["knobs"] = nlohmann::json::array();
  bool case_safe = true;
  for (const Knob& k : knobs) {
    summary["knobs"].push_back(knob_json(k));
    const nlohmann::json& own = summary["knobs"].back()["case_setting"];
    if (own.is_object() && !own["safe"].get<bool>()) case_safe = false;
  }
  summary["case_settings_safe"] = case_safe;
  summary["wall_s"] = wall_seconds() - t_start;
  summary["run"] = validate_run_info(options, c.resolved_path);
  write_json(out + "/stability.json", summary);
  draw_plot("plot_stability.py", {out});

  std::cout << fmt::format("\n{} stability map (DEM to strain {:g}; numerical tolerance {:.3g} rel. RMS u_z):\n", c.name, strain_to,
                           numerical_limit);
  for (const nlohmann::json& k : summary["knobs"]) {
    const nlohmann::json& first = k["first_failing"];
    std::vector<std::string> safe = k["safe_settings"].get<std::vector<std::string>>();
    std::cout << fmt::format("{:>3} {:<22} safe: {}\n{:>26}first failing: {}\n", k["method"].get<std::string>(), k["knob"].get<std::string>(),
                             safe.empty() ? std::string("none") : fmt::format("{}", fmt::join(safe, "; ")), "",
                             first.is_null() ? std::string("none in the values tried")
                                             : first["setting"].get<std::string>() + " (" + first["reason"].get<std::string>() + ")");
  }
  std::cout << (case_safe ? "the case's own settings are all in the safe ranges" : "OUTSIDE: a setting of the case itself fails (above)")
            << " -> " << out << "/stability.csv, stability.png\n";
  return case_safe ? kExitOk : kExitOutsideTolerance;
}

}  // namespace demfem::validation
