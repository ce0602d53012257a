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

/// Rows of comma-separated finite numbers under `header` (such as "x,y,z"), blank lines skipped, flattened row
/// by row. `kind` names the file in messages ("sphere", "control-point"), `rows` what its rows hold ("spheres").
/// Throws InputError naming the file, and the line of a malformed or non-finite value; row_lines, when given,
/// receives each row's line number.
std::vector<double> read_number_rows(const std::string& path, const std::string& header, const std::string& kind,
                                     const std::string& rows, std::vector<std::size_t>* row_lines = nullptr);

/// Writes spheres with the header `x,y,z,r` and full round-trip precision.
void write_spheres_csv(const std::string& path, const std::vector<Sphere>& spheres);

}  // namespace demfem
