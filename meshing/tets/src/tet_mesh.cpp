#include "demfem/meshing/tet_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/common/vtk_writer.hpp"

namespace demfem::meshing {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }

// The four faces of a tet, as local vertex numbers; face f is opposite vertex f.
constexpr int kFaceVertices[4][3] = {{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};

std::array<std::size_t, 3> face_key(const std::array<std::size_t, 4>& tet, int face) {
  std::array<std::size_t, 3> key{tet[kFaceVertices[face][0]], tet[kFaceVertices[face][1]], tet[kFaceVertices[face][2]]};
  std::sort(key.begin(), key.end());
  return key;
}

// For every face of every tet, the other tet sharing it (or kNone on the boundary). Sorting the
// 4N face keys is several times faster than a hash map at 10^6 tets (and deterministic).
constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
std::vector<std::array<std::size_t, 4>> face_neighbours(const TetMesh& mesh) {
  struct Face {
    std::array<std::size_t, 3> key;
    std::size_t owner;  // 4 * tet + local face
  };
  std::vector<Face> faces;
  faces.reserve(4 * mesh.tets.size());
  for (std::size_t t = 0; t < mesh.tets.size(); ++t)
    for (int f = 0; f < 4; ++f) faces.push_back({face_key(mesh.tets[t], f), 4 * t + static_cast<std::size_t>(f)});
  std::sort(faces.begin(), faces.end(), [](const Face& a, const Face& b) { return a.key < b.key || (a.key == b.key && a.owner < b.owner); });
  std::vector<std::array<std::size_t, 4>> neighbour(mesh.tets.size(), {kNone, kNone, kNone, kNone});
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i + 1;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    if (j - i > 2)
      throw InputError(fmt::format("mesh: a triangle is shared by more than two tetrahedra (tet {})", faces[i].owner / 4));
    if (j - i == 2) {
      neighbour[faces[i].owner / 4][faces[i].owner % 4] = faces[i + 1].owner / 4;
      neighbour[faces[i + 1].owner / 4][faces[i + 1].owner % 4] = faces[i].owner / 4;
    }
    i = j;
  }
  return neighbour;
}

std::size_t find_root(std::vector<std::size_t>& parent, std::size_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

int plane_of_triangle(const TetMesh& mesh, const std::array<std::size_t, 3>& tri, double tol) {
  // Bottom and top first: they carry the load, and a non-degenerate triangle lies in one plane.
  static constexpr int kAxisOfId[6] = {0, 0, 1, 1, 2, 2};
  for (int id : {kBoundaryBottom, kBoundaryTop, kBoundaryXMin, kBoundaryXMax, kBoundaryYMin, kBoundaryYMax}) {
    const int axis = kAxisOfId[id];
    const double plane = (id % 2 == 0) ? mesh.box.lo[axis] : mesh.box.hi[axis];
    bool on = true;
    for (std::size_t v : tri) on = on && std::abs(mesh.vertices[v][axis] - plane) <= tol;
    if (on) return id;
  }
  return kBoundaryPore;
}

}  // namespace

const char* boundary_name(int id) {
  switch (id) {
    case kBoundaryXMin: return "x_min";
    case kBoundaryXMax: return "x_max";
    case kBoundaryYMin: return "y_min";
    case kBoundaryYMax: return "y_max";
    case kBoundaryBottom: return "bottom";
    case kBoundaryTop: return "top";
    default: return "pore_surface";
  }
}

Box bounding_box(const std::vector<std::array<double, 3>>& vertices) {
  if (vertices.empty()) throw InputError("mesh: no vertices");
  Box box{vertices[0], vertices[0]};
  for (const auto& p : vertices)
    for (int a = 0; a < 3; ++a) {
      box.lo[a] = std::min(box.lo[a], p[a]);
      box.hi[a] = std::max(box.hi[a], p[a]);
    }
  return box;
}

double signed_volume(const TetMesh& mesh, std::size_t t) {
  const auto& c = mesh.tets[t];
  const Vec3& p0 = mesh.vertices[c[0]];
  return dot(sub(mesh.vertices[c[1]], p0), cross(sub(mesh.vertices[c[2]], p0), sub(mesh.vertices[c[3]], p0))) / 6.0;
}

