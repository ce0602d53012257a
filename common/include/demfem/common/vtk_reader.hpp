#pragma once
// Reads back the ParaView files this suite writes (vtk_writer.hpp: XML, appended raw data, UInt64 block
// headers, Float64 points and point arrays), so later stages can take a DEM frame as their input. Not a general
// VTK reader: other encodings are refused by name.
#include <string>
#include <utility>
#include <vector>

#include "demfem/common/vtk_writer.hpp"

namespace demfem::vtk {

/// The points and the Float64 point-data arrays of a .vtp (lines and line data are not read); InputError naming
/// the file on anything it cannot read (missing, truncated, another encoding).
PolyData read_vtp_points(const std::string& path);
/// The (time, file) entries of a .pvd collection, files as written (relative to the .pvd).
std::vector<std::pair<double, std::string>> read_pvd(const std::string& path);

}  // namespace demfem::vtk
