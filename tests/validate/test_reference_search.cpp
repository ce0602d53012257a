// The reference search's decisions (next_reference_step) on given sizes and estimates: which solve a
// verdict stands on, which mesh is solved next, and why the search stops.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "stages.hpp"

namespace {

using demfem::validation::LevelSize;
using demfem::validation::next_reference_step;
using demfem::validation::PairError;
using demfem::validation::ReferenceCheck;

ReferenceCheck finer_check() {
  ReferenceCheck rc;
  rc.mesh_scale = 0.67;
  rc.order = 2;
  rc.max_refinements = 2;
  rc.max_dofs = 2e6;
  return rc;
}

// The estimates of a pair at ratio r and order 2 from the fine solve's error.
PairError pair_with_fine_error(double fine, double ratio) {
  PairError e;
  e.fine_rel_rms_uz = fine;
  e.coarse_rel_rms_uz = fine / (ratio * ratio);
  e.fine_max_abs_uz = 10 * fine;
  e.coarse_max_abs_uz = 10 * e.coarse_rel_rms_uz;
  return e;
}

constexpr double kLimit = 0.015;

TEST(ReferenceSearch, TheCaseMeshIsTheReferenceWhenItsOwnEstimateIsWithinTheLimit) {
  const auto step = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}}, pair_with_fine_error(0.005, 0.67), kLimit, finer_check(), 0);
  EXPECT_EQ(step.reference, 0u);
  EXPECT_NEAR(step.reference_rel_rms_uz, 0.005 / (0.67 * 0.67), 1e-15);
  EXPECT_EQ(step.refine_steps, 0);
  EXPECT_TRUE(step.stopped_by.empty());
}

TEST(ReferenceSearch, TheFinerSolveIsAdoptedWhenOnlyItIsWithinTheLimit) {
  const auto step = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}}, pair_with_fine_error(0.012, 0.67), kLimit, finer_check(), 0);
  EXPECT_EQ(step.reference, 1u);
  EXPECT_DOUBLE_EQ(step.reference_rel_rms_uz, 0.012);
  EXPECT_EQ(step.refine_steps, 0);
  EXPECT_TRUE(step.stopped_by.empty());

  // A coarser check (x1.5): the case's mesh is the finer of the pair and is adopted on its own estimate.
  ReferenceCheck coarser = finer_check();
  coarser.mesh_scale = 1.5;
  const auto coarse_check = next_reference_step({{1.0, 1e5}, {1.5, 0.6e5}}, pair_with_fine_error(0.012, 1 / 1.5), kLimit, coarser, 0);
  EXPECT_EQ(coarse_check.reference, 0u);
  EXPECT_DOUBLE_EQ(coarse_check.reference_rel_rms_uz, 0.012);
}

TEST(ReferenceSearch, AfterARefinementTheVerdictStandsOnTheRefinedSolveNotOnTheCaseMesh) {
  // Levels x1, x0.67, x0.4489: the last pair (x0.67, x0.4489) says nothing of the case's mesh, whose estimate
  // (the first pair's) was above the limit.
  const auto step = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}, {0.4489, 2.25e5}}, pair_with_fine_error(0.009, 0.67), kLimit,
                                        finer_check(), 1);
  EXPECT_EQ(step.reference, 2u);
  EXPECT_DOUBLE_EQ(step.reference_rel_rms_uz, 0.009);
  EXPECT_TRUE(step.stopped_by.empty());
}

TEST(ReferenceSearch, TheMeshTheEstimateNeedsIsSolvedWithoutTheOnesBetween) {
  // 0.05 needs two steps of 0.67 (0.4489 each: 0.022, then 0.010): the mesh at x0.67^3 is solved next.
  const auto two = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}}, pair_with_fine_error(0.05, 0.67), kLimit, finer_check(), 0);
  EXPECT_EQ(two.refine_steps, 2);
  EXPECT_NEAR(two.refine_to, 0.67 * 0.67 * 0.67, 1e-12);
  EXPECT_EQ(two.reference, 1u);  // until then the finest is the reference
  // 0.03 needs one.
  const auto one = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}}, pair_with_fine_error(0.03, 0.67), kLimit, finer_check(), 0);
  EXPECT_EQ(one.refine_steps, 1);
  EXPECT_NEAR(one.refine_to, 0.67 * 0.67, 1e-12);
}

TEST(ReferenceSearch, ItStopsAndSaysWhyWhenTheBudgetCannotReachTheLimit) {
  ReferenceCheck rc = finer_check();
  // Unreachable: two steps leave 0.2 x 0.4489^2 = 0.04.
  const auto far = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}}, pair_with_fine_error(0.2, 0.67), kLimit, rc, 0);
  EXPECT_EQ(far.refine_steps, 0);
  EXPECT_EQ(far.reference, 1u);
  EXPECT_NE(far.stopped_by.find("above the limit"), std::string::npos) << far.stopped_by;
  // DoFs: growth 1.5 per step from 1.5e5; a budget of 2e5 allows none.
  rc.max_dofs = 2e5;
  const auto dofs = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}}, pair_with_fine_error(0.03, 0.67), kLimit, rc, 0);
  EXPECT_EQ(dofs.refine_steps, 0);
  EXPECT_NE(dofs.stopped_by.find("max_dofs"), std::string::npos) << dofs.stopped_by;
  // A budget of 2.5e5 allows one step, which 0.05 does not reach: not run.
  rc.max_dofs = 2.5e5;
  const auto one_step = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}}, pair_with_fine_error(0.05, 0.67), kLimit, rc, 0);
  EXPECT_EQ(one_step.refine_steps, 0);
  EXPECT_NE(one_step.stopped_by.find("1 more mesh "), std::string::npos) << one_step.stopped_by;
  // Every step taken.
  const auto spent = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}, {0.4489, 2.25e5}}, pair_with_fine_error(0.03, 0.67), kLimit,
                                         finer_check(), 2);
  EXPECT_EQ(spent.refine_steps, 0);
  EXPECT_EQ(spent.reference, 2u);
  EXPECT_NE(spent.stopped_by.find("max_refinements = 2"), std::string::npos) << spent.stopped_by;
}

TEST(ReferenceSearch, WithoutALimitTheCaseMeshIsTheReference) {
  const auto step = next_reference_step({{1.0, 1e5}, {0.67, 1.5e5}}, pair_with_fine_error(0.5, 0.67), -1, finer_check(), 0);
  EXPECT_EQ(step.reference, 0u);
  EXPECT_TRUE(step.stopped_by.empty());
}

}  // namespace

namespace {

TEST(ControlPointClearance, AnImageCaseKeepsPointsTheMeshFacetDistanceFromItsSurface) {
  demfem::validation::RunCase c;
  c.geometry.source = demfem::validation::GeometrySpec::Source::kFile;
  c.mesh.facet_distance = 0.8;
  EXPECT_EQ(demfem::validation::control_point_clearance(c), 0.8);
  c.mesh.facet_distance = 3.0;  // no voxel centre 2 deep is more than 1.5 from the pore
  EXPECT_EQ(demfem::validation::control_point_clearance(c), demfem::validation::kMaxPointClearance);
  c.point_clearance = 0.25;
  EXPECT_EQ(demfem::validation::control_point_clearance(c), 0.25);
  demfem::validation::RunCase lattice;
  lattice.geometry.source = demfem::validation::GeometrySpec::Source::kGenerator;
  EXPECT_EQ(demfem::validation::control_point_clearance(lattice), 0.0);  // the paper's points stay where it put them
}

}  // namespace
