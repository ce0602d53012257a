#pragma once
// Deformed DEM states back to binary images (issue 16; paper §5): a voxel is solid when its centre lies in a
// sphere of the frame. The grid is the sample's: the strain-0 frame's sphere extent rounded out to whole voxels
// (the input image's box for a model made from an image), voxel size 1 in the model's units; under strain the
// image keeps the voxels whose centres lie below the top plate, which has moved down by strain x height.
#include <string>
#include <vector>

#include "demfem/meshing/image.hpp"

namespace demfem::properties {

struct SphereFrame {
  std::vector<double> centres;  ///< x0 y0 z0 x1 ...
  std::vector<double> radii;
};

/// Lower corner and size (voxels) of the grid of a sample, from its strain-0 frame.
struct SampleGrid {
  std::array<std::int64_t, 3> lower{}, dims{};
};

SampleGrid sample_grid(const SphereFrame& rest);
/// The voxels of `grid` (height cut to the compressed sample at `strain`) whose centres lie in a sphere, its
/// radius grown by `growth` (voxels; below 1/2 an image model's rest frame still gives its image, as its radii
/// are floor(EDT) - 1/2, DESIGN.md §3.2).
meshing::VoxelImage voxelize(const SphereFrame& frame, const SampleGrid& grid, double strain, double growth = 0);
/// The number of voxel layers below the top plate at `strain`: centres under lower + (1 - strain) height.
std::int64_t compressed_layers(const SampleGrid& grid, double strain);

/// The spheres of one frame (.vtp positions and the `radius` array).
SphereFrame read_sphere_frame(const std::string& path);

struct DemState {
  double strain = 0;
  SphereFrame frame;
};
/// The states of a DEM output folder (dem.pvd and its frames) at `strains` and 0, sorted, every frame read: a
/// folder without frames, a strain without a frame (the message lists the strains there are) or a damaged frame
/// is an InputError before anything is made of them.
std::vector<DemState> read_dem_states(const std::string& dem_dir, std::vector<double> strains);
/// The file name of the image of the state at `strain`: strain_S.mhd (four decimals).
std::string state_image_name(double strain);

}  // namespace demfem::properties
