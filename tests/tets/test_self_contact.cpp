// Boundary surface of a tet mesh and the first self-contact strain of its linear motion
// x(e) = x0 + e u1 (issue 5, item 3), on motions whose closing strain is known exactly.
#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <vector>

#include "demfem/common/error.hpp"
#include "demfem/meshing/generators.hpp"
#include "demfem/meshing/image_mesher.hpp"
#include "demfem/meshing/self_contact.hpp"
#include "demfem/meshing/solid_cleaning.hpp"
#include "tet_mesh_builders.hpp"

namespace demfem::meshing {
namespace {

using testing::add_unit_cube;
using testing::vertex_at;
using Vec3 = std::array<double, 3>;
using Field = std::function<Vec3(const Vec3&)>;

TetMesh finalized(TetMesh mesh) {
  FinalizeOptions options;
  options.keep_only_spanning_components = false;  // the test bodies float freely
  finalize_mesh(mesh, options);
  return mesh;
}

// The boundary of a mesh with positions and u1 sampled at its vertices, as the pipeline does.
struct MovingSurface {
  BoundarySurface surface;
  std::vector<Vec3> positions, displacement;
};

MovingSurface moving_surface(const TetMesh& mesh, const std::vector<Vec3>& u1_at_mesh_vertices) {
  MovingSurface moving{boundary_surface(mesh), {}, {}};
  for (std::size_t v : moving.surface.mesh_vertices) {
    moving.positions.push_back(mesh.vertices[v]);
    moving.displacement.push_back(u1_at_mesh_vertices[v]);
  }
  return moving;
}

MovingSurface moving_surface(const TetMesh& mesh, const Field& u1) {
  std::vector<Vec3> u1_at_mesh_vertices;
  for (const Vec3& x : mesh.vertices) u1_at_mesh_vertices.push_back(u1(x));
  return moving_surface(mesh, u1_at_mesh_vertices);
}

std::optional<SelfContact> first_contact(const MovingSurface& moving, double strain_max) {
  return first_self_contact_strain(moving.surface, moving.positions, moving.displacement, strain_max);
}

// Enclosed volume by the divergence theorem: sum over the triangles of (a . (b x c)) / 6, which
// is the volume only if every triangle is outward oriented and the surface is closed.
double enclosed_volume(const TetMesh& mesh, const BoundarySurface& surface) {
  double volume = 0;
  for (const auto& t : surface.triangles) {
    const Vec3& a = mesh.vertices[surface.mesh_vertices[t[0]]];
    const Vec3& b = mesh.vertices[surface.mesh_vertices[t[1]]];
    const Vec3& c = mesh.vertices[surface.mesh_vertices[t[2]]];
    volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
  }
  return volume;
}

double mesh_volume(const TetMesh& mesh) {
  double volume = 0;
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) volume += signed_volume(mesh, t);
  return volume;
}

// A triangular prism: the triangle `end` swept by `length`, as 3 tets (every edge of the prism
// is a mesh edge, its long edges unsplit).
void add_prism(TetMesh& mesh, const std::array<Vec3, 3>& end, const Vec3& length) {
  std::array<std::size_t, 6> v{};
  for (std::size_t k = 0; k < 3; ++k) {
    v[k] = vertex_at(mesh, end[k]);
    v[k + 3] = vertex_at(mesh, {end[k][0] + length[0], end[k][1] + length[1], end[k][2] + length[2]});
  }
  mesh.tets.push_back({v[0], v[1], v[2], v[3]});
  mesh.tets.push_back({v[1], v[2], v[3], v[4]});
  mesh.tets.push_back({v[2], v[3], v[4], v[5]});
}

// --- boundary_surface ------------------------------------------------------------------------

TEST(BoundarySurface, SingleTetIsItsFourFacesOutward) {
  TetMesh mesh;
  mesh.vertices = {{0, 0, 0}, {2, 0, 0}, {0, 1, 0}, {0, 0, 3}};
  mesh.tets = {{0, 1, 2, 3}};
  const BoundarySurface surface = boundary_surface(mesh);
  EXPECT_EQ(surface.mesh_vertices, (std::vector<std::size_t>{0, 1, 2, 3}));
  ASSERT_EQ(surface.triangles.size(), 4u);
  EXPECT_NEAR(enclosed_volume(mesh, surface), 1.0, 1e-15);
}

TEST(BoundarySurface, BlockOfCubesHasNoInteriorFacesOrVertices) {
  TetMesh mesh;
  for (double z : {0, 1})
    for (double y : {0, 1})
      for (double x : {0, 1}) add_unit_cube(mesh, {x, y, z});
  mesh = finalized(mesh);
  const BoundarySurface surface = boundary_surface(mesh);
  EXPECT_EQ(surface.triangles.size(), 6u * 4u * 2u);  // 6 faces of 2 x 2 squares, 2 triangles each
  EXPECT_EQ(surface.mesh_vertices.size(), 27u - 1u);  // all but the centre (1, 1, 1)
  for (std::size_t v : surface.mesh_vertices) EXPECT_NE(mesh.vertices[v], (Vec3{1, 1, 1}));
  for (const auto& t : surface.triangles) {
    // An interior face lies in a plane x, y or z = 1; every boundary face in a plane = 0 or 2.
    bool on_an_outer_plane = false;
    for (int axis = 0; axis < 3; ++axis) {
      const double first = mesh.vertices[surface.mesh_vertices[t[0]]][static_cast<std::size_t>(axis)];
      bool same = first != 1.0;
      for (std::size_t k : t) same = same && mesh.vertices[surface.mesh_vertices[k]][static_cast<std::size_t>(axis)] == first;
      on_an_outer_plane = on_an_outer_plane || same;
    }
    EXPECT_TRUE(on_an_outer_plane);
  }
  EXPECT_NEAR(enclosed_volume(mesh, surface), mesh_volume(mesh), 1e-13);
  EXPECT_NEAR(mesh_volume(mesh), 8.0, 1e-13);
}

// --- first_self_contact_strain: exact closing strains ---------------------------------------

// Two unit cubes, the upper one 0.25 above the lower and shifted sideways so that vertices,
// edges and faces all meet. The lower cube rises at 0.5 per unit strain, the upper falls at 2
// and, with `spread`, also grows sideways (which makes the coplanarity cubics truly cubic
// without changing the gap): they close at 0.25 / 2.5 = 0.1.
MovingSurface approaching_cubes(double spread) {
  TetMesh mesh;
  add_unit_cube(mesh, {0, 0, 0});
  add_unit_cube(mesh, {0.3, 0.2, 1.25});
  return moving_surface(finalized(mesh), [spread](const Vec3& x) -> Vec3 {
    if (x[2] < 1.1) return {0, 0, 0.5};
    return {spread * (x[0] - 0.8), spread * (x[1] - 0.7), -2};
  });
}

TEST(SelfContact, ApproachingCubesCloseAtGapOverRate) {
  for (double spread : {0.0, 0.7}) {
    const MovingSurface cubes = approaching_cubes(spread);
    const auto contact = first_contact(cubes, 0.5);
    ASSERT_TRUE(contact.has_value()) << spread;
    EXPECT_NEAR(contact->strain, 0.1, 1e-13) << spread;
    EXPECT_NEAR(contact->deformed_point[2], 1.0 + 0.1 * 0.5, 1e-12);
    const double z0 = contact->reference_points[0][2], z1 = contact->reference_points[1][2];
    EXPECT_NEAR(std::min(z0, z1), 1.0, 1e-12);
    EXPECT_NEAR(std::max(z0, z1), 1.25, 1e-12);
    EXPECT_FALSE(first_contact(cubes, 0.0999).has_value()) << spread;
  }
}

// Two triangular bars crossed at right angles, ridge up under ridge down: the ridges are the
// only parts that meet, at their midpoints, so the first contact is edge-edge.
TEST(SelfContact, CrossedBarsMeetEdgeToEdge) {
  constexpr double gap = 0.2, rate = 1.5;
  TetMesh mesh;
  add_prism(mesh, {Vec3{-3, -1, -1}, Vec3{-3, 1, -1}, Vec3{-3, 0, 0}}, {6, 0, 0});
  add_prism(mesh, {Vec3{-1, -3, gap + 1}, Vec3{1, -3, gap + 1}, Vec3{0, -3, gap}}, {0, 6, 0});
  const MovingSurface bars = moving_surface(finalized(mesh), [](const Vec3& x) -> Vec3 {
    return {0, 0, x[2] >= gap ? -rate : 0.0};
  });
  const auto contact = first_contact(bars, 1.0);
  ASSERT_TRUE(contact.has_value());
  EXPECT_EQ(contact->kind, SelfContact::Kind::kEdgeEdge);
  EXPECT_NEAR(contact->strain, gap / rate, 1e-14);
  for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(contact->deformed_point[static_cast<std::size_t>(axis)], 0, 1e-12);
  EXPECT_NEAR(contact->reference_points[0][2] + contact->reference_points[1][2], gap, 1e-12);
  EXPECT_NE(contact->triangles[0], contact->triangles[1]);
}

// A vertex that comes to a triangle and leaves on the same side: the coplanarity function is
// (e - 1/2)^2 >= 0, a double root without a sign change. Triangle abc has c rising, c = (0, 1, e);
// p = (0.2, 1 - e, 1/4) touches it at e = 1/2 in (0.2, 1/2, 1/4). p carries a rigid triangle
// pointing up and away, which meets nothing before.
TEST(SelfContact, TangentialTouchWithoutCrossingIsFound) {
  BoundarySurface surface;
  surface.mesh_vertices = {0, 1, 2, 3, 4, 5};
  surface.triangles = {{0, 1, 2}, {3, 4, 5}};
  const std::vector<Vec3> positions{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.2, 1, 0.25}, {0.2, 3, 5}, {-2, 1, 5}};
  const std::vector<Vec3> displacement{{0, 0, 0}, {0, 0, 0}, {0, 0, 1}, {0, -1, 0}, {0, -1, 0}, {0, -1, 0}};
  const auto contact = first_self_contact_strain(surface, positions, displacement, 1.0);
  ASSERT_TRUE(contact.has_value());
  EXPECT_EQ(contact->kind, SelfContact::Kind::kVertexTriangle);
  EXPECT_NEAR(contact->strain, 0.5, 1e-9);
  EXPECT_EQ(contact->triangles, (std::array<std::size_t, 2>{1, 0}));
  EXPECT_NEAR(contact->deformed_point[1], 0.5, 1e-9);
}