namespace {

std::vector<std::size_t> components_from_neighbours(const std::vector<std::array<std::size_t, 4>>& neighbour,
                                                    std::size_t& component_count);
std::vector<BoundaryTriangle> boundary_from_neighbours(const TetMesh& mesh, const std::vector<std::array<std::size_t, 4>>& neighbour,
                                                       double plane_tolerance);

}  // namespace

std::vector<std::size_t> face_connected_components(const TetMesh& mesh, std::size_t& component_count) {
  return components_from_neighbours(face_neighbours(mesh), component_count);
}

std::vector<BoundaryTriangle> classify_boundary(const TetMesh& mesh, double plane_tolerance) {
  return boundary_from_neighbours(mesh, face_neighbours(mesh), plane_tolerance);
}

namespace {

std::vector<std::size_t> components_from_neighbours(const std::vector<std::array<std::size_t, 4>>& neighbour,
                                                    std::size_t& component_count) {
  std::vector<std::size_t> parent(neighbour.size());
  std::iota(parent.begin(), parent.end(), std::size_t{0});
  for (std::size_t t = 0; t < neighbour.size(); ++t)
    for (std::size_t n : neighbour[t])
      if (n != kNone) {
        const std::size_t a = find_root(parent, t), b = find_root(parent, n);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
      }
  // Number components in the order of their first tet (deterministic).
  std::vector<std::size_t> component(neighbour.size());
  std::vector<std::size_t> number_of_root(neighbour.size(), kNone);
  component_count = 0;
  for (std::size_t t = 0; t < neighbour.size(); ++t) {
    const std::size_t root = find_root(parent, t);
    if (number_of_root[root] == kNone) number_of_root[root] = component_count++;
    component[t] = number_of_root[root];
  }
  return component;
}

std::vector<BoundaryTriangle> boundary_from_neighbours(const TetMesh& mesh, const std::vector<std::array<std::size_t, 4>>& neighbour,
                                                       double plane_tolerance) {
  std::vector<BoundaryTriangle> boundary;
  for (std::size_t t = 0; t < mesh.tets.size(); ++t)
    for (int f = 0; f < 4; ++f) {
      if (neighbour[t][f] != kNone) continue;
      BoundaryTriangle tri;
      // Outward orientation for a positive tet: the face opposite vertex f, ordered so that its
      // normal points away from vertex f.
      const auto& c = mesh.tets[t];
      const int* fv = kFaceVertices[f];
      tri.vertices = {c[fv[0]], c[fv[1]], c[fv[2]]};
      if (f % 2 == 1) std::swap(tri.vertices[1], tri.vertices[2]);
      tri.id = plane_of_triangle(mesh, tri.vertices, plane_tolerance);
      boundary.push_back(tri);
    }
  return boundary;
}

/// Spreads the low 21 bits of v to every third bit (the Morton code of one axis).
std::uint64_t spread_bits(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

/// Puts the tets in Morton (Z-curve) order of their centroids, ties by their previous order. Mesh_3
/// emits cells in the order its refinement created them, scattered over the box; the FEM numbers its
/// DoFs cell by cell, so this order gives the matrix and the multigrid hierarchy the locality of the
/// geometry (cache reuse in assembly, AMG setup and CG).
void order_tets_along_z_curve(TetMesh& mesh) {
  const Box box = bounding_box(mesh.vertices);
  const auto code = [&](const std::array<std::size_t, 4>& tet) {
    std::uint64_t key = 0;
    for (int a = 0; a < 3; ++a) {
      double c = 0;
      for (std::size_t v : tet) c += mesh.vertices[v][a];
      const double unit = box.extent(a) > 0 ? (0.25 * c - box.lo[a]) / box.extent(a) : 0.0;
      const auto cell = static_cast<std::uint64_t>(std::clamp(unit, 0.0, 1.0) * 2097151.0);
      key |= spread_bits(cell) << a;
    }
    return key;
  };
  std::vector<std::pair<std::uint64_t, std::size_t>> keys(mesh.tets.size());
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) keys[t] = {code(mesh.tets[t]), t};
  std::sort(keys.begin(), keys.end());
  std::vector<std::array<std::size_t, 4>> ordered(mesh.tets.size());
  for (std::size_t t = 0; t < keys.size(); ++t) ordered[t] = mesh.tets[keys[t].second];
  mesh.tets = std::move(ordered);
}

// Nearly flat tets on the boundary: Mesh_3 leaves one where protecting balls of the box-face contours meet
// at a box edge (four feature points coplanar to round-off), and the snap onto the box planes flattens a tet
// whose four vertices lie on one plane. Such a tet has no volume and makes the stiffness matrix singular.
// One with a face on the boundary is removed: its faces shared with other tets become boundary faces, so the
// mesh stays conforming and loses a notch of no volume. Removal can expose another one; it repeats until
// none is left with a boundary face. One enclosed by other tets cannot go (it would leave a crack) and is
// left for the orientation check to refuse.
void remove_boundary_slivers(TetMesh& mesh, double sliver_quality, MeshCleanup& cleanup) {
  for (;;) {
    const auto neighbour = face_neighbours(mesh);
    std::vector<char> remove(mesh.tets.size(), 0);
    bool any = false;
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
      if (shape_quality(mesh, t) > sliver_quality) continue;
      const auto& n = neighbour[t];
      if (n[0] != kNone && n[1] != kNone && n[2] != kNone && n[3] != kNone) continue;
      remove[t] = 1;
      any = true;
      ++cleanup.removed_slivers;
      cleanup.removed_sliver_volume += std::abs(signed_volume(mesh, t));
    }
    if (!any) return;
    std::size_t kept = 0;
    for (std::size_t t = 0; t < mesh.tets.size(); ++t)
      if (!remove[t]) mesh.tets[kept++] = mesh.tets[t];
    mesh.tets.resize(kept);
    if (mesh.tets.empty()) throw InputError("mesh: every tetrahedron is degenerate");
  }
}

}  // namespace

