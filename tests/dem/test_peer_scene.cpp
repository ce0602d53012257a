// The peer scene cross-check (dem-peer-scene.md): under uniaxial strain the SC lattice is a bundle of
// identical spring-dashpot chains; LAMMPS and LIGGGHTS agree on 61.71927 N at step 2000.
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

}  // namespace
}  // namespace demfem::dem
