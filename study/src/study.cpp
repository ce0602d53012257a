#include "demfem/study/study.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <fmt/format.h>

#include "demfem/common/data_files.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/quantile.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/dem/compression.hpp"
#include "demfem/meshing/solid_cleaning.hpp"
#include "demfem/meshing/solid_network.hpp"
#include "demfem/meshing/sphere_model.hpp"
#include "demfem/meshing/sphere_report.hpp"
#include "demfem/properties/deformed_states.hpp"
#include "demfem/properties/measure.hpp"

namespace demfem::study {
namespace fs = std::filesystem;
namespace {

/// Writes `json` to `path` through a temporary file of this process and a rename, so that a file is whole or
/// absent, whichever of several processes (MPI ranks, shards) writes it.
void write_json_atomically(const fs::path& path, const nlohmann::json& json) {
  const fs::path partial = fmt::format("{}.{}.partial", path.string(), ::getpid());
  write_json(partial.string(), json);
  fs::rename(partial, path);
}

struct MeasuredStates {
  nlohmann::json rows = nlohmann::json::array();               ///< strain, property, value, normalised
  nlohmann::json lbm_not_converged = nlohmann::json::array();  ///< strains whose LBM did not settle
};

/// Every DEM state of a sample voxelised and measured, as the study's rows (normalised by the sample's strain 0).
MeasuredStates measure_states(const StudySpec& spec, const SampleSpec& sample, const meshing::Dims& dims, const std::string& dem_dir,
                              const fs::path& dir) {
  properties::DeformedStatesRequest states;
  states.dem_dir = dem_dir;
  states.strains = spec.strains;
  states.grid = properties::SampleGrid{{0, 0, 0}, dims};
  states.measure.only = properties::parse_property_list(spec.measure, "properties.measure");
  states.voxelize = spec.voxelize;
  states.voxel_size_m = spec.rocks[sample.rock].voxel_size_m;
  states.measure.lbm.tolerance = spec.lbm_tolerance;
  states.measure.progress = false;  // samples run side by side: the study prints one line per sample
  states.out_dir = (dir / "properties").string();
  const properties::DeformedStates measured = properties::measure_deformed_states(states);
  MeasuredStates out;
  out.lbm_not_converged = measured.lbm_not_converged;
  nlohmann::json rest;
  for (const nlohmann::json& state : measured.states) {
    const double strain = state["strain"].get<double>();
    nlohmann::json values = {{"porosity_of_sphere_union", state["porosity_of_sphere_union"]}};
    // A flow that did not settle gives no permeability and no tortuosity: left out of the table (and so of every
    // statistic) and listed in the result and in study.json.
    const bool settled = std::find(measured.lbm_not_converged.begin(), measured.lbm_not_converged.end(), strain) ==
                         measured.lbm_not_converged.end();
    for (const std::string& key : properties::scalar_property_keys())
      if (state["properties"].contains(key) && state["properties"][key]["value"].is_number() &&
          (settled || (key != "permeability_voxel2" && key != "permeability_m2" && key != "tortuosity")))
        values[key] = state["properties"][key]["value"];
    if (strain == 0.0) rest = values;
    for (const auto& [key, value] : values.items()) {
      const double v = value.get<double>();
      const double r = rest.contains(key) ? rest[key].get<double>() : std::nan("");
      out.rows.push_back({{"strain", strain}, {"property", key}, {"value", v}, {"normalised", r != 0 ? nlohmann::json(v / r) : nlohmann::json(nullptr)}});
    }
  }
  return out;
}

/// One subvolume through the whole chain; its result JSON (written by the caller). Runs on one thread.
nlohmann::json run_sample(const StudySpec& spec, const meshing::VoxelImage& rock, const SampleSpec& sample, const fs::path& dir) {
  const double t0 = wall_seconds();
  fs::remove_all(dir);  // what an interrupted attempt left
  fs::create_directories(dir);
  meshing::Crop crop;
  crop.origin = {sample.origin[0], sample.origin[1], sample.origin[2]};
  crop.size = {spec.size, spec.size, spec.size};
  // The solid that connects the loaded faces (the rule validate's models share); a subvolume without one is a
  // failed sample with that reason.
  const meshing::CleanedSolid cleaned = meshing::clean_solid(meshing::crop_image(rock, crop));
  const meshing::VoxelImage& solid = cleaned.image;
  const bool auto_model = spec.sphere_models.empty();
  const meshing::SphereModelParams model = auto_model ? meshing::choose_sphere_model(solid, spec.spheres_per_solid_voxel, meshing::OutsideIs::kVoid).params
                                                      : spec.sphere_models[sample.model];
  const meshing::FidelityOptions fidelity{1'000'000, spec.seed};
  const meshing::SphereRun spheres = meshing::run_sphere_model(solid, model, fidelity);

  dem::CompressionRequest request;
  request.spheres = spheres.spheres;
  request.params = spec.dem;
  if (request.params.engine.bond_rule == dem::BondRule::kSolidNeck)
    request.network = meshing::solid_network(solid, meshing::partition_solid(solid, spheres.spheres));
  request.params.compression.bottom_wall = 0.0;
  request.params.compression.top_wall = double(solid.dims[2]);
  request.target_strain = spec.strains.back();
  request.record_strains = spec.strains;
  request.out_dir = (dir / "dem").string();
  request.progress = false;
  dem::CompressionRun run(request);
  run.run();
  run.write_outputs();
  const double dem_s = wall_seconds() - t0;

  const MeasuredStates measured = spec.measure_states ? measure_states(spec, sample, solid.dims, request.out_dir, dir) : MeasuredStates{};
  const nlohmann::json summary = run.summary();
  return {{"id", sample.id},
          {"rock", spec.rocks[sample.rock].name},
          {"origin", sample.origin},
          {"subvolume", sample.subvolume},
          {"model", sample.model},
          {"size", spec.size},
          {"status", "complete"},
          {"solid_fraction", double(solid.count_solid()) / double(solid.size())},
          {"spheres", {{"auto", auto_model},
                       {"eps", model.eps},
                       {"r_max", model.r_max ? nlohmann::json(*model.r_max) : nlohmann::json(nullptr)},
                       {"r_min", model.r_min ? nlohmann::json(*model.r_min) : nlohmann::json(nullptr)},
                       {"count", spheres.spheres.size()},
                       {"volume_loss", spheres.volume_loss.value},
                       {"iou", spheres.agreement.iou}}},
          {"dem", {{"bonds", summary["bonds"]}, {"steps", summary["steps"]}, {"modulus", summary["modulus"]},
                   {"affine_modulus", summary["affine_modulus"]["value"]},
                   {"records_not_in_equilibrium", summary.value("records_not_in_equilibrium", 0)}}},
          {"lbm_not_converged_at_strains", measured.lbm_not_converged},
          {"rows", measured.rows},
          {"wall_s", {{"dem", dem_s}, {"total", wall_seconds() - t0}}}};
}

/// models.csv: every complete sample's sphere model and DEM modulus, with that modulus over the modulus of the
/// reference model on the same subvolume; with a grid of models (the paper's §3.2, Tables 2-3), per cell of the
/// grid the means over the subvolumes (null without a grid).
nlohmann::json write_models(const StudySpec& spec, const std::vector<SampleSpec>& samples, const std::vector<nlohmann::json>& results,
                            const fs::path& out) {
  const auto modulus = [](const nlohmann::json& r) {
    const nlohmann::json& v = r["dem"]["modulus"]["value"];
    return v.is_number() ? v.get<double>() : std::nan("");
  };
  const auto complete = [&](std::size_t i) { return results[i].is_object() && results[i]["status"] == "complete"; };
  std::map<std::size_t, double> reference;  // subvolume -> the modulus of its reference model
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (complete(i) && samples[i].model == spec.reference_model) reference[samples[i].subvolume] = modulus(results[i]);
  struct Cell {
    int samples = 0, ratios = 0;
    double spheres = 0, bonds = 0, modulus = 0, ratio = 0;
  };
  std::vector<Cell> cells(std::max<std::size_t>(1, spec.sphere_models.size()));
  const fs::path partial = out / fmt::format("models.csv.{}.partial", ::getpid());
  std::ofstream csv(partial);
  csv << "sample,rock,origin_x,origin_y,origin_z,eps,r_max,r_min,auto_model,spheres,volume_loss,iou,bonds,modulus,modulus_ratio,affine_modulus\n";
  const auto field = [](const nlohmann::json& v) { return v.is_number() ? fmt::format("{:.9g}", v.get<double>()) : std::string(); };
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!complete(i)) continue;
    const SampleSpec& s = samples[i];
    const nlohmann::json& r = results[i];
    const nlohmann::json& m = r["spheres"];
    const double e = modulus(r);
    const double ratio = reference.count(s.subvolume) ? e / reference[s.subvolume] : std::nan("");
    csv << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", s.id, r["rock"].get<std::string>(), s.origin[0], s.origin[1], s.origin[2],
                       field(m["eps"]), field(m["r_max"]), field(m["r_min"]), m["auto"].get<bool>() ? 1 : 0, m["count"].get<std::size_t>(),
                       field(m["volume_loss"]), field(m["iou"]), r["dem"]["bonds"].get<std::size_t>(), field(e), field(ratio), field(r["dem"].value("affine_modulus", nlohmann::json())));
    Cell& c = cells[s.model];
    ++c.samples;
    c.spheres += m["count"].get<double>(), c.bonds += r["dem"]["bonds"].get<double>(), c.modulus += e;
    if (std::isfinite(ratio)) ++c.ratios, c.ratio += ratio;
  }
  csv.close();
  if (!csv) throw RunError(fmt::format("cannot write {}", (out / "models.csv").string()));
  fs::rename(partial, out / "models.csv");
  if (spec.sphere_models.size() <= 1) return nullptr;
  const auto limit = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  nlohmann::json grid = nlohmann::json::array();
  for (std::size_t k = 0; k < cells.size(); ++k) {
    const Cell& c = cells[k];
    const meshing::SphereModelParams& p = spec.sphere_models[k];
    const auto mean = [&](double sum, int n) { return n ? nlohmann::json(sum / n) : nlohmann::json(nullptr); };
    grid.push_back({{"eps", p.eps}, {"r_max", limit(p.r_max)}, {"r_min", limit(p.r_min)}, {"samples", c.samples},
                    {"spheres", mean(c.spheres, c.samples)}, {"bonds", mean(c.bonds, c.samples)},
                    {"modulus", mean(c.modulus, c.samples)}, {"modulus_ratio", mean(c.ratio, c.ratios)}});
  }
  const meshing::SphereModelParams& ref = spec.sphere_models[spec.reference_model];
  return {{"reference", {{"eps", ref.eps}, {"r_max", limit(ref.r_max)}, {"r_min", limit(ref.r_min)}}},
          {"modulus", "the DEM's (stress2 - stress1) / (strain2 - strain1) between its held records, in the unit of the bond modulus"},
          {"modulus_ratio", "each sample's modulus over the reference model's on the same subvolume, then the mean over the subvolumes"},
          {"cells", grid}};
}

