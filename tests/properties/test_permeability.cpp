// The LBM permeability (properties/permeability.hpp) against the series solution of Poiseuille flow in a square
// duct (properties.md §2.2: <= 0.5 % at 20 voxels across) and Zick & Homsy's simple-cubic sphere arrays (§2.3),
// its independence of tau (TRT, Lambda = 3/16), of the precision of the populations, of the thread count and of
// the mirror images of the sample, and a pore space that does not join the x faces.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <random>

#include "demfem/common/error.hpp"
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
  EXPECT_LT(r.flux_nonuniformity, 1e-6);
  EXPECT_DOUBLE_EQ(r.percolating_porosity, 1.0);
}

/// A random pore space: solid balls of radius r_min to r_max voxels at random centres, `balls` of them (into
/// `spheres` when given).
meshing::VoxelImage random_pack(std::int64_t n, unsigned seed, double r_min = 1.5, double r_max = 3.5, int balls = 0,
                                std::vector<Sphere>* spheres = nullptr) {
  meshing::VoxelImage image = open_box(n, n, n);
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> at(0.0, double(n)), radius(r_min, r_max);
  for (int b = 0; b < (balls > 0 ? balls : int(n * n * n / 60)); ++b) {
    const double cx = at(random), cy = at(random), cz = at(random), r = radius(random);
    if (spheres) spheres->push_back({cx, cy, cz, r});
    for (std::int64_t k = 0; k < n; ++k)
      for (std::int64_t j = 0; j < n; ++j)
        for (std::int64_t i = 0; i < n; ++i)
          if ((i + 0.5 - cx) * (i + 0.5 - cx) + (j + 0.5 - cy) * (j + 0.5 - cy) + (k + 0.5 - cz) * (k + 0.5 - cz) < r * r)
            image.data[image.index(i, j, k)] = 1;
  }
  return image;
}

/// Zick & Homsy (1982) Table 2 for simple-cubic arrays (properties.md §2.3): solid fraction and the drag K,
/// k = 2 a^2 / (9 c K).
struct ZickHomsy {
  double solid_fraction, drag;
};

/// One period of a simple-cubic array: n^3 voxels, a sphere of solid fraction c at the centre (voxels whose centre
/// lies inside it); its radius is written to `radius`.
meshing::VoxelImage simple_cubic_period(std::int64_t n, double solid_fraction, double& radius) {
  radius = std::cbrt(solid_fraction * 3.0 / (4.0 * kPi)) * double(n);
  meshing::VoxelImage image = open_box(n, n, n);
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i) {
        const double x = i + 0.5 - n / 2.0, y = j + 0.5 - n / 2.0, z = k + 0.5 - n / 2.0;
        image.data[image.index(i, j, k)] = x * x + y * y + z * z < radius * radius ? 1 : 0;
      }
  return image;
}

TEST(LbmPermeability, SimpleCubicSphereArraysMatchZickAndHomsy) {
  LbmOptions options;
  options.periodic_sides = true;
  // At a sphere radius of 9.9 voxels (c = 0.125) the staircase sphere is within 1 %; at 13.9 (c = 0.343) the
  // narrow gaps between neighbours are 4 voxels and K is 4 % high (properties.md §2.3 measured the same, +4.2 %;
  // +1.4 % at radius 20.8): bench/properties.sh prints the convergence in resolution.
  for (const auto& [reference, tolerance] : {std::pair{ZickHomsy{0.125, 4.292}, 0.01}, std::pair{ZickHomsy{0.343, 15.4}, 0.05}}) {
    double a = 0;
    const meshing::VoxelImage image = simple_cubic_period(32, reference.solid_fraction, a);  // radius 9.9 and 13.9
    const PermeabilityResult r = lbm_permeability(image, options);
    ASSERT_TRUE(r.converged);
    const double expected = 2.0 * a * a / (9.0 * reference.solid_fraction * reference.drag);
    EXPECT_NEAR(r.permeability, expected, tolerance * expected) << "c = " << reference.solid_fraction;
    EXPECT_LT(r.flux_nonuniformity, 1e-3);
    EXPECT_EQ(r.interpolated_links, 0u);
  }
}

