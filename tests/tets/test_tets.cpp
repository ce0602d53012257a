// TetMesh cleanup, boundary ids, .msh round trip, and the CGAL image mesher (issue 4 "Mesh").
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <filesystem>

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/meshing/image.hpp"
#include "demfem/meshing/image_mesher.hpp"
#include "demfem/meshing/tet_mesh.hpp"
#include "tet_mesh_builders.hpp"

namespace demfem::meshing {
namespace {

using testing::add_unit_cube;

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("demfem_test_tets_" + name)).string();
}

TEST(TetMesh, FinalizeFixesOrientationAndClassifiesTheSixFaces) {
  TetMesh mesh;
  add_unit_cube(mesh, {0, 0, 0});
  // Invert two of the six tets: finalize must repair them (deal.II would not, fem-meshing.md §2).
  std::swap(mesh.tets[1][0], mesh.tets[1][1]);
  std::swap(mesh.tets[4][2], mesh.tets[4][3]);
  const MeshCleanup cleanup = finalize_mesh(mesh);
  EXPECT_EQ(cleanup.flipped_tets, 2u);
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) EXPECT_GT(signed_volume(mesh, t), 0);
  ASSERT_EQ(mesh.boundary.size(), 12u);
  std::array<int, 7> per_id{};
  for (const auto& tri : mesh.boundary) ++per_id[static_cast<std::size_t>(tri.id)];
  for (int id = 0; id < 6; ++id) EXPECT_EQ(per_id[static_cast<std::size_t>(id)], 2) << boundary_name(id);
  EXPECT_EQ(per_id[kBoundaryPore], 0);
  const MeshQuality q = mesh_quality(mesh);
  EXPECT_NEAR(q.volume, 1.0, 1e-14);
  EXPECT_NEAR(q.top_area, 1.0, 1e-14);
  EXPECT_NEAR(q.bottom_area, 1.0, 1e-14);
  // Kuhn tets have dihedral angles of 45, 60 and 90 degrees.
  EXPECT_NEAR(q.min_dihedral_deg, 45.0, 1e-9);
  EXPECT_NEAR(q.max_dihedral_deg, 90.0, 1e-9);
}