double shape_quality(const TetMesh& mesh, std::size_t t) {
  const auto& c = mesh.tets[t];
  double edges2 = 0;
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) {
      const Vec3 e = sub(mesh.vertices[c[a]], mesh.vertices[c[b]]);
      edges2 += dot(e, e);
    }
  const double rms = std::sqrt(edges2 / 6.0);
  if (!(rms > 0)) return 0.0;
  return 6.0 * std::sqrt(2.0) * std::abs(signed_volume(mesh, t)) / (rms * rms * rms);
}

MeshCleanup finalize_mesh(TetMesh& mesh, const FinalizeOptions& options) {
  MeshCleanup cleanup;
  if (mesh.tets.empty()) throw InputError("mesh: no tetrahedra");
  for (const auto& tet : mesh.tets)
    for (std::size_t v : tet)
      if (v >= mesh.vertices.size()) throw InputError("mesh: a tetrahedron refers to a missing vertex");
  for (const auto& p : mesh.vertices)
    for (double x : p)
      if (!std::isfinite(x)) throw InputError("mesh: a vertex coordinate is not finite");
  if (mesh.box.extent(0) <= 0 || mesh.box.extent(1) <= 0 || mesh.box.extent(2) <= 0)
    mesh.box = bounding_box(mesh.vertices);
  const double tol = options.plane_tolerance;

  // Snap onto the box planes: CGAL puts plane vertices ~4e-5 off the plane (fem-meshing.md §2).
  for (auto& p : mesh.vertices) {
    bool snapped = false;
    for (int a = 0; a < 3; ++a)
      for (double plane : {mesh.box.lo[a], mesh.box.hi[a]})
        if (p[a] != plane && std::abs(p[a] - plane) <= tol) {
          p[a] = plane;
          snapped = true;
        }
    cleanup.snapped_vertices += snapped;
  }

  remove_boundary_slivers(mesh, options.sliver_quality, cleanup);

  // Orientation: deal.II 9.4 accepts inverted tets silently and then solves garbage
  // (fem-meshing.md §2 "Orientation"), so fix it here; a flat tet left inside the solid is refused.
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    const double quality = shape_quality(mesh, t);
    if (!(quality > options.sliver_quality))
      throw InputError(fmt::format("mesh: tetrahedron {} inside the solid is degenerate (volume {:.3g}, shape quality {:.3g})",
                                   t, signed_volume(mesh, t), quality));
    if (signed_volume(mesh, t) < 0) {
      std::swap(mesh.tets[t][2], mesh.tets[t][3]);
      ++cleanup.flipped_tets;
    }
  }

  order_tets_along_z_curve(mesh);

  // Component filter: keep what touches both loaded planes (the voxel rule of clean_solid,
  // applied to tets; unsmoothed Mesh_3 output has stray face-disconnected bits, note 4 of §1).
  std::size_t count = 0;
  auto neighbour = face_neighbours(mesh);
  const auto component = components_from_neighbours(neighbour, count);
  cleanup.components = count;
  if (options.keep_only_spanning_components) {
    std::vector<char> touches_bottom(count, 0), touches_top(count, 0);
    for (std::size_t t = 0; t < mesh.tets.size(); ++t)
      for (int f = 0; f < 4; ++f) {
        if (neighbour[t][f] != kNone) continue;
        const auto& c = mesh.tets[t];
        const std::array<std::size_t, 3> tri{c[kFaceVertices[f][0]], c[kFaceVertices[f][1]], c[kFaceVertices[f][2]]};
        const int id = plane_of_triangle(mesh, tri, tol);
        if (id == kBoundaryBottom) touches_bottom[component[t]] = 1;
        if (id == kBoundaryTop) touches_top[component[t]] = 1;
      }
    std::vector<std::array<std::size_t, 4>> kept;
    kept.reserve(mesh.tets.size());
    std::vector<char> removed_component(count, 0);
    std::vector<std::size_t> new_tet(mesh.tets.size(), kNone);
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
      if (touches_bottom[component[t]] && touches_top[component[t]]) {
        new_tet[t] = kept.size();
        kept.push_back(mesh.tets[t]);
      } else {
        removed_component[component[t]] = 1;
        ++cleanup.removed_tets;
        cleanup.removed_volume += std::abs(signed_volume(mesh, t));
      }
    }
    cleanup.removed_components = static_cast<std::size_t>(std::count(removed_component.begin(), removed_component.end(), 1));
    if (kept.empty())
      throw InputError(fmt::format("mesh: none of its {} face-connected components touches both loaded planes z = {} and z = {}",
                                   count, mesh.box.lo[2], mesh.box.hi[2]));
    mesh.tets = std::move(kept);
    // Face neighbours of a kept tet are in its own component, so they are kept too.
    std::vector<std::array<std::size_t, 4>> kept_neighbour(mesh.tets.size());
    for (std::size_t t = 0; t < new_tet.size(); ++t)
      if (new_tet[t] != kNone)
        for (int f = 0; f < 4; ++f) kept_neighbour[new_tet[t]][f] = neighbour[t][f] == kNone ? kNone : new_tet[neighbour[t][f]];
    neighbour.swap(kept_neighbour);
  }

  // Drop unused vertices (deal.II's own CGAL converter keeps them, fem-meshing.md §2), keeping order.
  std::vector<std::size_t> new_index(mesh.vertices.size(), kNone);
  for (const auto& tet : mesh.tets)
    for (std::size_t v : tet) new_index[v] = 0;
  std::size_t next = 0;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    if (new_index[v] == 0) {
      new_index[v] = next;
      mesh.vertices[next++] = mesh.vertices[v];
    }
  cleanup.removed_unused_vertices = mesh.vertices.size() - next;
  mesh.vertices.resize(next);
  for (auto& tet : mesh.tets)
    for (std::size_t& v : tet) v = new_index[v];

  mesh.boundary = boundary_from_neighbours(mesh, neighbour, tol);
  return cleanup;
}

