// DemSystem: set-up, walls, the bond and contact records, and the bonds a model starts with (DESIGN.md §4).
// The neighbour grid is in neighbours.cpp, the force pass in force_pass.cpp, the time step and the integrator
// in integrator.cpp, the checkpoint in checkpoint.cpp.
#include "demfem/dem/system.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "demfem/common/error.hpp"

namespace demfem::dem {

DemSystem::DemSystem(const EngineParams& params, const std::vector<Sphere>& spheres, const Periodicity& periodicity)
    : params_(params), periodicity_(periodicity) {
  params_.validate();
  if (spheres.empty()) throw InputError("the sphere model holds no spheres");
  if (spheres.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() / 4))
    throw InputError("too many spheres for 32-bit indices");
  for (int a = 0; a < 2; ++a)
    if (periodicity_.periodic[a]) {
      require_finite("periodic lower bound", periodicity_.lower[a]);
      require_positive("periodic length", periodicity_.length[a]);
    }
  const std::size_t n = spheres.size();
  Particles& p = particles_;
  p.position.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Sphere& s = spheres[k];
    for (double v : {s.x, s.y, s.z})
      if (!std::isfinite(v)) throw InputError(fmt::format("sphere {} has a non-finite coordinate", k));
    if (!(s.r > 0) || !std::isfinite(s.r))
      throw InputError(fmt::format("sphere {} has radius {}, not positive", k, s.r));
    p.position[k] = {s.x, s.y, s.z};
    p.radius.push_back(s.r);
    const double mass_radius = std::max(s.r, params_.min_mass_radius);  // density scaling (parameters.hpp)
    const double mass = params_.mass_scale * params_.density * 4.0 / 3.0 * kPi * mass_radius * mass_radius * mass_radius;
    p.mass.push_back(mass);
    p.inertia.push_back(0.4 * mass * mass_radius * mass_radius);
    p.inv_mass.push_back(1.0 / mass);
    p.inv_inertia.push_back(1.0 / p.inertia.back());
  }
  p.initial_position = p.position;
  p.velocity.assign(n, Vec3{});
  p.angular_velocity.assign(n, Vec3{});
  p.rotation.assign(n, Vec3{});
  p.force.assign(n, Vec3{});
  p.torque.assign(n, Vec3{});
  load_sums_.resize(n);
  sphere_state_.resize(n);
  p.prescribed.assign(n, 0);
  min_radius_ = *std::min_element(p.radius.begin(), p.radius.end());
  double mean_radius = 0;
  for (double r : p.radius) mean_radius += r;
  mean_radius /= static_cast<double>(n);
  skin_ = params_.skin > 0 ? params_.skin : 0.2 * mean_radius;
  max_range_ = params_.contact_reference_gap;
}

void DemSystem::add_wall(const Wall& wall) {
  if (initialized_) throw InputError("walls must be added before the system is initialised");
  for (double v : {wall.point.x, wall.point.y, wall.point.z, wall.normal.x, wall.normal.y, wall.normal.z,
                   wall.velocity.x, wall.velocity.y, wall.velocity.z})
    require_finite("wall coordinate", v);
  const double length = norm(wall.normal);
  if (!(length > 0)) throw InputError("wall normal must not be zero");
  Wall w = wall;
  w.normal = wall.normal * (1.0 / length);
  for (const Wall& other : walls_)
    if (dot(other.normal, w.normal) < -0.999999 && !(dot(w.point - other.point, other.normal) > 0.0))
      throw InputError(fmt::format("walls overlap: the wall through ({}, {}, {}) lies behind the opposite wall",
                                   w.point.x, w.point.y, w.point.z));
  for (std::size_t k = 0; k < particles_.size(); ++k)
    if (!(dot(particles_.position[k] - w.point, w.normal) > 0.0))
      throw InputError(fmt::format("sphere {} has its centre behind the wall through ({}, {}, {})", k, w.point.x,
                                   w.point.y, w.point.z));
  walls_.push_back(w);
  wall_forces_.push_back({});
}

void DemSystem::prescribe_velocity(std::size_t particle, const Vec3& velocity) {
  particles_.prescribed.at(particle) = 1;
  particles_.velocity[particle] = velocity;
  particles_.angular_velocity[particle] = {};
}

