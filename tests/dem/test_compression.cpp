// The quasi-static compression driver: closed-form modulus of a bonded simple-cubic block, roller and
// clamped plates, control-point motion, contact onset and pore closing, bit-identical restart,
// thread-count independence.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "demfem/common/error.hpp"
#include "demfem/dem/bond_graph.hpp"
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

/// Spheres of radius `radius` on the unit lattice nx x ny x nz (radius 0.71 bonds the face diagonals too).
std::vector<Sphere> lattice(int nx, int ny, int nz, double radius) {
  std::vector<Sphere> spheres = cubic_block(nx, ny, nz);
  for (Sphere& s : spheres) s.r = radius;
  return spheres;
}

/// The lattices here carry the paper's bonds (every pair within bond_gap, sections pi min(R)^2): they are not
/// cut from a voxel solid, so there are no necks to bond (the solid-neck rule has tests of its own).
CompressionRequest block_request(std::vector<Sphere> spheres, double strain) {
  CompressionRequest r;
  r.params.engine.bond_rule = BondRule::kSurfaceGap;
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
    const double wall_k = p.contact.of<LinearContactLaw>().young_modulus * kPi * 0.25 / 0.5;
    const double compliance = (nz - 1) / chain_k + 2.0 / wall_k;
    const double expected = nz / compliance;
    const double measured = run.summary()["modulus"]["value"];  // over 0.0025 .. 0.0075 from the held records
    EXPECT_NEAR(measured, expected, 0.01 * expected) << "lateral boundary " << static_cast<int>(lateral);
    // The bonds' affine estimate: only the 4 x 4 x 7 z-bonds (branch 1, n_z = 1) count (the lateral ones have
    // n_z = 0), over the loaded 4 x 4 x nz box; the wall contacts are not bonds and are left out.
    const double affine = 112 * chain_k / (16.0 * nz);
    EXPECT_NEAR(run.summary()["affine_modulus"]["value"].get<double>(), affine, 1e-9 * affine);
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
  const double wall_k = p.contact.of<LinearContactLaw>().young_modulus * kPi * 0.25 / 0.5;
  const double expected = nz / ((nz - 1) / chain_k + 2.0 / wall_k);
  EXPECT_NEAR(run.summary()["modulus"]["value"].get<double>(), expected, 0.01 * expected);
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

TEST(DemCompression, ControlPointOutsideTheSphereModelIsRefused) {
  CompressionRequest request = block_request(cubic_block(3, 3, 6), 0.01);
  request.control_points = {{1.5, 1.5, 3.0}, {4.9, 1.5, 3.0}};  // in a sphere; 1.9 voxels off the model's box
  EXPECT_NO_THROW(CompressionRun{request});
  request.control_points.push_back({500, 1.5, 3.0});
  try {
    CompressionRun run(request);
    FAIL() << "a control point 497 voxels off the model was carried";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("control point 2 (500, 1.5, 3) lies 497 outside"), std::string::npos) << e.what();
  }
}

TEST(DemCompression, LoadingFasterThanAWaveCrossesTheSampleIsRefused) {
  CompressionRequest request = block_request(cubic_block(3, 3, 6), 0.002);
  request.params.compression.loading_velocity = 10;  // the target in a few steps, before the sample can respond
  EXPECT_THROW(CompressionRun{request}, InputError);
  request.params.compression.loading_velocity = 0;
  request.params.compression.loading_transit_times = 0.5;
  EXPECT_THROW(CompressionRun{request}, InputError);
  request.params.compression.loading_transit_times = 1.0;  // the fastest load allowed
  CompressionRun run(request);
  ASSERT_TRUE(run.run());
  EXPECT_FALSE(run.summary()["quasi_static_index"]["max_in_modulus_window"].is_null());
}