/// study.csv (long form), study.json (per property and strain: count, mean, median, bounds), models.csv from every
/// complete sample in OUT, and the figures drawn from the CSVs.
void aggregate(const StudySpec& spec, const std::vector<SampleSpec>& samples, const fs::path& out, const StudyProgress& progress) {
  std::vector<nlohmann::json> results(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (const fs::path result = out / "samples" / samples[i].id / "result.json"; fs::exists(result)) results[i] = read_json(result.string());
  const fs::path partial = out / fmt::format("study.csv.{}.partial", ::getpid());
  std::ofstream csv(partial);
  csv << "sample,rock,origin_x,origin_y,origin_z,strain,property,value,normalised\n";
  std::map<std::pair<std::string, double>, std::vector<std::pair<double, double>>> by_property;
  nlohmann::json failed = nlohmann::json::array(), unsettled = nlohmann::json::array();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const SampleSpec& s = samples[i];
    const nlohmann::json& r = results[i];
    if (r.is_null()) continue;
    if (r["status"] != "complete") {
      failed.push_back({{"sample", s.id}, {"reason", r["reason"]}});
      continue;
    }
    if (!r["lbm_not_converged_at_strains"].empty())
      unsettled.push_back({{"sample", s.id}, {"strains", r["lbm_not_converged_at_strains"]}});
    for (const nlohmann::json& row : r["rows"]) {
      const double strain = row["strain"].get<double>(), value = row["value"].get<double>();
      const double normalised = row["normalised"].is_number() ? row["normalised"].get<double>() : std::nan("");
      csv << fmt::format("{},{},{},{},{},{},{},{:.9g},{}\n", s.id, r["rock"].get<std::string>(), s.origin[0], s.origin[1], s.origin[2], strain,
                         row["property"].get<std::string>(), value, std::isfinite(normalised) ? fmt::format("{:.9g}", normalised) : "");
      by_property[{row["property"].get<std::string>(), strain}].push_back({value, normalised});
    }
  }
  csv.close();
  if (!csv) throw RunError(fmt::format("cannot write {}", (out / "study.csv").string()));
  fs::rename(partial, out / "study.csv");
  nlohmann::json stats = nlohmann::json::object();
  for (const auto& [key, values] : by_property) {
    std::vector<double> v, n;
    for (const auto& [value, normalised] : values) {
      v.push_back(value);
      if (std::isfinite(normalised)) n.push_back(normalised);
    }
    const auto summary = [](const std::vector<double>& x) -> nlohmann::json {
      if (x.empty()) return nullptr;
      double mean = 0;
      for (double e : x) mean += e / double(x.size());
      return {{"mean", mean}, {"median", nearest_rank_quantile(x, 0.5)}, {"lower", nearest_rank_quantile(x, 0.0)}, {"upper", nearest_rank_quantile(x, 1.0)},
              {"p10", nearest_rank_quantile(x, 0.1)}, {"p90", nearest_rank_quantile(x, 0.9)}};
    };
    stats[key.first].push_back({{"strain", key.second}, {"samples", v.size()}, {"value", summary(v)}, {"normalised", summary(n)}});
  }
  // The paper's fitted trend of each property, on the mean normalised values.
  const std::map<std::string, std::string> paper_trend = {{"permeability_voxel2", "exponential"}, {"porosity", "biphasic_linear"},
                                                          {"succolarity", "biphasic_linear"}, {"characteristic_length_1", "biphasic_linear"},
                                                          {"characteristic_length_2", "biphasic_linear"}};
  for (auto& [property, rows] : stats.items()) {
    std::vector<double> e, m;
    for (const nlohmann::json& row : rows)
      if (row["normalised"].is_object()) e.push_back(row["strain"].get<double>()), m.push_back(row["normalised"]["mean"].get<double>());
    nlohmann::json trend = {{"series", rows}, {"trends", fitted_trends(e, m)}};
    if (paper_trend.count(property)) trend["paper_trend"] = paper_trend.at(property);
    rows = trend;
  }
  nlohmann::json study = run_info();
  study["study"] = spec.name;
  study["source"] = spec.source;
  study["seed"] = spec.seed;  // the subvolumes' origins and each model's Monte Carlo volume loss
  study["subvolume_size"] = spec.size;
  study["strains"] = spec.strains;
  study["samples"] = {{"total", samples.size()},
                      {"complete", int(samples.size()) - progress.missing - progress.failed},
                      {"missing", progress.missing},
                      {"failed", failed},
                      {"lbm_not_converged", unsettled}};  // their k and tortuosity at those strains are not in the table
  study["normalised"] = "each sample's value over its own strain-0 state (the sphere model at rest), as the paper normalises";
  study["bounds"] = "lower and upper are the smallest and largest sample; p10 and p90 the nearest-rank deciles";
  study["properties"] = stats;
  study["sphere_model_grid"] = write_models(spec, samples, results, out);
  study["trends"] = "fitted to the mean normalised value over the strains: linear 1 + a e, exponential exp(-b e), biphasic linear "
                    "(slope a1 to a breakpoint among the strains, a2 after it); paper_trend names the one the paper fits";
  write_json_atomically(out / "study.json", study);
  fs::create_directories(out / "figures");
  draw_plot("plot_study.py", {(out / "study.csv").string(), (out / "models.csv").string(), (out / "figures").string()});
}

}  // namespace