void BondColumns::set(std::size_t b, const Bond& bond) {
  pair[b] = bond.pair;
  state[b] = bond.state;
  values(b, reference_gap) = bond.reference_gap;
  values(b, stiffness_length) = bond.stiffness_length;
  values(b, area_radius) = bond.area_radius;
  values(b, arm_shift) = bond.arm_shift;
  values.set(b, contact_offset, bond.contact_offset);
  values.set(b, normal, bond.normal);
  values.set(b, linear_shear_force, bond.linear_history.shear_force);
  values(b, normal_force) = bond.history.normal_force, values(b, twist_moment) = bond.history.twist_moment;
  values.set(b, shear_force, bond.history.shear_force);
  values.set(b, bending_moment, bond.history.bending_moment);
}

Bond DemSystem::bond_record(std::size_t b) const {
  const BlockTable<BondColumns::kWidth>& v = bonds_.values;
  Bond bond;
  bond.pair = bonds_.pair[b];
  bond.state = bonds_.state[b];
  bond.reference_gap = v(b, BondColumns::reference_gap);
  bond.stiffness_length = v(b, BondColumns::stiffness_length);
  bond.area_radius = v(b, BondColumns::area_radius);
  bond.arm_shift = v(b, BondColumns::arm_shift);
  bond.contact_offset = v.get(b, BondColumns::contact_offset);
  bond.normal = v.get(b, BondColumns::normal);
  bond.linear = make_linear_springs(params_.bonded_linear, bond.area_radius, bond.stiffness_length,
                                    contact_mass(bond.pair.i, bond.pair.j));
  bond.linear_history.shear_force = v.get(b, BondColumns::linear_shear_force);
  bond.section = make_bond_section(params_.bond, bond.area_radius, bond.stiffness_length);
  bond.history = {v(b, BondColumns::normal_force), v.get(b, BondColumns::shear_force),
                  v(b, BondColumns::twist_moment), v.get(b, BondColumns::bending_moment)};
  return bond;
}

void ContactColumns::set(std::size_t c, const Contact& contact) {
  pair[c] = contact.pair;
  active[c] = contact.active;
  values(c, stiffness_length) = contact.stiffness_length;
  values.set(c, normal, contact.normal);
  values.set(c, shear_force, contact.history.shear_force);
}

Contact DemSystem::contact_record(std::size_t c) const {
  const BlockTable<ContactColumns::kWidth>& v = contacts_.values;
  Contact contact;
  contact.pair = contacts_.pair[c];
  contact.active = contacts_.active[c];
  contact.stiffness_length = v(c, ContactColumns::stiffness_length);
  contact.normal = v.get(c, ContactColumns::normal);
  contact.history.shear_force = v.get(c, ContactColumns::shear_force);
  if (contact.active) {
    const PairKey& key = contact.pair;
    const double gap = norm(branch(key)) - particles_.radius[key.i] - particles_.radius[key.j];
    contact.stiffness = contact_stiffness(contact, params_.contact_reference_gap - gap);
  }
  return contact;
}

ContactShape DemSystem::contact_shape(const PairKey& key, double stiffness_length) const {
  const double ri = particles_.radius[key.i], rj = particles_.radius[key.j];
  return {std::min(ri, rj), stiffness_length, ri * rj / (ri + rj), contact_mass(key.i, key.j)};
}

ContactShape DemSystem::wall_shape(const WallContact& contact) const {
  const auto k = static_cast<std::size_t>(contact.particle);
  return {contact.area_radius, contact.stiffness_length, particles_.radius[k], particles_.mass[k]};
}

double DemSystem::wall_gap(const WallContact& contact) const {
  const Wall& wall = walls_[contact.wall];
  const auto k = static_cast<std::size_t>(contact.particle);
  return dot(particles_.position[k] - wall.point, wall.normal) - particles_.radius[k];
}

ContactStiffness DemSystem::contact_stiffness(const Contact& contact, double overlap) const {
  return params_.contact.visit([&](auto law, const auto& law_params) {
    using Law = decltype(law);
    return Law::stiffness(law_params, Law::springs(law_params, contact_shape(contact.pair, contact.stiffness_length)),
                          overlap);
  });
}

ContactStiffness DemSystem::wall_stiffness(const WallContact& contact, double overlap) const {
  // A plate tie: the bonded linear group, whatever the contact law (force_pass.cpp, wall_contact_force).
  if (contact.tied) return LinearContactLaw::stiffness(params_.bonded_linear, tie_springs(contact), overlap);
  return params_.contact.visit([&](auto law, const auto& law_params) {
    using Law = decltype(law);
    return Law::stiffness(law_params, Law::springs(law_params, wall_shape(contact)), overlap);
  });
}

double DemSystem::contact_energy(const ContactShape& shape, double overlap, const ContactHistory& history) const {
  return params_.contact.visit([&](auto law, const auto& law_params) {
    using Law = decltype(law);
    return Law::energy(law_params, Law::springs(law_params, shape), overlap, history);
  });
}