TEST(SelfContact, MotionsThatNeverCloseGiveNone) {
  TetMesh block;
  for (double y : {0, 1})
    for (double x : {0, 1, 2}) add_unit_cube(block, {x, y, 0});
  block = finalized(block);
  // An affine compression x -> (x, y, (1 - e) z) is one-to-one for e < 1: no self-contact.
  EXPECT_FALSE(first_contact(moving_surface(block, [](const Vec3& x) -> Vec3 { return {0, 0, -x[2]}; }), 0.9).has_value());
  // Nor is a rigid translation, nor a uniform expansion.
  EXPECT_FALSE(first_contact(moving_surface(block, [](const Vec3&) -> Vec3 { return {0.3, -2, 5}; }), 10).has_value());
  EXPECT_FALSE(first_contact(moving_surface(block, [](const Vec3& x) { return x; }), 10).has_value());
  // The cubes of the first test moving apart.
  TetMesh cubes;
  add_unit_cube(cubes, {0, 0, 0});
  add_unit_cube(cubes, {0.3, 0.2, 1.25});
  const auto apart = [](const Vec3& x) -> Vec3 { return {0, 0, x[2] < 1.1 ? -1.0 : 1.0}; };
  EXPECT_FALSE(first_contact(moving_surface(finalized(cubes), apart), 5).has_value());
}

