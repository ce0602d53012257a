#pragma once
// The solid split among the spheres of a model, and the bonds and plate contacts that follow from it
// (issue 13 item 3). A bonded-sphere model whose bond sections are pi min(R)^2 counts the same solid many
// times over where spheres overlap deeply and hardly at all where they barely touch, so its stiffness
// follows how the spheres happen to overlap, not the solid. Here every solid voxel belongs to one sphere,
// two spheres are bonded exactly when their parts of the solid touch, and the bond's section is the area
// they share; a sphere whose part reaches a loaded face of the box presses on the plate with that area.
// This is the rigid-body-spring construction of lattice models (a bond per facet of a tessellation, of
// the facet's area), on the solid the image defines.
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "demfem/common/bond_network.hpp"
#include "demfem/common/sphere_csv.hpp"
#include "demfem/meshing/image.hpp"

namespace demfem::meshing {

/// Which sphere each solid voxel belongs to. A voxel whose centre lies in a sphere belongs to the one of
/// lowest power |x - c|^2 - r^2 (the power diagram of the spheres: between two overlapping spheres its face
/// is the radical plane through the circle where they meet; ties to the lower sphere number); a sphere
/// always keeps the voxel that holds its centre, so no sphere is left without solid. Solid that no sphere
/// covers (the model's volume loss) goes to the owner nearest through the solid: a breadth-first flood over
/// face neighbours, seeded in voxel order. Solid out of the flood's reach (a piece without any sphere)
/// stays unowned.
struct SolidPartition {
  std::vector<std::int32_t> owner;  ///< per voxel (VoxelImage::index); -1: pore or unowned solid
  std::size_t covered_voxels = 0;   ///< solid voxels whose centre lies in a sphere
  std::size_t flooded_voxels = 0;   ///< solid in no sphere, given to the nearest owner through the solid
  std::size_t unowned_voxels = 0;   ///< solid out of every sphere's reach
};
SolidPartition partition_solid(const VoxelImage& solid, const std::vector<Sphere>& spheres);

/// The bonds and plate faces of a partition. A neck joins two spheres whose voxels share at least one face;
/// its area is the length of the sum of the shared faces' normals (oriented from the lower sphere number),
/// which is the true area of a plane interface of any orientation however the voxels stair-step it, and at
/// least one voxel face (a cell wrapped by another has normals that cancel). A plate face counts the
/// sphere's voxels in the bottom (z = 0) or top (z = nz) layer.
BondNetwork solid_network(const VoxelImage& solid, const SolidPartition& partition);

/// Counts for the summary: bonds, the mean number per sphere, spheres without any, plate faces, the
/// partition's counts, and the bonded area crossing each of a few horizontal planes against the solid area
/// there (the two follow each other, unlike pi min(R)^2 sections).
nlohmann::json network_report(const VoxelImage& solid, const std::vector<Sphere>& spheres, const SolidPartition& partition,
                              const BondNetwork& network);

}  // namespace demfem::meshing
