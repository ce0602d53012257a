// Free two-sphere dynamics: energy conservation of the integrator, the dashpot's restitution, the
// time-step limit and blow-up detection (dem-model.md §1.4, §1.7).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "demfem/common/error.hpp"
#include "two_spheres.hpp"

namespace demfem::dem {
namespace {

using test_support::two_spheres;
using test_support::undamped_params;

/// Largest relative drift of kinetic + elastic energy of a bonded pair oscillating for ~6 periods.
/// With normal motion the linear group switches on and off at its reference gap (a kink in the force
/// law, which costs the scheme an order), so the order test uses the smooth twist and bending modes.
double energy_drift(double time_step, double normal_speed) {
  EngineParams p = undamped_params();
  p.time_step = time_step;
  DemSystem s = two_spheres(p, 0.0);
  s.bond_initial_contacts();
  s.initialize();
  s.particles().velocity[0] = {-normal_speed, 0, 0};
  s.particles().velocity[1] = {normal_speed, 0, 0};
  s.particles().angular_velocity[0] = {-0.002, 0, -0.003};
  s.particles().angular_velocity[1] = {0.002, 0, 0.003};
  const double initial = s.kinetic_energy() + s.elastic_energy();
  double worst = 0;
  const int steps = static_cast<int>(std::lround(0.6 / time_step));
  for (int k = 0; k < steps; ++k) {
    s.step();
    worst = std::max(worst, std::abs(s.kinetic_energy() + s.elastic_energy() - initial) / initial);
  }
  return worst;
}

TEST(DemDynamics, UndampedOscillationConservesEnergyToSecondOrder) {
  // Bond + linear group, unit spheres: omega ~ sqrt(2 k / m_c) ~ 33 rad/s; steps of 2e-3 and 1e-3 s.
  const double coarse = energy_drift(2e-3, 0.0), fine = energy_drift(1e-3, 0.0);
  EXPECT_LT(coarse, 1e-3);
  EXPECT_GT(coarse, 0.0);
  EXPECT_NEAR(coarse / fine, 4.0, 0.5) << coarse << " vs " << fine;  // velocity Verlet: error ~ dt^2
  // Through the kink the drift stays small and still falls with the step.
  const double kinked_coarse = energy_drift(2e-3, 0.01), kinked_fine = energy_drift(1e-3, 0.01);
  EXPECT_LT(kinked_coarse, 1e-3);
  EXPECT_GT(kinked_coarse / kinked_fine, 2.0);
}

TEST(DemDynamics, DashpotGivesTheRestitutionOfItsDampingRatio) {
  // A linear contact with normal damping ratio beta ends a collision at e = exp(-pi beta / sqrt(1 - beta^2)).
  EngineParams p;
  p.contact_reference_gap = 0.0;
  p.contact.of<LinearContactLaw>().normal_damping_ratio = 0.3;
  p.contact.of<LinearContactLaw>().shear_damping_ratio = 0.0;
  p.time_step = 2e-4;
  DemSystem s = two_spheres(p, 0.01);
  s.initialize();
  s.particles().velocity[0] = {0.05, 0, 0};
  s.particles().velocity[1] = {-0.05, 0, 0};
  for (int k = 0; k < 3000; ++k) s.step();
  ASSERT_EQ(s.contacts()[0].active, 0);  // separated again
  const double restitution = (s.particles().velocity[1].x - s.particles().velocity[0].x) / 0.1;
  const double beta = 0.3;
  EXPECT_NEAR(restitution, std::exp(-3.14159265358979 * beta / std::sqrt(1 - beta * beta)), 2e-3);
}

TEST(DemDynamics, StepAboveTheStableLimitIsRefused) {
  EngineParams p;
  DemSystem automatic = two_spheres(p, 0.0);
  automatic.bond_initial_contacts();
  automatic.initialize();
  const double limit = automatic.stable_time_step();
  EXPECT_DOUBLE_EQ(automatic.time_step(), p.time_step_safety * limit);
  p.time_step = 1.01 * limit;
  DemSystem too_long = two_spheres(p, 0.0);
  too_long.bond_initial_contacts();
  try {
    too_long.initialize();
    FAIL() << "a step above the stable limit was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("exceeds the stable limit"), std::string::npos) << e.what();
  }
  p.time_step = 0.99 * limit;
  DemSystem accepted = two_spheres(p, 0.0);
  accepted.bond_initial_contacts();
  EXPECT_NO_THROW(accepted.initialize());
}

TEST(DemDynamics, LocalDampingOpposesVelocityByAlphaTimesForce) {
  // Sphere 1 overlaps the fixed sphere 0 by 0.1 and moves into it: F_d = -alpha |F| sign(v) per component.
  double normal[2];
  for (const int damped : {0, 1}) {
    EngineParams p = undamped_params();
    p.local_damping = damped ? 0.7 : 0.0;
    p.contact_reference_gap = 0.0;
    DemSystem s = two_spheres(p, -0.1);
    s.prescribe_velocity(0, {});
    s.particles().velocity[1] = {-0.2, 0.1, 0};
    s.initialize();
    normal[damped] = s.particles().force[1].x;
    EXPECT_EQ(s.particles().force[1].y, 0.0);
  }
  EXPECT_NEAR(normal[0], 2e6 * 3.14159265358979 / 1.9 * 0.1, 1e-3);  // k_n = E pi R^2 / L, L = 1.9
  EXPECT_NEAR(normal[1], 1.7 * normal[0], 1e-9 * normal[0]);
}

TEST(DemDynamics, RunawayMotionStopsTheRun) {
  EngineParams p;
  DemSystem s = two_spheres(p, 0.5);
  s.initialize();
  s.particles().velocity[1] = {-1e4, 0, 0};
  EXPECT_THROW(s.step(), RunError);
}

}  // namespace
}  // namespace demfem::dem