TEST(DemCompression, SpheresOffTheBondedLoadPathNeitherWidenTheAreaNorCarryLoad) {
  const CompressionRequest clean = block_request(cubic_block(3, 3, 6), 0.01);
  CompressionRun reference(clean);
  ASSERT_TRUE(reference.run());
  EXPECT_DOUBLE_EQ(reference.loaded_area(), 9.0);
  CompressionRequest stray = clean;
  stray.spheres.push_back({1e7, 1.5, 3.0, 0.5});  // one far-off row of a sphere CSV
  CompressionRun run(stray);
  EXPECT_DOUBLE_EQ(run.loaded_area(), 9.0);
  ASSERT_TRUE(run.run());
  EXPECT_EQ(run.summary()["spheres_off_the_load_path"], 1);
  const double expected = reference.summary()["modulus"]["value"];
  EXPECT_NEAR(run.summary()["modulus"]["value"].get<double>(), expected, 1e-6 * expected);
  stray.spheres.back() = {1.5, 1.5, 1e7, 0.5};  // far above: the plates no longer hold the block
  EXPECT_THROW(CompressionRun{stray}, InputError);
}

TEST(DemCompression, ABlockCutAcrossItsBondsDoesNotSpanThePlatesWithBonds) {
  // The stability map's limit of eps: the run reports whether a path of initial bonds joins the plates.
  const CompressionRequest whole = block_request(cubic_block(3, 3, 6), 0.01);
  EXPECT_TRUE(CompressionRun(whole).summary()["bonds_span_plates"].get<bool>());
  CompressionRequest cut = whole;
  for (Sphere& s : cut.spheres)
    if (s.z > 3) s.z += 0.15;  // a gap above bond_gap (0.1) between the upper and lower three layers, within the neighbour skin
  const CompressionRun run(cut);
  EXPECT_FALSE(run.summary()["bonds_span_plates"].get<bool>());
  EXPECT_EQ(run.summary()["spheres_off_the_load_path"], 0);  // neighbours still join them: it is a sample, without a bonded path
}

TEST(DemCompression, ARefusedRestartLeavesNoOutput) {
  CompressionRequest request = block_request(cubic_block(3, 3, 6), 0.01);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "demfem_refused_restart";
  std::filesystem::remove_all(dir);
  const std::string junk = (std::filesystem::temp_directory_path() / "demfem_not_a_checkpoint.bin").string();
  std::ofstream(junk) << "not a checkpoint";
  request.out_dir = dir.string();
  CompressionRun run(request);
  EXPECT_THROW(run.restore(junk), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "frames"));
  std::filesystem::remove(junk);
  std::filesystem::remove_all(dir);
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

TEST(DemCompression, ClampedPlatesCarryTheirSpheresRigidly) {
  // The first and last layers of the block move with the plates: no lateral motion, no rotation, the
  // plate's travel exactly. The wall contacts leave the load path, so the block is the nz - 1 bonded
  // contacts of each column alone: E = k_c H / (nz - 1), stiffer than the roller value with its two wall
  // springs per column (BondedCubicBlockMatchesItsSpringChains).
  const int nz = 8;
  CompressionRequest request = block_request(cubic_block(4, 4, nz), 0.01);
  request.params.compression.plates = Plates::kClamped;
  CompressionRun run(request);
  ASSERT_EQ(run.bottom_plate_spheres().size(), 16u);
  ASSERT_EQ(run.top_plate_spheres().size(), 16u);
  ASSERT_TRUE(run.run());
  const Particles& p = run.system().particles();
  const double travel = run.strain() * run.sample_height();
  for (const std::int32_t k : run.bottom_plate_spheres()) {
    const Vec3 u = p.position[k] - p.initial_position[k];
    EXPECT_EQ(u.x, 0.0);
    EXPECT_EQ(u.y, 0.0);
    EXPECT_EQ(u.z, 0.0);
    EXPECT_EQ(norm(p.rotation[k]), 0.0);
  }
  for (const std::int32_t k : run.top_plate_spheres()) {
    const Vec3 u = p.position[k] - p.initial_position[k];
    EXPECT_EQ(u.x, 0.0);
    EXPECT_EQ(u.y, 0.0);
    EXPECT_NEAR(u.z, -travel, 1e-12);
    EXPECT_EQ(norm(p.rotation[k]), 0.0);
  }
  const EngineParams& e = request.params.engine;
  const double chain_k = (e.bond.young_modulus + e.bonded_linear.young_modulus) * kPi * 0.25;
  const double expected = chain_k * nz / (nz - 1);
  EXPECT_NEAR(run.summary()["modulus"]["value"].get<double>(), expected, 0.01 * expected);
  EXPECT_EQ(run.summary()["plate_spheres"]["top"], 16);
}