nlohmann::json to_json(const MeshCleanup& c) {
  return {{"flipped_tets", c.flipped_tets},         {"snapped_vertices", c.snapped_vertices},
          {"removed_slivers", c.removed_slivers},   {"removed_sliver_volume", c.removed_sliver_volume},
          {"removed_unused_vertices", c.removed_unused_vertices}, {"components", c.components},
          {"removed_components", c.removed_components}, {"removed_tets", c.removed_tets},
          {"removed_volume", c.removed_volume}};
}

MeshQuality mesh_quality(const TetMesh& mesh) {
  MeshQuality q;
  q.vertices = mesh.vertices.size();
  q.tets = mesh.tets.size();
  q.boundary_triangles = mesh.boundary.size();
  q.min_dihedral_deg = 180;
  q.min_tet_volume = std::numeric_limits<double>::infinity();
  double dihedral_sum = 0;
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    const auto& c = mesh.tets[t];
    Vec3 normal[4];  // outward normals of the faces opposite each vertex
    for (int f = 0; f < 4; ++f) {
      const Vec3& a = mesh.vertices[c[kFaceVertices[f][0]]];
      Vec3 n = cross(sub(mesh.vertices[c[kFaceVertices[f][1]]], a), sub(mesh.vertices[c[kFaceVertices[f][2]]], a));
      if (dot(n, sub(mesh.vertices[c[f]], a)) > 0) n = {-n[0], -n[1], -n[2]};
      const double len = norm(n);
      normal[f] = {n[0] / len, n[1] / len, n[2] / len};
    }
    double tet_min = 180;
    for (int f = 0; f < 4; ++f)
      for (int g = f + 1; g < 4; ++g) {
        // The interior dihedral angle at the edge shared by faces f and g.
        const double angle = kDeg * (3.14159265358979323846 - std::acos(std::clamp(dot(normal[f], normal[g]), -1.0, 1.0)));
        dihedral_sum += angle;
        tet_min = std::min(tet_min, angle);
        q.max_dihedral_deg = std::max(q.max_dihedral_deg, angle);
      }
    q.min_dihedral_deg = std::min(q.min_dihedral_deg, tet_min);
    q.min_shape_quality = std::min(q.min_shape_quality, shape_quality(mesh, t));
    q.tets_below_5deg += tet_min < 5.0;
    const double vol = signed_volume(mesh, t);
    q.volume += vol;
    q.min_tet_volume = std::min(q.min_tet_volume, vol);
  }
  q.mean_dihedral_deg = mesh.tets.empty() ? 0 : dihedral_sum / (6.0 * static_cast<double>(mesh.tets.size()));
  for (const auto& tri : mesh.boundary) {
    if (tri.id != kBoundaryBottom && tri.id != kBoundaryTop) continue;
    const Vec3& a = mesh.vertices[tri.vertices[0]];
    const double area = 0.5 * norm(cross(sub(mesh.vertices[tri.vertices[1]], a), sub(mesh.vertices[tri.vertices[2]], a)));
    (tri.id == kBoundaryTop ? q.top_area : q.bottom_area) += area;
  }
  return q;
}

