#pragma once
// The sphere-model exchange format between meshing/ and dem/ (DESIGN.md §3): CSV with the
// header `x,y,z,r`, voxel units, one sphere per line in selection order.
#include <string>
#include <vector>

namespace demfem {

struct Sphere {
  double x = 0, y = 0, z = 0, r = 0;
};

/// Reads a sphere CSV; throws InputError on a missing file, a wrong header, a malformed or
/// non-finite value, a non-positive radius, or an empty file (the line number is named).
std::vector<Sphere> read_spheres_csv(const std::string& path);

/// Writes spheres with the header `x,y,z,r` and full round-trip precision.
void write_spheres_csv(const std::string& path, const std::vector<Sphere>& spheres);

}  // namespace demfem