/// Modulus of an n x n x n lattice block between its end layers: stress over the strain of the distance
/// between the mean heights of the first and the last layer, from two recorded strains. It leaves out the
/// roller plates' wall springs, so roller and clamped plates differ only by what holding the end layers
/// (no lateral motion, no rotation, one height per layer) does to the block.
double between_layers_modulus(Plates plates, int n, double radius) {
  CompressionRequest request = block_request(lattice(n, n, n, radius), 0.01);
  request.params.compression.plates = plates;
  const int layer = n * n;
  for (int k = 0; k < layer * n; ++k)
    if (k < layer || k >= layer * (n - 1)) {
      const Sphere& s = request.spheres[k];
      request.control_points.push_back({s.x, s.y, s.z});
    }
  CompressionRun run(request);
  EXPECT_TRUE(run.run());
  const std::vector<double>& at = request.record_strains;
  double gap_strain[2] = {};  // at the two record strains: (mean u_z of the first layer - of the last) / (n - 1)
  for (const PointRecord& r : run.point_records())
    for (int s = 0; s < 2; ++s)
      if (r.strain == at[s]) gap_strain[s] += (r.point < layer ? 1.0 : -1.0) * r.displacement.z / (layer * (n - 1));
  // Stresses of the equilibrium states the plate held at the two record strains.
  const std::vector<RecordState>& held = run.record_states();
  return (held[1].stress_zz - held[0].stress_zz) / (gap_strain[1] - gap_strain[0]);
}

TEST(DemCompression, ClampedPlatesStiffenABlockOnlyThroughWhatTheyHold) {
  // Holding the end layers adds constraints to the roller problem, so at the same end-layer distance the
  // clamped block carries at least the roller stress. A simple-cubic block (radius 0.5: bonds along the
  // edges only) has no Poisson effect and no rotation under uniaxial load, so the constraints do nothing;
  // bonding the face diagonals too (radius 0.71) couples lateral motion and rotation to the axial load.
  const double cubic_roller = between_layers_modulus(Plates::kRoller, 4, 0.5);
  const double cubic_clamped = between_layers_modulus(Plates::kClamped, 4, 0.5);
  EXPECT_NEAR(cubic_clamped / cubic_roller, 1.0, 1e-3);  // both k_c of a column, to the loading-rate error
  const double diagonal_roller = between_layers_modulus(Plates::kRoller, 4, 0.71);
  const double diagonal_clamped = between_layers_modulus(Plates::kClamped, 4, 0.71);
  EXPECT_GT(diagonal_clamped / diagonal_roller, 1.02);  // measured 1.063
}

TEST(DemCompression, ClampedPlatesNeedSpheresOnBothPlates) {
  CompressionRequest request = block_request(cubic_block(2, 2, 4), 0.01);
  request.params.compression.plates = Plates::kClamped;
  request.params.compression.bottom_wall = -0.5;  // 0.5 below the lowest sphere
  EXPECT_THROW(
      {
        try {
          CompressionRun run(request);
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find("no sphere touches the bottom plate"), std::string::npos) << e.what();
          throw;
        }
      },
      InputError);
  request.params.compression.bottom_wall = 0.0;  // touching: z - r = 0 exactly, as in a voxel sphere model
  EXPECT_NO_THROW(CompressionRun{request});
  request.spheres = cubic_block(2, 2, 1);  // one layer: every sphere touches both plates
  request.params.compression.bottom_wall = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(CompressionRun{request}, InputError);
}

