// `validate CASE` for a case with [fracture] (issue 18, paper §4.4): the DEM alone compresses the sample past its
// peak, continuously, at the case's loading rate and then at half of it while that moves the peak by more than the
// tolerance; the case's rate is also run at half the time step. Outputs: the DEM folder (its frames carry each sphere's fragment and each bond's state), fracture_frames.csv
// (the frames' spheres, long form), fracture_convergence.csv, summary.json, run.json and the plots of
// plot_fracture.py.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>

#include <fmt/format.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "demfem/common/data_files.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/common/vtk_reader.hpp"
#include "demfem/fem/mpi.hpp"
#include "pipeline.hpp"
#include "stages.hpp"

namespace demfem::validation {
namespace {

namespace fs = std::filesystem;

/// One run of the convergence check: the case's DEM with the loading slowed or the time step cut.
struct FractureRun {
  std::string name;
  double loading_transit_times = 0, time_step = 0;
  std::string dir;  // its DEM folder
  DemModelRun dem;
};

/// fracture_frames.csv: every sphere of every frame (strain, its input row, centre, radius, fragment), read back
/// from the DEM's ParaView frames, for the PNG series.
void write_frames_csv(const std::string& dem_dir, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw RunError("cannot write " + path);
  out << "strain,sphere,x,y,z,radius,fragment\n";
  for (const auto& [strain, file] : vtk::read_pvd(dem_dir + "/dem.pvd")) {
    const vtk::PolyData frame = vtk::read_vtp_points(dem_dir + "/" + file);
    const auto array = [&](const char* name) -> const std::vector<double>& {
      for (const vtk::Array& a : frame.point_data)
        if (a.name == name) return a.values;
      throw RunError(fmt::format("{}/{} has no point array '{}'", dem_dir, file, name));
    };
    const std::vector<double>&radius = array("radius"), &row = array("sphere_row"), &fragment = array("fragment");
    for (std::size_t k = 0; k < radius.size(); ++k)
      out << fmt::format("{},{},{},{},{},{},{}\n", strain, row[k], frame.points[3 * k], frame.points[3 * k + 1],
                         frame.points[3 * k + 2], radius[k], fragment[k]);
  }
}

/// fracture_state.py: the ParaView state of scripts/paraview_fracture_state.py with the run's dem.pvd filled in.
void write_paraview_state(const std::string& out) {
  const std::string template_path = data_directory("scripts") + "/paraview_fracture_state.py";
  std::ifstream in(template_path);
  if (!in) throw RunError("cannot read " + template_path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string literal;  // the path as the body of a Python string literal
  for (char ch : fs::absolute(out + "/dem/dem.pvd").lexically_normal().string()) {
    if (ch == '\\' || ch == '"') literal += '\\';
    literal += ch;
  }
  const std::string marker = "@DEM_PVD@";
  const std::size_t at = text.find(marker);
  if (at == std::string::npos) throw RunError(template_path + " has no " + marker);
  text.replace(at, marker.size(), literal);
  const std::string path = out + "/fracture_state.py";
  std::ofstream file(path);
  if (!(file << text)) throw RunError("cannot write " + path);
}

double relative_change(double value, double reference) { return std::abs(value - reference) / std::abs(reference); }

}  // namespace

int validate_fracture(const ValidateOptions& options, const RunCase& c, double t_start) {
  const std::string& out = options.out_dir;
  if (fem::MpiSession::size() > 1) throw InputError("a fracture case runs the DEM alone: run it without mpirun");
  if (options.split) throw InputError("--split splits a DEM-FEM discrepancy: a fracture case has no FEM");
  Sample sample = prepare_sample(c);
  sample.section_points.clear();  // no comparison: the DEM reports the case's [points] only
  nlohmann::json sphere_model;
  const meshing::SphereModelParams params = case_sphere_model(c, sample, sphere_model);
#ifdef _OPENMP
  if (options.threads > 0) omp_set_num_threads(options.threads);
#endif
  const double strain_to = c.loading.strains.back();
  // The rate search: the case's loading, then twice as slow while the peak moves by more than the tolerance
  // (at most max_rate_halvings times); the slowest run is the one reported. Every run writes its DEM folder under
  // convergence/; the reported one becomes dem/.
  std::vector<FractureRun> runs;
  const auto run_once = [&](const std::string& name, const RunCase& variant) {
    const std::string dir = out + "/convergence/" + name;
    std::cout << fmt::format("fracture: {} (loading over {:g} transit times)", name, variant.dem.compression.loading_transit_times)
              << std::endl;  // flushed: the DEM reports its progress on stderr
    FractureRun r{name, variant.dem.compression.loading_transit_times, 0, dir, run_dem_model(variant, params, sample, dir, strain_to)};
    r.time_step = r.dem.summary["time_step"].get<double>();
    runs.push_back(std::move(r));
    return runs.back().dem.failure.peak_stress;
  };
  const auto name_of = [](double transit_times) { return fmt::format("rate_{:g}", transit_times); };
  RunCase variant = c;
  double peak = run_once(name_of(variant.dem.compression.loading_transit_times), variant);
  nlohmann::json convergence = {{"checked", c.fracture.convergence_check}, {"peak_tolerance", c.fracture.peak_tolerance},
                                {"max_rate_halvings", c.fracture.max_rate_halvings}};
  bool rate_converged = false, step_converged = false;
  std::size_t reported = 0;
  if (c.fracture.convergence_check) {
    for (int k = 0; k < c.fracture.max_rate_halvings && !rate_converged; ++k) {
      variant.dem.compression.loading_transit_times *= 2;
      const double slower = run_once(name_of(variant.dem.compression.loading_transit_times), variant);
      convergence["peak_change_half_loading_rate"] = relative_change(slower, peak);
      rate_converged = relative_change(slower, peak) <= c.fracture.peak_tolerance;
      peak = slower;
    }
    reported = runs.size() - 1;
    // The time step is checked at the case's own (fastest) rate, where the breaks are the most violent and the
    // run the cheapest: at 100 and 400 transit times the BCC's peak moved by 0.0 % and 0.15 % with half the step.
    RunCase finer = c;
    if (finer.dem.engine.time_step > 0)
      finer.dem.engine.time_step *= 0.5;
    else
      finer.dem.engine.time_step_safety *= 0.5;
    const double finer_peak = run_once("half_time_step", finer);
    convergence["peak_change_half_time_step"] = relative_change(finer_peak, runs.front().dem.failure.peak_stress);
    step_converged = relative_change(finer_peak, runs.front().dem.failure.peak_stress) <= c.fracture.peak_tolerance;
  }
  const bool converged = rate_converged && step_converged;
  convergence["reported_run"] = runs[reported].name;
  convergence["converged"] = c.fracture.convergence_check ? nlohmann::json(converged) : nlohmann::json(nullptr);
  {
    const std::string path = out + "/fracture_convergence.csv";
    std::ofstream csv(path);
    if (!csv) throw RunError("cannot write " + path);
    csv << "run,loading_transit_times,time_step,steps,wall_s,peak_stress,peak_strain,residual_stress,bonds_broken,fragments,"
           "reported\n";
    nlohmann::json list = nlohmann::json::array();
    for (std::size_t k = 0; k < runs.size(); ++k) {
      const FractureRun& r = runs[k];
      const dem::FailureSummary& f = r.dem.failure;
      csv << fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", r.name, r.loading_transit_times, r.time_step, r.dem.steps, r.dem.dem_s,
                         f.peak_stress, f.peak_strain, f.residual_stress, f.broken_tension + f.broken_shear, f.fragments,
                         k == reported);
      nlohmann::json j = dem::to_json(f);
      j["run"] = r.name, j["loading_transit_times"] = r.loading_transit_times, j["time_step"] = r.time_step;
      j["steps"] = r.dem.steps, j["wall_s"] = r.dem.dem_s;
      list.push_back(j);
    }
    convergence["runs"] = list;
  }
  // The reported run's folder becomes dem/; the others keep their CSV and run.json, not their frames.
  fs::remove_all(out + "/dem");
  fs::rename(runs[reported].dir, out + "/dem");
  for (std::size_t k = 0; k < runs.size(); ++k)
    if (k != reported) {
      fs::remove_all(runs[k].dir + "/frames");
      fs::remove(runs[k].dir + "/dem.pvd");
    }
  write_frames_csv(out + "/dem", out + "/fracture_frames.csv");
  write_paraview_state(out);

