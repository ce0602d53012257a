#include "demfem/meshing/generators.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem::meshing {
namespace {

void check_size(int size) {
  if (size < 4) throw InputError(fmt::format("lattice size must be at least 4 voxels, got {}", size));
}

void check_radius(const char* name, double fraction) {
  require_positive(name, fraction);
  if (fraction >= 1.0) throw InputError(fmt::format("{} = {} must be below 1 (fraction of the lattice constant)", name, fraction));
}

}  // namespace

std::vector<Sphere> fcc_sites(int size, const FccRadii& radii) {
  check_size(size);
  check_radius("fcc corner radius", radii.corner);
  check_radius("fcc top/bottom face radius", radii.top_bottom_face);
  check_radius("fcc side face radius", radii.side_face);
  const double a = size, h = 0.5 * size;
  std::vector<Sphere> s;
  for (double z : {0.0, a})
    for (double y : {0.0, a})
      for (double x : {0.0, a}) s.push_back({x, y, z, radii.corner * a});
  s.push_back({h, h, 0.0, radii.top_bottom_face * a});
  s.push_back({h, h, a, radii.top_bottom_face * a});
  s.push_back({0.0, h, h, radii.side_face * a});
  s.push_back({a, h, h, radii.side_face * a});
  s.push_back({h, 0.0, h, radii.side_face * a});
  s.push_back({h, a, h, radii.side_face * a});
  return s;
}

std::vector<std::string> fcc_site_kinds(int) {
  std::vector<std::string> kinds(8, "C");
  kinds.insert(kinds.end(), {"B", "T", "S", "S", "S", "S"});
  return kinds;
}

std::vector<Sphere> bcc_sites(int size, const BccRadii& radii) {
  check_size(size);
  check_radius("bcc corner radius", radii.corner);
  check_radius("bcc centre radius", radii.centre);
  const double a = size;
  std::vector<Sphere> s;
  for (double z : {0.0, a})
    for (double y : {0.0, a})
      for (double x : {0.0, a}) s.push_back({x, y, z, radii.corner * a});
  s.push_back({0.5 * a, 0.5 * a, 0.5 * a, radii.centre * a});
  return s;
}

std::vector<std::string> bcc_site_kinds(int) {
  std::vector<std::string> kinds(8, "C");
  kinds.push_back("M");
  return kinds;
}

VoxelImage rasterize_lattice(const std::vector<Sphere>& sites, int size) {
  check_size(size);
  VoxelImage image = make_image({size, size, size});
  for (std::int64_t k = 0; k < size; ++k)
    for (std::int64_t j = 0; j < size; ++j)
      for (std::int64_t i = 0; i < size; ++i) {
        const double x = i + 0.5, y = j + 0.5, z = k + 0.5;
        for (const Sphere& s : sites) {
          const double dx = x - s.x, dy = y - s.y, dz = z - s.z;
          if (dx * dx + dy * dy + dz * dz <= s.r * s.r) {
            image.data[image.index(i, j, k)] = 1;
            break;
          }
        }
      }
  return image;
}

std::vector<SitePair> lattice_pairs(const std::vector<Sphere>& sites, const std::vector<std::string>& kinds) {
  // For each kind pair keep the closest pair and, among equally close ones, the one whose gap
  // closes first under vertical compression (vertical pairs are the ones that meet).
  std::map<std::string, SitePair> best;
  for (std::size_t p = 0; p < sites.size(); ++p)
    for (std::size_t q = p + 1; q < sites.size(); ++q) {
      const Sphere &a = sites[p], &b = sites[q];
      const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
      const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
      SitePair pair;
      pair.kind = std::min(kinds[p], kinds[q]) + "-" + std::max(kinds[p], kinds[q]);
      pair.centre_distance = d;
      pair.surface_gap = d - a.r - b.r;
      const double reach = a.r + b.r, horizontal2 = dx * dx + dy * dy;
      if (pair.surface_gap > 0 && std::abs(dz) > 0 && reach * reach > horizontal2)
        pair.affine_contact_strain = 1.0 - std::sqrt(reach * reach - horizontal2) / std::abs(dz);
      auto it = best.find(pair.kind);
      const double tol = 1e-9 * d;
      if (it == best.end() || d < it->second.centre_distance - tol ||
          (std::abs(d - it->second.centre_distance) <= tol && pair.affine_contact_strain >= 0 &&
           (it->second.affine_contact_strain < 0 || pair.affine_contact_strain < it->second.affine_contact_strain)))
        best[pair.kind] = pair;
    }
  std::vector<SitePair> out;
  for (auto& [kind, pair] : best) out.push_back(pair);
  std::sort(out.begin(), out.end(), [](const SitePair& x, const SitePair& y) { return x.centre_distance < y.centre_distance; });
  return out;
}

}  // namespace demfem::meshing