TEST(DemBondGraph, ShortestPathFollowsTheInitialBonds) {
  // A U of touching unit spheres: 0-1-2 along x at z = 0, then up at both ends; the tips 4 and 6 are 2
  // apart but 6 apart along the bonds. Sphere 7 is alone.
  const std::vector<Sphere> spheres = {{0, 0, 0, 0.5}, {1, 0, 0, 0.5}, {2, 0, 0, 0.5}, {0, 0, 1, 0.5},
                                       {0, 0, 2, 0.5}, {2, 0, 1, 0.5}, {2, 0, 2, 0.5}, {5, 0, 2, 0.5}};
  DemSystem system(EngineParams{}, spheres);
  system.bond_initial_contacts();
  ASSERT_EQ(system.bonds().size(), 6u);
  const BondGraph graph(system);
  const PairKey tips{4, 6, 0, 0};
  EXPECT_DOUBLE_EQ(graph.shortest_path(tips, 100.0), 6.0);
  EXPECT_TRUE(std::isinf(graph.shortest_path(tips, 5.9)));            // the search stops at the limit
  EXPECT_TRUE(std::isinf(graph.shortest_path({4, 7, 0, 0}, 100.0)));  // not connected
  EXPECT_DOUBLE_EQ(graph.shortest_path({0, 2, 0, 0}, 100.0), 2.0);
}

TEST(DemBondGraph, PathsKeepTrackOfThePeriodicImage) {
  // A ring: six touching spheres along x, periodic over [0, 6), so sphere 5 is bonded to sphere 0 across
  // the boundary (key shift -1). Sphere 5 next to sphere 0 is one bond away; the image of sphere 5 in the
  // same cell is five bonds away along the chain.
  std::vector<Sphere> spheres;
  for (int k = 0; k < 6; ++k) spheres.push_back({k + 0.5, 0.5, 0.5, 0.5});
  Periodicity periodic_x;
  periodic_x.periodic[0] = true;
  periodic_x.length[0] = 6.0;
  DemSystem system(EngineParams{}, spheres, periodic_x);
  system.bond_initial_contacts();
  ASSERT_EQ(system.bonds().size(), 6u);
  const BondGraph graph(system);
  EXPECT_DOUBLE_EQ(graph.shortest_path({0, 5, -1, 0}, 100.0), 1.0);
  EXPECT_DOUBLE_EQ(graph.shortest_path({0, 5, 0, 0}, 100.0), 5.0);
}

TEST(DemBondGraph, ClustersAreTheBondConnectedPiecesLargestFirst) {
  // Three touching spheres along x, two more far off, one alone; then two pairs of equal size.
  const std::vector<Sphere> spheres = {{10, 0, 0, 0.5}, {11, 0, 0, 0.5}, {0, 0, 0, 0.5}, {1, 0, 0, 0.5},
                                       {2, 0, 0, 0.5},  {20, 0, 0, 0.5}};
  DemSystem system(EngineParams{}, spheres);
  system.bond_initial_contacts();
  ASSERT_EQ(system.bonds().size(), 3u);
  const BondClusters clusters = intact_bond_clusters(system);
  EXPECT_EQ(clusters.sizes, (std::vector<std::int64_t>{3, 2, 1}));
  EXPECT_EQ(clusters.cluster, (std::vector<std::int32_t>{1, 1, 0, 0, 0, 2}));
  EXPECT_EQ(clusters.count_with_share(0.01), 3);
  EXPECT_EQ(clusters.count_with_share(0.3), 2);  // 2 of 6 spheres is a fragment at 30 %, 1 of 6 is debris
  EXPECT_EQ(clusters.count_with_share(0.5), 1);
  const std::vector<Sphere> pairs = {{10, 0, 0, 0.5}, {11, 0, 0, 0.5}, {0, 0, 0, 0.5}, {1, 0, 0, 0.5}};
  DemSystem two(EngineParams{}, pairs);
  two.bond_initial_contacts();
  EXPECT_EQ(intact_bond_clusters(two).cluster, (std::vector<std::int32_t>{0, 0, 1, 1}));  // the lower sphere first
}

