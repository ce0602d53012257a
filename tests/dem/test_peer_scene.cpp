// The peer scene cross-check (dem-peer-scene.md): under uniaxial strain the SC lattice is a bundle of
// identical spring-dashpot chains; LAMMPS and LIGGGHTS agree on 61.71927 N at step 2000. The bonded FCC
// scene (Yade CohFrict's scene in bench/dem_bonded.sh) must bond exactly the lattice contacts.
#include <gtest/gtest.h>

#include "demfem/dem/peer_scene.hpp"

namespace demfem::dem {
namespace {

TEST(DemPeerScene, SimpleCubicMatchesLammpsTopPlatenForce) {
  PeerScene scene = make_peer_scene(peer_scene_spec(PeerLattice::kSimpleCubic));
  ASSERT_EQ(scene.system->particles().size(), 40460u);
  ASSERT_EQ(scene.system->counts().contacts, 120224u);  // every lattice neighbour starts in contact
  for (int s = 0; s < 500; ++s) scene.system->step();
  EXPECT_NEAR(top_platen_force(scene), 18.15858, 18.15858 * 1e-5);  // LAMMPS 18.1585804, Yade 18.15858 at step 500
  for (int s = 500; s < 2000; ++s) scene.system->step();
  EXPECT_NEAR(top_platen_force(scene), 61.71927, 61.71927 * 1e-4);
}

// The same scene with Hertz-Mindlin contacts against LIGGGHTS 3.8.0 (`model hertz tangential history`,
// bench/dem/peer_sc_hertz.liggghts, run here): 11.8929398 N at step 500, 60.5484614 N at 2000. (At step 0
// LIGGGHTS's platen has not yet been given its speed, so its 2.5995328 N is the Hertz springs' alone.)
TEST(DemPeerScene, SimpleCubicHertzMindlinMatchesLiggghtsTopPlatenForce) {
  PeerSceneSpec spec = peer_scene_spec(PeerLattice::kSimpleCubic);
  spec.hertz = true;
  PeerScene scene = make_peer_scene(spec);
  ASSERT_EQ(scene.system->counts().contacts, 120224u);
  for (int s = 0; s < 500; ++s) scene.system->step();
  EXPECT_NEAR(top_platen_force(scene), 11.8929398, 11.8929398 * 1e-5);
  for (int s = 500; s < 2000; ++s) scene.system->step();
  EXPECT_NEAR(top_platen_force(scene), 60.5484614, 60.5484614 * 1e-5);
}

/// Lattice contacts of an FCC block of nx x ny x nz unit cells, periodic in x and y, bounded in z: 2 nz
/// (001) layers of 2 nx ny spheres, each sphere with 4 neighbours in its layer and 4 in each adjacent
/// layer, so 2 nz x 4 nx ny in-layer pairs and (2 nz - 1) x 8 nx ny between layers.
std::size_t fcc_periodic_xy_contacts(std::size_t nx, std::size_t ny, std::size_t nz) { return nx * ny * (24 * nz - 8); }

TEST(DemPeerScene, BondedFccBondsEveryLatticeContactOfThePublishedSize) {
  const PeerScene scene = make_peer_scene(peer_scene_spec(PeerLattice::kFaceCentredCubic, true));
  ASSERT_EQ(scene.system->particles().size(), 40656u);
  EXPECT_EQ(fcc_periodic_xy_contacts(22, 22, 21), 240064u);  // dem-peer-scene.md
  const InteractionCounts counts = scene.system->counts();
  EXPECT_EQ(counts.bonds_intact, 240064u);  // Yade's CohFrict run bonds the same 240,064 interactions
  EXPECT_EQ(counts.contacts, 0u);           // second neighbours (gap 0.83 R) lie beyond bond gap and skin
}

TEST(DemPeerScene, BondedFccSmallBlockBondsTheClosedFormCountAndKeepsItsBonds) {
  PeerSceneSpec spec = peer_scene_spec(PeerLattice::kFaceCentredCubic, true);
  spec.cells_x = spec.cells_y = spec.cells_z = 4;
  PeerScene scene = make_peer_scene(spec);
  const std::size_t expected = fcc_periodic_xy_contacts(4, 4, 4);
  ASSERT_EQ(scene.system->particles().size(), 4u * 4 * 4 * 4);
  ASSERT_EQ(scene.system->bonds().size(), expected);
  std::size_t periodic_images = 0;
  for (const Bond& b : scene.system->bonds()) {
    EXPECT_EQ(b.state, BondState::kIntact);
    // Every bond is a nearest neighbour at the lattice's 0.1 % overlap, through a periodic image or not.
    EXPECT_NEAR(norm(scene.system->branch(b.pair)), spec.spacing_factor * 2.0 * spec.radius, 1e-12);
    periodic_images += b.pair.shift_x != 0 || b.pair.shift_y != 0;
  }
  EXPECT_GT(periodic_images, 0u);
  // The peers' 5e-6 s is above the bonded limit, so the scene runs at the engine's own step.
  EXPECT_LT(scene.system->stable_time_step(), 5e-6);
  for (int s = 0; s < 200; ++s) scene.system->step();
  const InteractionCounts counts = scene.system->counts();
  EXPECT_EQ(counts.bonds_intact, expected);
  EXPECT_EQ(counts.bonds_broken, 0u);
  EXPECT_TRUE(scene.system->breaks().empty());
  EXPECT_EQ(counts.contacts, 0u);
  EXPECT_GT(top_platen_force(scene), 0.0);  // the bonded block pushes back on the descending top layer
}

}  // namespace
}  // namespace demfem::dem
