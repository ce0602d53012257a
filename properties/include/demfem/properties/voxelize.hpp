#pragma once
// Deformed DEM states back to binary images (issue 16; paper §5): a voxel is solid when its centre lies in a
// sphere of the frame. The grid is the sample's: the strain-0 frame's sphere extent rounded out to whole voxels
// (the input image's box for a model made from an image), voxel size 1 in the model's units; under strain the
// image keeps the voxels whose centres lie below the top plate, which has moved down by strain x height.
#include <string>
#include <vector>

#include "demfem/common/sphere_csv.hpp"
#include "demfem/meshing/image.hpp"

namespace demfem {
class TableReader;
}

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

/// When a voxel of a deformed state is solid. Neither rule follows the mechanics at sub-voxel displacements
/// (README, "Deformed states as images": at strain 0.005 on 50-60^3 crops the centre rule raised the porosity by
/// 3-14 % and the half-volume rule moved it by -2.4 to +5.4 %, where the spheres' own union lost 0.2-0.9 %), so
/// every state also reports the union's porosity, which needs no rule.
enum class VoxelRule {
  /// Its centre lies in a sphere (the rule; an image model's rest frame then gives its image voxel for
  /// voxel). The default. Small motions uncover solid voxels long before they cover pore ones: the radii stop
  /// half a voxel short of every pore centre.
  centre,
  /// More than half of its volume below the plate lies in the spheres (4^3 sub-samples per voxel). A radius-1/2
  /// sphere fills exactly half of its voxel's sub-samples, so the smallest spheres of a model are pore under it.
  half_volume,
};
VoxelRule parse_voxel_rule(const std::string& name, const std::string& where);
std::string to_string(VoxelRule rule);
/// What the rule, the compressed height and the union porosity mean, for the outputs.
std::string voxel_rule_text(VoxelRule rule);
inline constexpr const char* kCompressedHeightText =
    "at strain e the image keeps the voxel layers whose centres lie below the top plate, lower z + (1 - e) height: "
    "ceil((1 - e) nz - 1/2) layers";
inline constexpr const char* kUnionPorosityText =
    "the fraction of the box up to the top plate outside every sphere of the state (4^3 sub-samples per voxel): the "
    "sphere model's own porosity, which no voxel rule shifts";

struct VoxelizeOptions {
  VoxelRule rule = VoxelRule::centre;
  double growth = 0;  ///< voxels added to every radius (0 to 0.49)
  /// The LBM of each state bounces back at the surfaces of its spheres (LbmOptions::wall_spheres) instead of
  /// halfway between voxels: the walls then move with the spheres, where the voxels only flip. Needs the centre
  /// rule (the image is then the spheres' union).
  bool walls_at_spheres = false;
  void validate() const;  ///< InputError naming the option
};
/// [properties] voxel_rule, sphere_growth and lbm_walls ("halfway" or "spheres") of a case or study file.
VoxelizeOptions read_voxelize_options(TableReader& table);

/// The spheres of `frame` in the grid's coordinates (voxel (0, 0, 0) at the grid's lower corner), radii grown.
std::vector<Sphere> grid_spheres(const SphereFrame& frame, const SampleGrid& grid, double growth);

struct VoxelizedState {
  meshing::VoxelImage image;  ///< the grid's voxels, height cut to the compressed sample (compressed_layers)
  /// The fraction of the compressed box (the grid up to the plate) outside every sphere: the sphere model's own
  /// porosity, without a voxel rule (4^3 sub-samples per voxel).
  double union_porosity = 0;
};
/// The state of `frame` at `strain` on `grid`, every radius grown by options.growth.
VoxelizedState voxelize(const SphereFrame& frame, const SampleGrid& grid, double strain, const VoxelizeOptions& options);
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