// A few hundred loose cubes with a reproducible pseudo-random u1: many contacts, many ties.
MovingSurface jostled_cubes() {
  TetMesh mesh;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) add_unit_cube(mesh, {1.5 * i, 1.5 * j, 1.5 * k});
  std::uint64_t state = 12345;
  const auto uniform = [&state] {  // Knuth's MMIX linear congruential generator
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5;
  };
  return moving_surface(finalized(mesh), [&uniform](const Vec3&) -> Vec3 { return {uniform(), uniform(), uniform()}; });
}

void expect_same(const SelfContact& a, const SelfContact& b) {
  EXPECT_EQ(a.strain, b.strain);
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.reference_points, b.reference_points);
  EXPECT_EQ(a.deformed_point, b.deformed_point);
}

TEST(SelfContact, ResultDoesNotDependOnTheThreadCount) {
  const int threads = omp_get_max_threads();
  const MovingSurface jostled = jostled_cubes(), cubes = approaching_cubes(0.7);
  omp_set_num_threads(1);
  const auto jostled_serial = first_contact(jostled, 2.0), cubes_serial = first_contact(cubes, 0.5);
  ASSERT_TRUE(jostled_serial.has_value());
  ASSERT_TRUE(cubes_serial.has_value());
  for (int n : {2, 3, 5}) {
    omp_set_num_threads(n);
    expect_same(*first_contact(jostled, 2.0), *jostled_serial);
    expect_same(*first_contact(cubes, 0.5), *cubes_serial);
  }
  omp_set_num_threads(threads);
  // The first contact does not depend on how far the search looks, and nothing comes before it
  // (just before it the two primitives are already within the touching distance).
  EXPECT_NEAR(first_contact(jostled, 1.5 * jostled_serial->strain)->strain, jostled_serial->strain, 1e-12);
  EXPECT_FALSE(first_contact(jostled, 0.999 * jostled_serial->strain).has_value());
}

