// `validate CASE --crops` (issue 13 item 5): what the comparison tells a user about a rock rather than about one
// cube of it. Seeded random cubes of the case's image are each validated as a case of their own (every output of
// `validate` in OUT/crop_NN), and the distribution of the discrepancy is reported: median, 90th percentile, the
// worst crop with what its own summary says about it.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <random>

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/common/quantile.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/fem/mpi.hpp"
#include "pipeline.hpp"
#include "stages.hpp"

namespace demfem::validation {
namespace {

struct CropRun {
  std::string id;
  std::array<std::int64_t, 3> origin{};  // in the case's image (its geometry.crop included)
  int status = kExitOk;
  std::string error;                      // the one line of a crop that did not run (status 2 or 3)
  nlohmann::json summary;                 // its summary.json when it ran
};

/// Seeded origins, uniform over the positions a cube of edge `size` takes in `dims`. The draw is a plain
/// modulo of a 64-bit Mersenne twister, so the same seed gives the same crops with every standard library.
std::vector<std::array<std::int64_t, 3>> crop_origins(const meshing::Dims& dims, const CropsSpec& spec) {
  std::mt19937_64 rng(spec.seed);
  std::vector<std::array<std::int64_t, 3>> origins(std::size_t(spec.count));
  for (auto& o : origins)
    for (int a = 0; a < 3; ++a) o[a] = std::int64_t(rng() % std::uint64_t(dims[a] - spec.size + 1));
  return origins;
}

/// What a crop's summary says about why it is where it is: the numbers a user acts on, most specific first.
std::string diagnosis(const nlohmann::json& s) {
  std::vector<std::string> notes;
  const nlohmann::json& split = s.value("split", nlohmann::json());
  if (split.is_object() && split.contains("geometry_rel_rms_uz"))
    notes.push_back(fmt::format("split: sphere-model geometry {:.3f} (voxel FEM vs sphere FEM), bond-network mechanics {:.3f} (sphere "
                                "FEM vs DEM)",
                                split["geometry_rel_rms_uz"].get<double>(), split["network_rel_rms_uz"].get<double>()));
  const nlohmann::json& dem = s["dem"];
  if (dem.value("records_not_in_equilibrium", 0) > 0)
    notes.push_back(fmt::format("{} DEM records not at rest", dem["records_not_in_equilibrium"].get<int>()));
  const nlohmann::json& network = dem.value("bond_network", nlohmann::json());
  if (network.is_object() && network.value("spheres_without_bonds", 0) > 0)
    notes.push_back(fmt::format("{} spheres without a bond", network["spheres_without_bonds"].get<int>()));
  const nlohmann::json& reference = s["fem"].value("discretisation_error", nlohmann::json());
  if (reference.is_object() && !reference.value("converged", true)) notes.push_back("FEM reference not converged");
  // The control points sample four places; the section plane thousands. Where the two disagree, the point that
  // carries the difference is named.
  const nlohmann::json& section = s.value("section_metrics", nlohmann::json());
  if (section.is_object())
    notes.push_back(fmt::format("section plane ({} points) rel. RMS u_z {:.3f}, pre-contact {:.3f}", section["points"].get<int>(),
                                section["rel_rms_uz"].get<double>(), section["pre_contact_rel_rms_uz"].get<double>()));
  double total = 0, worst = -1;
  std::string worst_id;
  for (const nlohmann::json& p : s["points"]) {
    double d2 = 0;
    for (std::size_t k = 0; k < p["dem_uz"].size(); ++k) d2 += std::pow(p["dem_uz"][k].get<double>() - p["fem_uz"][k].get<double>(), 2);
    total += d2;
    if (d2 > worst) worst = d2, worst_id = p["id"].get<std::string>();
  }
  if (total > 0) {
    const nlohmann::json& p = *std::find_if(s["points"].begin(), s["points"].end(), [&](const nlohmann::json& q) { return q["id"] == worst_id; });
    notes.push_back(fmt::format("{} carries {:.0f} % of the squared difference (u_z at the last strain: DEM {:.3f}, FEM {:.3f})", worst_id,
                                100 * worst / total, p["dem_uz"].back().get<double>(), p["fem_uz"].back().get<double>()));
  }
  notes.push_back(fmt::format("pre-contact window {} strains", s["metrics"].value("pre_contact_strains", 0)));
  notes.push_back(fmt::format("solid fraction {:.3f}", s.value("solid_fraction", 0.0)));
  std::string text;
  for (const std::string& n : notes) text += (text.empty() ? "" : "; ") + n;
  return text;
}

/// Median, 90th percentile, maximum and the crop at the maximum of one figure of the summaries (a JSON pointer
/// such as /metrics/rel_rms_uz) over the crops that ran and have it.
nlohmann::json distribution(const std::vector<CropRun>& runs, const std::string& figure, double limit) {
  const nlohmann::json::json_pointer at(figure);
  // Over the judged crops: a crop whose reference did not converge has no verdict, so its figure (against that
  // reference) is listed apart, not mixed into the distribution.
  std::vector<double> values;
  std::vector<std::string> not_judged;
  const CropRun* worst = nullptr;
  for (const CropRun& r : runs) {
    if (r.summary.is_null() || !r.summary.contains(at)) continue;
    if (r.status == kExitNotJudged) {
      not_judged.push_back(r.id);
      continue;
    }
    const double v = r.summary[at].get<double>();
    values.push_back(v);
    if (!worst || v > worst->summary[at].get<double>()) worst = &r;
  }
  if (values.empty()) return nullptr;
  nlohmann::json j = {{"crops", values.size()},
                      {"median", nearest_rank_quantile(values, 0.5)},
                      {"p90", nearest_rank_quantile(values, 0.9)},
                      {"max", nearest_rank_quantile(values, 1.0)},
                      {"worst", worst->id},
                      {"worst_diagnosis", diagnosis(worst->summary)},
                      {"not_judged", not_judged}};
  if (limit > 0) {
    j["limit"] = limit;
    j["fraction_within"] = double(std::count_if(values.begin(), values.end(), [&](double v) { return v <= limit; })) / double(values.size());
  } else {
    j["limit"] = nullptr;
  }
  return j;
}

/// crops.csv, long form: one row per crop and measured quantity.
void write_crops_csv(const std::string& path, const std::vector<CropRun>& runs, int size) {
  std::ofstream csv(path);
  if (!csv) throw RunError("cannot write " + path);
  csv << "crop,x0,y0,z0,size,status,quantity,value\n";
  for (const CropRun& r : runs) {
    const std::string head = fmt::format("{},{},{},{},{},{}", r.id, r.origin[0], r.origin[1], r.origin[2], size, r.status);
    if (r.summary.is_null()) continue;
    const nlohmann::json& s = r.summary;
    const auto row = [&](const char* quantity, double value) { csv << fmt::format("{},{},{}\n", head, quantity, value); };
    row("rel_rms_uz", s["metrics"]["rel_rms_uz"].get<double>());
    row("pre_contact_rel_rms_uz", s["metrics"]["pre_contact_rel_rms_uz"].get<double>());
    row("pre_contact_strains", s["metrics"].value("pre_contact_strains", 0));
    if (s["section_metrics"].is_object()) {
      row("section_rel_rms_uz", s["section_metrics"]["rel_rms_uz"].get<double>());
      row("section_pre_contact_rel_rms_uz", s["section_metrics"]["pre_contact_rel_rms_uz"].get<double>());
    }
    row("solid_fraction", s.value("solid_fraction", 0.0));
    row("dem_spheres", s["dem"]["spheres"].get<double>());
    row("wall_s", s["wall_s"].get<double>());
    if (s.contains("split") && s["split"].contains("geometry_rel_rms_uz")) {
      row("split_geometry_rel_rms_uz", s["split"]["geometry_rel_rms_uz"].get<double>());
      row("split_network_rel_rms_uz", s["split"]["network_rel_rms_uz"].get<double>());
    }
  }
}

}  // namespace

int validate_crops(const ValidateOptions& options) {
  const bool root = fem::MpiSession::rank() == 0;
  const double t_start = wall_seconds();
  const RunCase c = resolve_case(options);
  refuse_fracture_case(c, "--crops");
  if (c.geometry.source != GeometrySpec::Source::kFile)
    throw InputError(fmt::format("--crops needs a case whose [geometry] is an image file; {} is generated", c.name));
  const CropsSpec& spec = c.crops;
  if (root && !spec.from_table)
    std::cout << fmt::format("note: the case has no [crops] table: {} crops of {}^3 voxels, seed {}\n", spec.count, spec.size, spec.seed);
  const meshing::Dims dims = case_image(c).dims;  // reads (and so checks) the image once
  for (int a = 0; a < 3; ++a)
    if (dims[a] < spec.size)
      throw InputError(fmt::format("crops.size = {} is larger than the image ({} x {} x {})", spec.size, dims[0], dims[1], dims[2]));
  const std::array<std::int64_t, 3> base =
      c.geometry.read.crop ? c.geometry.read.crop->origin : std::array<std::int64_t, 3>{0, 0, 0};

  std::vector<CropRun> runs;
  for (const auto& origin : crop_origins(dims, spec)) {
    CropRun run;
    run.id = fmt::format("crop_{:02d}", runs.size());
    run.origin = {base[0] + origin[0], base[1] + origin[1], base[2] + origin[2]};
    ValidateOptions crop = options;
    crop.out_dir = options.out_dir + "/" + run.id;
    crop.overrides.push_back(fmt::format("name=\"{}_{}\"", c.name, run.id));
    crop.overrides.push_back(fmt::format("geometry.crop=[{},{},{},{},{},{}]", run.origin[0], run.origin[1], run.origin[2], spec.size,
                                         spec.size, spec.size));
    if (!spec.frames) crop.overrides.push_back("fem.vtu=false");
    // The case's points keep their fractional place in the box, given in the crop's voxels.
    crop.overrides.push_back("points.units=\"voxels\"");
    for (const ControlPoint& p : c.points)
      crop.overrides.push_back(fmt::format("points.{}=[{},{},{}]", p.id, p.xyz[0] / dims[0] * spec.size, p.xyz[1] / dims[1] * spec.size,
                                           p.xyz[2] / dims[2] * spec.size));
    if (root)
      std::cout << fmt::format("\n=== {} {}/{}: origin ({}, {}, {}), {}^3 ===\n", c.name, runs.size() + 1, spec.count, run.origin[0],
                               run.origin[1], run.origin[2], spec.size)
                << std::flush;
    try {
      run.status = validate_case(crop);
      if (root) run.summary = read_json(crop.out_dir + "/summary.json");
    } catch (const InputError& e) {  // this cube is not a sample (no solid joins its plates, ...): said, and the next one
      run.status = kExitBadInput;
      run.error = e.what();
    } catch (const RunError& e) {
      run.status = kExitRunFailed;
      run.error = e.what();
    }
    if (root && !run.error.empty()) std::cout << fmt::format("{}: not run: {}\n", run.id, run.error);
    runs.push_back(std::move(run));
  }

  int status = kExitOk;
  bool failed = false;
  std::size_t ran = 0;
  for (const CropRun& r : runs) {
    if (r.status == kExitBadInput) continue;
    if (r.status == kExitRunFailed) {
      failed = true;
      continue;
    }
    status = std::max(status, r.status);
    ++ran;
  }
  if (failed) status = kExitRunFailed;
  if (ran == 0) throw InputError(fmt::format("none of the {} crops of {} could be validated (the first: {})", runs.size(), c.name,
                                             runs.front().error));
  if (!root) return status;

  nlohmann::json summary;
  summary["case"] = c.name;
  summary["crops"] = {{"count", spec.count}, {"size", spec.size}, {"seed", spec.seed}, {"image_dims", dims}};
  summary["rel_rms_uz"] = distribution(runs, "/metrics/rel_rms_uz", c.tolerances.rel_rms_uz);
  summary["pre_contact_rel_rms_uz"] = distribution(runs, "/metrics/pre_contact_rel_rms_uz", c.tolerances.pre_contact_rel_rms_uz);
  summary["section_rel_rms_uz"] = distribution(runs, "/section_metrics/rel_rms_uz", -1);
  summary["section_pre_contact_rel_rms_uz"] = distribution(runs, "/section_metrics/pre_contact_rel_rms_uz", -1);
  std::vector<double> walls;
  for (const CropRun& r : runs)
    if (!r.summary.is_null()) walls.push_back(r.summary["wall_s"].get<double>());
  summary["wall_s_per_crop"] = {{"median", nearest_rank_quantile(walls, 0.5)}, {"max", nearest_rank_quantile(walls, 1.0)}};
  summary["runs"] = nlohmann::json::array();
  for (const CropRun& r : runs) {
    nlohmann::json j = {{"crop", r.id}, {"origin", r.origin}, {"status", r.status}};
    if (r.summary.is_null()) {
      j["error"] = r.error;
    } else {
      j["verdict"] = r.summary["verdict"];
      j["rel_rms_uz"] = r.summary["metrics"]["rel_rms_uz"];
      j["pre_contact_rel_rms_uz"] = r.summary["metrics"]["pre_contact_rel_rms_uz"];
      j["section_pre_contact_rel_rms_uz"] =
          r.summary["section_metrics"].is_object() ? r.summary["section_metrics"]["pre_contact_rel_rms_uz"] : nlohmann::json(nullptr);
      j["wall_s"] = r.summary["wall_s"];
      j["diagnosis"] = diagnosis(r.summary);
    }
    summary["runs"].push_back(j);
  }
  summary["status"] = status;
  summary["wall_s"] = wall_seconds() - t_start;
  nlohmann::json run = validate_run_info(options, c.resolved_path);
  summary["run"] = run;
  write_json(options.out_dir + "/crops.json", summary);
  write_crops_csv(options.out_dir + "/crops.csv", runs, spec.size);

  std::cout << fmt::format("\n{}: {} crops of {}^3 (seed {}), {} validated\n", c.name, runs.size(), spec.size, spec.seed, walls.size());
  std::cout << fmt::format("{:10} {:>16} {:>7} {:>9} {:>9} {:>9} {:>8}  {}\n", "crop", "origin", "status", "rel RMS", "pre-cont",
                           "section", "wall s", "diagnosis / error");
  for (const nlohmann::json& j : summary["runs"]) {
    const auto o = j["origin"];
    const std::string origin = fmt::format("{},{},{}", o[0].get<int>(), o[1].get<int>(), o[2].get<int>());
    if (j.contains("error"))
      std::cout << fmt::format("{:10} {:>16} {:>7} {:>9} {:>9} {:>9} {:>8}  {}\n", j["crop"].get<std::string>(), origin,
                               j["status"].get<int>(), "-", "-", "-", "-", j["error"].get<std::string>());
    else
      std::cout << fmt::format("{:10} {:>16} {:>7} {:>9.4f} {:>9.4f} {:>9} {:>8.0f}  {}\n", j["crop"].get<std::string>(), origin,
                               j["status"].get<int>(), j["rel_rms_uz"].get<double>(), j["pre_contact_rel_rms_uz"].get<double>(),
                               j["section_pre_contact_rel_rms_uz"].is_null()
                                   ? std::string("-")
                                   : fmt::format("{:.4f}", j["section_pre_contact_rel_rms_uz"].get<double>()),
                               j["wall_s"].get<double>(), j["diagnosis"].get<std::string>());
  }
  for (const char* metric : {"rel_rms_uz", "pre_contact_rel_rms_uz", "section_rel_rms_uz", "section_pre_contact_rel_rms_uz"}) {
    const nlohmann::json& d = summary[metric];
    if (d.is_null()) continue;
    std::cout << fmt::format("{}: median {:.4f}, p90 {:.4f}, worst {:.4f} ({}){}\n", metric, d["median"].get<double>(),
                             d["p90"].get<double>(), d["max"].get<double>(), d["worst"].get<std::string>(),
                             d["limit"].is_null() ? std::string()
                                                  : fmt::format(", {:.0f} % within {}", 100 * d["fraction_within"].get<double>(),
                                                                d["limit"].get<double>()));
  }
  std::cout << "-> " << options.out_dir << "/crops.csv, crops.json\n";
  return status;
}

}  // namespace demfem::validation
