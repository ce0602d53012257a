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

}  // namespace demfem::meshing