/// Spheres of radius 0.5 at (x, 0.5, z).
std::vector<Sphere> profile(const std::vector<std::pair<double, double>>& xz) {
  std::vector<Sphere> spheres;
  for (const auto& [x, z] : xz) spheres.push_back({x, 0.5, z, 0.5});
  return spheres;
}

TEST(DemCompression, ContactAcrossAPoreIsPoreClosing) {
  // A C of bonded spheres open to the right: bottom arm along z = 0.5, a column at x = 0.5, a top arm along
  // z = 5.5 that the top plate pushes down, with a sphere hanging from its tip at (4.5, 4.5); a stub rising
  // from the bottom arm ends 0.15 below it (sphere 17 at z = 3.35). The hanging tip and the stub meet once
  // that gap has closed by 0.05; through the bonds they are 16.85 apart, against a centre distance of 1.15.
  std::vector<std::pair<double, double>> xz;
  for (int i = 0; i < 5; ++i) xz.emplace_back(i + 0.5, 0.5);               // 0-4: bottom arm
  for (int k = 1; k < 6; ++k) xz.emplace_back(0.5, k + 0.5);               // 5-9: column and the top arm's first sphere
  for (int i = 1; i < 5; ++i) xz.emplace_back(i + 0.5, 5.5);               // 10-13: top arm
  xz.insert(xz.end(), {{4.5, 4.5}, {4.5, 1.5}, {4.5, 2.5}, {4.5, 3.35}});  // 14 hanging tip; 15-17 stub
  CompressionRequest request = block_request(profile(xz), 0.03);
  CompressionRun run(request);
  ASSERT_TRUE(run.run());
  ASSERT_TRUE(run.first_pore_closing_contact().has_value());
  const ContactEvent& event = *run.first_pore_closing_contact();
  const std::vector<std::int32_t>& rows = run.sphere_rows();  // the engine numbers the spheres spatially
  EXPECT_EQ(std::minmax(rows[event.pair.i], rows[event.pair.j]), std::minmax(14, 17));
  EXPECT_TRUE(event.pore_closing);
  EXPECT_NEAR(event.location.x, 4.5, 1e-3);
  EXPECT_NEAR(event.location.z, 3.9, 0.05);  // middle of a gap of at most 0.1 above the stub top 3.85
  for (const StressStrainRow& r : run.rows()) EXPECT_EQ(r.pore_closing_contacts, r.step < event.step ? 0 : 1);
  EXPECT_LT(event.centre_distance, 1.1 + 1e-12);  // active at a gap of g_r = 0.1 or less
  EXPECT_EQ(run.first_contact()->pair, event.pair);
  EXPECT_EQ(run.rows().back().pore_closing_contacts, 1);
  const nlohmann::json summary = run.summary();
  EXPECT_EQ(summary["pore_closing_contact_strain"], event.strain);
  EXPECT_EQ(summary["pore_closing_contact"]["spheres"], nlohmann::json({14, 17}));
  EXPECT_EQ(summary["pore_closing_contacts"], 1);
}

TEST(DemCompression, ContactWithinOneGrainIsNotPoreClosing) {
  // A straight column whose spheres 2 and 4 start 0.15 apart (unbonded) and are joined through the small
  // sphere 3 between them, as neighbouring spheres of one solid in a voxel model: their contact follows a
  // bond path as long as their distance.
  std::vector<Sphere> spheres = profile({{0.5, 0.5}, {0.5, 1.5}, {0.5, 2.5}});
  spheres.push_back({0.5, 0.5, 3.075, 0.3});
  for (const Sphere& s : profile({{0.5, 3.65}, {0.5, 4.65}, {0.5, 5.65}})) spheres.push_back(s);
  CompressionRequest request = block_request(spheres, 0.04);
  CompressionRun run(request);
  ASSERT_TRUE(run.run());
  ASSERT_TRUE(run.first_contact().has_value());
  EXPECT_EQ(run.first_contact()->pair, (PairKey{2, 4, 0, 0}));
  EXPECT_FALSE(run.first_contact()->pore_closing);
  EXPECT_FALSE(run.first_pore_closing_contact().has_value());
  EXPECT_EQ(run.rows().back().pore_closing_contacts, 0);
  const nlohmann::json summary = run.summary();
  EXPECT_EQ(summary["first_contact_strain"], run.first_contact()->strain);
  EXPECT_TRUE(summary["pore_closing_contact_strain"].is_null());
}

