#include "demfem/meshing/image.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "demfem/common/error.hpp"

namespace demfem::meshing {
namespace {

using ValueTable = std::array<std::uint8_t, 256>;  // stored value -> 1 (solid) or 0 (pore)

std::array<std::size_t, 256> histogram(const std::vector<std::uint8_t>& values) {
  std::array<std::size_t, 256> counts{};
  for (const std::uint8_t v : values) ++counts[v];
  return counts;
}

/// The default selection: the data must be binary already, 1 = solid.
ValueTable binary_table(const std::vector<std::uint8_t>& values) {
  const auto counts = histogram(values);
  std::vector<int> seen;
  for (int v = 0; v < 256; ++v)
    if (counts[static_cast<std::size_t>(v)] > 0) seen.push_back(v);
  if (std::any_of(seen.begin(), seen.end(), [](int v) { return v > 1; })) {
    constexpr std::size_t kShown = 8;
    std::string list;
    for (std::size_t n = 0; n < std::min(seen.size(), kShown); ++n) list += (n ? ", " : "") + std::to_string(seen[n]);
    if (seen.size() > kShown) list += fmt::format(" ... ({} distinct values)", seen.size());
    throw InputError(
        fmt::format("image is not binary (values seen: {}); choose the solid phase with --solid or --threshold", list));
  }
  ValueTable table{};
  table[1] = 1;
  return table;
}

ValueTable solid_values_table(const std::vector<int>& solid_values) {
  ValueTable table{};
  for (const int v : solid_values) {
    if (v < 0 || v > 255) throw InputError(fmt::format("--solid value {} is outside the uint8 range 0..255", v));
    table[static_cast<std::size_t>(v)] = 1;
  }
  return table;
}

ValueTable threshold_table(double threshold) {
  require_finite("--threshold", threshold);
  ValueTable table{};
  for (int v = 0; v < 256; ++v) table[static_cast<std::size_t>(v)] = v >= threshold ? 1 : 0;
  return table;
}

}  // namespace

std::size_t VoxelImage::count_solid() const {
  return static_cast<std::size_t>(std::count_if(data.begin(), data.end(), [](std::uint8_t v) { return v != 0; }));
}

// NaN for an empty image: its porosity is undefined.
double VoxelImage::porosity() const { return 1.0 - static_cast<double>(count_solid()) / static_cast<double>(size()); }

std::string to_string(const Dims& dims) { return fmt::format("{} x {} x {}", dims[0], dims[1], dims[2]); }

std::size_t checked_voxel_count(const Dims& dims, const std::string& source) {
  std::int64_t count = 1;
  for (const std::int64_t n : dims) {
    if (n <= 0) throw InputError(fmt::format("{}: dimensions {} must all be positive", source, to_string(dims)));
    if (count > std::numeric_limits<std::int64_t>::max() / n)
      throw InputError(fmt::format("{}: dimensions {} are too large", source, to_string(dims)));
    count *= n;
  }
  return static_cast<std::size_t>(count);
}

VoxelImage make_image(const Dims& dims, double voxel_size_m) {
  VoxelImage image;
  image.dims = dims;
  image.data.assign(checked_voxel_count(dims, "image"), 0);
  image.voxel_size_m = require_non_negative("voxel size", voxel_size_m);
  return image;
}

VoxelImage select_solid(const RawVolume& volume, const PhaseSelection& phase) {
  if (!phase.solid_values.empty() && phase.threshold)
    throw InputError("choose the solid phase with either --solid or --threshold, not both");
  const ValueTable table = phase.threshold               ? threshold_table(*phase.threshold)
                           : !phase.solid_values.empty() ? solid_values_table(phase.solid_values)
                                                         : binary_table(volume.values);
  VoxelImage image;
  image.dims = volume.dims;
  image.voxel_size_m = volume.voxel_size_m;
  image.data.resize(volume.values.size());
  std::transform(volume.values.begin(), volume.values.end(), image.data.begin(),
                 [&table](std::uint8_t v) { return table[v]; });
  return image;
}

VoxelImage crop_image(const VoxelImage& image, const Crop& crop) {
  for (int a = 0; a < 3; ++a)
    if (crop.origin[a] < 0 || crop.size[a] < 1 || crop.origin[a] > image.dims[a] - crop.size[a])
      throw InputError(fmt::format("crop origin {} size {} does not lie inside the image of {} voxels", to_string(crop.origin),
                                   to_string(crop.size), to_string(image.dims)));
  VoxelImage out = make_image(crop.size, image.voxel_size_m);
  for (std::int64_t k = 0; k < crop.size[2]; ++k)
    for (std::int64_t j = 0; j < crop.size[1]; ++j) {
      const auto from = image.data.begin() + static_cast<std::ptrdiff_t>(
                                                 image.index(crop.origin[0], crop.origin[1] + j, crop.origin[2] + k));
      std::copy(from, from + crop.size[0], out.data.begin() + static_cast<std::ptrdiff_t>(out.index(0, j, k)));
    }
  return out;
}

VoxelImage read_image(const std::string& path, const ReadOptions& options) {
  const RawVolume volume = read_volume(path, options.dims);
  VoxelImage image;
  try {
    image = select_solid(volume, options.phase);
    if (options.crop) image = crop_image(image, *options.crop);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", path, e.what()));
  }
  if (!options.allow_no_solid && image.count_solid() == 0)
    throw InputError(fmt::format("{}: image has no solid voxels (check the phase selection)", path));
  return image;
}

}  // namespace demfem::meshing
