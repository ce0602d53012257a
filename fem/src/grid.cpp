// TetMesh -> distributed deal.II triangulation, and deal.II-generated box meshes for tests and benchmarks.
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/tria.h>
#include <deal.II/grid/tria_description.h>

#include <algorithm>
#include <functional>
#include <numeric>

#include "demfem/common/error.hpp"
#include "system.hpp"

namespace demfem::fem {
namespace internal {

Lame lame(const Material& m) {
  const double E = m.young_modulus, nu = m.poisson_ratio;
  return {E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))};
}

namespace {

// Owner rank of every tet: recursive coordinate bisection of the tet centroids, each cut across
// the longest extent of its part and in proportion to the ranks on either side. Every rank
// computes the same partition from the same mesh (ties broken by tet number), so no rank has to
// send one; compact parts keep the interface, and so the ghost layer and the communication, small.
std::vector<unsigned> partition_tets(const meshing::TetMesh& mesh, unsigned parts) {
  std::vector<unsigned> owner(mesh.tets.size(), 0);
  if (parts <= 1) return owner;
  std::vector<std::array<double, 3>> centroid(mesh.tets.size(), {0, 0, 0});
  for (std::size_t t = 0; t < mesh.tets.size(); ++t)
    for (std::size_t v : mesh.tets[t])
      for (int a = 0; a < 3; ++a) centroid[t][a] += 0.25 * mesh.vertices[v][a];
  std::vector<std::size_t> order(mesh.tets.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  const std::function<void(std::size_t, std::size_t, unsigned, unsigned)> bisect = [&](std::size_t begin, std::size_t end,
                                                                                       unsigned first_rank, unsigned ranks) {
    if (ranks == 1) {
      for (std::size_t i = begin; i < end; ++i) owner[order[i]] = first_rank;
      return;
    }
    std::array<double, 3> lo = centroid[order[begin]], hi = lo;
    for (std::size_t i = begin; i < end; ++i)
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], centroid[order[i]][a]);
        hi[a] = std::max(hi[a], centroid[order[i]][a]);
      }
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (hi[a] - lo[a] > hi[axis] - lo[axis]) axis = a;
    const unsigned left_ranks = ranks / 2;
    const std::size_t split = begin + (end - begin) * left_ranks / ranks;
    std::nth_element(order.begin() + static_cast<std::ptrdiff_t>(begin), order.begin() + static_cast<std::ptrdiff_t>(split),
                     order.begin() + static_cast<std::ptrdiff_t>(end), [&](std::size_t p, std::size_t q) {
                       return centroid[p][axis] < centroid[q][axis] || (centroid[p][axis] == centroid[q][axis] && p < q);
                     });
    bisect(begin, split, first_rank, left_ranks);
    bisect(split, end, first_rank + left_ranks, ranks - left_ranks);
  };
  bisect(0, mesh.tets.size(), 0, parts);
  return owner;
}

// Boundary id of each classified triangle, found from its smallest vertex (CSR over the vertices:
// a handful of triangles per vertex, so a lookup is a short scan instead of a tree search).
class BoundaryLookup {
 public:
  explicit BoundaryLookup(const meshing::TetMesh& mesh) : offset_(mesh.vertices.size() + 1, 0) {
    for (const auto& tri : mesh.boundary) ++offset_[smallest(tri.vertices) + 1];
    std::partial_sum(offset_.begin(), offset_.end(), offset_.begin());
    entries_.resize(mesh.boundary.size());
    std::vector<std::size_t> next(offset_.begin(), offset_.end() - 1);
    for (const auto& tri : mesh.boundary) {
      auto key = tri.vertices;
      std::sort(key.begin(), key.end());
      entries_[next[key[0]]++] = {key[1], key[2], tri.id};
    }
  }
  /// The id of the triangle with these (sorted) vertices, or -1 when it is not a boundary triangle.
  int find(const std::array<std::size_t, 3>& sorted) const {
    for (std::size_t i = offset_[sorted[0]]; i < offset_[sorted[0] + 1]; ++i)
      if (entries_[i].b == sorted[1] && entries_[i].c == sorted[2]) return entries_[i].id;
    return -1;
  }

 private:
  struct Entry {
    std::size_t b, c;
    int id;
  };
  static std::size_t smallest(const std::array<std::size_t, 3>& v) { return std::min({v[0], v[1], v[2]}); }
  std::vector<std::size_t> offset_;
  std::vector<Entry> entries_;
};

}  // namespace

