#pragma once
// Exact Euclidean distance map (DESIGN.md §3.1): for every solid voxel, the squared distance
// from its centre to the nearest void voxel centre, by the separable lower-envelope algorithm of
// Felzenszwalb & Huttenlocher (2012) — linear in the voxel count, one 1-D pass per axis.
#include <cstdint>
#include <limits>
#include <vector>

#include "demfem/meshing/image.hpp"

namespace demfem::meshing {

/// How the region outside the image box counts.
enum class OutsideIs { kVoid, kSolid };

/// Squared distance in voxel units (an integer) per voxel; 0 for void voxels; kNoVoid when the
/// image (with its outside) contains no void at all.
inline constexpr std::uint32_t kNoVoid = std::numeric_limits<std::uint32_t>::max();
std::vector<std::uint32_t> squared_distance_map(const VoxelImage& image, OutsideIs outside = OutsideIs::kVoid);

/// floor(sqrt(n)) exactly, for the integer squared distances above.
std::uint32_t integer_sqrt(std::uint64_t n);

}  // namespace demfem::meshing
