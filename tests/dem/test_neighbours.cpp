// The cell-list neighbour search against brute force, with a 1:10 radius ratio and periodic x/y; the sphere
// order the engine prefers, and motion that does not depend on it.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>
#include <tuple>

#include "demfem/dem/system.hpp"

namespace demfem::dem {
namespace {

struct Scene {
  std::vector<Sphere> spheres;
  Periodicity periodicity;
};

/// Random spheres, radii 0.3 ... 3.0, in a 30 x 30 x 20 box.
Scene random_scene(bool periodic) {
  Scene scene;
  std::uint64_t state = 99;
  const auto uniform = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (int k = 0; k < 1500; ++k)
    scene.spheres.push_back({30 * uniform(), 30 * uniform(), 20 * uniform(), 0.3 + 2.7 * uniform() * uniform()});
  if (periodic)
    for (int a = 0; a < 2; ++a) scene.periodicity.periodic[a] = true, scene.periodicity.length[a] = 30;
  return scene;
}

/// Every pair (i < j, image shift) with surface gap <= gap, by testing all pairs and all images.
std::set<std::tuple<int, int, int, int>> brute_force_pairs(const Scene& scene, double gap) {
  std::set<std::tuple<int, int, int, int>> pairs;
  const int images = scene.periodicity.periodic[0] ? 1 : 0;
  const auto& s = scene.spheres;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j)
      for (int sx = -images; sx <= images; ++sx)
        for (int sy = -images; sy <= images; ++sy) {
          const double dx = s[j].x + sx * 30.0 - s[i].x, dy = s[j].y + sy * 30.0 - s[i].y, dz = s[j].z - s[i].z;
          if (std::sqrt(dx * dx + dy * dy + dz * dz) - s[i].r - s[j].r <= gap)
            pairs.emplace(static_cast<int>(i), static_cast<int>(j), sx, sy);
        }
  return pairs;
}

TEST(DemNeighbours, CellListFindsExactlyThePairsWithinRangeAtRadiusRatioTen) {
  for (const bool periodic : {false, true}) {
    const Scene scene = random_scene(periodic);
    EngineParams p;
    p.bond_gap = 0.25;
    DemSystem s(p, scene.spheres, scene.periodicity);
    s.bond_initial_contacts();
    std::set<std::tuple<int, int, int, int>> found;
    for (const Bond& b : s.bonds()) found.emplace(b.pair.i, b.pair.j, b.pair.shift_x, b.pair.shift_y);
    const auto expected = brute_force_pairs(scene, p.bond_gap);
    EXPECT_GT(expected.size(), 1000u);
    EXPECT_EQ(found, expected) << (periodic ? "periodic" : "bounded");
    EXPECT_EQ(found.size(), s.bonds().size());  // no pair twice
  }
}

TEST(DemNeighbours, ContactsFormAcrossThePeriodicBoundaryWhileSpheresDrift) {
  // A sphere drifting across x = 30 keeps meeting its neighbour through the periodic image.
  EngineParams p;
  p.contact_reference_gap = 0.0;
  Periodicity periodic;
  periodic.periodic[0] = periodic.periodic[1] = true;
  periodic.length[0] = periodic.length[1] = 30;
  DemSystem s(p, {{29.0, 15, 5, 1.0}, {1.5, 15, 5, 1.0}, {15, 15, 5, 1.0}}, periodic);
  s.initialize();
  s.particles().velocity[0] = {0.5, 0, 0};  // towards the wall-free boundary at x = 30
  bool touched = false;
  for (int k = 0; k < 4000 && !touched; ++k) {
    s.step();
    for (const Contact& c : s.contacts()) touched |= c.active && c.pair.i == 0 && c.pair.j == 1;
  }
  EXPECT_TRUE(touched);
  EXPECT_GT(s.particles().velocity[1].x, 0.0);  // the image pushed sphere 1 in +x
}

/// A simple-cubic block of touching unit spheres (radius 0.5), n x n x n.
std::vector<Sphere> cubic_lattice(int n) {
  std::vector<Sphere> spheres;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) spheres.push_back({x + 0.5, y + 0.5, z + 0.5, 0.5});
  return spheres;
}

/// The lattice in a scrambled order (a fixed-seed Fisher-Yates shuffle): rows[k] is the lattice row of sphere k.
std::vector<std::int32_t> scrambled_rows(std::size_t n) {
  std::vector<std::int32_t> rows(n);
  for (std::size_t k = 0; k < n; ++k) rows[k] = static_cast<std::int32_t>(k);
  std::uint64_t state = 7;
  for (std::size_t k = n - 1; k > 0; --k) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    std::swap(rows[k], rows[(state >> 33) % (k + 1)]);
  }
  return rows;
}