/// The trends the paper fits to a property's mean normalised value m(e) over the strains (m(0) = 1): linear
/// m = 1 + a e; exponential m = exp(-b e) (its k, Fig. 25); biphasic linear, slope a1 up to a breakpoint e_b (one
/// of the study's strains) and a2 after it (its porosity, succolarity, l_I, l_II: "a two-stage linear decline").
/// Least squares, each with its RMS residual.
nlohmann::json fitted_trends(const std::vector<double>& e, const std::vector<double>& m) {
  double see = 0, sem = 0, sel = 0;
  bool positive = true;
  for (std::size_t i = 0; i < e.size(); ++i) {
    see += e[i] * e[i], sem += e[i] * (m[i] - 1);
    positive = positive && m[i] > 0;
    if (positive) sel += e[i] * std::log(m[i]);
  }
  const auto rms = [&](const auto& model) {
    double r = 0;
    for (std::size_t i = 0; i < e.size(); ++i) r += std::pow(model(e[i]) - m[i], 2) / double(e.size());
    return std::sqrt(r);
  };
  nlohmann::json j;
  if (see == 0) return nullptr;
  const double a = sem / see;
  j["linear"] = {{"slope", a}, {"rms_residual", rms([&](double x) { return 1 + a * x; })}};
  if (positive) {
    const double rate = -sel / see;
    j["exponential"] = {{"rate", rate}, {"rms_residual", rms([&](double x) { return std::exp(-rate * x); })}};
  }
  nlohmann::json best;
  for (std::size_t b = 1; b + 1 < e.size(); ++b) {
    // m - 1 = a1 min(e, e_b) + a2 max(e - e_b, 0): two unknowns, the normal equations by hand.
    double s11 = 0, s12 = 0, s22 = 0, r1 = 0, r2 = 0;
    for (std::size_t i = 0; i < e.size(); ++i) {
      const double x1 = std::min(e[i], e[b]), x2 = std::max(e[i] - e[b], 0.0);
      s11 += x1 * x1, s12 += x1 * x2, s22 += x2 * x2, r1 += x1 * (m[i] - 1), r2 += x2 * (m[i] - 1);
    }
    const double det = s11 * s22 - s12 * s12;
    if (det == 0) continue;
    const double a1 = (r1 * s22 - r2 * s12) / det, a2 = (s11 * r2 - s12 * r1) / det;
    const double residual = rms([&](double x) { return 1 + a1 * std::min(x, e[b]) + a2 * std::max(x - e[b], 0.0); });
    if (best.is_null() || residual < best["rms_residual"].get<double>())
      best = {{"breakpoint", e[b]}, {"slope_before", a1}, {"slope_after", a2}, {"rms_residual", residual}};
  }
  if (!best.is_null()) j["biphasic_linear"] = best;
  return j;
}

