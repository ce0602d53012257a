#pragma once
// A sphere-model run with its fidelity figures, as written by `demfem spheres --stats` and used
// by the parameter sweep, the benchmarks and the validation pipeline.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "demfem/meshing/fidelity.hpp"
#include "demfem/meshing/sphere_model.hpp"

namespace demfem::meshing {

struct FidelityOptions {
  // The paper's §3.3 uses 5M points; 1M give the volume loss of the 100^3 Berea to a standard error of
  // 0.0006 (0.0003 with 5M) in a fifth of the time (0.045 s on 2 cores). Stratifying by voxel (voxels a sphere covers whole
  // counted exactly) did not lower the error there: a surface crosses nearly every solid voxel's cube.
  std::uint64_t mc_samples = 1'000'000;
  std::uint64_t seed = 1;
};

struct SphereRun {
  SphereModel model;
  std::vector<Sphere> spheres;
  VolumeLoss volume_loss;
  VoxelAgreement agreement;
  double model_wall_s = 0, fidelity_wall_s = 0;
};

SphereRun run_sphere_model(const VoxelImage& image, const SphereModelParams& params, const FidelityOptions& fidelity);

/// The stats JSON of issue 2: counts, radius histogram, volume loss (value, standard error,
/// samples, seed), IoU, Dice, porosities, wall times, the resolved parameters and run info.
nlohmann::json sphere_stats_json(const VoxelImage& image, const SphereModelParams& params,
                                 const FidelityOptions& fidelity, const SphereRun& run);

/// Spheres as a ParaView .vtp point set with the point array "radius".
void write_spheres_vtp(const std::string& path, const std::vector<Sphere>& spheres);

/// The parameter grid of the paper's Figs 5, 6, 7, 9, 10 and 15.
struct SweepSpec {
  std::vector<double> eps;                 // default 0, 0.1, ..., 2.0
  std::vector<double> r_max;               // default 100, 15, 10, 5
  std::vector<double> r_min;               // default none (0), 1, 2, 3; 0 means "no R_min"
  FidelityOptions fidelity{1'000'000, 1};  // fewer samples per point than a single run
  static SweepSpec paper_defaults();
};

/// Runs the sweep and writes long-form CSV rows `eps,r_max,r_min,metric,radius,value` to path:
/// metrics n_initial, n_spheres, n_smallest (spheres of radius 0.5), radius_count (per radius),
/// volume_loss, volume_loss_se, wall_s. Reports progress on stderr.
void run_sphere_sweep(const VoxelImage& image, const SweepSpec& spec, const std::string& csv_path);

}  // namespace demfem::meshing
