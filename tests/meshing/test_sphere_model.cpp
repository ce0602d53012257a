// The sphere model against exact reference algorithms (DESIGN.md §3): brute-force EDT,
// brute-force all-pairs Algorithm 1, and the exact invariants of §3.6 on real rock.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "demfem/common/error.hpp"
#include "demfem/meshing/distance_map.hpp"
#include "demfem/meshing/fidelity.hpp"
#include "demfem/meshing/sphere_model.hpp"

using namespace demfem;
using namespace demfem::meshing;

namespace {

VoxelImage random_image(const Dims& dims, double solid_fraction, std::uint64_t seed) {
  VoxelImage image = make_image(dims);
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution solid(solid_fraction);
  for (auto& v : image.data) v = solid(rng);
  return image;
}

/// Random overlapping balls: a rock-like solid with a range of radii.
VoxelImage random_balls(const Dims& dims, int n_balls, double r_lo, double r_hi, std::uint64_t seed) {
  VoxelImage image = make_image(dims);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(0, double(dims[0])), uy(0, double(dims[1])), uz(0, double(dims[2])), ur(r_lo, r_hi);
  for (int b = 0; b < n_balls; ++b) {
    const double cx = ux(rng), cy = uy(rng), cz = uz(rng), r = ur(rng);
    for (std::int64_t k = 0; k < dims[2]; ++k)
      for (std::int64_t j = 0; j < dims[1]; ++j)
        for (std::int64_t i = 0; i < dims[0]; ++i) {
          const double dx = i + 0.5 - cx, dy = j + 0.5 - cy, dz = k + 0.5 - cz;
          if (dx * dx + dy * dy + dz * dz <= r * r) image.data[image.index(i, j, k)] = 1;
        }
  }
  return image;
}

/// Brute force: squared distance to the nearest void voxel centre, the outside (all voxels
/// with an index in {-1, n} along some axis, i.e. the box's neighbours) counted as void.
std::vector<std::uint32_t> brute_force_edt(const VoxelImage& image, bool outside_void) {
  const std::int64_t nx = image.nx(), ny = image.ny(), nz = image.nz();
  std::vector<std::uint32_t> d2(image.size(), 0);
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) {
        if (!image.solid(i, j, k)) continue;
        std::uint64_t best = kNoVoid;
        for (std::int64_t c = -1; c <= nz; ++c)
          for (std::int64_t b = -1; b <= ny; ++b)
            for (std::int64_t a = -1; a <= nx; ++a) {
              const bool outside = a < 0 || b < 0 || c < 0 || a >= nx || b >= ny || c >= nz;
              if (outside ? !outside_void : image.solid(a, b, c)) continue;
              const std::uint64_t d = (a - i) * (a - i) + (b - j) * (b - j) + (c - k) * (c - k);
              best = std::min(best, d);
            }
        d2[image.index(i, j, k)] = static_cast<std::uint32_t>(best);
      }
  return d2;
}

/// Algorithm 1 literally: all candidates in a list, pick the largest (ties: smaller index),
/// compare it with every remaining sphere.
std::vector<VoxelSphere> brute_force_reduction(const VoxelImage& image, const std::vector<std::uint16_t>& radii, double eps) {
  struct Candidate {
    std::uint32_t voxel;
    std::uint16_t steps;
    bool alive;
  };
  std::vector<Candidate> all;
  for (std::uint32_t v = 0; v < radii.size(); ++v)
    if (radii[v] != kNotSolid) all.push_back({v, radii[v], true});
  auto centre = [&](std::uint32_t v) {
    return std::array<double, 3>{double(v % image.nx()), double((v / image.nx()) % image.ny()),
                                 double(v / (image.nx() * image.ny()))};
  };
  std::vector<VoxelSphere> kept;
  for (;;) {
    Candidate* a = nullptr;
    for (Candidate& c : all)
      if (c.alive && (!a || c.steps > a->steps)) a = &c;  // first of the largest = smallest index
    if (!a) break;
    a->alive = false;
    kept.push_back({a->voxel, a->steps});
    const auto ca = centre(a->voxel);
    for (Candidate& b : all) {
      if (!b.alive) continue;
      const auto cb = centre(b.voxel);
      const double d2 = (ca[0] - cb[0]) * (ca[0] - cb[0]) + (ca[1] - cb[1]) * (ca[1] - cb[1]) + (ca[2] - cb[2]) * (ca[2] - cb[2]);
      if (removes(a->steps + 0.5, b.steps + 0.5, eps, d2)) b.alive = false;
    }
  }
  return kept;
}

double distance(const Sphere& a, const Sphere& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
}

}  // namespace