/// Records rebuilt from the engine's columns when `revision` has moved since they were made.
template <class Record, class MakeRecord>
const std::vector<Record>& refresh_records(std::vector<Record>& records, std::int64_t& made_at, std::int64_t revision,
                                           std::size_t count, MakeRecord make) {
  if (made_at != revision) {
    records.resize(count);
    for (std::size_t k = 0; k < count; ++k) records[k] = make(k);
    made_at = revision;
  }
  return records;
}

const std::vector<Bond>& DemSystem::bonds() const {
  return refresh_records(bond_records_, bond_records_revision_, revision_, bonds_.size(),
                         [this](std::size_t b) { return bond_record(b); });
}

const std::vector<Contact>& DemSystem::contacts() const {
  return refresh_records(contact_records_, contact_records_revision_, revision_, contacts_.size(),
                         [this](std::size_t c) { return contact_record(c); });
}

Vec3 DemSystem::branch(const PairKey& key) const {
  Vec3 d = particles_.position[key.j] - particles_.position[key.i];
  d.x += key.shift_x * periodicity_.length[0];
  d.y += key.shift_y * periodicity_.length[1];
  return d;
}

double DemSystem::stiffness_length(double radius_i, double radius_j, double distance) const {
  return params_.stiffness_length == StiffnessLength::kRadiusSum ? radius_i + radius_j : distance;
}

double DemSystem::contact_mass(std::size_t i, std::size_t j) const {
  const double mi = particles_.mass[i], mj = particles_.mass[j];
  return mi * mj / (mi + mj);
}


Bond DemSystem::initial_bond(const PairKey& key, double area_radius, const Vec3* centroid) const {
  const double distance = norm(branch(key));
  if (!(distance > 0)) throw InputError(fmt::format("spheres {} and {} have the same centre", key.i, key.j));
  const double ri = particles_.radius[key.i], rj = particles_.radius[key.j];
  Bond b;
  b.pair = key;
  b.reference_gap = distance - ri - rj;
  b.stiffness_length = stiffness_length(ri, rj, distance);
  b.area_radius = area_radius;
  b.normal = branch(key) * (1.0 / distance);
  if (centroid) {
    const Vec3 arm = *centroid - particles_.position[key.i];
    const double along = dot(arm, b.normal);
    b.arm_shift = along - (ri + 0.5 * b.reference_gap);
    b.contact_offset = arm - along * b.normal;
  }
  return b;
}

void DemSystem::install_bonds(const std::vector<Bond>& bonds) {
  if (initialized_) throw InputError("bonds must be installed before the system is initialised");
  bonds_.resize(bonds.size());
  for (std::size_t b = 0; b < bonds.size(); ++b) bonds_.set(b, bonds[b]);
  ++revision_;
}

void DemSystem::bond_initial_contacts() {
  std::vector<PairKey> pairs;
  collect_pairs(params_.bond_gap, pairs);
  std::vector<Bond> bonds;
  for (const PairKey& key : pairs) {
    const double ri = particles_.radius[key.i], rj = particles_.radius[key.j];
    if (norm(branch(key)) - ri - rj > params_.bond_gap) continue;
    bonds.push_back(initial_bond(key, std::min(ri, rj)));
  }
  install_bonds(bonds);
}

