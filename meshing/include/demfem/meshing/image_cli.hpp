#pragma once
// Command-line options shared by every command that reads a voxel image.
#include <cstdint>
#include <string>
#include <vector>

#include "demfem/meshing/image.hpp"
#include "demfem/meshing/solid_cleaning.hpp"

namespace CLI {
class App;
}

namespace demfem::meshing {

struct ImageArgs {
  std::string path;
  std::vector<std::int64_t> dims;   // --dims NX NY NZ
  std::vector<int> solid_values;    // --solid V[,V...]
  double threshold = -1;            // --threshold T (negative: unset)
  double voxel_size_m = 0;          // --voxel-size (overrides the file's spacing)
  std::vector<std::int64_t> crop;   // --crop X0 Y0 Z0 NX NY NZ

  ReadOptions options() const;
  /// read_image with these options; InputError on any problem.
  VoxelImage read() const;
  /// clean_solid of an image read(), for the commands that load the solid between z = 0 and z = nz: a solid
  /// that does not connect the loaded faces is an InputError that names the file.
  CleanedSolid clean(const VoxelImage& image) const;
};

/// Adds the positional IMAGE and --dims/--solid/--threshold/--voxel-size/--crop to cmd.
void add_image_options(CLI::App* cmd, ImageArgs& args);

}  // namespace demfem::meshing
