// Two scalings a quasi-static run must be indifferent to. The DEM-modulus calibration of `validate`
// (issue 5 §3) rests on the first: multiplying every DEM modulus by one factor scales the forces by it and
// leaves the displacement history unchanged, because the time step, the default loading rate (wave transit
// time) and the dashpots (critical-damping ratios) all follow the stiffness. The second is density scaling
// (min_mass_radius): heavier small spheres allow a longer step and leave the equilibrium where it was.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "demfem/dem/compression.hpp"

namespace demfem::dem {
namespace {

/// A jittered bonded block: bonds, new contacts and wall contacts all carry load.
CompressionRequest jittered_block_request(double modulus_scale) {
  CompressionRequest r;
  r.params.engine.bond_rule = BondRule::kSurfaceGap;  // a lattice, not cut from a voxel solid
  std::uint64_t state = 777;
  const auto next = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5;
  };
  for (int k = 0; k < 6; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) r.spheres.push_back({i + 0.5 + 0.2 * next(), j + 0.5 + 0.2 * next(), k + 0.5 + 0.2 * next(), 0.5});
  r.target_strain = 0.02;
  r.record_strains = {0.005, 0.01, 0.015};
  r.control_points = {{1.5, 1.5, 5.2}, {0.6, 1.4, 3.0}, {2.4, 0.5, 1.0}};
  EngineParams& e = r.params.engine;
  e.bond.young_modulus *= modulus_scale;
  e.bonded_linear.young_modulus *= modulus_scale;
  e.contact.of<LinearContactLaw>().young_modulus *= modulus_scale;
  r.params.compression.modulus_strain_from = 0.005;
  r.params.compression.modulus_strain_to = 0.015;
  return r;
}

TEST(DemModulusScaling, ScalesTheModulusAndKeepsTheDisplacements) {
  CompressionRun base(jittered_block_request(1.0));
  CompressionRun stiff(jittered_block_request(2500.0));
  ASSERT_TRUE(base.run());
  ASSERT_TRUE(stiff.run());
  ASSERT_GT(base.rows().back().contacts, 0) << "the scene should form new contacts so that their law is covered";
  const double e_base = base.summary()["modulus"]["value"].get<double>();
  const double e_stiff = stiff.summary()["modulus"]["value"].get<double>();
  EXPECT_NEAR(e_stiff / e_base, 2500.0, 2500.0 * 1e-3);
  ASSERT_EQ(base.point_records().size(), stiff.point_records().size());
  double largest = 0, worst = 0;
  for (std::size_t k = 0; k < base.point_records().size(); ++k) {
    const Vec3 a = base.point_records()[k].displacement, b = stiff.point_records()[k].displacement;
    largest = std::max(largest, std::abs(a.z));
    worst = std::max({worst, std::abs(a.x - b.x), std::abs(a.y - b.y), std::abs(a.z - b.z)});
  }
  EXPECT_LT(worst, 1e-3 * largest);
}

TEST(DemDensityScaling, HeavierSmallSpheresLengthenTheStepAndKeepTheDisplacements) {
  // Under continuous loading: the records are taken in passing, so the loading itself must be slow enough, and
  // density scaling must not change that. (With held records the sliding contacts of this block make the
  // states recorded depend on the stop-and-go path; DemRecordHold covers holds on a block without them.)
  CompressionRequest base_request = jittered_block_request(1.0);
  base_request.params.compression.record_hold = false;
  CompressionRun base(base_request);
  CompressionRequest scaled_request = base_request;
  scaled_request.params.engine.min_mass_radius = 1.0;  // radius 0.5 spheres weigh as radius 1: 8x
  CompressionRun scaled(scaled_request);
  const Particles& p = scaled.system().particles();
  EXPECT_NEAR(p.mass[0], 8.0 * base.system().particles().mass[0], 1e-12 * p.mass[0]);
  EXPECT_NEAR(p.inertia[0], 32.0 * base.system().particles().inertia[0], 1e-12 * p.inertia[0]);
  // Same springs, 8x the mass and 32x the moment of inertia: the stable step grows by sqrt(8) to sqrt(32).
  const double longer = scaled.system().stable_time_step() / base.system().stable_time_step();
  EXPECT_GE(longer, std::sqrt(8.0) * 0.99);
  EXPECT_LE(longer, std::sqrt(32.0) * 1.1);
  ASSERT_TRUE(base.run());
  ASSERT_TRUE(scaled.run());
  // The loading takes sqrt(8) times longer (the transit time follows the scaled density), in fewer steps.
  EXPECT_LT(scaled.system().step_count(), 0.6 * base.system().step_count());
  double largest = 0, worst = 0;
  for (std::size_t k = 0; k < base.point_records().size(); ++k) {
    const Vec3 a = base.point_records()[k].displacement, b = scaled.point_records()[k].displacement;
    largest = std::max(largest, std::abs(a.z));
    worst = std::max(worst, std::abs(a.z - b.z));
  }
  EXPECT_LT(worst, 0.02 * largest);
}

}  // namespace
}  // namespace demfem::dem
