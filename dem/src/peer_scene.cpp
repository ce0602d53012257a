#include "demfem/dem/peer_scene.hpp"

#include <cmath>

#include "demfem/common/error.hpp"

namespace demfem::dem {

PeerSceneSpec peer_scene_spec(PeerLattice lattice, bool bonded) {
  PeerSceneSpec spec;
  spec.lattice = lattice;
  spec.bonded = bonded;
  if (lattice == PeerLattice::kFaceCentredCubic) {
    spec.cells_x = 22, spec.cells_y = 22, spec.cells_z = 21;
    // The peers' 5e-6 s is 1.9x the engine's estimate for FCC (12 tangential dashpots on I = 0.4 m R^2: 2.66e-6
    // s). The estimate is conservative: at 5e-6 s (dem_bench fcc N peer-dt, beyond the estimate) the scene ran
    // 20,000 steps without blowing up, as the peers do; the bonded FCC blew up at step 116. The engine keeps its
    // estimate (a uniform factor is not safe, see bench/dem/stable_step.sh), so FCC runs at its own step; it
    // is a throughput scene, not a force check.
    spec.time_step = 0.0;
  }
  // Bonded, every neighbour holds a bond plus its linear group (twice the contact's stiffness) and the bond's
  // bending and twist springs: the limit falls to about 2.5e-6 s (FCC) and 4.5e-6 s (SC), below the peers'
  // 5e-6 s, so the bonded scene runs at the engine's own step whatever the lattice.
  if (bonded) spec.time_step = 0.0;
  return spec;
}

PeerScene make_peer_scene(const PeerSceneSpec& spec) {
  if (spec.cells_x < 1 || spec.cells_y < 1 || spec.cells_z < 2)
    throw InputError("peer scene needs at least 1 x 1 x 2 cells");
  const double contact_distance = spec.spacing_factor * 2.0 * spec.radius;
  const bool fcc = spec.lattice == PeerLattice::kFaceCentredCubic;
  // SC: lattice constant = contact distance; FCC: nearest neighbours along face diagonals, a = sqrt(2) d.
  const double a = fcc ? std::sqrt(2.0) * contact_distance : contact_distance;
  std::vector<Vec3> basis = {{0, 0, 0}};
  if (fcc) basis = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::vector<Sphere> spheres;
  for (int k = 0; k < spec.cells_z; ++k)
    for (int j = 0; j < spec.cells_y; ++j)
      for (int i = 0; i < spec.cells_x; ++i)
        for (const Vec3& b : basis)
          spheres.push_back({(i + b.x + 0.25) * a, (j + b.y + 0.25) * a, (k + b.z) * a + spec.radius, spec.radius});
  double top_z = 0;
  for (const Sphere& s : spheres) top_z = std::max(top_z, s.z);

  EngineParams params;
  // k_n = k_t = E pi R^2 / (2R) = 3141.59 N/m, mu, beta; Coulomb limit on spring + dashpot as the peers do.
  params.contact.of<LinearContactLaw>() = {2e6, 1.0, 0.577, 0.5, 0.5, true};
  if (spec.hertz) {
    // bench/dem/peer_sc_hertz.liggghts: E = 5e7 Pa, nu = 0.25, mu = 0.577 and restitution e = 0.5, whose
    // damping ratio is beta = -ln e / sqrt(ln^2 e + pi^2) (hertz_mindlin.hpp). The tangent stiffness at the
    // scene's overlaps (2 to about 20 micrometres) spans 1.7 to 5.3 kN/m, around the linear scene's 3.1 kN/m.
    params.contact.select(HertzMindlinLaw::kName);
    HertzMindlinParams& hertz = params.contact.of<HertzMindlinLaw>();
    const double log_restitution = std::log(0.5);
    hertz.young_modulus = 5e7;
    hertz.poisson_ratio = 0.25;
    hertz.friction = 0.577;
    hertz.damping_ratio = -log_restitution / std::sqrt(log_restitution * log_restitution + kPi * kPi);
  }
  params.contact_reference_gap = 0.0;  // contact while the spheres overlap
  params.stiffness_length = StiffnessLength::kRadiusSum;
  params.density = 2700;
  params.time_step = spec.time_step;
  params.time_step_beyond_estimate = spec.time_step_beyond_estimate;
  params.skin = spec.skin;
  // Bonded: params.bond and params.bonded_linear keep their Table 1 defaults. Table 1's bond gap (0.1) is in
  // voxels, i.e. 0.1 x the smallest radius of a sphere model; here the same 0.1 R bonds every lattice
  // neighbour (gap -0.002 R) and no second neighbour (gap 0.83 R in either lattice).
  if (spec.bonded) params.bond_gap = 0.1 * spec.radius;
  Periodicity periodic;
  periodic.periodic[0] = periodic.periodic[1] = true;
  periodic.length[0] = spec.cells_x * a;
  periodic.length[1] = spec.cells_y * a;

  PeerScene scene;
  scene.system = std::make_unique<DemSystem>(params, spheres, periodic);
  for (std::size_t k = 0; k < spheres.size(); ++k) {
    if (spheres[k].z == spec.radius) {
      scene.system->prescribe_velocity(k, {});
      scene.bottom_platen.push_back(k);
    } else if (spheres[k].z == top_z) {
      scene.system->prescribe_velocity(k, {0, 0, -spec.platen_speed});
      scene.top_platen.push_back(k);
    }
  }
  if (spec.bonded) scene.system->bond_initial_contacts();
  scene.system->initialize();
  return scene;
}

double top_platen_force(const PeerScene& scene) {
  double force = 0;
  for (std::size_t k : scene.top_platen) force += scene.system->particles().force[k].z;
  return force;
}

}  // namespace demfem::dem
