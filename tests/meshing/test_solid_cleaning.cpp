// Solid cleaning (issue 4): face connectivity, keep what joins z = 0 to z = nz, report the rest.
#include <gtest/gtest.h>

#include "demfem/common/error.hpp"
#include "demfem/meshing/image.hpp"
#include "demfem/meshing/solid_cleaning.hpp"

namespace demfem::meshing {
namespace {

void fill_column(VoxelImage& image, std::int64_t i, std::int64_t j, std::int64_t k0, std::int64_t k1) {
  for (std::int64_t k = k0; k <= k1; ++k) image.data[image.index(i, j, k)] = 1;
}

TEST(SolidCleaning, KeepsSpanningColumnAndRemovesFloatingAndHangingPieces) {
  VoxelImage image = make_image({6, 6, 8});
  fill_column(image, 1, 1, 0, 7);        // spans: 8 voxels
  image.data[image.index(1, 2, 3)] = 1;  // side branch of the column, face-attached: kept
  image.data[image.index(4, 4, 4)] = 1;  // floating single voxel
  fill_column(image, 4, 1, 0, 5);        // touches the bottom only: 6 voxels
  fill_column(image, 1, 4, 2, 7);        // touches the top only: 6 voxels

  const CleanedSolid cleaned = clean_solid(image);
  EXPECT_EQ(cleaned.report.components, 4u);
  EXPECT_EQ(cleaned.report.components_kept, 1u);
  EXPECT_EQ(cleaned.report.solid_voxels_before, 22u);
  EXPECT_EQ(cleaned.report.solid_voxels_kept, 9u);
  EXPECT_EQ(cleaned.report.solid_voxels_removed, 13u);
  EXPECT_EQ(cleaned.report.largest_removed_component, 6u);
  EXPECT_EQ(cleaned.image.count_solid(), 9u);
  EXPECT_TRUE(cleaned.image.solid(1, 2, 3));
  EXPECT_FALSE(cleaned.image.solid(4, 4, 4));
  EXPECT_FALSE(cleaned.image.solid(4, 1, 0));
  EXPECT_FALSE(cleaned.image.solid(1, 4, 7));
  EXPECT_EQ(cleaned.image.dims, image.dims);
}

TEST(SolidCleaning, KeepsEverySpanningComponent) {
  VoxelImage image = make_image({5, 5, 4});
  fill_column(image, 0, 0, 0, 3);
  fill_column(image, 3, 3, 0, 3);
  const CleanedSolid cleaned = clean_solid(image);
  EXPECT_EQ(cleaned.report.components_kept, 2u);
  EXPECT_EQ(cleaned.report.solid_voxels_removed, 0u);
  EXPECT_EQ(cleaned.image.data, image.data);
}

// Two half-columns that meet only along a voxel edge (and, in the second image, only at a
// corner) are not connected under the face rule: nothing spans, which is a clear input error.
TEST(SolidCleaning, EdgeAndCornerContactsDoNotConnect) {
  VoxelImage edge = make_image({4, 4, 6});
  fill_column(edge, 1, 1, 0, 3);
  fill_column(edge, 2, 2, 2, 5);  // shares the vertical edge x = 2, y = 2 for k = 2, 3
  EXPECT_THROW(clean_solid(edge), InputError);

  VoxelImage corner = make_image({4, 4, 6});
  fill_column(corner, 1, 1, 0, 2);
  fill_column(corner, 2, 2, 3, 5);  // shares only the point (2, 2, 3)
  EXPECT_THROW(clean_solid(corner), InputError);

  // The same pieces joined by one face-neighbour voxel span the sample.
  edge.data[edge.index(2, 1, 2)] = 1;
  EXPECT_EQ(clean_solid(edge).report.components_kept, 1u);
}

TEST(SolidCleaning, ImageWithoutSolidIsAnInputError) {
  EXPECT_THROW(clean_solid(make_image({3, 3, 3})), InputError);
}

TEST(SolidCleaning, SingleLayerImageKeepsEverySolidVoxel) {
  VoxelImage image = make_image({3, 3, 1});
  image.data[image.index(0, 0, 0)] = 1;
  image.data[image.index(2, 2, 0)] = 1;
  const CleanedSolid cleaned = clean_solid(image);
  EXPECT_EQ(cleaned.report.components_kept, 2u);
  EXPECT_EQ(cleaned.report.solid_voxels_kept, 2u);
}

TEST(SolidCleaning, ReportJsonNamesTheConnectivity) {
  VoxelImage image = make_image({2, 2, 2});
  fill_column(image, 0, 0, 0, 1);
  const auto json = to_json(clean_solid(image).report);
  EXPECT_EQ(json.at("connectivity"), "face (6-neighbour)");
  EXPECT_EQ(json.at("solid_voxels_kept"), 2);
}

}  // namespace
}  // namespace demfem::meshing