StudyProgress run_study(const StudySpec& spec, const RunOptions& options) {
  if (options.shard < 1 || options.shards < 1 || options.shard > options.shards)
    throw InputError(fmt::format("--shard {}/{}: K must lie in 1..N", options.shard, options.shards));
  const fs::path out = options.out;
  fs::create_directories(out / "samples");
  const std::vector<SampleSpec> samples = draw_samples(spec);
  std::vector<meshing::VoxelImage> rocks;
  for (const RockSpec& rock : spec.rocks) {
    meshing::ReadOptions read;
    read.dims = rock.dims;
    rocks.push_back(meshing::read_image(rock.path, read));
  }
  std::vector<const SampleSpec*> todo;
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (int(i % std::size_t(options.shards)) == options.shard - 1 && !fs::exists(out / "samples" / samples[i].id / "result.json"))
      todo.push_back(&samples[i]);
  const int jobs = std::max(1, std::min<int>(options.jobs > 0 ? options.jobs : int(std::thread::hardware_concurrency()), int(todo.size())));
  if (options.progress)
    std::cout << fmt::format("study {}: {} samples of {}^3, {} to run in this shard ({}/{}), {} at a time\n", spec.name, samples.size(),
                             spec.size, todo.size(), options.shard, options.shards, jobs)
              << std::flush;
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex report;
  const double t0 = wall_seconds();
  const auto worker = [&] {
#ifdef _OPENMP
    omp_set_num_threads(1);  // one sample per core; each result is the same for any thread count
#endif
    for (std::size_t k; (k = next++) < todo.size();) {
      const SampleSpec& s = *todo[k];
      const fs::path dir = out / "samples" / s.id;
      nlohmann::json result;
      try {
        result = run_sample(spec, rocks[s.rock], s, dir);
      } catch (const std::exception& e) {
        // Recorded with its reason (a subvolume without a solid that spans it, a DEM that blew up, ...); the
        // study goes on.
        result = {{"id", s.id}, {"rock", spec.rocks[s.rock].name}, {"origin", s.origin}, {"status", "failed"}, {"reason", e.what()}};
      }
      write_json_atomically(dir / "result.json", result);
      const std::size_t n = ++done;
      if (options.progress) {
        const std::lock_guard<std::mutex> lock(report);
        const double elapsed = wall_seconds() - t0, rate = double(n) / elapsed;
        std::cout << fmt::format("study: {} / {} samples ({} {}), {:.1f} s per sample, about {:.0f} s left\n", n, todo.size(), s.id,
                                 result["status"].get<std::string>(), elapsed / double(n) * jobs, double(todo.size() - n) / rate)
                  << std::flush;
      }
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < jobs; ++j) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();

  // Aggregated until no result appeared meanwhile: shards or ranks that end together each write the tables, and
  // whichever writes last has seen every result that was there when it began.
  for (;;) {
    StudyProgress progress;
    progress.total = int(samples.size());
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const fs::path result = out / "samples" / samples[i].id / "result.json";
      if (!fs::exists(result)) {
        ++progress.missing;
      } else if (read_json(result.string())["status"] != "complete") {
        ++progress.failed;
        if (int(i % std::size_t(options.shards)) == options.shard - 1) progress.failed_here.push_back(samples[i].id);
      }
    }
    aggregate(spec, samples, out, progress);
    int missing_now = 0;
    for (const SampleSpec& s : samples) missing_now += !fs::exists(out / "samples" / s.id / "result.json");
    if (missing_now == progress.missing) return progress;
  }
}

}  // namespace demfem::study