TEST(TetMesh, OutwardBoundaryTriangles) {
  TetMesh mesh;
  add_unit_cube(mesh, {0, 0, 0});
  finalize_mesh(mesh);
  for (const auto& tri : mesh.boundary) {
    const auto& a = mesh.vertices[tri.vertices[0]];
    const auto& b = mesh.vertices[tri.vertices[1]];
    const auto& c = mesh.vertices[tri.vertices[2]];
    const std::array<double, 3> u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const std::array<double, 3> n{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    const std::array<double, 3> centre{(a[0] + b[0] + c[0]) / 3 - 0.5, (a[1] + b[1] + c[1]) / 3 - 0.5, (a[2] + b[2] + c[2]) / 3 - 0.5};
    EXPECT_GT(n[0] * centre[0] + n[1] * centre[1] + n[2] * centre[2], 0);
  }
}

TEST(TetMesh, ComponentFilterKeepsOnlyWhatSpansTheLoadedPlanes) {
  TetMesh mesh;
  add_unit_cube(mesh, {0, 0, 0});
  add_unit_cube(mesh, {0, 0, 1});  // stacked: spans z = 0..2 with the first cube
  add_unit_cube(mesh, {3, 0, 0});  // touches the bottom only
  add_unit_cube(mesh, {5, 0, 0.5});  // floating
  const MeshCleanup cleanup = finalize_mesh(mesh);
  EXPECT_EQ(cleanup.components, 3u);
  EXPECT_EQ(cleanup.removed_components, 2u);
  EXPECT_EQ(cleanup.removed_tets, 12u);
  EXPECT_NEAR(cleanup.removed_volume, 2.0, 1e-12);
  EXPECT_EQ(mesh.tets.size(), 12u);
  EXPECT_EQ(mesh.vertices.size(), 12u);  // unused vertices dropped
  EXPECT_EQ(mesh.box.hi[0], 6.0);        // the box is the input's bounding box
  std::size_t count = 0;
  face_connected_components(mesh, count);
  EXPECT_EQ(count, 1u);
}

TEST(TetMesh, SharingOnlyAnEdgeDoesNotConnect) {
  TetMesh mesh;
  add_unit_cube(mesh, {0, 0, 0});
  add_unit_cube(mesh, {1, 0, 1});  // shares only the edge x = 1, z = 1 with the first cube
  std::size_t count = 0;
  face_connected_components(mesh, count);
  EXPECT_EQ(count, 2u);
  EXPECT_THROW(finalize_mesh(mesh), InputError);  // neither piece alone spans z = 0..2
}

TEST(TetMesh, FlatTetOnTheBoundaryIsRemoved) {
  // Four coplanar points on the bottom face, one of its faces shared with the cube (as the snap onto a box
  // plane leaves a sliver there): removing it leaves the cube, conforming and of the same volume.
  TetMesh mesh;
  add_unit_cube(mesh, {0, 0, 0});
  mesh.tets.push_back({testing::vertex_at(mesh, {0, 0, 0}), testing::vertex_at(mesh, {1, 0, 0}),
                       testing::vertex_at(mesh, {1, 1, 0}), testing::vertex_at(mesh, {0.5, 0.5, 0})});
  const MeshCleanup cleanup = finalize_mesh(mesh);
  EXPECT_EQ(cleanup.removed_slivers, 1u);
  EXPECT_EQ(cleanup.removed_sliver_volume, 0.0);
  EXPECT_EQ(mesh.tets.size(), 6u);
  EXPECT_EQ(mesh.boundary.size(), 12u);
  EXPECT_NEAR(mesh_quality(mesh).volume, 1.0, 1e-12);
  EXPECT_GT(mesh_quality(mesh).min_shape_quality, 0.1);
}

TEST(TetMesh, FlatTetInsideTheSolidIsAnInputError) {
  // The classic sliver: the square ABCD at z = 1 split along one diagonal by the tets above (apex P) and along
  // the other by those below (apex Q); the flat tet ABCD between them shares all four faces.
  TetMesh mesh;
  mesh.vertices = {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}, {0.5, 0.5, 2}, {0.5, 0.5, 0}};
  const std::size_t a = 0, b = 1, c = 2, d = 3, p = 4, q = 5;
  mesh.tets = {{p, a, b, c}, {p, a, c, d}, {q, a, b, d}, {q, b, c, d}, {a, b, c, d}};
  try {
    finalize_mesh(mesh);
    ADD_FAILURE() << "an enclosed flat tet was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("inside the solid is degenerate"), std::string::npos) << e.what();
  }
}

TEST(TetMesh, ShapeQualityIsOneForARegularTetAndZeroForAFlatOne) {
  TetMesh mesh;
  mesh.vertices = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}, {0, 0, -1}};
  mesh.tets = {{0, 1, 2, 3}, {1, 2, 4, 3}};
  EXPECT_NEAR(shape_quality(mesh, 0), 1.0, 1e-12);
  mesh.vertices[3] = {0.2, 0.3, -1};  // now 1, 2, 3 and 4 lie in z = -1
  EXPECT_EQ(shape_quality(mesh, 1), 0.0);
}

TEST(TetMesh, MshRoundTrip) {
  TetMesh mesh;
  add_unit_cube(mesh, {0, 0, 0});
  add_unit_cube(mesh, {0, 0, 1});
  finalize_mesh(mesh);
  for (double version : {4.1, 2.2})
    for (bool binary : {true, false}) {
      const std::string path = temp_path(fmt::format("round{}{}.msh", version, binary ? "b" : "a"));
      write_msh(path, mesh, version, binary);
      const TetMesh back = read_msh(path, FinalizeOptions{});
      EXPECT_EQ(back.vertices, mesh.vertices);
      EXPECT_EQ(back.tets, mesh.tets);
      EXPECT_EQ(back.boundary.size(), mesh.boundary.size());
      std::remove(path.c_str());
    }
  EXPECT_THROW(read_msh(temp_path("missing.msh"), FinalizeOptions{}), InputError);
}