TEST(DemSphereOrder, SpatialOrderKeepsTouchingSpheresCloseInIndex) {
  const std::vector<Sphere> lattice = cubic_lattice(12);
  const std::vector<std::int32_t> rows = scrambled_rows(lattice.size());
  std::vector<Sphere> scrambled;
  for (const std::int32_t r : rows) scrambled.push_back(lattice[r]);
  const std::vector<std::int32_t> order = spatial_order(scrambled);
  std::vector<std::int32_t> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t k = 0; k < sorted.size(); ++k) ASSERT_EQ(sorted[k], static_cast<std::int32_t>(k));  // a permutation
  // Cells of one diameter: spheres in the same z layer and y row lie in x order, so a touching pair is at most
  // one z layer of 144 apart.
  std::vector<std::int32_t> position_of(lattice.size());
  for (std::size_t k = 0; k < order.size(); ++k) position_of[rows[order[k]]] = static_cast<std::int32_t>(k);
  for (int z = 0; z < 12; ++z)
    for (int y = 0; y < 12; ++y)
      for (int x = 0; x < 12; ++x) {
        const int row = x + 12 * (y + 12 * z);
        if (x + 1 < 12) {
          EXPECT_EQ(position_of[row + 1] - position_of[row], 1);
        }
        if (z + 1 < 12) {
          EXPECT_EQ(position_of[row + 144] - position_of[row], 144);
        }
      }
  scrambled[5].r = -1.0;  // invalid: the identity, so that DemSystem names the input row
  const std::vector<std::int32_t> identity = spatial_order(scrambled);
  for (std::size_t k = 0; k < identity.size(); ++k) ASSERT_EQ(identity[k], static_cast<std::int32_t>(k));
}

/// Positions (by lattice row) after 120 steps of the bonded lattice given in the order `rows`, set vibrating by a
/// velocity field of position.
std::vector<Vec3> vibrate(const std::vector<Sphere>& lattice, const std::vector<std::int32_t>& rows) {
  std::vector<Sphere> spheres;
  for (const std::int32_t r : rows) spheres.push_back(lattice[r]);
  DemSystem system(EngineParams{}, spheres);
  system.bond_initial_contacts();
  for (std::size_t k = 0; k < spheres.size(); ++k) {
    const Sphere& s = spheres[k];
    system.particles().velocity[k] = {0.05 * std::sin(s.y), 0.05 * std::cos(s.z), 0.05 * std::sin(s.x)};
    system.particles().angular_velocity[k] = {0.0, 0.1 * std::cos(s.x), 0.0};
  }
  system.initialize();
  for (int k = 0; k < 120; ++k) system.step();
  std::vector<Vec3> positions(spheres.size());
  for (std::size_t k = 0; k < spheres.size(); ++k) positions[rows[k]] = system.particles().position[k];
  return positions;
}

TEST(DemSphereOrder, MotionDoesNotDependOnTheSphereOrder) {
  // 21^3 = 9261 spheres: three chunks of 4096, so in the scrambled order most bonds join spheres two chunks apart
  // and pass their piece-2 loads through the deferred path, which the ordered lattice never uses. The orders
  // differ only in the order of the force sums, so the motions agree to round-off.
  const std::vector<Sphere> lattice = cubic_lattice(21);
  std::vector<std::int32_t> ordered(lattice.size());
  for (std::size_t k = 0; k < ordered.size(); ++k) ordered[k] = static_cast<std::int32_t>(k);
  const std::vector<Vec3> reference = vibrate(lattice, ordered);
  const std::vector<Vec3> scrambled = vibrate(lattice, scrambled_rows(lattice.size()));
  double largest_motion = 0, largest_difference = 0;
  for (std::size_t k = 0; k < lattice.size(); ++k) {
    const Vec3 start{lattice[k].x, lattice[k].y, lattice[k].z};
    largest_motion = std::max(largest_motion, norm(reference[k] - start));
    largest_difference = std::max(largest_difference, norm(scrambled[k] - reference[k]));
  }
  EXPECT_GT(largest_motion, 1e-4) << largest_motion;
  EXPECT_LT(largest_difference, 1e-9 * largest_motion) << largest_difference;
#ifdef _OPENMP
  // The deferred path and the waves of chunks give the same bits on any thread count.
  for (int threads : {2, 3}) {
    omp_set_num_threads(threads);
    const std::vector<Vec3> parallel = vibrate(lattice, scrambled_rows(lattice.size()));
    omp_set_num_threads(1);
    for (std::size_t k = 0; k < lattice.size(); ++k) {
      ASSERT_EQ(parallel[k].x, scrambled[k].x);
      ASSERT_EQ(parallel[k].y, scrambled[k].y);
      ASSERT_EQ(parallel[k].z, scrambled[k].z);
    }
  }
#endif
}

}  // namespace
}  // namespace demfem::dem