void DemSystem::bond_necks(const std::vector<NeckBond>& necks) {
  if (periodicity_.periodic[0] || periodicity_.periodic[1])
    throw InputError("bonds from the solid's necks need a non-periodic sample (lateral_boundary free or walls)");
  std::vector<Bond> bonds;
  for (const NeckBond& neck : necks) {
    const auto n = static_cast<std::int32_t>(particles_.size());
    if (neck.i < 0 || neck.j < 0 || neck.i >= n || neck.j >= n || neck.i == neck.j || !(neck.area > 0))
      throw InputError(fmt::format("neck ({}, {}) with area {} does not join two spheres of the {}", neck.i, neck.j, neck.area, n));
    PairKey key;
    key.i = std::min(neck.i, neck.j);
    key.j = std::max(neck.i, neck.j);
    const Vec3 centroid{neck.centroid[0], neck.centroid[1], neck.centroid[2]};
    bonds.push_back(initial_bond(key, std::sqrt(neck.area / kPi), &centroid));
  }
  std::sort(bonds.begin(), bonds.end(), [](const Bond& a, const Bond& b) { return a.pair < b.pair; });
  for (const Bond& b : bonds) {
    const double gap = b.reference_gap;
    const double along_i = particles_.radius[b.pair.i] + 0.5 * gap + b.arm_shift;
    const double along_j = particles_.radius[b.pair.j] + 0.5 * gap - b.arm_shift;
    raise_inertia_to_arm(static_cast<std::size_t>(b.pair.i), std::sqrt(along_i * along_i + norm2(b.contact_offset)));
    raise_inertia_to_arm(static_cast<std::size_t>(b.pair.j), std::sqrt(along_j * along_j + norm2(b.contact_offset)));
  }
  for (std::size_t b = 1; b < bonds.size(); ++b)
    if (bonds[b].pair == bonds[b - 1].pair)
      throw InputError(fmt::format("neck ({}, {}) is listed twice", bonds[b].pair.i, bonds[b].pair.j));
  install_bonds(bonds);
  std::vector<PairKey> near;
  collect_pairs(params_.contact_reference_gap, near);
  excluded_pairs_.clear();
  std::size_t b = 0;
  for (const PairKey& key : near) {
    if (norm(branch(key)) - particles_.radius[key.i] - particles_.radius[key.j] > params_.contact_reference_gap) continue;
    while (b < bonds.size() && bonds[b].pair < key) ++b;
    if (b < bonds.size() && bonds[b].pair == key) continue;
    excluded_pairs_.push_back(key);
  }
}

// A sphere of a solid-neck model stands for its part of the solid, which reaches out to its facets: its moment
// of inertia is at least that of a sphere of its mass reaching its farthest contact point, 0.4 m a^2. The
// contacts' forces turn it with levers up to that arm, so with the sphere's own 0.4 m r^2 the rotational
// stable step would be several times the translational one's smaller; the equilibrium the quasi-static loading
// follows does not depend on inertia (as density scaling, EngineParams::min_mass_radius).
void DemSystem::raise_inertia_to_arm(std::size_t k, double arm) {
  Particles& p = particles_;
  const double inertia = 0.4 * p.mass[k] * arm * arm;
  if (!(inertia > p.inertia[k])) return;
  p.inertia[k] = inertia;
  p.inv_inertia[k] = 1.0 / inertia;
}

void DemSystem::add_plate_face(std::size_t wall, std::size_t particle, double area, const Vec3& centroid) {
  if (initialized_) throw InputError("plate faces must be added before the system is initialised");
  if (wall >= walls_.size() || particle >= particles_.size() || !(area > 0) || !std::isfinite(area))
    throw InputError(fmt::format("plate face of sphere {} on wall {} with area {}: no such sphere or wall, or no area",
                                 particle, wall, area));
  const Wall& w = walls_[wall];
  WallContact face;
  face.wall = static_cast<std::int32_t>(wall);
  face.particle = static_cast<std::int32_t>(particle);
  face.stiffness_length = dot(particles_.position[particle] - w.point, w.normal);
  face.reference_gap = face.stiffness_length - particles_.radius[particle];
  face.area_radius = std::sqrt(area / kPi);
  face.tied = 1;
  const Vec3 foot = particles_.position[particle] - face.stiffness_length * w.normal;
  face.contact_offset = centroid - foot;
  face.contact_offset -= dot(face.contact_offset, w.normal) * w.normal;
  raise_inertia_to_arm(particle, std::sqrt(face.stiffness_length * face.stiffness_length + norm2(face.contact_offset)));
  const auto before = [](const WallContact& a, const WallContact& b) {
    return a.particle < b.particle || (a.particle == b.particle && a.wall < b.wall);
  };
  const auto at = std::lower_bound(plate_faces_.begin(), plate_faces_.end(), face, before);
  if (at != plate_faces_.end() && !before(face, *at))
    throw InputError(fmt::format("sphere {} has two plate faces on wall {}", particle, wall));
  plate_faces_.insert(at, face);
}

InteractionCounts DemSystem::counts() const {
  InteractionCounts c;
  const Particles& p = particles_;
  for (std::size_t b = 0; b < bonds_.size(); ++b) {
    if (bonds_.state[b] == BondState::kIntact) {
      ++c.bonds_intact;
    } else {
      ++c.bonds_broken;
      const PairKey& pair = bonds_.pair[b];
      const double gap = norm(branch(pair)) - p.radius[pair.i] - p.radius[pair.j];
      if (gap <= bonds_(b, BondColumns::reference_gap)) ++c.contacts;
    }
  }
  for (const std::uint8_t active : contacts_.active) c.contacts += active;
  for (const WallContact& k : wall_contacts_) c.wall_contacts += k.active;
  return c;
}

}  // namespace demfem::dem
