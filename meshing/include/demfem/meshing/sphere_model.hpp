#pragma once
// Image -> sphere model (paper §2.2, Algorithm 1; DESIGN.md §3 fixes its open points):
// one sphere per solid voxel with radius floor(EDT) - 0.5, the R_max cut to half-integers,
// greedy reduction with relaxation eps, then R_min.
#include <cstdint>
#include <optional>
#include <vector>

#include "demfem/common/sphere_csv.hpp"
#include "demfem/meshing/distance_map.hpp"
#include "demfem/meshing/image.hpp"

namespace demfem::meshing {

struct SphereModelParams {
  double eps = 0.9;                     // relaxation ε >= 0
  std::optional<double> r_max;          // radii above are cut to the largest k + 0.5 <= r_max
  std::optional<double> r_min;          // kept spheres with r < r_min are dropped
  OutsideIs outside = OutsideIs::kVoid;
  /// Throws InputError for a negative/NaN ε, r_max < 0.5, or a NaN r_min.
  void validate() const;
};

/// A candidate sphere: a solid voxel and its radius as the half-integer (half_steps + 0.5).
struct VoxelSphere {
  std::uint32_t voxel = 0;      // linear index i + nx*(j + ny*k)
  std::uint16_t half_steps = 0; // radius = half_steps + 0.5
  double radius() const { return half_steps + 0.5; }
};

/// DESIGN.md §3.4: B is removed by the kept sphere A iff dist(A,B) <= R_A - R_B + ε·R_B.
/// Evaluated on squared distances (both sides are non-negative for R_B <= R_A).
inline bool removes(double r_a, double r_b, double eps, double dist_squared) {
  const double reach = r_a - r_b + eps * r_b;
  return reach >= 0.0 && dist_squared <= reach * reach;
}

/// Radii of all solid voxels after the EDT rule and the R_max cut: half_steps per voxel,
/// kNotSolid for pore. Throws InputError when the solid touches no void and r_max is unset.
inline constexpr std::uint16_t kNotSolid = 0xFFFF;
std::vector<std::uint16_t> initial_radii(const VoxelImage& image, const SphereModelParams& params);

struct SphereModel {
  std::vector<VoxelSphere> kept;            // in selection order, after R_min
  std::size_t n_initial = 0;                // one per solid voxel
  std::size_t n_before_rmin = 0;            // kept by the reduction, before R_min
  std::vector<std::size_t> radius_histogram;// count per half_steps (index 0 = r 0.5)
};

/// Runs the whole construction. Deterministic: ties in radius are broken by the smaller linear index.
SphereModel build_sphere_model(const VoxelImage& image, const SphereModelParams& params);

/// Greedy reduction (Algorithm 1) on given radii; exposed so tests can compare it with the
/// all-pairs reference. Returns the kept voxels in selection order (before R_min).
std::vector<VoxelSphere> reduce_spheres(const VoxelImage& image, const std::vector<std::uint16_t>& radii, double eps);

/// The R_min rule (DESIGN.md §3.5): the kept spheres with r >= r_min, in selection order.
std::vector<VoxelSphere> drop_below(const std::vector<VoxelSphere>& kept, double r_min);

/// Count of spheres per half_steps (index 0 = r 0.5), as long as the largest radius needs.
std::vector<std::size_t> radius_histogram(const std::vector<VoxelSphere>& spheres);

/// Centres in voxel coordinates (voxel centre i + 0.5) and radii, in selection order.
std::vector<Sphere> to_spheres(const VoxelImage& image, const std::vector<VoxelSphere>& kept);

/// The sphere model of `spheres.auto` (issue 13 item 4): the finest model a sphere budget allows, for a rock it
/// has never seen, without a sweep. With bonds on the solid's necks the spheres no longer set the stiffness; they
/// are the rigid cells of the network, and its error falls with their size (measured on the Pang crop: R_max 6.5,
/// 3.5, 2.5 gave rel. RMS u_z 0.11, 0.10, 0.086). So:
///  - eps = 1: every kept centre lies outside every other kept sphere (DESIGN.md §3.6 invariant with eps = 1), so
///    each sphere owns the solid around its own centre and the partition is well posed (eps 0.6 doubled the error);
///  - R_min = 1: no 0.5-radius spheres, single voxels on the surface whose solid goes to their neighbours;
///  - R_max: the smallest of 1.5, 2.5, ... 14.5 (or none) whose model has at most `spheres_per_solid_voxel` times
///    the solid voxel count spheres (the DEM's cost grows with their number at a fixed time step). With eps 1 the
///    count stops falling at a few R_max (the small spheres of the surface stay), so a tight budget can be missed:
///    the coarsest model is then the choice and within_budget says so.
/// The default budget: one sphere per 60 solid voxels. On the 100^3 rocks it gives R_max 4.5 to none (10-16
/// thousand spheres) and a DEM of 1-2 minutes on 2 cores beside the FEM; 1/40 gave R_max 3.5 (17-22 thousand
/// spheres, DEM up to 143 s) for pre-contact rel. RMS u_z 0.035-0.056 on the three shipped rocks.
constexpr double kAutoSpheresPerSolidVoxel = 1.0 / 60;
struct AutoSphereChoice {
  SphereModelParams params;
  std::size_t spheres = 0, budget = 0;
  std::vector<std::pair<double, std::size_t>> candidates;  ///< R_max tried (0: none) and its sphere count
  bool within_budget = true;                                ///< false: even the coarsest model exceeds the budget
};
AutoSphereChoice choose_sphere_model(const VoxelImage& solid, double spheres_per_solid_voxel, OutsideIs outside);

}  // namespace demfem::meshing
