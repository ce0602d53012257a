#pragma once
// ParaView XML writers (.vtp poly data, .vtu unstructured grid, .pvd series), binary appended
// raw encoding so 10^6-sphere frames stay small and fast to write.
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace demfem::vtk {

/// One named data array; values are stored tuple by tuple (components per tuple).
struct Array {
  std::string name;
  int components = 1;
  std::vector<double> values;
};

/// Points with optional line cells (bonds, contacts) between point indices.
struct PolyData {
  std::vector<double> points;                       // x0 y0 z0 x1 ...
  std::vector<Array> point_data;
  std::vector<std::pair<std::int64_t, std::int64_t>> lines;
  std::vector<Array> line_data;                     // one tuple per line
};

/// Unstructured grid of one or more VTK cell types (10 = tetra, 24 = quadratic tetra, 5 = triangle).
struct UnstructuredGrid {
  std::vector<double> points;
  std::vector<std::int64_t> connectivity;
  std::vector<std::int64_t> offsets;  // end offset of each cell in connectivity
  std::vector<std::uint8_t> types;
  std::vector<Array> point_data;
  std::vector<Array> cell_data;
};

/// Writes a .vtp file; throws InputError if it cannot be written or an array has the wrong size.
void write_vtp(const std::string& path, const PolyData& data);
/// Writes a .vtu file; throws InputError likewise.
void write_vtu(const std::string& path, const UnstructuredGrid& grid);
/// Writes a .vti image of nx x ny x nz unit cells (voxel units) with Float64 cell arrays (x fastest).
void write_vti(const std::string& path, const std::array<std::int64_t, 3>& dims, const std::vector<Array>& cell_data);
/// Writes a .pvd collection: (time, file relative to the .pvd) for each frame.
void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& frames);

}  // namespace demfem::vtk
