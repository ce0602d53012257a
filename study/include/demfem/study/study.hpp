#pragma once
// The strain study (issue 17; paper §5, Figs 25-33): seeded random subvolumes of one or more rocks, each made
// into the auto sphere model, compressed by the DEM through the study's strains (records held at rest), every
// state voxelised and measured; then the distribution of every property at every strain, normalised by each
// sample's own strain-0 state. A sample's result is written atomically when it completes, so a rerun skips what
// is done and a killed run loses only the samples in flight; `--shard K/N` runs every N-th sample, and any run
// over the same folder aggregates what all shards completed.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "demfem/dem/parameters.hpp"
#include "demfem/meshing/image.hpp"
#include "demfem/meshing/sphere_model.hpp"
#include "demfem/properties/voxelize.hpp"

namespace demfem::study {

struct RockSpec {
  std::string name, path;
  meshing::Dims dims{0, 0, 0};   // needed for headerless .raw
  double voxel_size_m = 0;       // 0: unknown (permeability in voxel^2 only)
};

struct StudySpec {
  std::string name, source;                 // the study's name and the file it was read from
  std::vector<RockSpec> rocks;
  std::int64_t size = 100;                  // subvolume edge (voxels)
  int count = 8;                            // subvolumes over all rocks, drawn round-robin from the rocks
  std::uint64_t seed = 1;
  std::vector<double> strains;              // increasing, > 0; strain 0 is always measured
  double spheres_per_solid_voxel = 1.0 / 60.0;  // the auto sphere model's budget (issue 13 item 4) ...
  /// ... unless [spheres] gives eps, r_max, r_min: one model, or, where they are lists, the grid of every
  /// combination (the paper's §3.2, Tables 2-3), each subvolume run with each model.
  std::vector<meshing::SphereModelParams> sphere_models;
  std::size_t reference_model = 0;          // the grid's cell whose DEM modulus the others are divided by
  bool measure_states = true;               // [properties] measure = "none": the DEM alone (a modulus grid)
  dem::DemParameters dem;
  std::string measure;                      // comma-separated property names; empty: all
  properties::VoxelizeOptions voxelize;
  /// [properties] lbm_tolerance: each state's LBM stops when k changes by less than this per 100 steps. 1e-5, where
  /// `demfem properties` takes 1e-6: k then lies within ~4e-5 of its converged value (README, "The strain study"),
  /// a hundredth of what a strain step of 0.005 moves it, in a third fewer steps.
  double lbm_tolerance = 1e-5;
};

/// Reads a (resolved) study file; every key is checked and every rock read once here, before any sample runs.
StudySpec read_study(const std::string& path);

/// One sample of the study: a subvolume (which rock, where) with one sphere model.
struct SampleSpec {
  std::string id;              // s0000, s0001, ...; with a grid of models s0000_m00, s0000_m01, ...
  std::size_t rock = 0;        // index into StudySpec::rocks
  std::array<std::int64_t, 3> origin{};
  std::size_t subvolume = 0;   // the subvolume's index (samples of one subvolume share it)
  std::size_t model = 0;       // index into StudySpec::sphere_models (unused for the auto model)
};
/// The study's samples, the same for every run of the same file (the seed, the rocks' sizes): every subvolume with
/// every sphere model.
std::vector<SampleSpec> draw_samples(const StudySpec& spec);

struct RunOptions {
  std::string out;
  int shard = 1, shards = 1;  // run the samples whose index % shards == shard - 1
  int jobs = 0;               // samples at a time (0: the processors); each sample runs single-threaded
  bool progress = true;
};

struct StudyProgress {
  int total = 0;                         ///< samples of the whole study
  std::vector<std::string> failed_here;  ///< samples of this shard that failed (each result says why)
  int missing = 0;                       ///< samples of the whole study without a result yet (other shards')
  int failed = 0;                        ///< samples of the whole study that failed
};

/// The trends the paper fits to a property's mean normalised value m over the strains e (with m(0) = 1 among
/// them): linear 1 + a e, exponential exp(-b e) (given every m > 0), biphasic linear (slope a1 up to a breakpoint
/// that is one of the strains, a2 after it); each {parameters, rms_residual}; null without a non-zero strain.
nlohmann::json fitted_trends(const std::vector<double>& e, const std::vector<double>& m);

/// Runs the samples of this shard that are not yet complete in OUT, then aggregates every complete sample in OUT
/// (study.csv, study.json, figures/).
StudyProgress run_study(const StudySpec& spec, const RunOptions& options);

}  // namespace demfem::study
