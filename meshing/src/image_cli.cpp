#include "demfem/meshing/image_cli.hpp"

#include <cmath>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "demfem/common/cli_checks.hpp"
#include "demfem/common/error.hpp"

namespace demfem::meshing {

ReadOptions ImageArgs::options() const {
  ReadOptions options;
  if (!dims.empty()) {
    if (dims.size() != 3) throw InputError("--dims needs three values NX NY NZ");
    options.dims = Dims{dims[0], dims[1], dims[2]};
  }
  options.phase.solid_values = solid_values;
  if (std::isnan(threshold)) throw InputError("--threshold is not a number (nan)");
  if (threshold >= 0) options.phase.threshold = threshold;
  if (!crop.empty()) {
    if (crop.size() != 6) throw InputError("--crop needs six values X0 Y0 Z0 NX NY NZ");
    options.crop = Crop{{crop[0], crop[1], crop[2]}, {crop[3], crop[4], crop[5]}};
  }
  return options;
}

VoxelImage ImageArgs::read() const {
  if (voxel_size_m != 0) require_positive("--voxel-size", voxel_size_m);
  VoxelImage image = read_image(path, options());
  if (voxel_size_m > 0) image.voxel_size_m = voxel_size_m;
  return image;
}

CleanedSolid ImageArgs::clean(const VoxelImage& image) const {
  try {
    return clean_solid(image);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", path, e.what()));
  }
}

void add_image_options(CLI::App* cmd, ImageArgs& args) {
  cmd->add_option("IMAGE", args.path, "voxel image: .raw (with --dims), .mhd, .tif/.tiff, a folder of TIFF slices, .npy")
      ->required();
  cmd->add_option("--dims", args.dims, "NX NY NZ of a headerless .raw image")->expected(3);
  cmd->add_option("--solid", args.solid_values, "stored value(s) that are solid, e.g. --solid 1,2")->delimiter(',');
  cmd->add_option("--threshold", args.threshold, "stored values >= T are solid")->check(kNonNegativeNumber);
  cmd->add_option("--voxel-size", args.voxel_size_m, "physical voxel edge [m] (overrides the file)")
      ->check(kPositiveNumber);
  cmd->add_option("--crop", args.crop, "use only the box of voxels X0 Y0 Z0 NX NY NZ (origin and size) of the image")
      ->expected(6);
}

}  // namespace demfem::meshing
