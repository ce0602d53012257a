// A program of a user's own, built against an installed demfem: the FCC lattice's sphere model.
#include <cstdio>

#include "demfem/meshing/generators.hpp"
#include "demfem/meshing/sphere_model.hpp"

int main() {
  using namespace demfem::meshing;
  const VoxelImage image = rasterize_lattice(fcc_sites(40), 40);
  SphereModelParams params;
  params.eps = 1.0;
  const auto model = build_sphere_model(image, params);
  std::printf("%zu solid voxels -> %zu spheres\n", image.count_solid(), model.kept.size());
  return model.kept.empty() ? 1 : 0;
}