TEST(SelfContact, RejectsBadInput) {
  const MovingSurface cubes = approaching_cubes(0);
  EXPECT_THROW(first_self_contact_strain(cubes.surface, cubes.positions, cubes.displacement, 0.0), InputError);
  EXPECT_THROW(first_self_contact_strain(cubes.surface, cubes.positions, {}, 0.5), InputError);
  auto bad = cubes.displacement;
  bad[3][1] = std::nan("");
  EXPECT_THROW(first_self_contact_strain(cubes.surface, cubes.positions, bad, 0.5), InputError);
  BoundarySurface out_of_range = cubes.surface;
  out_of_range.triangles[0][2] = cubes.positions.size();
  EXPECT_THROW(first_self_contact_strain(out_of_range, cubes.positions, cubes.displacement, 0.5), InputError);
}

// --- the FCC lattice of the validation case --------------------------------------------------

// cases/fcc.toml predicts that the top sphere T meets the side spheres S at strain 0.0783 when the
// sphere centres follow the affine field u1 = (0, 0, -z) and the spheres stay rigid. (The affine
// field itself can never close a gap: x -> (x, y, (1 - e) z) is one-to-one.) So: mesh the lattice
// as the case does, keep T and the ring of S (tets with their centroid within a voxel of those
// spheres and outside every corner sphere; T and S do not touch) and move each rigidly with its
// centre, T by -a and S by -a/2 per unit strain. The meshed spheres are voxel spheres, whose gap
// is good to about half a voxel; d gap / d strain = 0.34 a at the prediction.
TEST(SelfContact, FccTopAndSideSpheresMeetAtTheRigidSpherePrediction) {
  const int size = 100;
  const auto sites = fcc_sites(size);
  const Sphere& top = sites[9];  // order of fcc_sites: 8 corners, B, T, then the 4 S
  const std::vector<Sphere> corners(sites.begin(), sites.begin() + 8), sides(sites.begin() + 10, sites.end());
  const auto within = [](const Vec3& p, const Sphere& s, double margin) {
    return std::hypot(p[0] - s.x, p[1] - s.y, p[2] - s.z) < s.r + margin;
  };
  const auto within_any = [&within](const Vec3& p, const std::vector<Sphere>& spheres, double margin) {
    return std::any_of(spheres.begin(), spheres.end(), [&](const Sphere& s) { return within(p, s, margin); });
  };
  const ImageMeshOptions options;  // the [mesh] table of cases/fcc.toml: 3 / 0.5 / 4
  TetMesh mesh = mesh_image(clean_solid(rasterize_lattice(sites, size)).image, options);
  std::vector<std::array<std::size_t, 4>> pieces;
  std::vector<Vec3> u1(mesh.vertices.size(), {0, 0, 0});  // rigid T and S; 0 on unused vertices
  for (const auto& tet : mesh.tets) {
    Vec3 centroid{0, 0, 0};
    for (std::size_t v : tet)
      for (std::size_t axis = 0; axis < 3; ++axis) centroid[axis] += 0.25 * mesh.vertices[v][axis];
    if (within_any(centroid, corners, 0)) continue;
    const bool on_top = within(centroid, top, 1), on_side = within_any(centroid, sides, 1);
    ASSERT_FALSE(on_top && on_side);
    if (!on_top && !on_side) continue;
    pieces.push_back(tet);
    for (std::size_t v : tet) {
      const double downward = on_top ? size : 0.5 * size;
      ASSERT_TRUE(u1[v][2] == 0 || u1[v][2] == -downward) << "T and S share a vertex";
      u1[v][2] = -downward;
    }
  }
  mesh.tets = pieces;
  const MovingSurface spheres = moving_surface(mesh, u1);
  const auto start = std::chrono::steady_clock::now();
  const auto contact = first_contact(spheres, 0.2);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(contact.has_value());
  std::printf("FCC %d^3, T and S: %zu surface triangles, first contact at strain %.5f (%.3f s)\n", size,
              spheres.surface.triangles.size(), contact->strain, seconds);
  EXPECT_NEAR(contact->strain, 0.0783, 0.5 / (0.34 * size));
  const auto& [p, q] = contact->reference_points;
  EXPECT_TRUE((within(p, top, 1) && within_any(q, sides, 1)) || (within(q, top, 1) && within_any(p, sides, 1)));
}

}  // namespace
}  // namespace demfem::meshing
