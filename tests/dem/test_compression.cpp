// The quasi-static compression driver: closed-form modulus of a bonded simple-cubic block, control-point
// motion, bit-identical restart, thread-count independence.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "demfem/common/error.hpp"
#include "demfem/dem/compression.hpp"
#include "demfem/dem/peer_scene.hpp"

namespace demfem::dem {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// Touching spheres of radius 0.5 on the voxel-centre lattice, nx x ny x nz; jitter > 0 moves each centre
/// by a fixed pseudo-random offset (so contacts form, slide and rotate).
std::vector<Sphere> cubic_block(int nx, int ny, int nz, double jitter = 0.0) {
  std::vector<Sphere> spheres;
  std::uint64_t state = 12345;
  const auto next = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5;
  };
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        spheres.push_back({i + 0.5 + jitter * next(), j + 0.5 + jitter * next(), k + 0.5 + jitter * next(), 0.5});
  return spheres;
}

CompressionRequest block_request(std::vector<Sphere> spheres, double strain) {
  CompressionRequest r;
  r.spheres = std::move(spheres);
  r.target_strain = strain;
  r.record_strains = {0.25 * strain, 0.5 * strain};
  return r;
}

TEST(DemCompression, BondedCubicBlockMatchesItsSpringChains) {
  // Each column is a chain of nz spheres: nz - 1 bonded contacts (bond + linear group in parallel,
  // k_c = (E_b + E_l) pi R^2 / L, L = 1) in series with two wall contacts (k_w = E pi R^2 / R). Lateral bonds
  // stay unloaded, so E = H / (A_column * compliance), A_column = 1, H = nz.
  for (const LateralBoundary lateral : {LateralBoundary::kFree, LateralBoundary::kPeriodic}) {
    const int nz = 8;
    CompressionRequest request = block_request(cubic_block(4, 4, nz), 0.01);
    request.params.compression.lateral_boundary = lateral;
    CompressionRun run(request);
    // z-bonds 4 x 4 x 7; x- and y-bonds 3 x 4 x 8 each, or 4 x 4 x 8 each across the periodic boundary.
    EXPECT_EQ(run.system().bonds().size(), lateral == LateralBoundary::kPeriodic ? 112u + 2 * 128 : 112u + 2 * 96);
    ASSERT_TRUE(run.run());
    const EngineParams& p = request.params.engine;
    const double chain_k = (p.bond.young_modulus + p.bonded_linear.young_modulus) * kPi * 0.25;
    const double wall_k = p.contact.young_modulus * kPi * 0.25 / 0.5;
    const double compliance = (nz - 1) / chain_k + 2.0 / wall_k;
    const double expected = nz / compliance;
    const double measured = two_point_modulus(run.rows(), 0.0025, 0.0075);
    EXPECT_NEAR(measured, expected, 0.01 * expected) << "lateral boundary " << static_cast<int>(lateral);
    EXPECT_GE(run.strain(), 0.01);
    EXPECT_EQ(run.rows().back().bonds_broken, 0);
  }
}

TEST(DemCompression, WallsPlacedAgainstTheSampleStartForceFree) {
  // The validation loads both models between z = 0 and z = nz: the spheres touch those walls, and the
  // wall contacts present at the start take that state as their reference (no preload from g_r).
  const int nz = 8;
  CompressionRequest request = block_request(cubic_block(4, 4, nz), 0.01);
  request.params.compression.bottom_wall = 0.0;
  request.params.compression.top_wall = nz;
  CompressionRun run(request);
  EXPECT_EQ(run.rows().front().stress_zz, 0.0);
  ASSERT_TRUE(run.run());
  const EngineParams& p = request.params.engine;
  const double chain_k = (p.bond.young_modulus + p.bonded_linear.young_modulus) * kPi * 0.25;
  const double wall_k = p.contact.young_modulus * kPi * 0.25 / 0.5;
  const double expected = nz / ((nz - 1) / chain_k + 2.0 / wall_k);
  EXPECT_NEAR(two_point_modulus(run.rows(), 0.0025, 0.0075), expected, 0.01 * expected);
}

TEST(DemCompression, ControlPointsMoveRigidlyWithTheirCarrierSphere) {
  const std::vector<Sphere> spheres = {{0, 0, 0, 1.0}, {1.5, 0, 0, 2.0}, {10, 0, 0, 0.5}};
  EXPECT_EQ(carrier_sphere(spheres, {0.5, 0, 0}), 1u);   // inside both: the larger one
  EXPECT_EQ(carrier_sphere(spheres, {-0.9, 0, 0}), 0u);  // inside only the first
  EXPECT_EQ(carrier_sphere(spheres, {8, 0, 0}), 2u);     // inside none: nearest centre
  const Vec3 u = control_point_displacement({1, 0, 0}, {0, 0, 0}, {0.1, 0, 0}, {0, 0, 0.01});
  EXPECT_DOUBLE_EQ(u.x, 0.1);
  EXPECT_DOUBLE_EQ(u.y, 0.01);  // theta x (p - c)
  EXPECT_DOUBLE_EQ(u.z, 0.0);
}

