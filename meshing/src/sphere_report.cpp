#include "demfem/meshing/sphere_report.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/common/vtk_writer.hpp"

namespace demfem::meshing {

SphereRun run_sphere_model(const VoxelImage& image, const SphereModelParams& params, const FidelityOptions& fidelity) {
  SphereRun run;
  const double t0 = wall_seconds();
  run.model = build_sphere_model(image, params);
  run.spheres = to_spheres(image, run.model.kept);
  const double t1 = wall_seconds();
  run.volume_loss = monte_carlo_volume_loss(run.spheres, image, fidelity.mc_samples, fidelity.seed);
  run.agreement = voxel_agreement(image, voxelize_spheres(run.spheres, image.dims));
  run.model_wall_s = t1 - t0;
  run.fidelity_wall_s = wall_seconds() - t1;
  return run;
}

nlohmann::json sphere_stats_json(const VoxelImage& image, const SphereModelParams& params,
                                 const FidelityOptions& fidelity, const SphereRun& run) {
  nlohmann::json j;
  j["dims"] = image.dims;
  j["voxel_size_m"] = image.voxel_size_m;
  j["parameters"] = {{"eps", params.eps},
                     {"r_max", params.r_max ? nlohmann::json(*params.r_max) : nlohmann::json(nullptr)},
                     {"r_min", params.r_min ? nlohmann::json(*params.r_min) : nlohmann::json(nullptr)},
                     {"outside", params.outside == OutsideIs::kVoid ? "void" : "solid"},
                     {"mc_samples", fidelity.mc_samples},
                     {"seed", fidelity.seed}};
  j["n_solid_voxels"] = image.count_solid();
  j["n_initial"] = run.model.n_initial;
  j["n_before_rmin"] = run.model.n_before_rmin;
  j["n_final"] = run.model.kept.size();
  nlohmann::json histogram = nlohmann::json::array();
  for (std::size_t h = 0; h < run.model.radius_histogram.size(); ++h)
    if (run.model.radius_histogram[h]) histogram.push_back({{"r", h + 0.5}, {"count", run.model.radius_histogram[h]}});
  j["radius_histogram"] = histogram;
  j["volume_loss"] = {{"value", run.volume_loss.value},
                      {"standard_error", run.volume_loss.standard_error},
                      {"union_volume", run.volume_loss.union_volume},
                      {"samples", run.volume_loss.samples},
                      {"seed", run.volume_loss.seed}};
  j["iou"] = run.agreement.iou;
  j["dice"] = run.agreement.dice;
  j["porosity_image"] = run.agreement.porosity_image;
  j["porosity_spheres"] = run.agreement.porosity_spheres;
  j["wall_s"] = run.model_wall_s + run.fidelity_wall_s;
  j["stage_wall_s"] = {{"sphere_model", run.model_wall_s}, {"fidelity", run.fidelity_wall_s}};
  j["run"] = run_info();
  return j;
}

void write_spheres_vtp(const std::string& path, const std::vector<Sphere>& spheres) {
  vtk::PolyData data;
  vtk::Array radius{"radius", 1, {}};
  data.points.reserve(3 * spheres.size());
  radius.values.reserve(spheres.size());
  for (const Sphere& s : spheres) {
    data.points.insert(data.points.end(), {s.x, s.y, s.z});
    radius.values.push_back(s.r);
  }
  data.point_data.push_back(std::move(radius));
  vtk::write_vtp(path, data);
}

SweepSpec SweepSpec::paper_defaults() {
  SweepSpec spec;
  for (int e = 0; e <= 20; ++e) spec.eps.push_back(e / 10.0);
  spec.r_max = {100, 15, 10, 5};
  spec.r_min = {0, 1, 2, 3};
  return spec;
}

void run_sphere_sweep(const VoxelImage& image, const SweepSpec& spec, const std::string& csv_path) {
  if (spec.eps.empty() || spec.r_max.empty() || spec.r_min.empty()) throw InputError("sweep needs at least one eps, r_max and r_min");
  for (double r : spec.r_min) require_non_negative("r_min", r);
  std::ofstream out(csv_path);
  if (!out) throw InputError(fmt::format("cannot write {}", csv_path));
  out << "eps,r_max,r_min,metric,radius,value\n";
  auto row = [&](double eps, double r_max, double r_min, const char* metric, double radius, double value) {
    out << fmt::format("{},{},{},{},{},{}\n", eps, r_max, r_min, metric, radius, value);
  };
  const std::size_t total = spec.eps.size() * spec.r_max.size();
  std::size_t done = 0;
  for (double r_max : spec.r_max) {
    SphereModelParams base;
    base.r_max = r_max;
    const std::vector<std::uint16_t> radii = initial_radii(image, base);
    for (double r_min : spec.r_min) row(-0.1, r_max, r_min, "n_initial", 0, double(image.count_solid()));
    for (double eps : spec.eps) {
      SphereModelParams params = base;
      params.eps = eps;
      params.validate();
      const double t0 = wall_seconds();
      const std::vector<VoxelSphere> reduced = reduce_spheres(image, radii, eps);
      const double reduce_s = wall_seconds() - t0;
      for (double r_min : spec.r_min) {
        const std::vector<VoxelSphere> kept = drop_below(reduced, r_min);
        const std::vector<std::size_t> histogram = radius_histogram(kept);
        row(eps, r_max, r_min, "n_spheres", 0, double(kept.size()));
        row(eps, r_max, r_min, "n_smallest", 0.5, histogram.empty() ? 0.0 : double(histogram[0]));
        for (std::size_t h = 0; h < histogram.size(); ++h)
          if (histogram[h]) row(eps, r_max, r_min, "radius_count", h + 0.5, double(histogram[h]));
        const VolumeLoss loss =
            monte_carlo_volume_loss(to_spheres(image, kept), image, spec.fidelity.mc_samples, spec.fidelity.seed);
        row(eps, r_max, r_min, "volume_loss", 0, loss.value);
        row(eps, r_max, r_min, "volume_loss_se", 0, loss.standard_error);
        row(eps, r_max, r_min, "wall_s", 0, reduce_s);
      }
      ++done;
      std::fprintf(stderr, "\rsweep-spheres: %zu/%zu (r_max %g, eps %.1f)   ", done, total, r_max, eps);
    }
  }
  std::fprintf(stderr, "\n");
  if (!out) throw InputError(fmt::format("cannot write {}", csv_path));
}

}  // namespace demfem::meshing
