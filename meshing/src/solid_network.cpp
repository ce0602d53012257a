#include "demfem/meshing/solid_network.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdlib>
#include <map>

#include "demfem/common/error.hpp"

namespace demfem::meshing {

SolidPartition partition_solid(const VoxelImage& solid, const std::vector<Sphere>& spheres) {
  if (spheres.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw InputError("partition: too many spheres");
  SolidPartition partition;
  partition.owner.assign(solid.size(), -1);
  std::vector<double> power(solid.size(), std::numeric_limits<double>::infinity());
  const auto voxel_of = [](double x) { return static_cast<std::int64_t>(std::floor(x)); };
  const bool voronoi = std::getenv("CELLS_VORONOI") != nullptr;
  (void)voxel_of;
  for (std::size_t s = 0; s < spheres.size(); ++s) {
    const Sphere& sphere = spheres[s];
    const double c[3] = {sphere.x, sphere.y, sphere.z}, r2 = sphere.r * sphere.r;
    std::int64_t lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::max<std::int64_t>(0, static_cast<std::int64_t>(std::ceil(c[a] - sphere.r - 0.5)));
      hi[a] = std::min<std::int64_t>(solid.dims[a] - 1, static_cast<std::int64_t>(std::floor(c[a] + sphere.r - 0.5)));
    }
    for (std::int64_t k = lo[2]; k <= hi[2]; ++k)
      for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
        for (std::int64_t i = lo[0]; i <= hi[0]; ++i) {
          const double dx = i + 0.5 - c[0], dy = j + 0.5 - c[1], dz = k + 0.5 - c[2];
          const double d2 = dx * dx + dy * dy + dz * dz;
          if (d2 > r2) continue;
          const double p = voronoi ? d2 : d2 - r2;
          const std::size_t v = solid.index(i, j, k);
          if (!solid.data[v] || !(p < power[v])) continue;
          power[v] = p;
          partition.owner[v] = static_cast<std::int32_t>(s);
        }
  }
  std::vector<std::size_t> queue;
  for (std::size_t v = 0; v < solid.size(); ++v)
    if (solid.data[v] && partition.owner[v] >= 0) queue.push_back(v);
  partition.covered_voxels = queue.size();
  // Breadth-first over face neighbours from every owned voxel, in voxel order: each uncovered solid voxel
  // takes the owner of the voxel that reaches it first.
  const std::int64_t stride[3] = {1, solid.nx(), solid.nx() * solid.ny()};
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::size_t v = queue[head];
    const std::int64_t at[3] = {static_cast<std::int64_t>(v) % solid.nx(), (static_cast<std::int64_t>(v) / solid.nx()) % solid.ny(),
                                static_cast<std::int64_t>(v) / (solid.nx() * solid.ny())};
    for (int a = 0; a < 3; ++a)
      for (int side = -1; side <= 1; side += 2) {
        const std::int64_t q = at[a] + side;
        if (q < 0 || q >= solid.dims[a]) continue;
        const std::size_t w = static_cast<std::size_t>(static_cast<std::int64_t>(v) + side * stride[a]);
        if (!solid.data[w] || partition.owner[w] >= 0) continue;
        partition.owner[w] = partition.owner[v];
        queue.push_back(w);
      }
  }
  partition.flooded_voxels = queue.size() - partition.covered_voxels;
  partition.unowned_voxels = solid.count_solid() - queue.size();
  return partition;
}