TEST(DemCompression, RecordsPointsAtTheRequestedStrains) {
  CompressionRequest request = block_request(cubic_block(3, 3, 6), 0.01);
  request.control_points = {{1.5, 1.5, 5.5}, {1.5, 1.5, 0.5}};
  CompressionRun run(request);
  ASSERT_TRUE(run.run());
  ASSERT_EQ(run.point_records().size(), 6u);
  EXPECT_DOUBLE_EQ(run.point_records()[0].strain, 0.0025);
  EXPECT_DOUBLE_EQ(run.point_records()[5].strain, 0.01);
  // Chain of 5 bonded contacts and 2 wall contacts of equal stiffness (k_c = (E_b + E_l) pi R^2 / 1 and
  // k_w = E pi R^2 / R): the wall travel 0.06 splits into seven equal parts; the top sphere (point 0) keeps
  // 6/7 of it, the bottom one (point 1) 1/7.
  const double travel = 0.01 * 6;
  EXPECT_NEAR(run.point_records()[4].displacement.z, -travel * 6 / 7, 0.02 * travel);
  EXPECT_NEAR(run.point_records()[5].displacement.z, -travel / 7, 0.02 * travel / 7);
}

std::vector<double> flatten(const CompressionRun& run) {
  std::vector<double> values;
  for (const Vec3& x : run.system().particles().position) values.insert(values.end(), {x.x, x.y, x.z});
  for (const Vec3& w : run.system().particles().angular_velocity) values.insert(values.end(), {w.x, w.y, w.z});
  for (const StressStrainRow& r : run.rows()) values.insert(values.end(), {r.time, r.stress_zz, r.kinetic_energy});
  for (const PointRecord& p : run.point_records()) values.insert(values.end(), {p.displacement.x, p.displacement.z});
  return values;
}

TEST(DemCompression, RestartContinuesBitForBit) {
  CompressionRequest request = block_request(cubic_block(4, 4, 6, 0.08), 0.02);
  request.params.engine.bond_gap = 0.0;  // fewer bonds: contacts form and slide during loading
  request.control_points = {{2, 2, 5}};
  CompressionRun straight(request);
  ASSERT_TRUE(straight.run());

  const std::string path = (std::filesystem::temp_directory_path() / "demfem_restart_test.bin").string();
  CompressionRun first(request);
  ASSERT_FALSE(first.run(straight.system().step_count() / 3));
  first.save_checkpoint(path);
  CompressionRun resumed(request);
  resumed.restore(path);
  ASSERT_TRUE(resumed.run());
  CompressionRequest other = request;
  other.params.engine.density = 2000;
  CompressionRun mismatched(other);
  EXPECT_THROW(mismatched.restore(path), InputError);
  std::filesystem::remove(path);
  EXPECT_GT(straight.system().counts().contacts, 0u);
  EXPECT_EQ(resumed.system().step_count(), straight.system().step_count());
  EXPECT_EQ(flatten(resumed), flatten(straight));  // exact equality, not a tolerance
}

#ifdef _OPENMP
TEST(DemCompression, ResultsDoNotDependOnTheThreadCount) {
  // Large enough (> 4096 spheres) for the step to run in parallel.
  CompressionRequest request = block_request(cubic_block(16, 16, 18, 0.08), 0.004);
  request.params.engine.bond_gap = 0.0;
  request.params.compression.loading_transit_times = 1.0;  // a few hundred steps are enough here
  std::vector<double> results[2];
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    CompressionRun run(request);
    ASSERT_TRUE(run.run());
    results[threads - 1] = flatten(run);
  }
  omp_set_num_threads(1);
  EXPECT_EQ(results[0], results[1]);
}

TEST(DemPeerScene, SlidingFccIsIndependentOfTheThreadCount) {
  PeerSceneSpec spec = peer_scene_spec(PeerLattice::kFaceCentredCubic);
  spec.cells_x = spec.cells_y = 10;
  spec.cells_z = 11;
  std::vector<Vec3> positions[2];
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    PeerScene scene = make_peer_scene(spec);
    for (int k = 0; k < 150; ++k) scene.system->step();
    positions[threads - 1] = scene.system->particles().position;
  }
  omp_set_num_threads(1);
  ASSERT_EQ(positions[0].size(), positions[1].size());
  for (std::size_t k = 0; k < positions[0].size(); ++k) {
    ASSERT_EQ(positions[0][k].x, positions[1][k].x);
    ASSERT_EQ(positions[0][k].z, positions[1][k].z);
  }
}
#endif

}  // namespace
}  // namespace demfem::dem
