// TetMesh <-> deal.II triangulation, and deal.II-generated box meshes for tests and benchmarks.
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/tria.h>

#include <algorithm>
#include <map>

#include "demfem/common/error.hpp"
#include "system.hpp"

namespace demfem::fem {
namespace internal {

Lame lame(const Material& m) {
  const double E = m.youngs_modulus, nu = m.poisson_ratio;
  return {E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))};
}

void build_triangulation(const meshing::TetMesh& mesh, dealii::Triangulation<3>& tria) {
  std::vector<dealii::Point<3>> vertices;
  vertices.reserve(mesh.vertices.size());
  for (const auto& p : mesh.vertices) vertices.emplace_back(p[0], p[1], p[2]);
  std::vector<dealii::CellData<3>> cells(mesh.tets.size(), dealii::CellData<3>(4));
  for (std::size_t t = 0; t < mesh.tets.size(); ++t)
    for (unsigned v = 0; v < 4; ++v) cells[t].vertices[v] = static_cast<unsigned>(mesh.tets[t][v]);
  tria.create_triangulation(vertices, cells, dealii::SubCellData());

  // Boundary ids from the mesh's classified triangles (keyed by their sorted vertex numbers,
  // which deal.II keeps as given).
  std::map<std::array<unsigned, 3>, int> id_of_triangle;
  for (const auto& tri : mesh.boundary) {
    std::array<unsigned, 3> key{static_cast<unsigned>(tri.vertices[0]), static_cast<unsigned>(tri.vertices[1]),
                                static_cast<unsigned>(tri.vertices[2])};
    std::sort(key.begin(), key.end());
    id_of_triangle[key] = tri.id;
  }
  for (const auto& cell : tria.active_cell_iterators())
    for (const unsigned f : cell->face_indices()) {
      if (!cell->face(f)->at_boundary()) continue;
      std::array<unsigned, 3> key{cell->face(f)->vertex_index(0), cell->face(f)->vertex_index(1),
                                  cell->face(f)->vertex_index(2)};
      std::sort(key.begin(), key.end());
      const auto it = id_of_triangle.find(key);
      if (it == id_of_triangle.end()) throw InputError("mesh: a boundary face is missing from the classified boundary");
      cell->face(f)->set_boundary_id(static_cast<dealii::types::boundary_id>(it->second));
    }
}

}  // namespace internal

meshing::TetMesh structured_box_mesh(const std::array<unsigned, 3>& n, const std::array<double, 3>& lengths) {
  for (int a = 0; a < 3; ++a) {
    if (n[a] == 0) throw InputError("structured_box_mesh: every subdivision count must be positive");
    require_positive("structured_box_mesh length", lengths[a]);
  }
  dealii::Triangulation<3> hexes, tets;
  dealii::GridGenerator::subdivided_hyper_rectangle(hexes, {n[0], n[1], n[2]}, dealii::Point<3>(),
                                                    dealii::Point<3>(lengths[0], lengths[1], lengths[2]));
  dealii::GridGenerator::convert_hypercube_to_simplex_mesh(hexes, tets);
  meshing::TetMesh mesh;
  for (const auto& p : tets.get_vertices()) mesh.vertices.push_back({p[0], p[1], p[2]});
  for (const auto& cell : tets.active_cell_iterators())
    mesh.tets.push_back({cell->vertex_index(0), cell->vertex_index(1), cell->vertex_index(2), cell->vertex_index(3)});
  mesh.box.hi = lengths;
  meshing::finalize_mesh(mesh);
  return mesh;
}

}  // namespace demfem::fem