BondNetwork solid_network(const VoxelImage& solid, const SolidPartition& partition) {
  if (partition.owner.size() != solid.size()) throw InputError("solid_network: the partition is of another image");
  // Per pair: the sum of the shared faces' normals, oriented from the lower sphere number to the higher, and of
  // their centres, and their count.
  struct Shared {
    std::array<double, 3> normal{}, centre{};
    double faces = 0;
  };
  std::map<std::pair<std::int32_t, std::int32_t>, Shared> shared;
  const std::int64_t stride[3] = {1, solid.nx(), solid.nx() * solid.ny()};
  for (std::int64_t k = 0; k < solid.nz(); ++k)
    for (std::int64_t j = 0; j < solid.ny(); ++j)
      for (std::int64_t i = 0; i < solid.nx(); ++i) {
        const std::size_t v = solid.index(i, j, k);
        const std::int32_t a = partition.owner[v];
        if (a < 0) continue;
        const std::int64_t at[3] = {i, j, k};
        for (int axis = 0; axis < 3; ++axis) {
          if (at[axis] + 1 >= solid.dims[axis]) continue;
          const std::int32_t b = partition.owner[v + static_cast<std::size_t>(stride[axis])];
          if (b < 0 || b == a) continue;
          Shared& sum = shared[{std::min(a, b), std::max(a, b)}];
          sum.normal[static_cast<std::size_t>(axis)] += a < b ? 1.0 : -1.0;
          for (int c = 0; c < 3; ++c) sum.centre[static_cast<std::size_t>(c)] += double(at[c]) + (c == axis ? 1.0 : 0.5);
          sum.faces += 1;
        }
      }
  BondNetwork network;
  network.necks.reserve(shared.size());
  for (const auto& [pair, sum] : shared) {
    const auto& n = sum.normal;
    network.necks.push_back({pair.first, pair.second, std::max(1.0, std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])),
                             {sum.centre[0] / sum.faces, sum.centre[1] / sum.faces, sum.centre[2] / sum.faces}});
  }
  for (const LoadedFace face : {LoadedFace::kBottom, LoadedFace::kTop}) {
    const std::int64_t k = face == LoadedFace::kBottom ? 0 : solid.nz() - 1;
    std::map<std::int32_t, std::array<double, 3>> area;  // count, sum of x, sum of y
    for (std::int64_t j = 0; j < solid.ny(); ++j)
      for (std::int64_t i = 0; i < solid.nx(); ++i) {
        const std::int32_t a = partition.owner[solid.index(i, j, k)];
        if (a < 0) continue;
        std::array<double, 3>& sum = area[a];
        sum[0] += 1.0, sum[1] += double(i) + 0.5, sum[2] += double(j) + 0.5;
      }
    for (const auto& [sphere, sum] : area) network.plates.push_back({sphere, face, sum[0], {sum[1] / sum[0], sum[2] / sum[0]}});
  }
  return network;
}

nlohmann::json network_report(const VoxelImage& solid, const std::vector<Sphere>& spheres, const SolidPartition& partition,
                              const BondNetwork& network) {
  std::vector<std::int32_t> degree(spheres.size(), 0);
  for (const NeckBond& b : network.necks) ++degree[static_cast<std::size_t>(b.i)], ++degree[static_cast<std::size_t>(b.j)];
  const auto isolated = std::count(degree.begin(), degree.end(), 0);
  // Bonded area crossing the plane z = h (bonds whose centres lie on either side, weighted by |n_z|) over the
  // solid voxel area of the layer at h: about one wherever the bonds carry the solid's section.
  nlohmann::json planes = nlohmann::json::array();
  for (int q = 1; q <= 9; ++q) {
    const std::int64_t layer = q * solid.nz() / 10;
    const double h = double(layer) + 0.5;
    double bonded = 0, area = 0;
    for (const NeckBond& b : network.necks) {
      const Sphere &s = spheres[static_cast<std::size_t>(b.i)], &t = spheres[static_cast<std::size_t>(b.j)];
      if ((s.z < h) == (t.z < h)) continue;
      const double dx = t.x - s.x, dy = t.y - s.y, dz = t.z - s.z;
      bonded += b.area * std::abs(dz) / std::sqrt(dx * dx + dy * dy + dz * dz);
    }
    for (std::int64_t j = 0; j < solid.ny(); ++j)
      for (std::int64_t i = 0; i < solid.nx(); ++i) area += solid.solid(i, j, layer);
    planes.push_back({{"z", h}, {"bonded_area_over_solid_area", area > 0 ? bonded / area : 0.0}});
  }
  double bottom = 0, top = 0;
  for (const PlateFace& p : network.plates) (p.face == LoadedFace::kBottom ? bottom : top) += p.area;
  return {{"rule", "solid_neck"},
          {"bonds", network.necks.size()},
          {"bonds_per_sphere", spheres.empty() ? 0.0 : 2.0 * double(network.necks.size()) / double(spheres.size())},
          {"spheres_without_bonds", isolated},
          {"plate_faces", {{"bottom_spheres", std::count_if(network.plates.begin(), network.plates.end(),
                                                            [](const PlateFace& p) { return p.face == LoadedFace::kBottom; })},
                           {"bottom_area", bottom},
                           {"top_spheres", std::count_if(network.plates.begin(), network.plates.end(),
                                                         [](const PlateFace& p) { return p.face == LoadedFace::kTop; })},
                           {"top_area", top}}},
          {"covered_voxels", partition.covered_voxels},
          {"flooded_voxels", partition.flooded_voxels},
          {"unowned_voxels", partition.unowned_voxels},
          {"section_planes", planes}};
}

}  // namespace demfem::meshing