  const FractureRun& chosen = runs[reported];
  const DemModelRun& dem = chosen.dem;
  nlohmann::json frames = nlohmann::json::array();
  for (const nlohmann::json& record : dem.summary["records"])
    frames.push_back({{"strain", record["strain"]},
                      {"stress_zz", record["stress_zz"]},
                      {"bonds_broken", record["bonds_broken"]},
                      {"fragments", record["fragments"]},
                      {"largest_fragment_share", record["largest_fragment_share"]}});
  nlohmann::json summary;
  summary["case"] = c.name;
  summary["mode"] = "fracture";
  summary["pass"] = c.fracture.convergence_check ? nlohmann::json(converged) : nlohmann::json(nullptr);
  summary["verdict"] = !c.fracture.convergence_check ? "not judged: the case turns the convergence check off"
                       : converged ? "the peak stress is converged in loading rate and time step"
                       : !rate_converged
                           ? fmt::format("not judged: the peak stress still moved by more than {:.3g} when the loading rate was "
                                         "halved the {}th time (fracture.max_rate_halvings)",
                                         c.fracture.peak_tolerance, c.fracture.max_rate_halvings)
                           : fmt::format("not judged: halving the time step moves the peak stress by more than {:.3g}",
                                         c.fracture.peak_tolerance);
  summary["quick"] = options.quick;
  const dem::FailureSummary& base = dem.failure;
  summary["fracture"] = dem::to_json(base);
  summary["fracture"]["frames"] = frames;
  summary["fracture"]["fragment_share"] = c.dem.compression.fragment_share;
  summary["paper"] = c.fracture.paper;
  summary["convergence"] = convergence;
  summary["dem"] = {{"spheres", dem.spheres},
                    {"sphere_model", sphere_model},
                    {"bonds", dem.bonds},
                    {"steps", dem.steps},
                    {"time_step", chosen.time_step},
                    {"loading_transit_times", chosen.loading_transit_times},
                    {"wall_s", dem.dem_s},
                    {"volume_loss", dem.volume_loss},
                    {"quasi_static_index", dem.summary["quasi_static_index"]},
                    {"bond_network", dem.sphere_stats.value("bond_network", nlohmann::json(nullptr))}};
  summary["solid_fraction"] = double(sample.solid.count_solid()) / double(sample.solid.size());
  summary["solid_cleaning"] = meshing::to_json(sample.cleaning);
  summary["versions"] = {{"demfem", demfem_version()}};
  summary["wall_s"] = wall_seconds() - t_start;
  write_json(out + "/summary.json", summary);
  nlohmann::json run = validate_run_info(options, c.resolved_path);
  run["dem"] = dem.summary;
  run["spheres"] = dem.sphere_stats;
  write_json(out + "/run.json", run);
  draw_plot("plot_fracture.py", {out});

