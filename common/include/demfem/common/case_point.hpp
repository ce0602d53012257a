#pragma once
// A control point of a case file's `[points]` table (NAME = [x, y, z], voxel coordinates), read by
// read_case_points (case_table.hpp) for the validation, the DEM and the FEM alike.
#include <array>
#include <string>

namespace demfem {

struct CasePoint {
  std::string id;
  std::array<double, 3> xyz{};
};

}  // namespace demfem
