// Bonds on the necks of the solid (bond_rule = solid_neck, issue 13): a block cut from voxels compresses as the
// solid does, bonds act at their facets, spheres that share solid without a neck never touch, plate faces are
// tied, and the quasi-static records are equilibria.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "demfem/dem/compression.hpp"
#include "demfem/meshing/image.hpp"
#include "demfem/meshing/solid_network.hpp"
#include "demfem/meshing/sphere_model.hpp"

namespace demfem::dem {
namespace {

/// A sphere model of an all-solid block with its network, compressed between plates on its faces.
CompressionRequest voxel_block_request(std::int64_t nx, std::int64_t ny, std::int64_t nz, BondRule rule) {
  meshing::VoxelImage block = meshing::make_image({nx, ny, nz});
  std::fill(block.data.begin(), block.data.end(), 1);
  meshing::SphereModelParams params;
  params.eps = 1.0, params.r_max = 3.5, params.r_min = 1.0;
  CompressionRequest r;
  r.spheres = meshing::to_spheres(block, meshing::build_sphere_model(block, params).kept);
  r.network = meshing::solid_network(block, meshing::partition_solid(block, r.spheres));
  r.params.engine.bond_rule = rule;
  r.params.compression.bottom_wall = 0.0;
  r.params.compression.top_wall = double(nz);
  r.target_strain = 0.01;
  r.record_strains = {0.005};
  return r;
}

/// Largest |u_z - u_z(affine)| of the sphere centres over the plate's travel.
double departure_from_affine(const CompressionRun& run, double height) {
  const Particles& p = run.system().particles();
  const double strain = run.strain();
  double worst = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const double u = p.position[k].z - p.initial_position[k].z;
    worst = std::max(worst, std::abs(u + strain * p.initial_position[k].z));
  }
  return worst / (strain * height);
}

TEST(SolidNeck, BlockCutFromVoxelsCompressesAsTheSolid) {
  // Under frictionless plates a homogeneous block takes the uniform strain: with bonds on the solid's necks
  // (each of its shared area, acting at the facet, and the faces tied to the plates) every sphere centre follows
  // it; the bonded material in compression is bond + linear group, so E_eff = E_b + E_l (the rigid-body-spring
  // network with k_s = k_n carries the uniform strain exactly). The paper's pi min(R)^2 bonds of the same
  // spheres do neither: overlap counts the solid many times over, unevenly, and the small face spheres lag.
  const CompressionRequest neck = voxel_block_request(12, 12, 24, BondRule::kSolidNeck);
  CompressionRun run(neck);
  ASSERT_TRUE(run.run());
  const double departure = departure_from_affine(run, 24);
  EXPECT_LT(departure, 0.03);
  const EngineParams& e = neck.params.engine;
  const double modulus = run.summary()["modulus"]["value"];
  EXPECT_NEAR(modulus / (e.bond.young_modulus + e.bonded_linear.young_modulus), 1.0, 0.08);
  CompressionRequest gap = voxel_block_request(12, 12, 24, BondRule::kSurfaceGap);
  gap.params.compression.bottom_wall = gap.params.compression.top_wall = std::numeric_limits<double>::quiet_NaN();
  CompressionRun pfc(gap);
  ASSERT_TRUE(pfc.run());
  EXPECT_GT(departure_from_affine(pfc, 24), 2.0 * departure);
}

TEST(SolidNeck, BondsActAtTheirFacetsAndSpheresWithoutANeckNeverTouch) {
  // Three overlapping spheres in a row; the solid joins 0-1 and 1-2 but not 0-2 (sphere 1 lies between), which
  // overlap by 0.2 and would press on each other at once as a contact: they are kept apart instead.
  const std::vector<Sphere> spheres = {{0, 0, 1, 1.6}, {0, 0, 2.5, 1.6}, {0, 0, 4, 1.6}};
  EngineParams params;
  DemSystem s(params, spheres);
  s.bond_necks({{0, 1, 2.0, {1.5, -0.5, 1.75}}, {1, 2, 2.0, {0, 0, 3.25}}});
  ASSERT_EQ(s.bonds().size(), 2u);
  const Bond b = s.bond_record(0);
  EXPECT_NEAR(b.area_radius, std::sqrt(2.0 / M_PI), 1e-15);
  EXPECT_NEAR(b.contact_offset.x, 1.5, 1e-15);
  EXPECT_NEAR(b.contact_offset.y, -0.5, 1e-15);
  EXPECT_NEAR(b.contact_offset.z, 0.0, 1e-15);
  EXPECT_NEAR(b.arm_shift, 0.0, 1e-15);  // the facet lies at the middle of the overlap, z = 1.75
  // Sphere 0 reaches out to the facet: its inertia is 0.4 m a^2 with a^2 = 0.75^2 + 1.5^2 + 0.5^2, above its own
  // 0.4 m r^2; sphere 2, whose facet lies on the line of centres, keeps its own.
  const Particles& p = s.particles();
  EXPECT_NEAR(p.inertia[0], 0.4 * p.mass[0] * 3.0625, 1e-12 * p.inertia[0]);
  EXPECT_NEAR(p.inertia[2], 0.4 * p.mass[2] * 1.6 * 1.6, 1e-12 * p.inertia[2]);
  EXPECT_EQ(p.mass[0], p.mass[2]);
  s.initialize();
  for (int step = 0; step < 200; ++step) {
    s.particles().velocity[0] = {0, 0, 0.01};  // pushed toward sphere 2
    s.step();
  }
  for (const Contact& c : s.contacts()) EXPECT_FALSE(c.active && c.pair.i == 0 && c.pair.j == 2);
  EXPECT_EQ(s.counts().contacts, 0u);
}

TEST(SolidNeck, APlateFaceIsTiedToItsPlate) {
  // A sphere tied to the bottom wall with 4 voxel faces of area at a centroid off its axis: lifted, it is pulled
  // back (the tie carries tension, the linear contact does not), and tilted, it is turned back.
  EngineParams params;
  DemSystem s(params, {{1, 1, 1.5, 1.5}});
  s.add_wall({{0, 0, 0}, {0, 0, 1}, {}});
  s.add_plate_face(0, 0, 4.0, {1.5, 1, 0});
  s.initialize();
  ASSERT_EQ(s.wall_contacts().size(), 1u);
  EXPECT_TRUE(s.wall_contacts()[0].tied);
  EXPECT_NEAR(s.wall_contacts()[0].contact_offset.x, 0.5, 1e-15);
  s.particles().velocity[0] = {0, 0, 0.01};
  s.particles().angular_velocity[0] = {0.02, 0, 0};
  for (int step = 0; step < 5; ++step) s.step();
  EXPECT_GT(s.particles().position[0].z, 1.5);
  EXPECT_LT(s.particles().force[0].z, 0.0);   // pulled back toward the plate
  EXPECT_LT(s.particles().torque[0].x, 0.0);  // the tilt is resisted
  EXPECT_GT(s.elastic_energy(), 0.0);
}

TEST(SolidNeck, HeldRecordsAreEquilibria) {
  // The plate stops at every record strain until the sample is at rest (record_hold): the recorded state is the
  // static one, the same as under loading slow enough to be static all along, and the modulus comes from those
  // states. A bonded lattice without sliding contacts has one equilibrium per strain.
  CompressionRequest held = voxel_block_request(8, 8, 16, BondRule::kSolidNeck);
  held.record_strains = {0.0025, 0.005, 0.0075};
  held.control_points = {{4, 4, 12}, {2, 6, 4}, {7.5, 0.5, 8}};
  CompressionRun run(held);
  ASSERT_TRUE(run.run());
  ASSERT_EQ(run.record_states().size(), 4u);
  for (const RecordState& r : run.record_states()) {
    EXPECT_TRUE(r.converged) << r.strain;
    EXPECT_GT(r.hold_steps, 0) << r.strain;
    EXPECT_LE(r.motion, held.params.compression.hold_tolerance);
  }
  CompressionRequest slow = held;
  slow.params.compression.record_hold = false;
  slow.params.compression.loading_transit_times = 400;
  CompressionRun reference(slow);
  ASSERT_TRUE(reference.run());
  ASSERT_EQ(run.point_records().size(), reference.point_records().size());
  for (std::size_t k = 0; k < run.point_records().size(); ++k) {
    const double a = run.point_records()[k].displacement.z, b = reference.point_records()[k].displacement.z;
    EXPECT_NEAR(a, b, 0.03 * std::abs(b) + 1e-6) << "record " << k;
  }
  EXPECT_NEAR(run.summary()["modulus"]["value"].get<double>() / reference.summary()["modulus"]["value"].get<double>(), 1.0, 0.02);
  EXPECT_EQ(run.summary()["records_not_in_equilibrium"], 0);
}

TEST(SolidNeck, DensityScalingToTheMedianStepKeepsTheHeldRecords) {
  // density_scaling_quantile = 0.5: the spheres whose stable step lies below the median sphere's weigh (or turn)
  // as much as it takes to reach it, the others keep their mass and inertia; the step is then the median's, and the
  // held records, which are equilibria, stay where they were.
  CompressionRequest base_request = voxel_block_request(8, 8, 16, BondRule::kSolidNeck);
  base_request.record_strains = {0.0025, 0.005, 0.0075};
  base_request.control_points = {{4, 4, 12}, {2, 6, 4}, {7.5, 0.5, 8}};
  CompressionRequest scaled_request = base_request;
  scaled_request.params.engine.density_scaling_quantile = 0.5;
  CompressionRun base(base_request), scaled(scaled_request);
  const Particles &light = base.system().particles(), &heavy = scaled.system().particles();
  std::size_t unchanged = 0;
  for (std::size_t k = 0; k < light.size(); ++k) {
    EXPECT_GE(heavy.mass[k], light.mass[k]) << k;
    EXPECT_GE(heavy.inertia[k], light.inertia[k]) << k;
    if (heavy.mass[k] == light.mass[k] && heavy.inertia[k] == light.inertia[k]) ++unchanged;
  }
  EXPECT_GE(2 * unchanged, light.size()) << "only spheres below the median are scaled";
  EXPECT_LT(unchanged, light.size());
  std::vector<double> translation, rotation, limits;
  base.system().sphere_stable_limits(translation, rotation);
  for (std::size_t k = 0; k < translation.size(); ++k) limits.push_back(std::min(translation[k], rotation[k]));
  std::nth_element(limits.begin(), limits.begin() + static_cast<std::ptrdiff_t>(limits.size() - 1) / 2, limits.end());
  const double median = limits[(limits.size() - 1) / 2];
  EXPECT_GT(median, 1.5 * base.system().stable_time_step()) << "the block's spheres should differ in stable step";
  // A heavier sphere also raises the dashpots of its contacts, which shortens its neighbours' damped limits: the
  // scaling repeats its pass until no sphere is left below the median.
  EXPECT_NEAR(scaled.system().stable_time_step() / median, 1.0, 0.01);
  ASSERT_TRUE(base.run());
  ASSERT_TRUE(scaled.run());
  EXPECT_LT(scaled.system().step_count(), base.system().step_count());
  EXPECT_EQ(scaled.summary()["records_not_in_equilibrium"], 0);
  ASSERT_EQ(base.point_records().size(), scaled.point_records().size());
  for (std::size_t k = 0; k < base.point_records().size(); ++k) {
    const double a = scaled.point_records()[k].displacement.z, b = base.point_records()[k].displacement.z;
    EXPECT_NEAR(a, b, 0.01 * std::abs(b) + 1e-6) << "record " << k;
  }
  EXPECT_NEAR(scaled.summary()["modulus"]["value"].get<double>() / base.summary()["modulus"]["value"].get<double>(), 1.0, 0.005);
}

TEST(SolidNeck, TheRuleNeedsItsNetwork) {
  CompressionRequest r = voxel_block_request(4, 4, 4, BondRule::kSolidNeck);
  r.network = {};
  try {
    CompressionRun run(r);
    ADD_FAILURE() << "accepted a solid_neck run without its network";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("needs the bond network"), std::string::npos) << e.what();
  }
  r = voxel_block_request(4, 4, 4, BondRule::kSolidNeck);
  r.network.necks.front().area = -1;
  EXPECT_THROW(CompressionRun run(r), InputError);
}

}  // namespace
}  // namespace demfem::dem
