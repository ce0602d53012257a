#pragma once
// The DEM peer scene of docs/research/dem-peer-scene.md: an SC or FCC lattice of equal spheres,
// periodic in x and y, squeezed between a fixed bottom layer and a top layer moving down, with the
// unbonded linear spring-dashpot + Coulomb contact (or Hertz-Mindlin), or (bonded) with a parallel bond on
// every initial lattice contact. Used by the cross-check test and by bench/ (dem_peer.sh, dem_bonded.sh).
#include <cstddef>
#include <memory>
#include <vector>

#include "demfem/dem/system.hpp"

namespace demfem::dem {

enum class PeerLattice { kSimpleCubic, kFaceCentredCubic };

struct PeerSceneSpec {
  PeerLattice lattice = PeerLattice::kSimpleCubic;
  int cells_x = 34, cells_y = 34, cells_z = 35;  ///< SC: spheres per axis; FCC: unit cells (22 x 22 x 21)
  double radius = 1.0e-3;
  double spacing_factor = 0.999;  ///< nearest-neighbour distance / 2R
  double platen_speed = 0.05;
  double time_step = 5e-6;  ///< 0: the engine's automatic step
  bool time_step_beyond_estimate = false;  ///< EngineParams::time_step_beyond_estimate (stability studies)
  double skin = 2e-4;
  /// Parallel bonds (Table 1 defaults) on every initial lattice contact, the scene Yade's CohFrict runs in
  /// bench/dem/yade_bonded_fcc.py; false: the peers' unbonded contact law.
  bool bonded = false;
  /// The unbonded contact: the peers' linear spring-dashpot, or Hertz-Mindlin with the materials of
  /// bench/dem/peer_sc_hertz.liggghts (LIGGGHTS `model hertz tangential history`).
  bool hertz = false;
};

/// The benchmark's published sizes: SC 34 x 34 x 35 spheres, FCC 22 x 22 x 21 unit cells; `bonded` as in
/// PeerSceneSpec (then the time step is the engine's own, see peer_scene.cpp).
PeerSceneSpec peer_scene_spec(PeerLattice lattice, bool bonded = false);

struct PeerScene {
  std::unique_ptr<DemSystem> system;
  std::vector<std::size_t> top_platen, bottom_platen;
};

/// Builds and initialises the scene (contact parameters of dem-peer-scene.md).
PeerScene make_peer_scene(const PeerSceneSpec& spec);

/// Sum of the z-forces on the top-platen spheres (the peers' reported quantity).
double top_platen_force(const PeerScene& scene);

}  // namespace demfem::dem
