// The Hertz-Mindlin contact law against its closed forms (hertz_mindlin.hpp; Johnson 1985 §4.2, §7.2): the
// normal force and energy of two unequal spheres and of a sphere on a wall, Mindlin's tangential stiffness and
// the Coulomb cap, and the law's keys. The peer scene against LIGGGHTS is in test_peer_scene.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "demfem/common/error.hpp"
#include "demfem/dem/parameters.hpp"
#include "demfem/dem/system.hpp"

namespace demfem::dem {
namespace {

constexpr double kDt = 1e-4;

/// Hertz-Mindlin without dashpots, contacts from zero overlap, a fixed step.
EngineParams hertz_params(double friction = 0.0) {
  EngineParams p;
  p.contact.select("hertz_mindlin");
  HertzMindlinParams& h = p.contact.of<HertzMindlinLaw>();
  h.young_modulus = 7e7;
  h.poisson_ratio = 0.3;
  h.friction = friction;
  h.damping_ratio = 0.0;
  p.contact_reference_gap = 0.0;
  p.time_step = kDt;
  return p;
}

double effective_modulus(const HertzMindlinParams& h) {
  return 1.0 / (2.0 * (1.0 - h.poisson_ratio * h.poisson_ratio) / h.young_modulus);
}
double effective_shear_modulus(const HertzMindlinParams& h) {
  return 1.0 / (4.0 * (2.0 - h.poisson_ratio) * (1.0 + h.poisson_ratio) / h.young_modulus);
}

/// Radii 1 and 2 overlapping by `overlap` on the x axis, both held in place.
DemSystem unequal_pair(const EngineParams& p, double overlap) {
  DemSystem s(p, {{0, 0, 0, 1.0}, {3.0 - overlap, 0, 0, 2.0}});
  s.prescribe_velocity(0, {});
  s.prescribe_velocity(1, {});
  s.initialize();
  return s;
}

TEST(HertzMindlin, NormalForceAndEnergyOfTwoUnequalSpheresAreHertzs) {
  const EngineParams p = hertz_params();
  const HertzMindlinParams& h = p.contact.of<HertzMindlinLaw>();
  const double effective_radius = 1.0 * 2.0 / 3.0;
  for (const double overlap : {1e-4, 3e-3, 2e-2}) {
    DemSystem s = unequal_pair(p, overlap);
    ASSERT_EQ(s.counts().contacts, 1u);
    const double force = 4.0 / 3.0 * effective_modulus(h) * std::sqrt(effective_radius) * std::pow(overlap, 1.5);
    EXPECT_NEAR(s.particles().force[1].x, force, 1e-9 * force) << "overlap " << overlap;
    EXPECT_NEAR(s.particles().force[0].x, -force, 1e-9 * force);
    // The work of the force: the integral of 4/3 E* sqrt(R*) d^1.5 from 0 to the overlap.
    const double energy = 8.0 / 15.0 * effective_modulus(h) * std::sqrt(effective_radius) * std::pow(overlap, 2.5);
    EXPECT_NEAR(s.elastic_energy(), energy, 1e-9 * energy);
    // The stiffness the stable step is estimated with: the tangent dF/d delta = 2 E* sqrt(R* delta), at least
    // at the stable-step overlap.
    const double depth = std::max(overlap, h.stable_step_overlap * effective_radius);
    const double tangent = 2.0 * effective_modulus(h) * std::sqrt(effective_radius * depth);
    EXPECT_NEAR(s.contacts()[0].stiffness.kn, tangent, 1e-9 * tangent);
  }
}

TEST(HertzMindlin, ASphereOnAWallHasTheSphereRadiusAsEffectiveRadius) {
  // A wall placed against a sphere carries no force in the reference state (DESIGN.md §4), so the sphere
  // starts touching it and is pressed in.
  const EngineParams p = hertz_params();
  const HertzMindlinParams& h = p.contact.of<HertzMindlinLaw>();
  const double radius = 1.5;
  DemSystem s(p, {{0, 0, radius, radius}});
  s.add_wall({{0, 0, 0}, {0, 0, 1}, {}});
  s.prescribe_velocity(0, {0, 0, -1.0});
  s.initialize();
  for (int k = 0; k < 40; ++k) s.step();
  const double overlap = radius - s.particles().position[0].z;
  ASSERT_NEAR(overlap, 40 * kDt, 1e-12);
  const double force = 4.0 / 3.0 * effective_modulus(h) * std::sqrt(radius) * std::pow(overlap, 1.5);
  EXPECT_NEAR(s.particles().force[0].z, force, 1e-9 * force);
  EXPECT_NEAR(s.wall_force(0).z, -force, 1e-9 * force);
}

TEST(HertzMindlin, TangentialSpringIsMindlinsUntilItSlipsAtFrictionTimesNormalForce) {
  // Equal spin about z of both spheres shears the contact at (R1 + R2 - delta) omega per unit time without
  // turning the normal; the overlap, and with it k_s = 8 G* sqrt(R* delta), stays fixed.
  const EngineParams p = hertz_params(0.3);
  const HertzMindlinParams& h = p.contact.of<HertzMindlinLaw>();
  const double overlap = 1e-2, effective_radius = 2.0 / 3.0;
  DemSystem s = unequal_pair(p, overlap);
  const double omega = 0.05;
  s.particles().angular_velocity[0] = s.particles().angular_velocity[1] = {0, 0, omega};
  const double normal = 4.0 / 3.0 * effective_modulus(h) * std::sqrt(effective_radius) * std::pow(overlap, 1.5);
  const double shear_stiffness = 8.0 * effective_shear_modulus(h) * std::sqrt(effective_radius * overlap);
  const double per_step = (3.0 - overlap) * omega * kDt;
  bool slipped = false;
  for (int k = 1; k <= 400; ++k) {
    s.step();
    const double shear = norm(s.contacts()[0].history.shear_force);
    const double elastic = shear_stiffness * per_step * k;
    if (elastic < h.friction * normal) {
      EXPECT_NEAR(shear, elastic, 1e-9 * elastic) << "step " << k;
    } else {
      slipped = true;
      EXPECT_NEAR(shear, h.friction * normal, 1e-9 * normal) << "step " << k;
    }
  }
  EXPECT_TRUE(slipped);
  EXPECT_NEAR(s.particles().force[1].x, normal, 1e-9 * normal);
}

TEST(HertzMindlin, IsSelectedAndCheckedThroughTheDemKeys) {
  DemParameters params;
  EXPECT_STREQ(params.engine.contact.selected_name(), "linear");
  set_parameter(params, "contact_law", "\"hertz_mindlin\"");
  set_parameter(params, "hertz_young_modulus", "3e8");
  EXPECT_STREQ(params.engine.contact.selected_name(), "hertz_mindlin");
  EXPECT_EQ(params.engine.contact.of<HertzMindlinLaw>().young_modulus, 3e8);
  EXPECT_EQ(to_json(params)["contact_law"], "hertz_mindlin");
  EXPECT_NO_THROW(params.engine.validate());
  set_parameter(params, "hertz_poisson_ratio", "0.5");
  EXPECT_THROW(params.engine.validate(), InputError);
  EXPECT_THROW(set_parameter(params, "contact_law", "\"jkr\""), InputError);
  // The moduli the calibration scales: the bond's, its linear group's and the selected law's only.
  const std::vector<std::string> moduli = modulus_keys(params);
  EXPECT_EQ(moduli, (std::vector<std::string>{"bond_young_modulus", "bonded_young_modulus", "hertz_young_modulus"}));
}

}  // namespace
}  // namespace demfem::dem
