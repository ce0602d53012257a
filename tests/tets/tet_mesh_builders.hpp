#pragma once
// Small tet meshes built by hand for the tests of meshing/tets.
#include <algorithm>
#include <array>
#include <cstddef>

#include "demfem/meshing/tet_mesh.hpp"

namespace demfem::meshing::testing {

/// The index of vertex p in the mesh, added if it is not there yet (so pieces share corners).
inline std::size_t vertex_at(TetMesh& mesh, const std::array<double, 3>& p) {
  const auto it = std::find(mesh.vertices.begin(), mesh.vertices.end(), p);
  if (it != mesh.vertices.end()) return static_cast<std::size_t>(it - mesh.vertices.begin());
  mesh.vertices.push_back(p);
  return mesh.vertices.size() - 1;
}

/// The unit cube with its low corner at `corner`, as the 6 Kuhn tets around its main diagonal;
/// cubes added side by side share faces.
inline void add_unit_cube(TetMesh& mesh, const std::array<double, 3>& corner) {
  const auto v = [&mesh, &corner](int i, int j, int k) {
    return vertex_at(mesh, {corner[0] + i, corner[1] + j, corner[2] + k});
  };
  const std::size_t a = v(0, 0, 0), g = v(1, 1, 1);
  mesh.tets.push_back({a, v(1, 0, 0), v(1, 1, 0), g});
  mesh.tets.push_back({a, v(1, 1, 0), v(0, 1, 0), g});
  mesh.tets.push_back({a, v(0, 1, 0), v(0, 1, 1), g});
  mesh.tets.push_back({a, v(0, 1, 1), v(0, 0, 1), g});
  mesh.tets.push_back({a, v(0, 0, 1), v(1, 0, 1), g});
  mesh.tets.push_back({a, v(1, 0, 1), v(1, 0, 0), g});
}

}  // namespace demfem::meshing::testing
