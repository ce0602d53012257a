#pragma once
// How faithfully a sphere model represents its image (DESIGN.md §3.7): Monte Carlo volume loss
// (paper §3.3) and voxel-level agreement after re-voxelising the spheres at voxel centres.
#include <cstdint>
#include <vector>

#include "demfem/common/sphere_csv.hpp"
#include "demfem/meshing/image.hpp"

namespace demfem::meshing {

/// Marks every voxel whose centre lies inside (or on) at least one sphere.
VoxelImage voxelize_spheres(const std::vector<Sphere>& spheres, const Dims& dims);

struct VolumeLoss {
  double value = 0;            // (V_solid - V_union) / V_solid
  double standard_error = 0;   // of value, from the binomial variance of the hit fraction
  double union_volume = 0;     // estimated volume of the union of spheres inside the image box
  std::uint64_t samples = 0;
  std::uint64_t seed = 0;
};

/// Estimates the volume of the union of spheres inside the box [0,nx]x[0,ny]x[0,nz] with
/// `samples` uniform points, and compares it with the solid voxel volume. The points come from
/// fixed-size blocks, each with its own generator seeded from (seed, block), so the estimate does
/// not depend on the thread count.
VolumeLoss monte_carlo_volume_loss(const std::vector<Sphere>& spheres, const VoxelImage& image,
                                   std::uint64_t samples, std::uint64_t seed);

struct VoxelAgreement {
  double iou = 0, dice = 0;
  double porosity_image = 0, porosity_spheres = 0;
};
VoxelAgreement voxel_agreement(const VoxelImage& image, const VoxelImage& spheres_voxelized);

}  // namespace demfem::meshing