std::vector<std::size_t> build_triangulation(const meshing::TetMesh& mesh, dealii::parallel::fullydistributed::Triangulation<3>& tria) {
  const MPI_Comm comm = tria.get_communicator();
  const unsigned rank = dealii::Utilities::MPI::this_mpi_process(comm);
  const std::vector<unsigned> owner = partition_tets(mesh, dealii::Utilities::MPI::n_mpi_processes(comm));

  // This rank's cells and the ghost layer deal.II needs: every cell that shares a vertex with
  // one of them (what create_description_from_triangulation keeps), built directly from the
  // TetMesh instead of from a serial deal.II triangulation of the whole mesh on every rank.
  std::vector<char> near_owned(mesh.vertices.size(), 0);
  for (std::size_t t = 0; t < mesh.tets.size(); ++t)
    if (owner[t] == rank)
      for (std::size_t v : mesh.tets[t]) near_owned[v] = 1;
  std::vector<std::size_t> relevant_tets;
  std::vector<unsigned> local_vertex(mesh.vertices.size(), dealii::numbers::invalid_unsigned_int);
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    const auto& tet = mesh.tets[t];
    if (!std::any_of(tet.begin(), tet.end(), [&](std::size_t v) { return near_owned[v] != 0; })) continue;
    relevant_tets.push_back(t);
    for (std::size_t v : tet) local_vertex[v] = 0;
  }
  // Local vertices and cells keep the mesh's relative order (deal.II keeps the order it is given).
  dealii::TriangulationDescription::Description<3, 3> description;
  std::vector<std::size_t> global_vertex;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    if (local_vertex[v] == 0) {
      local_vertex[v] = static_cast<unsigned>(global_vertex.size());
      global_vertex.push_back(v);
      const auto& p = mesh.vertices[v];
      description.coarse_cell_vertices.emplace_back(p[0], p[1], p[2]);
    }

  const BoundaryLookup boundary(mesh);
  const dealii::ReferenceCell tet_reference = dealii::ReferenceCells::Tetrahedron;
  description.coarse_cells.resize(relevant_tets.size(), dealii::CellData<3>(4));
  description.coarse_cell_index_to_coarse_cell_id.resize(relevant_tets.size());
  description.cell_infos.resize(1);
  auto& infos = description.cell_infos[0];
  infos.resize(relevant_tets.size());
  int owned_boundary_faces = 0;
  for (std::size_t i = 0; i < relevant_tets.size(); ++i) {
    const auto& tet = mesh.tets[relevant_tets[i]];
    for (unsigned v = 0; v < 4; ++v) description.coarse_cells[i].vertices[v] = local_vertex[tet[v]];
    description.coarse_cell_index_to_coarse_cell_id[i] = relevant_tets[i];
    auto& info = infos[i];
    info.id = dealii::CellId(relevant_tets[i], {}).to_binary<3>();
    info.subdomain_id = owner[relevant_tets[i]];
    info.level_subdomain_id = owner[relevant_tets[i]];
    info.manifold_id = dealii::numbers::flat_manifold_id;
    info.manifold_line_ids.fill(dealii::numbers::flat_manifold_id);
    info.manifold_quad_ids.fill(dealii::numbers::flat_manifold_id);
    // Boundary ids of the faces on the mesh boundary. A ghost cell's faces on the edge of the
    // local part are boundary faces of the local triangulation too; they keep deal.II's default
    // id 0, and only the bottom and top ids are ever queried.
    for (unsigned f = 0; f < 4; ++f) {
      std::array<std::size_t, 3> key{};
      for (unsigned k = 0; k < 3; ++k) key[k] = tet[tet_reference.face_to_cell_vertices(f, k, 1)];
      std::sort(key.begin(), key.end());
      const int id = boundary.find(key);
      if (id < 0) continue;
      info.boundary_ids.emplace_back(f, static_cast<dealii::types::boundary_id>(id));
      owned_boundary_faces += info.subdomain_id == rank;
    }
  }
  description.comm = comm;
  description.settings = dealii::TriangulationDescription::Settings::default_setting;
  description.smoothing = dealii::Triangulation<3>::none;
  tria.create_triangulation(description);
  // Every neighbour of an owned cell is in the local triangulation, so each boundary face of an
  // owned cell there is a mesh boundary face and must be a classified triangle.
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned())
      for (const unsigned f : cell->face_indices()) owned_boundary_faces -= cell->face(f)->at_boundary();
  if (dealii::Utilities::MPI::max(owned_boundary_faces, comm) != 0)
    throw InputError("mesh: a boundary face is missing from the classified boundary");
  return global_vertex;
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