TEST(DistanceMap, MatchesBruteForceOnRandomImages) {
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    const Dims dims{3 + std::int64_t(seed % 5), 4 + std::int64_t(seed % 3), 2 + std::int64_t(seed % 7)};
    const VoxelImage image = random_image(dims, 0.5 + 0.04 * double(seed), seed);
    for (bool outside_void : {true, false}) {
      const auto fast = squared_distance_map(image, outside_void ? OutsideIs::kVoid : OutsideIs::kSolid);
      EXPECT_EQ(fast, brute_force_edt(image, outside_void)) << "seed " << seed << " outside_void " << outside_void;
    }
  }
}

TEST(DistanceMap, BallCentreIsItsRadiusFromTheVoid) {
  VoxelImage image = random_balls({21, 21, 21}, 0, 0, 0, 1);
  for (std::int64_t k = 0; k < 21; ++k)
    for (std::int64_t j = 0; j < 21; ++j)
      for (std::int64_t i = 0; i < 21; ++i)
        image.data[image.index(i, j, k)] = (i - 10) * (i - 10) + (j - 10) * (j - 10) + (k - 10) * (k - 10) <= 64;
  const auto d2 = squared_distance_map(image);
  // The nearest void centres are the off-axis ones such as (18,11,10): 8^2 + 1^2 = 65 > 64.
  EXPECT_EQ(d2[image.index(10, 10, 10)], 65u);
  EXPECT_EQ(d2[image.index(18, 10, 10)], 1u);
  EXPECT_EQ(d2[image.index(0, 0, 0)], 0u);
}

TEST(DistanceMap, FullySolidImageHasNoVoidUnlessOutsideIsVoid) {
  VoxelImage image = make_image({4, 5, 6});
  std::fill(image.data.begin(), image.data.end(), 1);
  const auto inside = squared_distance_map(image, OutsideIs::kSolid);
  EXPECT_TRUE(std::all_of(inside.begin(), inside.end(), [](std::uint32_t d) { return d == kNoVoid; }));
  const auto boxed = squared_distance_map(image, OutsideIs::kVoid);
  EXPECT_EQ(boxed[image.index(0, 0, 0)], 1u);
  EXPECT_EQ(boxed[image.index(1, 2, 2)], 4u);  // 2 voxels from the x = -1 layer
  SphereModelParams params;
  params.outside = OutsideIs::kSolid;
  EXPECT_THROW(initial_radii(image, params), InputError);
  params.r_max = 1.7;
  const auto radii = initial_radii(image, params);
  EXPECT_TRUE(std::all_of(radii.begin(), radii.end(), [](std::uint16_t h) { return h == 1; }));  // r = 1.5
}

TEST(SphereModel, RadiusRuleAndRmaxCut) {
  VoxelImage image = make_image({1, 1, 1});
  image.data[0] = 1;
  SphereModelParams params;
  EXPECT_EQ(initial_radii(image, params)[0], 0);  // a voxel touching void by a face: r = 0.5
  VoxelImage big = make_image({15, 15, 15});
  std::fill(big.data.begin(), big.data.end(), 1);
  // Centre voxel: EDT = 8 (to the outside layer), r = 7.5; R_max 5 cuts it to 4.5, 4.49 to 3.5.
  EXPECT_EQ(initial_radii(big, params)[big.index(7, 7, 7)] + 0.5, 7.5);
  params.r_max = 5.0;
  EXPECT_EQ(initial_radii(big, params)[big.index(7, 7, 7)] + 0.5, 4.5);
  params.r_max = 4.49;
  EXPECT_EQ(initial_radii(big, params)[big.index(7, 7, 7)] + 0.5, 3.5);
}

TEST(SphereModel, ReductionMatchesAllPairsAlgorithm) {
  const double eps_values[] = {0.0, 0.1, 0.3, 0.5, 0.9, 1.0, 1.5, 2.0};
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const VoxelImage image = seed % 2 ? random_balls({14, 12, 13}, 6, 2.0, 5.5, seed) : random_image({9, 10, 8}, 0.8, seed);
    for (double r_max : {100.0, 2.0}) {
      SphereModelParams params;
      params.r_max = r_max;
      const auto radii = initial_radii(image, params);
      for (double eps : eps_values) {
        const auto fast = reduce_spheres(image, radii, eps);
        const auto slow = brute_force_reduction(image, radii, eps);
        ASSERT_EQ(fast.size(), slow.size()) << "seed " << seed << " eps " << eps;
        for (std::size_t i = 0; i < fast.size(); ++i) {
          EXPECT_EQ(fast[i].voxel, slow[i].voxel);
          EXPECT_EQ(fast[i].half_steps, slow[i].half_steps);
        }
      }
    }
  }
}

