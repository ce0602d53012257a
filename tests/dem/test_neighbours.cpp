// The cell-list neighbour search against brute force, with a 1:10 radius ratio and periodic x/y.
#include <gtest/gtest.h>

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

}  // namespace
}  // namespace demfem::dem