nlohmann::json to_json(const MeshQuality& q) {
  return {{"vertices", q.vertices},
          {"tets", q.tets},
          {"boundary_triangles", q.boundary_triangles},
          {"min_dihedral_deg", q.min_dihedral_deg},
          {"min_shape_quality", q.min_shape_quality},
          {"mean_dihedral_deg", q.mean_dihedral_deg},
          {"max_dihedral_deg", q.max_dihedral_deg},
          {"tets_below_5deg", q.tets_below_5deg},
          {"volume", q.volume},
          {"min_tet_volume", q.min_tet_volume},
          {"top_area", q.top_area},
          {"bottom_area", q.bottom_area}};
}

void write_mesh_vtu(const std::string& path, const TetMesh& mesh) {
  vtk::UnstructuredGrid grid;
  grid.points.reserve(mesh.vertices.size() * 3);
  for (const auto& p : mesh.vertices) grid.points.insert(grid.points.end(), p.begin(), p.end());
  std::size_t count = 0;
  const auto component = face_connected_components(mesh, count);
  vtk::Array component_array{"component", 1, {}}, boundary_array{"boundary_id", 1, {}};
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    for (std::size_t v : mesh.tets[t]) grid.connectivity.push_back(static_cast<std::int64_t>(v));
    grid.offsets.push_back(static_cast<std::int64_t>(grid.connectivity.size()));
    grid.types.push_back(10);
    component_array.values.push_back(static_cast<double>(component[t]));
    boundary_array.values.push_back(-1);
  }
  for (const auto& tri : mesh.boundary) {
    for (std::size_t v : tri.vertices) grid.connectivity.push_back(static_cast<std::int64_t>(v));
    grid.offsets.push_back(static_cast<std::int64_t>(grid.connectivity.size()));
    grid.types.push_back(5);
    component_array.values.push_back(-1);
    boundary_array.values.push_back(tri.id);
  }
  grid.cell_data = {component_array, boundary_array};
  vtk::write_vtu(path, grid);
}

}  // namespace demfem::meshing