TEST(SphereModel, RminBeforeOrAfterGivesTheSameModel) {
  const VoxelImage image = random_balls({20, 20, 20}, 10, 2.0, 6.0, 7);
  SphereModelParams params;
  params.eps = 0.5;
  params.r_min = 1.0;
  const SphereModel after = build_sphere_model(image, params);
  // R_min first: drop the small candidates, then reduce.
  auto radii = initial_radii(image, params);
  for (auto& r : radii)
    if (r != kNotSolid && r + 0.5 < 1.0) r = kNotSolid;
  const auto before = reduce_spheres(image, radii, params.eps);
  ASSERT_EQ(before.size(), after.kept.size());
  for (std::size_t i = 0; i < before.size(); ++i) EXPECT_EQ(before[i].voxel, after.kept[i].voxel);
  for (const auto& s : after.kept) EXPECT_GE(s.radius(), 1.0);
}

TEST(SphereModel, RejectsBadParameters) {
  const VoxelImage image = random_balls({8, 8, 8}, 3, 2, 3, 3);
  SphereModelParams params;
  params.eps = std::nan("");
  EXPECT_THROW(build_sphere_model(image, params), InputError);
  params.eps = -0.1;
  EXPECT_THROW(build_sphere_model(image, params), InputError);
  params.eps = 0.5;
  params.r_max = 0.4;
  EXPECT_THROW(build_sphere_model(image, params), InputError);
  params.r_max.reset();
  params.r_min = 1000;
  EXPECT_THROW(build_sphere_model(image, params), InputError);
  EXPECT_THROW(build_sphere_model(make_image({4, 4, 4}), SphereModelParams{}), InputError);
}

namespace {

VoxelImage berea_or_skip() {
  const std::string path = std::string(DEMFEM_CASES_DIR) + "/sandstone/berea_icl_100.raw";
  if (!std::filesystem::exists(path)) return {};
  ReadOptions options;
  options.dims = Dims{100, 100, 100};
  return read_image(path, options);
}

void check_invariants(const VoxelImage& image, double eps, std::optional<double> r_max) {
  SphereModelParams params;
  params.eps = eps;
  params.r_max = r_max;
  const SphereModel model = build_sphere_model(image, params);
  const std::vector<Sphere> kept = to_spheres(image, model.kept);
  // DESIGN.md §3.6: for every kept pair with R_A >= R_B, dist(A,B) > R_A - R_B + ε·R_B (and no
  // overlap at ε = 2). Such a pair can only fail within max(1, ε)·R_A of A, so each sphere scans
  // the cells of a 2-voxel grid within that reach for partners no larger than itself.
  constexpr double kCell = 2.0;
  const int n = int(std::ceil(100 / kCell));
  std::vector<std::vector<std::size_t>> cells(std::size_t(n) * n * n);
  auto cell_of = [&](double c) { return std::clamp(int(c / kCell), 0, n - 1); };
  for (std::size_t i = 0; i < kept.size(); ++i)
    cells[std::size_t(cell_of(kept[i].x) + n * (cell_of(kept[i].y) + n * cell_of(kept[i].z)))].push_back(i);
  std::size_t violations = 0, pairs = 0;
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const Sphere& big = kept[i];
    const double reach = std::max(1.0, eps) * big.r;
    for (int c = cell_of(big.z - reach); c <= cell_of(big.z + reach); ++c)
      for (int b = cell_of(big.y - reach); b <= cell_of(big.y + reach); ++b)
        for (int a = cell_of(big.x - reach); a <= cell_of(big.x + reach); ++a)
          for (std::size_t j : cells[std::size_t(a + n * (b + n * c))]) {
            const Sphere& small = kept[j];
            if (j == i || small.r > big.r) continue;
            const double d = distance(big, small);
            if (d > reach) continue;
            ++pairs;
            if (!(d > big.r - small.r + eps * small.r)) ++violations;
            if (eps == 2.0 && d < big.r + small.r) ++violations;  // no overlap at ε = 2
          }
  }
  EXPECT_EQ(violations, 0u) << "eps " << eps;
  EXPECT_GT(pairs, 0u);
}

}  // namespace

TEST(SphereModelOnRock, KeptPairsSatisfyTheCriterion) {
  const VoxelImage image = berea_or_skip();
  if (image.size() == 0) GTEST_SKIP() << "cases/sandstone/berea_icl_100.raw missing";
  for (double eps : {0.0, 0.4, 0.9, 2.0}) check_invariants(image, eps, std::nullopt);
  check_invariants(image, 0.9, 4.5);
}