// --- CGAL image mesher ---------------------------------------------------------------------

VoxelImage ball_pore_image(int n, double radius) {
  VoxelImage image = make_image({n, n, n});
  const double c = n / 2.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double d2 = std::pow(i + 0.5 - c, 2) + std::pow(j + 0.5 - c, 2) + std::pow(k + 0.5 - c, 2);
        image.data[image.index(i, j, k)] = d2 > radius * radius;
      }
  return image;
}

VoxelImage cylinder_image(int n, double radius) {
  VoxelImage image = make_image({n, n, n});
  const double c = n / 2.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        image.data[image.index(i, j, k)] = std::pow(i + 0.5 - c, 2) + std::pow(j + 0.5 - c, 2) <= radius * radius;
  return image;
}

ImageMeshOptions coarse_options() {
  ImageMeshOptions o;
  o.facet_size = 2.0;
  o.facet_distance = 0.35;
  o.cell_size = 2.6;
  return o;
}

TEST(ImageMesher, SolidImageGivesTheExactBox) {
  VoxelImage image = make_image({10, 8, 12});
  std::fill(image.data.begin(), image.data.end(), 1);
  ImageMeshReport report;
  const TetMesh mesh = mesh_image(image, coarse_options(), &report);
  EXPECT_EQ(mesh.box.hi, (std::array<double, 3>{10, 8, 12}));
  EXPECT_NEAR(report.quality.volume, 960.0, 1e-6);
  EXPECT_NEAR(report.quality.top_area, 80.0, 1e-6);
  EXPECT_NEAR(report.quality.bottom_area, 80.0, 1e-6);
  EXPECT_GE(report.quality.min_dihedral_deg, 4.99);
  for (const auto& tri : mesh.boundary) EXPECT_NE(tri.id, kBoundaryPore);
}

TEST(ImageMesher, BallPoreVolumePlanarFacesAndDeterminism) {
  const VoxelImage image = ball_pore_image(20, 6.0);
  ImageMeshReport report;
  const TetMesh mesh = mesh_image(image, coarse_options(), &report);
  // Stated fraction: the mesh volume is within 1 % of the voxel volume.
  EXPECT_NEAR(report.volume_ratio, 1.0, 0.01) << report.quality.volume << " vs " << report.voxel_volume;
  EXPECT_NEAR(report.quality.top_area, 400.0, 1e-6);
  std::size_t pore_triangles = 0;
  for (const auto& tri : mesh.boundary) {
    if (tri.id == kBoundaryPore) ++pore_triangles;
    if (tri.id == kBoundaryBottom || tri.id == kBoundaryTop) {
      for (std::size_t v : tri.vertices) EXPECT_EQ(mesh.vertices[v][2], tri.id == kBoundaryTop ? 20.0 : 0.0);
    }
  }
  EXPECT_GT(pore_triangles, 50u);
  EXPECT_GT(report.protected_polylines, 0u);
  const TetMesh again = mesh_image(image, coarse_options());
  EXPECT_EQ(again.vertices, mesh.vertices);
  EXPECT_EQ(again.tets, mesh.tets);
}

// A column that does not touch the lateral faces: its contact area on the loaded planes must be
// (almost) the voxel area, which needs the protected face contours (fem-meshing.md §1 note 5).
TEST(ImageMesher, ProtectedContoursKeepTheContactArea) {
  const VoxelImage image = cylinder_image(16, 5.0);
  std::size_t layer_voxels = 0;
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 16; ++i) layer_voxels += image.solid(i, j, 15);
  ImageMeshReport report;
  mesh_image(image, coarse_options(), &report);
  EXPECT_NEAR(report.quality.top_area / static_cast<double>(layer_voxels), 1.0, 0.03);
  EXPECT_NEAR(report.quality.bottom_area / static_cast<double>(layer_voxels), 1.0, 0.03);
  EXPECT_NEAR(report.volume_ratio, 1.0, 0.02);
}

