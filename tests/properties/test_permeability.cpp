// The LBM permeability (properties/permeability.hpp) against the series solution of Poiseuille flow in a square
// duct (properties.md §2.2: <= 0.5 % at 20 voxels across), its independence of tau (TRT, Lambda = 3/16), and a
// pore space that does not join the x faces.
#include <gtest/gtest.h>

#include <cmath>

#include "demfem/properties/permeability.hpp"

namespace demfem::properties {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// k of a square duct of side a (fluid cells; the walls half a voxel beyond them): the mean velocity
/// g a^2 / (12 nu) [1 - 192 / pi^5 sum_{n odd} tanh(n pi / 2) / n^5] times nu / g.
double duct_permeability(double a) {
  double sum = 0;
  for (int n = 1; n < 400; n += 2) sum += std::tanh(n * kPi / 2) / std::pow(n, 5);
  return a * a / 12.0 * (1.0 - 192.0 / std::pow(kPi, 5) * sum);
}

meshing::VoxelImage open_box(std::int64_t nx, std::int64_t ny, std::int64_t nz) {
  meshing::VoxelImage image;
  image.dims = {nx, ny, nz};
  image.data.assign(image.size(), 0);
  return image;
}

TEST(LbmPermeability, SquareDuctMatchesTheSeriesSolution) {
  const PermeabilityResult r = lbm_permeability(open_box(2, 20, 20));
  ASSERT_TRUE(r.converged);
  const double expected = duct_permeability(20);
  EXPECT_NEAR(r.permeability, expected, 0.005 * expected) << r.permeability << " vs " << expected;
  EXPECT_NEAR(r.tortuosity, 1.0, 1e-9);  // straight streamlines
  EXPECT_LT(r.flux_nonuniformity, 1e-9);
  EXPECT_DOUBLE_EQ(r.percolating_porosity, 1.0);
}

TEST(LbmPermeability, DoesNotDependOnTheRelaxationTime) {
  LbmOptions slow, fast;
  slow.tau = 0.8, fast.tau = 1.5;
  const double k_slow = lbm_permeability(open_box(2, 12, 12), slow).permeability;
  const double k_fast = lbm_permeability(open_box(2, 12, 12), fast).permeability;
  EXPECT_NEAR(k_slow, k_fast, 0.005 * k_fast);
}

TEST(LbmPermeability, APoreSpaceThatDoesNotJoinTheFacesHasNone) {
  meshing::VoxelImage image = open_box(6, 8, 8);
  for (std::int64_t k = 0; k < 8; ++k)
    for (std::int64_t j = 0; j < 8; ++j) image.data[image.index(3, j, k)] = 1;  // a solid wall across x
  const PermeabilityResult r = lbm_permeability(image);
  EXPECT_EQ(r.permeability, 0.0);
  EXPECT_EQ(r.percolating_porosity, 0.0);
  EXPECT_EQ(r.steps, 0u);
  EXPECT_TRUE(std::isnan(r.tortuosity));
}

}  // namespace
}  // namespace demfem::properties
