#pragma once
// When does a linear-elastic FEM solution stop being physical? Under displacement loading the
// displacement at strain e is e * u1 (u1: the solution at unit strain), so the deformed boundary
// is x(e) = x0 + e * u1 and every vertex moves on a straight line. The first e at which that
// moving surface touches itself is where the FEM solid starts to penetrate itself (a pore
// closes), while the DEM forms a contact there (issue 5, item 3). Plain C++, no CGAL.
#include <array>
#include <cstddef>
#include <optional>
#include <vector>

#include "demfem/meshing/tet_mesh.hpp"

namespace demfem::meshing {

/// The boundary of a tet mesh as a triangle surface on its own vertex numbering, so that a field
/// needs to be evaluated at the boundary vertices only.
struct BoundarySurface {
  /// Surface vertex i is mesh vertex mesh_vertices[i] (ascending).
  std::vector<std::size_t> mesh_vertices;
  /// Indices into mesh_vertices; counter-clockwise seen from outside the solid (the right-hand
  /// normal points out of the solid).
  std::vector<std::array<std::size_t, 3>> triangles;
};

/// The faces that belong to exactly one tet (box faces and pore surface alike), outward
/// oriented for the positively oriented tets of finalize_mesh. InputError if a triangle is shared
/// by more than two tets.
BoundarySurface boundary_surface(const TetMesh& mesh);

/// The first time the moving surface touches itself, and where.
struct SelfContact {
  enum class Kind { kVertexTriangle, kEdgeEdge };
  double strain = 0;
  Kind kind = Kind::kVertexTriangle;
  /// One surface triangle on each side of the contact: for kVertexTriangle, triangles[0] holds
  /// the vertex and triangles[1] is the triangle it hits; for kEdgeEdge each holds one edge.
  std::array<std::size_t, 2> triangles{};
  /// The two points that meet, in the reference configuration (one on each side).
  std::array<std::array<double, 3>, 2> reference_points{};
  /// Where they meet in the deformed configuration x0 + strain * u1.
  std::array<double, 3> deformed_point{};
};

/// Smallest strain e in [0, strain_max] at which the surface with vertex positions
/// positions[i] + e * displacement_per_unit_strain[i] (i indexes surface.mesh_vertices) touches
/// itself, or nullopt if it does not up to strain_max. 0 means it already touches itself.
///
/// Continuous collision detection of linear trajectories (Provot 1997, "Collision and
/// self-collision handling in cloth model dedicated to design garments"; Bridson, Fedkiw &
/// Anderson 2002, SIGGRAPH): two triangles first touch when a vertex of one meets the other
/// (vertex-triangle) or an edge of each meets (edge-edge). Either contact needs the four points
/// to be coplanar, a cubic in e; its roots in [0, strain_max] are isolated between the critical
/// points (each piece monotone, then bisection; lower degrees and tangential double roots
/// included) and accepted when the two primitives are within 1e-6 of their edge length there.
/// A vertex is not tested against its own triangles, nor an edge against the edges it shares a
/// vertex with (they touch from the start), so triangles that share a vertex are not tested
/// against each other through the shared part. Candidates come from a uniform grid over the
/// boxes the primitives sweep on [0, strain_max]. OpenMP over vertices and edges; the
/// result (the minimum strain, ties broken by the lowest kind and indices) does not depend on
/// the thread count.
///
/// Limitations: (1) the surface is the straight-sided triangles through the vertices and the
/// field is sampled at the vertices only, so a P2 solution's curved deformed edges (its mid-edge
/// values) are not seen; the contact strain is exact for the piecewise-linear interpolant of u1.
/// (2) Four points that stay coplanar for every e (two triangles of one flat box face, which the
/// plate and roller conditions keep planar) have no isolated root; such pairs are skipped, so a
/// purely in-plane overlap (an inverted element, not a contact) is not reported.
/// InputError for mismatched sizes, an index out of range, non-finite values or strain_max <= 0.
std::optional<SelfContact> first_self_contact_strain(const BoundarySurface& surface,
                                                     const std::vector<std::array<double, 3>>& positions,
                                                     const std::vector<std::array<double, 3>>& displacement_per_unit_strain,
                                                     double strain_max);

}  // namespace demfem::meshing