// A 4 x 4 voxel column under sizes for rock (facet 3): the first mesh holds 0.88 of the solid, an FEM on it
// would be 12 % soft without a word; the sizes are halved until the mesh holds the interpolated solid to 3 %.
TEST(ImageMesher, SizesTooCoarseForTheSolidAreHalvedUntilTheMeshHoldsIt) {
  VoxelImage image = make_image({12, 12, 12});
  for (int k = 0; k < 12; ++k)
    for (int j = 4; j < 8; ++j)
      for (int i = 4; i < 8; ++i) image.data[image.index(i, j, k)] = 1;
  ImageMeshOptions o;
  o.facet_size = 3.0, o.cell_size = 3.0;
  ImageMeshReport report;
  mesh_image(image, o, &report);
  EXPECT_LT(report.size_scale, 1.0);
  EXPECT_GT(report.attempts, 1u);
  EXPECT_NEAR(report.quality.volume / report.field_volume, 1.0, 0.03);
  // The corners of a thin column lie outside its interpolated surface: 189 of 192 voxels (4^3 samples a voxel).
  EXPECT_NEAR(report.field_volume, 189.0, 1.0);
  // With sizes that fit (and on every rock crop of bench/mesh/mesh_crops.py) the first mesh is kept.
  o.facet_size = 0.5, o.facet_distance = 0.125, o.cell_size = 0.5;
  mesh_image(image, o, &report);
  EXPECT_EQ(report.size_scale, 1.0);
}

// A crop of the shipped tight sandstone (Pang 1_12) where Mesh_3's protecting balls of two box-face contours
// leave a flat tet at a box edge (issue 13: found by bench/mesh/mesh_crops.py, crop 30): the sliver goes, the
// rest is a usable mesh with flat loaded faces.
TEST(ImageMesher, SliverAtABoxEdgeIsRemoved) {
  ReadOptions read;
  read.dims = Dims{100, 100, 100};
  read.crop = Crop{{44, 31, 29}, {56, 56, 56}};
  const VoxelImage image = read_image(std::string(DEMFEM_CASES_DIR) + "/rocks/sandstone_pang_1_12_100.raw", read);
  ImageMeshOptions o;
  o.facet_size = 6.0, o.facet_distance = 1.0, o.cell_size = 8.0;  // the rock cases' sizes
  ImageMeshReport report;
  const TetMesh mesh = mesh_image(image, o, &report);
  EXPECT_GE(report.cleanup.removed_slivers, 1u);
  EXPECT_LT(report.cleanup.removed_sliver_volume, 1e-6);
  EXPECT_GT(report.quality.min_shape_quality, 1e-3);
  EXPECT_EQ(report.attempts, 1u);
  EXPECT_NEAR(report.volume_ratio, 1.0, 0.05);
  for (const auto& tri : mesh.boundary) {
    if (tri.id != kBoundaryBottom && tri.id != kBoundaryTop) continue;
    for (std::size_t v : tri.vertices) EXPECT_EQ(mesh.vertices[v][2], tri.id == kBoundaryTop ? 56.0 : 0.0);
  }
}

TEST(ImageMesher, RejectsBadInput) {
  EXPECT_THROW(mesh_image(make_image({4, 4, 4}), coarse_options()), InputError);
  VoxelImage image = make_image({4, 4, 4});
  std::fill(image.data.begin(), image.data.end(), 1);
  ImageMeshOptions bad = coarse_options();
  bad.facet_size = -1;
  EXPECT_THROW(mesh_image(image, bad), InputError);
}

}  // namespace
}  // namespace demfem::meshing