TEST(SphereModelOnRock, AtEpsZeroEveryRemovedSphereLiesInAKeptOne) {
  const VoxelImage full = berea_or_skip();
  if (full.size() == 0) GTEST_SKIP() << "cases/sandstone/berea_icl_100.raw missing";
  // A 40^3 corner keeps the all-candidates check cheap.
  VoxelImage image = make_image({40, 40, 40});
  for (std::int64_t k = 0; k < 40; ++k)
    for (std::int64_t j = 0; j < 40; ++j)
      for (std::int64_t i = 0; i < 40; ++i) image.data[image.index(i, j, k)] = full.data[full.index(i, j, k)];
  SphereModelParams params;
  params.eps = 0.0;
  const auto radii = initial_radii(image, params);
  const auto kept = to_spheres(image, reduce_spheres(image, radii, 0.0));
  std::size_t uncovered = 0;
  for (std::uint32_t v = 0; v < radii.size(); ++v) {
    if (radii[v] == kNotSolid) continue;
    const Sphere b{double(v % 40) + 0.5, double((v / 40) % 40) + 0.5, double(v / 1600) + 0.5, radii[v] + 0.5};
    bool inside = false;
    for (const Sphere& a : kept)
      if (distance(a, b) <= a.r - b.r) {
        inside = true;
        break;
      }
    uncovered += !inside;
  }
  EXPECT_EQ(uncovered, 0u);
}

TEST(Fidelity, MonteCarloVolumeOfOneSphere) {
  VoxelImage image = make_image({40, 40, 40});
  const Sphere s{20, 20, 20, 10};
  image = voxelize_spheres({s}, image.dims);
  const VolumeLoss loss = monte_carlo_volume_loss({s}, image, 2'000'000, 5);
  const double exact = 4.0 / 3.0 * M_PI * 1000.0;
  EXPECT_NEAR(loss.union_volume, exact, 4 * loss.standard_error * double(image.count_solid()));
  EXPECT_NEAR(loss.value, 1.0 - exact / double(image.count_solid()), 4 * loss.standard_error);
  EXPECT_GT(loss.standard_error, 0.0);
  // Thread-count independence and reproducibility: the same seed gives the same estimate.
  EXPECT_EQ(monte_carlo_volume_loss({s}, image, 2'000'000, 5).union_volume, loss.union_volume);
  EXPECT_NE(monte_carlo_volume_loss({s}, image, 2'000'000, 6).union_volume, loss.union_volume);
}

TEST(Fidelity, VoxelAgreementOfIdenticalAndDisjointImages) {
  VoxelImage a = make_image({4, 4, 4}), b = make_image({4, 4, 4});
  a.data[0] = 1;
  a.data[1] = 1;
  b.data[1] = 1;
  b.data[2] = 1;
  const VoxelAgreement same = voxel_agreement(a, a);
  EXPECT_EQ(same.iou, 1.0);
  EXPECT_EQ(same.dice, 1.0);
  const VoxelAgreement half = voxel_agreement(a, b);
  EXPECT_DOUBLE_EQ(half.iou, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(half.dice, 0.5);
  EXPECT_DOUBLE_EQ(half.porosity_image, 62.0 / 64.0);
}

TEST(SphereModelOnRock, AutoPicksTheFinestModelWithinTheBudget) {
  const VoxelImage image = berea_or_skip();
  if (image.size() == 0) GTEST_SKIP() << "cases/sandstone/berea_icl_100.raw missing";
  const AutoSphereChoice choice = choose_sphere_model(image, kAutoSpheresPerSolidVoxel, OutsideIs::kVoid);
  ASSERT_TRUE(choice.within_budget);
  ASSERT_GE(choice.candidates.size(), 1u);
  EXPECT_EQ(choice.params.eps, 1.0);
  EXPECT_EQ(choice.params.r_min, 1.0);
  EXPECT_LE(choice.spheres, choice.budget);
  EXPECT_EQ(choice.budget, std::size_t(kAutoSpheresPerSolidVoxel * double(image.count_solid())));
  // Each candidate tried before the choice is finer (smaller R_max) and over the budget; the chosen count is
  // what build_sphere_model gives for the chosen parameters.
  for (std::size_t k = 0; k + 1 < choice.candidates.size(); ++k) {
    EXPECT_GT(choice.candidates[k].second, choice.budget);
    EXPECT_LT(choice.candidates[k].first, choice.candidates.back().first);
  }
  EXPECT_EQ(build_sphere_model(image, choice.params).kept.size(), choice.spheres);
  // A budget below even the coarsest model says so instead of pretending.
  const AutoSphereChoice tight = choose_sphere_model(image, 1e-7, OutsideIs::kVoid);
  EXPECT_FALSE(tight.within_budget);
  ASSERT_EQ(tight.candidates.size(), 10u);  // every R_max tried
  for (const auto& [r_max, count] : tight.candidates) EXPECT_LE(tight.spheres, count);
  EXPECT_EQ(build_sphere_model(image, tight.params).kept.size(), tight.spheres);
  EXPECT_THROW(choose_sphere_model(image, std::nan(""), OutsideIs::kVoid), InputError);
}
