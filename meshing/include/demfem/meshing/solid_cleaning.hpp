#pragma once
// Solid cleaning (DESIGN.md §5, issue 4): the one rule, applied once before either model is
// built, that decides which solid carries load between the loaded faces z = 0 and z = nz.
//
// Connectivity is by shared voxel FACES (6-neighbours). That is the only choice consistent with
// both models: two solid voxels that meet only along an edge or at a corner are joined in the
// tetrahedral mesh by at most an edge or a vertex (a hinge, a zero-energy mode; fem-meshing.md §2
// "Floating islands / hinges"), and in the sphere model their r = 0.5 spheres are sqrt(2) or
// sqrt(3) apart, i.e. not touching. The mesher applies the same rule to tetrahedra (shared
// triangles) after meshing; see demfem/meshing/tet_mesh.hpp.
#include <cstddef>

#include <nlohmann/json.hpp>

#include "demfem/meshing/image.hpp"

namespace demfem::meshing {

struct SolidCleaningReport {
  std::size_t solid_voxels_before = 0;
  std::size_t solid_voxels_kept = 0;
  std::size_t solid_voxels_removed = 0;
  std::size_t components = 0;           // face-connected solid components before cleaning
  std::size_t components_kept = 0;      // those touching both z = 0 and z = nz
  std::size_t largest_removed_component = 0;  // voxels; 0 if nothing was removed
};

struct CleanedSolid {
  VoxelImage image;  // same dims and voxel size; removed voxels set to pore
  SolidCleaningReport report;
};

/// Keeps every face-connected solid component that has a voxel in the bottom layer (k = 0) and a
/// voxel in the top layer (k = nz - 1); all other solid becomes pore. Throws InputError when no
/// component touches both loaded faces (the sample cannot carry the load; both models would be
/// singular or meaningless).
CleanedSolid clean_solid(const VoxelImage& image);

/// The report as JSON (keys as the struct fields, plus "connectivity": "face (6-neighbour)").
nlohmann::json to_json(const SolidCleaningReport& report);

}  // namespace demfem::meshing