  std::cout << fmt::format("\n{}: DEM {} spheres, {} bonds, {} steps to strain {}\n", c.name, dem.spheres, dem.bonds, dem.steps,
                           strain_to);
  std::cout << fmt::format("peak stress {:.4g} Pa at strain {:.4g}; residual {:.4g} Pa; {} bonds broken ({} tension, {} shear); "
                           "{} fragments at the end (largest {:.1f} % of the spheres)\n",
                           base.peak_stress, base.peak_strain, base.residual_stress, base.broken_tension + base.broken_shear,
                           base.broken_tension, base.broken_shear, base.fragments, 100 * base.largest_fragment_share);
  for (const auto& [name, value] : c.fracture.paper) std::cout << fmt::format("paper: {} {:.4g}\n", name, value);
  for (const FractureRun& r : runs)
    std::cout << fmt::format("  {:>18}: peak {:.4g} Pa at strain {:.4g}, {} steps, {:.0f} s{}\n", r.name, r.dem.failure.peak_stress,
                             r.dem.failure.peak_strain, r.dem.steps, r.dem.dem_s, &r == &chosen ? " (reported)" : "");
  std::cout << (!c.fracture.convergence_check ? "NOT JUDGED (no convergence check)"
                : converged                   ? "PASS (peak converged)"
                                              : "NOT JUDGED: the peak is not converged in loading rate and time step")
            << " -> " << out << "\n";
  if (!c.fracture.convergence_check) return kExitOk;
  return converged ? kExitOk : kExitNotJudged;
}

}  // namespace demfem::validation
