#include "demfem/meshing/solid_cleaning.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem::meshing {
namespace {

constexpr std::int32_t kPore = -1;

struct ComponentInfo {
  std::size_t voxels = 0;
  std::int64_t k_min = std::numeric_limits<std::int64_t>::max();
  std::int64_t k_max = -1;
};

// Labels face-connected solid components by breadth-first flood fill (an explicit queue, so a
// 200^3 image cannot overflow the stack). label[v] is the component of voxel v or kPore.
std::vector<ComponentInfo> label_components(const VoxelImage& image, std::vector<std::int32_t>& label) {
  const std::int64_t nx = image.nx(), ny = image.ny(), nz = image.nz();
  label.assign(image.size(), kPore);
  std::vector<ComponentInfo> components;
  std::vector<std::size_t> queue;
  for (std::size_t seed = 0; seed < image.size(); ++seed) {
    if (image.data[seed] == 0 || label[seed] != kPore) continue;
    if (components.size() >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
      throw InputError("solid cleaning: too many solid components");
    const auto id = static_cast<std::int32_t>(components.size());
    ComponentInfo info;
    queue.clear();
    queue.push_back(seed);
    label[seed] = id;
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const std::size_t v = queue[head];
      const auto i = static_cast<std::int64_t>(v % static_cast<std::size_t>(nx));
      const auto j = static_cast<std::int64_t>((v / static_cast<std::size_t>(nx)) % static_cast<std::size_t>(ny));
      const auto k = static_cast<std::int64_t>(v / static_cast<std::size_t>(nx * ny));
      ++info.voxels;
      info.k_min = std::min(info.k_min, k);
      info.k_max = std::max(info.k_max, k);
      const auto visit = [&](std::int64_t a, std::int64_t b, std::int64_t c) {
        const std::size_t w = image.index(a, b, c);
        if (image.data[w] != 0 && label[w] == kPore) {
          label[w] = id;
          queue.push_back(w);
        }
      };
      if (i > 0) visit(i - 1, j, k);
      if (i + 1 < nx) visit(i + 1, j, k);
      if (j > 0) visit(i, j - 1, k);
      if (j + 1 < ny) visit(i, j + 1, k);
      if (k > 0) visit(i, j, k - 1);
      if (k + 1 < nz) visit(i, j, k + 1);
    }
    components.push_back(info);
  }
  return components;
}

}  // namespace

CleanedSolid clean_solid(const VoxelImage& image) {
  if (image.data.size() != image.size() || image.size() == 0)
    throw InputError("solid cleaning: image data does not match its dimensions");
  std::vector<std::int32_t> label;
  const std::vector<ComponentInfo> components = label_components(image, label);

  const std::int64_t top_layer = image.nz() - 1;
  std::vector<char> keep(components.size(), 0);
  CleanedSolid result{image, {}};
  SolidCleaningReport& report = result.report;
  report.components = components.size();
  const ComponentInfo* largest = nullptr;
  for (std::size_t c = 0; c < components.size(); ++c) {
    const ComponentInfo& info = components[c];
    report.solid_voxels_before += info.voxels;
    keep[c] = info.k_min == 0 && info.k_max == top_layer;
    if (keep[c]) {
      ++report.components_kept;
      report.solid_voxels_kept += info.voxels;
    } else {
      report.solid_voxels_removed += info.voxels;
      report.largest_removed_component = std::max(report.largest_removed_component, info.voxels);
    }
    if (largest == nullptr || info.voxels > largest->voxels) largest = &info;
  }
  if (report.components_kept == 0) {
    if (largest == nullptr)
      throw InputError("solid cleaning: the image has no solid voxel");
    throw InputError(fmt::format(
        "solid cleaning: no face-connected solid component touches both loaded faces z = 0 and z = {} "
        "({} components; the largest has {} voxels and spans layers k = {}..{})",
        image.nz(), components.size(), largest->voxels, largest->k_min, largest->k_max));
  }
  for (std::size_t v = 0; v < label.size(); ++v)
    if (label[v] != kPore && !keep[static_cast<std::size_t>(label[v])]) result.image.data[v] = 0;
  return result;
}

nlohmann::json to_json(const SolidCleaningReport& report) {
  return {{"connectivity", "face (6-neighbour)"},
          {"solid_voxels_before", report.solid_voxels_before},
          {"solid_voxels_kept", report.solid_voxels_kept},
          {"solid_voxels_removed", report.solid_voxels_removed},
          {"components", report.components},
          {"components_kept", report.components_kept},
          {"largest_removed_component", report.largest_removed_component}};
}

}  // namespace demfem::meshing