TEST(LbmPermeability, SphereWallsBringEverySimpleCubicArrayWithinOnePercentOfZickAndHomsy) {
  // With the sphere known, the links bounce back at its surface (CLI): within 1 % of Zick & Homsy at a radius of
  // 10 voxels over the solid fractions, where the staircase sphere is off by up to 4 % (the test above; the bench
  // prints both at radius 10-20). Mass is kept, so the plane fluxes still converge to uniform.
  LbmOptions options;
  options.periodic_sides = true;
  for (const ZickHomsy& reference : {ZickHomsy{0.125, 4.292}, ZickHomsy{0.343, 15.4}, ZickHomsy{0.45, 28.1}}) {
    const auto n = std::int64_t(std::ceil(10.0 / std::cbrt(reference.solid_fraction * 3.0 / (4.0 * kPi))));
    double a = 0;
    const meshing::VoxelImage image = simple_cubic_period(n, reference.solid_fraction, a);
    ASSERT_GE(a, 10.0);
    options.wall_spheres = {Sphere{n / 2.0, n / 2.0, n / 2.0, a}};
    const PermeabilityResult r = lbm_permeability(image, options);
    ASSERT_TRUE(r.converged) << "c = " << reference.solid_fraction;
    EXPECT_GT(r.interpolated_links, 0u);
    const double expected = 2.0 * a * a / (9.0 * reference.solid_fraction * reference.drag);
    EXPECT_NEAR(r.permeability, expected, 0.01 * expected) << "c = " << reference.solid_fraction << ", " << n << " voxels";
  }
}

/// A square duct of side `side` (voxels 0..n-1 in y and z; the wall at `wall` from each face) whose walls are four
/// spheres so large that they are planes to 1e-6 voxel over the duct, and the spheres.
meshing::VoxelImage sphere_walled_duct(std::int64_t n, double wall, std::vector<Sphere>& walls) {
  const double big = 1e5, low = wall, high = double(n) - wall, mid = n / 2.0;
  meshing::VoxelImage image = open_box(2, n, n);
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < 2; ++i) {
        const bool pore = j + 0.5 > low && j + 0.5 < high && k + 0.5 > low && k + 0.5 < high;
        image.data[image.index(i, j, k)] = pore ? 0 : 1;
      }
  walls = {{1, low - big, mid, big}, {1, high + big, mid, big}, {1, mid, low - big, big}, {1, mid, high + big, big}};
  return image;
}

TEST(LbmPermeability, SphereWallsKeepKIndependentOfTauAndConvergeInResolution) {
  // The walls of a duct a fraction q = 0.3 of a link beyond the last fluid cells: halfway bounce-back puts them at
  // 0.5 (k 9 % off at 20 voxels across), the interpolated rule where they are. The central linear interpolation
  // keeps the TRT's k independent of tau, and the error falls as the square of the resolution.
  std::vector<double> errors;
  for (const std::int64_t n : {12, 22, 42}) {
    std::vector<Sphere> walls;
    const meshing::VoxelImage image = sphere_walled_duct(n, 2.2, walls);
    const double side = double(n) - 4.4;
    const double expected = duct_permeability(side) * side * side / double(n * n);
    LbmOptions at_06, at_1;
    at_06.tau = 0.6, at_1.tau = 1.0;
    at_06.wall_spheres = at_1.wall_spheres = walls;
    const PermeabilityResult a = lbm_permeability(image, at_06), b = lbm_permeability(image, at_1);
    ASSERT_TRUE(a.converged && b.converged);
    EXPECT_NEAR(a.permeability, b.permeability, 1e-4 * b.permeability) << n;
    errors.push_back(std::abs(b.permeability / expected - 1));
    if (n == 22) {
      const PermeabilityResult halfway = lbm_permeability(image);
      EXPECT_GT(std::abs(halfway.permeability / expected - 1), 5 * errors.back());
    }
  }
  EXPECT_LT(errors[2], 0.005);
  EXPECT_GT(errors[0] / errors[2], 10.0);  // second order: 3.5 times finer, about 12 times smaller
}

TEST(LbmPermeability, SphereWallsThatAreNotTheImagesSolidAreRefused) {
  double a = 0;
  const meshing::VoxelImage image = simple_cubic_period(16, 0.125, a);
  LbmOptions options;
  options.periodic_sides = true;
  options.wall_spheres = {Sphere{8, 8, 8, a - 1}};  // smaller: solid voxels next to the pore lie in no sphere
  EXPECT_THROW(
      try { lbm_permeability(image, options); } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("lies in no sphere"), std::string::npos) << e.what();
        throw;
      },
      InputError);
  options.wall_spheres = {Sphere{8, 8, 8, a + 1}};  // larger: pore voxels have their centres in it
  EXPECT_THROW(
      try { lbm_permeability(image, options); } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("has its centre in the sphere"), std::string::npos) << e.what();
        throw;
      },
      InputError);
  options.wall_spheres = {Sphere{8, 8, std::nan(""), a}};
  EXPECT_THROW(lbm_permeability(image, options), InputError);
}

