// The solid split among the spheres and the bonds it gives (meshing/solid_network.hpp, issue 13): exact
// areas and centroids on bars, the pore that cuts a neck, the flood of uncovered solid, and on a real rock the
// bonded section that follows the solid where pi min(R)^2 sections do not.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "demfem/meshing/image.hpp"
#include "demfem/meshing/solid_cleaning.hpp"
#include "demfem/meshing/solid_network.hpp"
#include "demfem/meshing/sphere_model.hpp"

namespace demfem::meshing {
namespace {

VoxelImage solid_box(std::int64_t nx, std::int64_t ny, std::int64_t nz) {
  VoxelImage image = make_image({nx, ny, nz});
  std::fill(image.data.begin(), image.data.end(), 1);
  return image;
}

TEST(SolidNetwork, TwoSpheresInABarShareItsWholeSection) {
  // Both spheres cover the whole 6 x 6 x 12 bar; equal radii put the face between their parts at z = 6.
  const VoxelImage bar = solid_box(6, 6, 12);
  const std::vector<Sphere> spheres = {{3, 3, 3, 5}, {3, 3, 9, 5}};
  const SolidPartition partition = partition_solid(bar, spheres);
  EXPECT_EQ(partition.covered_voxels, bar.size());
  EXPECT_EQ(partition.flooded_voxels, 0u);
  for (std::int64_t k = 0; k < 12; ++k) EXPECT_EQ(partition.owner[bar.index(2, 4, k)], k < 6 ? 0 : 1) << k;
  const BondNetwork network = solid_network(bar, partition);
  ASSERT_EQ(network.necks.size(), 1u);
  EXPECT_EQ(network.necks[0].i, 0);
  EXPECT_EQ(network.necks[0].j, 1);
  EXPECT_DOUBLE_EQ(network.necks[0].area, 36.0);
  EXPECT_EQ(network.necks[0].centroid, (std::array<double, 3>{3, 3, 6}));
  ASSERT_EQ(network.plates.size(), 2u);
  EXPECT_EQ(network.plates[0].sphere, 0);
  EXPECT_EQ(network.plates[0].face, LoadedFace::kBottom);
  EXPECT_DOUBLE_EQ(network.plates[0].area, 36.0);
  EXPECT_EQ(network.plates[0].centroid, (std::array<double, 2>{3, 3}));
  EXPECT_EQ(network.plates[1].sphere, 1);
  EXPECT_EQ(network.plates[1].face, LoadedFace::kTop);
  network.validate(spheres.size(), "test");
}

TEST(SolidNetwork, APoreCutsTheNeckToTheSolidThatCrossesIt) {
  // A slot through the bar at z = 5..7 leaves an off-centre 2 x 2 post: the spheres still overlap across the
  // slot, but they share only the post's section, and the bond acts at the post.
  VoxelImage bar = solid_box(6, 6, 12);
  for (std::int64_t k = 5; k < 7; ++k)
    for (std::int64_t j = 0; j < 6; ++j)
      for (std::int64_t i = 0; i < 6; ++i)
        if (!(i >= 3 && i < 5 && j >= 1 && j < 3)) bar.data[bar.index(i, j, k)] = 0;
  const BondNetwork network = solid_network(bar, partition_solid(bar, {{3, 3, 3, 5}, {3, 3, 9, 5}}));
  ASSERT_EQ(network.necks.size(), 1u);
  EXPECT_DOUBLE_EQ(network.necks[0].area, 4.0);
  EXPECT_EQ(network.necks[0].centroid, (std::array<double, 3>{4, 2, 6}));
  // With the post gone the bar is two pieces: no neck, however much the spheres overlap.
  for (std::int64_t k = 5; k < 7; ++k)
    for (std::int64_t j = 0; j < 6; ++j)
      for (std::int64_t i = 0; i < 6; ++i) bar.data[bar.index(i, j, k)] = 0;
  EXPECT_TRUE(solid_network(bar, partition_solid(bar, {{3, 3, 3, 5}, {3, 3, 9, 5}})).necks.empty());
}

TEST(SolidNetwork, ALargerSphereOwnsTheSolidUpToTheRadicalPlane) {
  // Power distance |x - c|^2 - r^2: radii 5 and 3 at centres 6 apart meet at the radical plane
  // z = (36 + 25 - 9) / 12 + 4 = 8.33 (a third of the way from the smaller centre, not halfway), so the voxel
  // layers up to z = 7.5 are the larger sphere's and the face between the two lies at z = 8.
  const VoxelImage bar = solid_box(4, 4, 14);
  const std::vector<Sphere> spheres = {{2, 2, 4, 5}, {2, 2, 10, 3}};
  const SolidPartition partition = partition_solid(bar, spheres);
  for (std::int64_t k = 4; k < 12; ++k) EXPECT_EQ(partition.owner[bar.index(1, 2, k)], k < 8 ? 0 : 1) << k;
  const BondNetwork network = solid_network(bar, partition);
  ASSERT_EQ(network.necks.size(), 1u);
  EXPECT_DOUBLE_EQ(network.necks[0].area, 16.0);
  EXPECT_EQ(network.necks[0].centroid, (std::array<double, 3>{2, 2, 8}));
}

TEST(SolidNetwork, AStairStepInterfaceCountsItsProjectedArea) {
  // Equal spheres on the diagonal of an 8 x 8 x 4 block: their parts meet along the stair-stepped plane
  // x + y = 8. The shared faces point 7 + 7 ways per layer, along x and along y; their summed normal, of
  // length 28 sqrt(2), is the plane's area at the staircase's depth (56 faces would overcount it by sqrt 2).
  const VoxelImage block = solid_box(8, 8, 4);
  const BondNetwork network = solid_network(block, partition_solid(block, {{2, 2, 2, 20}, {6, 6, 2, 20}}));
  ASSERT_EQ(network.necks.size(), 1u);
  EXPECT_NEAR(network.necks[0].area, 28.0 * std::sqrt(2.0), 1e-12);
}

TEST(SolidNetwork, SolidNoSphereCoversGoesToTheNearestPartThroughTheSolid) {
  // One small sphere at each end of a 3 x 3 x 20 bar: the middle is covered by neither and is flooded from
  // both ends, so the two spheres are bonded through the bar (a neck the spheres alone would miss).
  const VoxelImage bar = solid_box(3, 3, 20);
  const SolidPartition partition = partition_solid(bar, {{1.5, 1.5, 1.5, 1.5}, {1.5, 1.5, 18.5, 1.5}});
  EXPECT_GT(partition.flooded_voxels, 100u);
  EXPECT_EQ(partition.unowned_voxels, 0u);
  EXPECT_EQ(partition.covered_voxels + partition.flooded_voxels, bar.size());
  for (std::size_t v = 0; v < bar.size(); ++v) EXPECT_GE(partition.owner[v], 0);
  const BondNetwork network = solid_network(bar, partition);
  ASSERT_EQ(network.necks.size(), 1u);
  EXPECT_DOUBLE_EQ(network.necks[0].area, 9.0);
  // A piece of solid no sphere reaches stays unowned.
  VoxelImage split = bar;
  for (std::int64_t j = 0; j < 3; ++j)
    for (std::int64_t i = 0; i < 3; ++i) split.data[split.index(i, j, 10)] = 0;
  const SolidPartition cut = partition_solid(split, {{1.5, 1.5, 1.5, 1.5}});
  EXPECT_EQ(cut.unowned_voxels, 9u * 9u);
}

TEST(SolidNetwork, BondedSectionFollowsTheSolidOfARock) {
  // The shipped Berea crop with the sandstone case's sphere model: across horizontal planes, the area of the
  // necks (weighted by |n_z|) stays within 25 % of the solid's area there (measured 0.83-0.95: a facet tilted to
  // its bond projects less), where pi min(R)^2 sections of every pair within 0.1 voxel carry several times the
  // solid's area and vary with the plane.
  ReadOptions read;
  read.dims = Dims{100, 100, 100};
  const VoxelImage solid = clean_solid(read_image(std::string(DEMFEM_CASES_DIR) + "/sandstone/berea_icl_100.raw", read)).image;
  SphereModelParams params;
  params.eps = 1.0, params.r_max = 6.5, params.r_min = 1.0;
  const std::vector<Sphere> spheres = to_spheres(solid, build_sphere_model(solid, params).kept);
  const SolidPartition partition = partition_solid(solid, spheres);
  const BondNetwork network = solid_network(solid, partition);
  const nlohmann::json report = network_report(solid, spheres, partition, network);
  EXPECT_EQ(report["spheres_without_bonds"], 0);
  EXPECT_GT(report["bonds_per_sphere"].get<double>(), 4.0);
  // The paper's bonds: every pair within a surface gap of 0.1 (found along x-sorted spheres).
  struct PfcBond {
    double z_low, z_high, weighted_area;  // pi min(R)^2 |n_z|
  };
  std::vector<PfcBond> pfc_bonds;
  std::vector<Sphere> by_x = spheres;
  std::sort(by_x.begin(), by_x.end(), [](const Sphere& a, const Sphere& b) { return a.x < b.x; });
  for (std::size_t a = 0; a < by_x.size(); ++a)
    for (std::size_t b = a + 1; b < by_x.size() && by_x[b].x - by_x[a].x <= 2 * 6.5 + 0.1; ++b) {
      const Sphere &s = by_x[a], &t = by_x[b];
      const double dx = t.x - s.x, dy = t.y - s.y, dz = t.z - s.z, d = std::sqrt(dx * dx + dy * dy + dz * dz);
      if (d - s.r - t.r <= 0.1)
        pfc_bonds.push_back({std::min(s.z, t.z), std::max(s.z, t.z), M_PI * std::min(s.r, t.r) * std::min(s.r, t.r) * std::abs(dz) / d});
    }
  double min_ratio = 1e9, max_ratio = 0, min_pfc = 1e9, max_pfc = 0;
  for (const auto& plane : report["section_planes"]) {
    const double ratio = plane["bonded_area_over_solid_area"], h = plane["z"];
    min_ratio = std::min(min_ratio, ratio), max_ratio = std::max(max_ratio, ratio);
    EXPECT_GT(ratio, 0.75) << h;
    EXPECT_LT(ratio, 1.25) << h;
    double pfc = 0, area = 0;
    for (const PfcBond& b : pfc_bonds)
      if (b.z_low < h && b.z_high >= h) pfc += b.weighted_area;
    for (std::int64_t j = 0; j < 100; ++j)
      for (std::int64_t i = 0; i < 100; ++i) area += solid.solid(i, j, std::int64_t(h));
    min_pfc = std::min(min_pfc, pfc / area), max_pfc = std::max(max_pfc, pfc / area);
  }
  EXPECT_GT(max_pfc, 2.0);               // measured 5-9: the same solid counted many times over
  EXPECT_GT(max_pfc / min_pfc, 1.5);     // and unevenly from plane to plane
  EXPECT_LT(max_ratio / min_ratio, 1.25);
}

}  // namespace
}  // namespace demfem::meshing
