// Two spheres driven kinematically: every parallel-bond spring, breakage and Coulomb slip against
// their closed forms (dem-model.md §1.3-§1.5, P&C04).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "two_spheres.hpp"

namespace demfem::dem {
namespace {

using test_support::two_spheres;
using test_support::undamped_params;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 1e-3;

/// Bonded pair of unit spheres touching (L = 2), both moving prescribed, fixed step.
DemSystem bonded_pair(EngineParams p) {
  p.time_step = kDt;
  DemSystem s = two_spheres(p, 0.0);
  s.prescribe_velocity(0, {});
  s.prescribe_velocity(1, {});
  s.bond_initial_contacts();
  s.initialize();
  return s;
}

TEST(ParallelBond, NormalSpringInTensionAndCompression) {
  const EngineParams p = undamped_params();
  const double bond_kn = p.bond.young_modulus / 2.0 * kPi;             // k̄_n Ā, L = 2, R̄ = 1
  const double linear_kn = p.bonded_linear.young_modulus * kPi / 2.0;  // E pi r^2 / L
  for (const double speed : {1e-3, -1e-3}) {
    DemSystem s = bonded_pair(p);
    ASSERT_EQ(s.bonds().size(), 1u);
    s.particles().velocity[1] = {speed, 0, 0};
    for (int k = 0; k < 50; ++k) s.step();
    const double opening = speed * kDt * 50;
    EXPECT_NEAR(s.bonds()[0].history.normal_force, -bond_kn * opening, 1e-9 * bond_kn * std::abs(opening));
    // The linear group acts only in compression (no tension), in parallel with the bond.
    const double expected = -(bond_kn + (opening < 0 ? linear_kn : 0.0)) * opening;
    EXPECT_NEAR(s.particles().force[1].x, expected, 1e-9 * std::abs(expected));
    EXPECT_NEAR(s.particles().force[0].x, -expected, 1e-9 * std::abs(expected));
  }
}

TEST(ParallelBond, ShearSpringFromEqualRotations) {
  // Equal spin about z of both spheres shears the contact point without turning the normal:
  // relative tangential velocity -(R1 + R2) omega (z x n).
  const EngineParams p = undamped_params();
  DemSystem s = bonded_pair(p);
  const double omega = 0.01;
  s.particles().angular_velocity[0] = s.particles().angular_velocity[1] = {0, 0, omega};
  for (int k = 0; k < 40; ++k) s.step();
  const double shear = 2.0 * omega * kDt * 40;
  const double bond_ks = p.bond.young_modulus / p.bond.stiffness_ratio / 2.0 * kPi;
  EXPECT_NEAR(s.bonds()[0].history.shear_force.y, bond_ks * shear, 1e-9 * bond_ks * shear);
  EXPECT_NEAR(s.bonds()[0].history.bending_moment.z, 0.0, 1e-12);
  // The linear group is active at its reference gap but carries no normal force, so its Coulomb limit
  // mu F_n^l is zero and the whole shear load is the bond's.
  EXPECT_NEAR(s.particles().force[1].y, bond_ks * shear, 1e-9 * bond_ks * shear);
  EXPECT_EQ(norm(s.bonds()[0].linear_history.shear_force), 0.0);
}

TEST(ParallelBond, TwistSpring) {
  const EngineParams p = undamped_params();
  DemSystem s = bonded_pair(p);
  const double omega = 0.02;
  s.particles().angular_velocity[1] = {omega, 0, 0};
  for (int k = 0; k < 30; ++k) s.step();
  const double polar = kPi / 2.0;  // J̄ = pi R̄^4 / 2
  const double ks = p.bond.young_modulus / p.bond.stiffness_ratio / 2.0;
  EXPECT_NEAR(s.bonds()[0].history.twist_moment, -ks * polar * omega * kDt * 30, 1e-9 * ks * polar * omega * kDt * 30);
  EXPECT_NEAR(s.particles().torque[1].x, -ks * polar * omega * kDt * 30, 1e-9 * ks * polar * omega * kDt * 30);
  EXPECT_NEAR(norm(s.bonds()[0].history.shear_force), 0.0, 1e-12);
}

TEST(ParallelBond, BendingSpring) {
  // Opposite spins about z bend the bond without shearing the contact point.
  const EngineParams p = undamped_params();
  DemSystem s = bonded_pair(p);
  const double omega = 0.02;
  s.particles().angular_velocity[0] = {0, 0, -omega};
  s.particles().angular_velocity[1] = {0, 0, omega};
  for (int k = 0; k < 30; ++k) s.step();
  const double inertia = kPi / 4.0;  // Ī = pi R̄^4 / 4
  const double kn = p.bond.young_modulus / 2.0;
  const double expected = -kn * inertia * 2.0 * omega * kDt * 30;
  EXPECT_NEAR(s.bonds()[0].history.bending_moment.z, expected, 1e-9 * std::abs(expected));
  EXPECT_NEAR(norm(s.bonds()[0].history.shear_force), 0.0, 1e-12);
}

TEST(ParallelBond, BreaksExactlyAtTensileStrength) {
  EngineParams p = undamped_params();
  p.bond.tensile_strength = 1e5;  // sigma = k̄_n delta = 1e6 delta: breaks at delta = 0.1, step 67 at 1.5e-3 a step
  DemSystem s = bonded_pair(p);
  s.particles().velocity[1] = {1.5, 0, 0};
  int broken_at = 0;
  for (int k = 1; k <= 100 && !broken_at; ++k) {
    const double before = -s.bonds()[0].history.normal_force / s.bonds()[0].section.area;
    s.step();
    if (s.bonds()[0].state != BondState::kIntact) {
      broken_at = k;
      EXPECT_LT(before, p.bond.tensile_strength);
    }
  }
  EXPECT_EQ(broken_at, 67);
  EXPECT_EQ(s.bonds()[0].state, BondState::kBrokenTension);
  ASSERT_EQ(s.breaks().size(), 1u);
  EXPECT_EQ(s.breaks()[0].step, 67);
  EXPECT_NEAR(s.breaks()[0].location.x, 1.0 + 0.5 * 67 * 1.5e-3, 1e-9);
  // A broken bond carries no tension: nothing holds the spheres together any more.
  s.step();
  EXPECT_EQ(norm(s.particles().force[1]), 0.0);
  EXPECT_EQ(s.bonds()[0].history.normal_force, 0.0);
  EXPECT_EQ(norm(s.bonds()[0].history.shear_force), 0.0);
}

TEST(ParallelBond, BreaksAtCohesionAndFrictionAngleRaisesShearStrength) {
  for (const double friction_angle : {0.0, 30.0}) {
    EngineParams p = undamped_params();
    p.bond.cohesion = 1e5;
    p.bond.friction_angle = friction_angle;
    DemSystem s = bonded_pair(p);
    // Pre-compress by 0.05 (mean normal stress -5e4 Pa), then shear by (R1 + R2 + gap) omega dt a step.
    s.particles().velocity[1] = {-1.0, 0, 0};
    for (int k = 0; k < 50; ++k) s.step();
    s.particles().velocity[1] = {};
    s.particles().angular_velocity[0] = s.particles().angular_velocity[1] = {0, 0, 0.75};
    const double compression = -s.bonds()[0].history.normal_force / s.bonds()[0].section.area;
    const double strength = p.bond.cohesion - compression * std::tan(friction_angle * kPi / 180.0);
    const double per_step = (2.0 - 0.05) * 0.75 * kDt;
    const int expected_step = static_cast<int>(std::ceil(strength / 1e6 / per_step));
    int broken_at = 0;
    for (int k = 1; k <= 200 && !broken_at; ++k) {
      s.step();
      if (s.bonds()[0].state != BondState::kIntact) broken_at = k;
    }
    EXPECT_EQ(broken_at, expected_step) << "friction angle " << friction_angle;
    EXPECT_EQ(s.bonds()[0].state, BondState::kBrokenShear);
  }
}

TEST(ParallelBond, HistoryTurnsWithTheContactPlane) {
  // Shear the bond, then rotate the pair rigidly about z: the relative contact motion is zero, so the
  // stored shear force must turn with the pair, keeping its length (dem-model.md §1.4).
  EngineParams p = undamped_params();
  p.time_step = 1e-3;
  DemSystem s = bonded_pair(p);
  s.particles().angular_velocity[0] = s.particles().angular_velocity[1] = {0, 0, 0.01};
  for (int k = 0; k < 10; ++k) s.step();
  const Vec3 sheared = s.bonds()[0].history.shear_force;
  ASSERT_GT(sheared.y, 0.0);
  const double orbit = 0.5;  // rad/s about sphere 0
  Particles& particles = s.particles();
  for (int k = 0; k < 1000; ++k) {  // turn by 0.5 rad
    const Vec3 arm = particles.position[1] - particles.position[0];
    // Velocity of the exact circle at mid-step, so the chord of each step stays on the circle.
    const double angle = std::atan2(arm.y, arm.x) + 0.5 * orbit * 1e-3;
    particles.velocity[1] = {-2.0 * orbit * std::sin(angle) * std::sin(0.5 * orbit * 1e-3) / (0.5 * orbit * 1e-3),
                             2.0 * orbit * std::cos(angle) * std::sin(0.5 * orbit * 1e-3) / (0.5 * orbit * 1e-3), 0};
    particles.angular_velocity[0] = particles.angular_velocity[1] = {0, 0, orbit};
    s.step();
  }
  const Vec3 turned = s.bonds()[0].history.shear_force;
  const Vec3 expected{-std::sin(0.5) * sheared.y, std::cos(0.5) * sheared.y, 0};
  // The incremental scheme is first order in the turn per step (0.5 mrad here): allow 1e-3.
  EXPECT_NEAR(norm(turned), norm(sheared), 1e-3 * norm(sheared));
  EXPECT_NEAR(norm(turned - expected), 0.0, 1e-3 * norm(sheared));
  EXPECT_NEAR(turned.z, 0.0, 1e-9 * norm(sheared));
}

TEST(ParallelBond, FastVerdictAgreesWithThePeakStresses) {
  // The step loop decides failure without square roots; it must agree with σ̄ >= σ̄_c, τ̄ >= τ̄_c.
  ParallelBondParams p;
  p.tensile_strength = 2e5;
  p.cohesion = 3e5;
  p.friction_angle = 25;
  p.moment_contribution = 0.6;
  const BondStrength strength(p);
  const BondSection section = make_bond_section(p, 1.0, 2.0);
  std::uint64_t state = 7;
  const auto uniform = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0 * 2.0 - 1.0;
  };
  int broken[3] = {0, 0, 0};
  for (int k = 0; k < 20000; ++k) {
    BondHistory h;
    h.normal_force = 1e6 * uniform();
    h.shear_force = {0, 1e6 * uniform(), 1e6 * uniform()};
    h.twist_moment = 2e5 * uniform();
    h.bending_moment = {0, 2e5 * uniform(), 2e5 * uniform()};
    const BondStress s = parallel_bond_stress(strength, section, h);
    const BondState expected = s.tensile >= p.tensile_strength ? BondState::kBrokenTension
                               : s.shear >= s.shear_strength   ? BondState::kBrokenShear
                                                               : BondState::kIntact;
    EXPECT_EQ(parallel_bond_verdict(strength, section, h), expected) << k;
    ++broken[expected == BondState::kIntact ? 0 : expected == BondState::kBrokenTension ? 1 : 2];
  }
  for (int count : broken) EXPECT_GT(count, 1000);  // all three outcomes are exercised
}

TEST(LinearContact, SlipsAtFrictionTimesNormalForce) {
  EngineParams p = undamped_params();
  p.contact.of<LinearContactLaw>().friction = 0.5;
  p.contact_reference_gap = 0.0;
  p.time_step = kDt;
  DemSystem s = two_spheres(p, -0.01);  // overlap 0.01, unbonded
  s.prescribe_velocity(0, {});
  s.prescribe_velocity(1, {});
  s.initialize();
  const double omega = 0.5;
  s.particles().angular_velocity[0] = s.particles().angular_velocity[1] = {0, 0, omega};
  ASSERT_EQ(s.contacts().size(), 1u);
  const ContactStiffness springs = s.contacts()[0].stiffness;
  EXPECT_NEAR(springs.kn, p.contact.of<LinearContactLaw>().young_modulus * kPi / 1.99, 1e-6);  // L = centre distance at creation
  const double normal = springs.kn * 0.01;
  const double per_step = 1.99 * omega * kDt;  // (R1 + R2 + gap) omega dt
  for (int k = 1; k <= 60; ++k) {
    s.step();
    const double shear = norm(s.contacts()[0].history.shear_force);
    const double elastic = springs.ks * per_step * k;
    if (elastic < 0.5 * normal) {
      EXPECT_NEAR(shear, elastic, 1e-9 * elastic) << "step " << k;
    } else {
      EXPECT_NEAR(shear, 0.5 * normal, 1e-9 * normal) << "step " << k;
    }
  }
  EXPECT_NEAR(s.particles().force[1].x, normal, 1e-9 * normal);
}

}  // namespace
}  // namespace demfem::dem