TEST(LbmPermeability, SinglePrecisionPopulationsAgreeWithDouble) {
  const meshing::VoxelImage image = random_pack(20, 7);
  LbmOptions single, twice;
  twice.single_precision = false;
  const PermeabilityResult a = lbm_permeability(image, single), b = lbm_permeability(image, twice);
  ASSERT_TRUE(a.converged && b.converged);
  ASSERT_GT(b.permeability, 0.0);
  EXPECT_NEAR(a.permeability, b.permeability, 1e-4 * b.permeability);
  EXPECT_NEAR(a.tortuosity, b.tortuosity, 1e-4 * b.tortuosity);
}

TEST(LbmPermeability, AWarmStartReachesTheSameFlowInFewerSteps) {
  // The steady flow does not depend on where the run starts: from the flow of a nearby pore space (the same pack
  // with a few more balls, as a compressed DEM state is to the one before it) it gets there sooner; a start from
  // the flow of the same image is steady at once.
  const meshing::VoxelImage before = random_pack(24, 5, 1.5, 3.5, 200);
  const meshing::VoxelImage after = random_pack(24, 5, 1.5, 3.5, 206);
  ASSERT_NE(before.data, after.data);
  LbmWarmStart flow, again;
  const PermeabilityResult first = lbm_permeability(before, {}, {}, nullptr, &flow);
  const PermeabilityResult cold = lbm_permeability(after);
  const PermeabilityResult warm = lbm_permeability(after, {}, {}, &flow, &again);
  ASSERT_TRUE(first.converged && cold.converged && warm.converged);
  EXPECT_GT(warm.warm_started, 0.9);
  EXPECT_LT(warm.steps, cold.steps / 2) << cold.steps;
  EXPECT_NEAR(warm.permeability, cold.permeability, 1e-4 * cold.permeability);
  EXPECT_NEAR(warm.tortuosity, cold.tortuosity, 1e-4 * cold.tortuosity);
  const PermeabilityResult steady = lbm_permeability(after, {}, {}, &again);
  EXPECT_EQ(steady.steps, LbmOptions{}.check_every * 2);  // the first check has no change to compare yet
  EXPECT_NEAR(steady.permeability, warm.permeability, 1e-5 * warm.permeability);  // within what the stop allows
}

TEST(LbmPermeability, DoesNotDependOnTheThreadCount) {
  // Halfway bounce-back, and walls at the balls' surfaces (links across the periodic x faces included).
  std::vector<Sphere> balls;
  const meshing::VoxelImage image = random_pack(20, 11, 1.5, 3.5, 0, &balls);
  LbmOptions curved;
  curved.wall_spheres = balls;
  for (const LbmOptions& options : {LbmOptions{}, curved}) {
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const PermeabilityResult one = lbm_permeability(image, options);
    omp_set_num_threads(3);
    const PermeabilityResult three = lbm_permeability(image, options);
    omp_set_num_threads(threads);
    ASSERT_TRUE(one.converged);
    EXPECT_EQ(one.interpolated_links > 0, !options.wall_spheres.empty());
    EXPECT_EQ(one.steps, three.steps);
    EXPECT_EQ(one.permeability, three.permeability);
    EXPECT_EQ(one.tortuosity, three.tortuosity);
  }
}

TEST(LbmPermeability, MirrorImagesOfTheSampleHaveTheSamePermeability) {
  // D3Q19 and the bounce-back are symmetric under x -> -x and y <-> z: the flow in a mirrored sample is the
  // mirrored flow (an asymmetric velocity table, weight or wall rule breaks this). Stokes flow is reversible;
  // the inertia the LBM carries (Re ~ 1e-4 at the default force) is not, and shows as 8e-6 between x and -x:
  // a force of 1e-9 makes it negligible.
  const std::int64_t n = 16;
  const meshing::VoxelImage image = random_pack(n, 3);
  meshing::VoxelImage mirrored = image, swapped = image;
  LbmOptions exact;  // double precision run to 1e-8: the three runs differ by round-off only
  exact.single_precision = false, exact.tolerance = 1e-8, exact.force = 1e-9, exact.tau = 1.0;
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i) {
        mirrored.data[mirrored.index(n - 1 - i, j, k)] = image.data[image.index(i, j, k)];
        swapped.data[swapped.index(i, k, j)] = image.data[image.index(i, j, k)];
      }
  const double k = lbm_permeability(image, exact).permeability;
  ASSERT_GT(k, 0.0);
  EXPECT_NEAR(lbm_permeability(mirrored, exact).permeability, k, 1e-6 * k);
  EXPECT_NEAR(lbm_permeability(swapped, exact).permeability, k, 1e-6 * k);
}