TEST(DemCompression, BreaksNameTheInputRowsOfTheirSpheres) {
  // A bent column listed top down: a bottom pair on x = 0.5 and a top sphere bonded to it at 45 degrees. The
  // engine numbers the spheres bottom up, so its numbers and the input rows differ. A low cohesion breaks
  // the bonds within the first steps of loading; every line of breaks.csv names two input rows whose centres
  // lie either side of the recorded break location.
  const double d = std::sqrt(0.5);
  const std::vector<Sphere> spheres = profile({{0.5 + d, 1.5 + d}, {0.5, 1.5}, {0.5, 0.5}});
  CompressionRequest request = block_request(spheres, 0.01);
  request.params.engine.bond.cohesion = 1e3;
  request.out_dir = (std::filesystem::temp_directory_path() / "demfem_test_break_rows").string();
  std::filesystem::remove_all(request.out_dir);
  CompressionRun run(request);
  ASSERT_TRUE(run.run());
  ASSERT_NE(run.sphere_rows(), (std::vector<std::int32_t>{0, 1, 2}));  // the bottom sphere comes first
  ASSERT_FALSE(run.system().breaks().empty());
  run.write_outputs();
  std::ifstream csv(request.out_dir + "/breaks.csv");
  std::string line;
  std::getline(csv, line);
  ASSERT_EQ(line, "step,time,strain,bond,sphere_i,sphere_j,mode,x,y,z");
  std::size_t lines = 0;
  double previous_strain = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> field;
    std::stringstream row(line);
    for (std::string value; std::getline(row, value, ',');) field.push_back(value);
    ASSERT_EQ(field.size(), 10u) << line;
    // The strain at the break: within the run, never decreasing, and the plate's strain at that step.
    const double strain = std::stod(field[2]);
    EXPECT_GE(strain, previous_strain) << line;
    EXPECT_LE(strain, run.strain()) << line;
    previous_strain = strain;
    const Sphere& a = spheres.at(std::stoul(field[4]));
    const Sphere& b = spheres.at(std::stoul(field[5]));
    EXPECT_NEAR(std::stod(field[7]), 0.5 * (a.x + b.x), 0.05) << line;
    EXPECT_NEAR(std::stod(field[9]), 0.5 * (a.z + b.z), 0.05) << line;
    ++lines;
  }
  EXPECT_EQ(lines, run.system().breaks().size());
  // Every break is counted by its mode, and the column is in pieces: with the bonds of a tree broken, one
  // cluster more than bonds remain intact per broken bond.
  const FailureSummary failure = run.failure();
  EXPECT_EQ(static_cast<std::size_t>(failure.broken_tension + failure.broken_shear), lines);
  EXPECT_EQ(failure.fragments, 1 + failure.broken_tension + failure.broken_shear);
  EXPECT_EQ(run.record_states().back().bonds_broken, failure.broken_tension + failure.broken_shear);
  std::filesystem::remove_all(request.out_dir);
}

