#pragma once
// The bonds of a sphere model as the solid defines them, the exchange format between meshing/ (which
// knows the image) and dem/ (which does not): for every pair of spheres whose parts of the solid touch,
// the area of the solid they share, and for every sphere whose part touches a loaded face of the box, the
// area it presses on the plate with (issue 13; meshing/solid_network.hpp says how the solid is split).
// Sphere numbers are rows of the sphere model, areas are in voxel faces (voxel edge squared).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace demfem {

struct NeckBond {
  std::int32_t i = 0, j = 0;  ///< i < j
  double area = 0;            ///< > 0
  /// Centroid of the shared area (voxel coordinates): where the bond acts. Under a uniform strain the forces
  /// of bonds placed at their facets' centroids balance each sphere's moments exactly; placed on the line of
  /// centres they turn the spheres (the rigid-body-spring condition of elastic uniformity).
  std::array<double, 3> centroid{};
};

enum class LoadedFace : std::uint8_t { kBottom = 0, kTop = 1 };  ///< z = 0 and z = nz

struct PlateFace {
  std::int32_t sphere = 0;
  LoadedFace face = LoadedFace::kBottom;
  double area = 0;                   ///< > 0
  std::array<double, 2> centroid{};  ///< x, y of the area's centroid on the plate
};

struct BondNetwork {
  std::vector<NeckBond> necks;  ///< sorted by (i, j), each pair once
  std::vector<PlateFace> plates;  ///< sorted by (face, sphere), each once

  bool empty() const { return necks.empty() && plates.empty(); }
  /// Throws InputError naming the first entry that refers to a sphere outside [0, spheres), a pair with
  /// i >= j, a repeated entry, an area that is not a positive finite number, or a centroid that is not finite.
  void validate(std::size_t spheres, const std::string& source) const;
};

/// CSV with the header `kind,sphere_i,sphere_j,area,x,y,z`: kind `neck` (two spheres) or `bottom` / `top` (one
/// sphere, sphere_j empty; z is ignored on reading), one entry a line, x, y, z the area's centroid. Reading validates against the number of spheres and names
/// the file and line of anything malformed.
void write_bond_network_csv(const std::string& path, const BondNetwork& network);
BondNetwork read_bond_network_csv(const std::string& path, std::size_t spheres);

}  // namespace demfem