TEST(LbmPermeability, APeriodicShiftOfTheSampleGivesTheSameFlow) {
  // Periodic on every face, a shift in y and z is the same sample, its cells in another order: they fall into
  // other groups of the odd step's vector loads and stores (single and double precision), so every cell must
  // still exchange with its own neighbours. The cells' arithmetic is the same; only the order of the sums over
  // the cells differs.
  const std::int64_t n = 20;
  const meshing::VoxelImage image = random_pack(n, 5);
  meshing::VoxelImage shifted = image;
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i) shifted.data[shifted.index(i, (j + 3) % n, (k + 7) % n)] = image.data[image.index(i, j, k)];
  for (const bool single : {true, false}) {
    LbmOptions periodic;
    periodic.periodic_sides = true, periodic.single_precision = single;
    const PermeabilityResult a = lbm_permeability(image, periodic), b = lbm_permeability(shifted, periodic);
    ASSERT_TRUE(a.converged);
    EXPECT_EQ(a.steps, b.steps);
    EXPECT_NEAR(b.permeability, a.permeability, 1e-12 * a.permeability);
    EXPECT_NEAR(b.tortuosity, a.tortuosity, 1e-12 * a.tortuosity);
  }
}

TEST(LbmPermeability, StackedCopiesOfAChannelHaveItsPermeability) {
  // A 2 x 2 channel along x in solid (8 cells), and copies of it stacked in z: the same flow in every copy, so
  // the same k per image voxel, whether the pore space is less than one of the odd step's groups of 16 cells,
  // exactly one (2 copies) or several and a partial one (9 copies).
  const auto channels = [](std::int64_t copies) {
    meshing::VoxelImage image = open_box(2, 4, 4 * copies);
    for (std::int64_t k = 0; k < image.nz(); ++k)
      for (std::int64_t j = 0; j < 4; ++j)
        for (std::int64_t i = 0; i < 2; ++i) image.data[image.index(i, j, k)] = (j == 0 || j == 3 || k % 4 == 0 || k % 4 == 3) ? 1 : 0;
    return image;
  };
  const PermeabilityResult one = lbm_permeability(channels(1));
  ASSERT_TRUE(one.converged);
  ASSERT_GT(one.permeability, 0.0);
  for (const std::int64_t copies : {2, 9}) {
    const PermeabilityResult many = lbm_permeability(channels(copies));
    EXPECT_EQ(many.steps, one.steps);
    EXPECT_NEAR(many.permeability, one.permeability, 1e-12 * one.permeability) << copies << " copies";
  }
}

TEST(LbmPermeability, DoesNotDependOnTheRelaxationTime) {
  LbmOptions slow, fast;
  slow.tau = 0.8, fast.tau = 1.5;
  const double k_slow = lbm_permeability(open_box(2, 12, 12), slow).permeability;
  const double k_fast = lbm_permeability(open_box(2, 12, 12), fast).permeability;
  EXPECT_NEAR(k_slow, k_fast, 0.005 * k_fast);
  // ... and in a random pore space (walls at every angle) resolved as a rock image is (balls of 3-6 voxels),
  // within 0.5 % (issue 16). Throats of one or two voxels make k rise with nu: +2.4 % from tau 0.6 to 1.2 on
  // balls of 1.5-3.5 voxels (the README's LBM notes).
  const meshing::VoxelImage pack = random_pack(32, 5, 3.0, 6.0, 90);
  slow.tau = 0.6, fast.tau = 1.2;
  const double pack_slow = lbm_permeability(pack, slow).permeability, pack_fast = lbm_permeability(pack, fast).permeability;
  EXPECT_NEAR(pack_slow, pack_fast, 0.005 * pack_fast);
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