std::vector<double> flatten(const CompressionRun& run) {
  std::vector<double> values;
  for (const Vec3& x : run.system().particles().position) values.insert(values.end(), {x.x, x.y, x.z});
  for (const Vec3& w : run.system().particles().angular_velocity) values.insert(values.end(), {w.x, w.y, w.z});
  for (const StressStrainRow& r : run.rows())
    values.insert(values.end(), {r.time, r.stress_zz, r.kinetic_energy, static_cast<double>(r.pore_closing_contacts)});
  for (const auto* event : {&run.first_contact(), &run.first_pore_closing_contact()})
    if (event->has_value()) values.insert(values.end(), {(*event)->strain, (*event)->location.x, (*event)->location.z});
  for (const PointRecord& p : run.point_records()) values.insert(values.end(), {p.displacement.x, p.displacement.z});
  return values;
}

TEST(DemCompression, HoldsWithoutDashpotsReachTheSameEquilibriumInFewerSteps) {
  // A hold is dynamic relaxation: the dashpots vanish at rest, so relaxing without them (the default) records the
  // equilibrium that relaxing with them does, at the longer stable step of an undamped sample; the loading between
  // the holds keeps Table 1's dashpots and its damped step. Measured on this block: at hold_tolerance 1e-4 the
  // damped holds take 160k steps, the undamped ones 7.7k, and both records lie within 0.2 % of those at 1e-5.
  CompressionRequest request = block_request(cubic_block(4, 4, 8, 0.08), 0.01);
  request.control_points = {{2, 2, 7}, {1, 3, 4}};
  request.params.compression.hold_tolerance = 1e-4;
  request.params.compression.hold_transit_times = 2000;
  request.params.compression.hold_dashpots = true;
  CompressionRun damped(request);
  ASSERT_TRUE(damped.run());
  request.params.compression.hold_dashpots = false;
  CompressionRun relaxed(request);
  ASSERT_TRUE(relaxed.run());
  ASSERT_EQ(relaxed.point_records().size(), damped.point_records().size());
  for (std::size_t k = 0; k < damped.point_records().size(); ++k) {
    const double expected = damped.point_records()[k].displacement.z;
    EXPECT_NEAR(relaxed.point_records()[k].displacement.z, expected, 0.01 * std::abs(expected)) << k;
  }
  for (const auto* run : {&damped, &relaxed})
    for (const RecordState& r : run->record_states()) EXPECT_TRUE(r.converged) << r.strain;
  EXPECT_LT(3 * relaxed.system().step_count(), damped.system().step_count());
  // After the holds the loading is back on the dashpots and on the damped step of the present contacts.
  EXPECT_TRUE(relaxed.system().linear_dashpots());
  EXPECT_DOUBLE_EQ(relaxed.system().time_step(), request.params.engine.time_step_safety * relaxed.system().stable_time_step());
}

TEST(DemCompression, RestartContinuesBitForBit) {
  for (const Plates plates : {Plates::kRoller, Plates::kClamped}) {
    CompressionRequest request = block_request(cubic_block(4, 4, 6, 0.08), 0.02);
    request.params.engine.bond_gap = 0.0;  // fewer bonds: contacts form and slide during loading
    request.params.compression.plates = plates;
    request.control_points = {{2, 2, 5}};
    CompressionRun straight(request);
    ASSERT_TRUE(straight.run());
    ASSERT_TRUE(straight.first_pore_closing_contact().has_value());
    // The checkpoint falls after the first new contacts, in the middle of the plate's hold at the second record
    // strain (the hold's relaxation state is part of the checkpoint).
    const RecordState& held = straight.record_states().at(1);
    ASSERT_GT(held.hold_steps, 2);
    const std::int64_t checkpoint_step = held.step - held.hold_steps / 2;
    ASSERT_LT(straight.first_contact()->step, checkpoint_step);

    const std::string path = (std::filesystem::temp_directory_path() / "demfem_restart_test.bin").string();
    CompressionRun first(request);
    ASSERT_FALSE(first.run(checkpoint_step));
    first.save_checkpoint(path);
    CompressionRun resumed(request);
    resumed.restore(path);
    ASSERT_TRUE(resumed.run());
    CompressionRequest other = request;
    other.params.engine.density = 2000;
    CompressionRun mismatched(other);
    EXPECT_THROW(mismatched.restore(path), InputError);
    CompressionRequest moved = request;  // as many spheres, one of them elsewhere: another model
    moved.spheres[0].x += 1e-3;
    CompressionRun other_model(moved);
    EXPECT_THROW(other_model.restore(path), InputError);
    std::filesystem::remove(path);
    EXPECT_GT(straight.system().counts().contacts, 0u);
    EXPECT_EQ(resumed.system().step_count(), straight.system().step_count());
    EXPECT_EQ(flatten(resumed), flatten(straight));  // exact equality, not a tolerance
    EXPECT_EQ(resumed.summary()["contacts_formed"], straight.summary()["contacts_formed"]);
  }
}

#ifdef _OPENMP
TEST(DemCompression, ResultsDoNotDependOnTheThreadCount) {
  // Large enough (> 4096 spheres) for the step to run in parallel; 3 threads start their blocks of bonds
  // in the middle of a SIMD pack, so this also checks that the pack boundaries change no result.
  CompressionRequest request = block_request(cubic_block(17, 16, 18, 0.08), 0.004);
  request.params.engine.bond_gap = 0.0;
  request.params.compression.loading_transit_times = 1.0;  // a few hundred steps are enough here
  std::vector<double> results[3];
  for (int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    CompressionRun run(request);
    ASSERT_TRUE(run.run());
    results[threads - 1] = flatten(run);
  }
  omp_set_num_threads(1);
  EXPECT_EQ(results[0], results[1]);
  EXPECT_EQ(results[0], results[2]);
}

TEST(DemCompression, FractureIsIndependentOfTheThreadCount) {
  // A jittered block with the paper's weak bonds (tensile 4e3, cohesion 5e3: bond strain ~0.002) compressed to
  // 0.02, well past its first breaks: the breaks, their order and the failure summary are the same on 1 and 3
  // threads (bonds break in a pass over packs that the threads share).
  CompressionRequest request = block_request(cubic_block(17, 16, 18, 0.08), 0.02);
  request.params.engine.bond.tensile_strength = 4e3;
  request.params.engine.bond.cohesion = 5e3;
  request.params.compression.record_hold = false;
  request.params.compression.loading_transit_times = 4.0;
  std::vector<std::vector<double>> results;
  for (int threads : {1, 3}) {
    omp_set_num_threads(threads);
    CompressionRun run(request);
    ASSERT_TRUE(run.run());
    std::vector<double> values = flatten(run);
    for (const BondBreak& b : run.system().breaks())
      values.insert(values.end(), {static_cast<double>(b.step), static_cast<double>(b.bond), static_cast<double>(b.mode)});
    const FailureSummary f = run.failure();
    values.insert(values.end(), {f.peak_stress, f.peak_strain, f.residual_stress, static_cast<double>(f.fragments),
                                 f.largest_fragment_share});
    EXPECT_GT(run.system().breaks().size(), 100u);
    results.push_back(values);
  }
  omp_set_num_threads(1);
  EXPECT_EQ(results[0], results[1]);
}

TEST(DemPeerScene, SlidingFccIsIndependentOfTheThreadCount) {
  PeerSceneSpec spec = peer_scene_spec(PeerLattice::kFaceCentredCubic);
  spec.cells_x = spec.cells_y = 10;
  spec.cells_z = 11;
  std::vector<Vec3> positions[3];
  for (int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    PeerScene scene = make_peer_scene(spec);
    for (int k = 0; k < 150; ++k) scene.system->step();
    positions[threads - 1] = scene.system->particles().position;
  }
  omp_set_num_threads(1);
  for (int threads : {2, 3}) {
    ASSERT_EQ(positions[0].size(), positions[threads - 1].size());
    for (std::size_t k = 0; k < positions[0].size(); ++k) {
      ASSERT_EQ(positions[0][k].x, positions[threads - 1][k].x);
      ASSERT_EQ(positions[0][k].z, positions[threads - 1][k].z);
    }
  }
}
#endif

}  // namespace
}  // namespace demfem::dem
