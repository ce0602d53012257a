// DemSystem's time step and integrator: the stable step estimate, the velocity-Verlet step with its blow-up
// checks, and the energies.
#include "demfem/dem/system.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "demfem/common/error.hpp"

namespace demfem::dem {

// Stable step of the central-difference scheme per body and degree of freedom (dem-model.md §1.7):
// f * sqrt(M / K), with K the summed stiffness acting on the body (translation: N/m, rotation: N m/rad
// including tangential springs x lever arm^2), and f = sqrt(1 + zeta^2) - zeta the viscous correction for
// that degree of freedom's own damping ratio zeta = C / (2 sqrt(M K)), C the summed dashpots. Using the
// per-body ratio rather than the contact's beta matters for rotation: the tangential dashpots act on
// I = 0.4 m R^2 through R^2 and make rotation far more damped (and the explicit step shorter) than
// translation. K includes at least one wall contact per sphere, so an isolated sphere is covered too.
void DemSystem::sphere_stable_limits(std::vector<double>& translation_limit, std::vector<double>& rotation_limit) const {
  const Particles& p = particles_;
  const std::size_t n = p.size();
  using Dof = DofLoad;
  std::vector<Dof>& translation = translation_load_;
  std::vector<Dof>& rotation = rotation_load_;
  translation.assign(n, Dof{});
  rotation.assign(n, Dof{});
  // arm2: the squared distance from the centre to the contact point. On the line of centres only the shear
  // springs turn the sphere; off it (off_line) the normal ones do too.
  const auto add = [&](std::size_t k, const ContactStiffness& s, double bond_kt, double bond_kr, double arm2,
                       bool off_line) {
    translation[k].stiffness += std::max(s.kn, s.ks) + bond_kt;
    translation[k].damping += std::max(s.cn, s.cs);
    rotation[k].stiffness += ((off_line ? std::max(s.kn, s.ks) : s.ks) + bond_kt) * arm2 + bond_kr;
    rotation[k].damping += (off_line ? std::max(s.cn, s.cs) : s.cs) * arm2;
  };
  const auto radius2 = [&](std::size_t k) { return p.radius[k] * p.radius[k]; };
  for (std::size_t k = 0; k < bonds_.size(); ++k) {
    const Bond b = bond_record(k);
    const bool intact = b.state == BondState::kIntact;
    const double kt = intact ? std::max(b.section.normal_stiffness(), b.section.shear_stiffness()) : 0.0;
    const double kr = intact ? std::max(b.section.bending_stiffness(), b.section.twist_stiffness()) : 0.0;
    // A bond off the line of centres (Bond::contact_offset) turns its spheres with the offset as lever too.
    const double gap = norm(branch(b.pair)) - p.radius[b.pair.i] - p.radius[b.pair.j];
    const double along_i = p.radius[b.pair.i] + 0.5 * gap + b.arm_shift, along_j = p.radius[b.pair.j] + 0.5 * gap - b.arm_shift;
    const double offset2 = norm2(b.contact_offset);
    const bool off_line = offset2 > 0.0;
    const ContactStiffness linear = LinearContactLaw::stiffness(params_.bonded_linear, b.linear, 0.0);
    add(b.pair.i, linear, kt, kr, off_line ? std::max(radius2(b.pair.i), along_i * along_i + offset2) : radius2(b.pair.i), off_line);
    add(b.pair.j, linear, kt, kr, off_line ? std::max(radius2(b.pair.j), along_j * along_j + offset2) : radius2(b.pair.j), off_line);
  }
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    if (!contacts_.active[k]) continue;
    const Contact c = contact_record(k);
    add(c.pair.i, c.stiffness, 0, 0, radius2(c.pair.i), false), add(c.pair.j, c.stiffness, 0, 0, radius2(c.pair.j), false);
  }
  for (const WallContact& c : wall_contacts_) {
    if (!c.active) continue;
    const ContactStiffness s = wall_stiffness(c, c.reference_gap - wall_gap(c));
    if (!c.tied) {
      add(c.particle, s, 0, 0, radius2(c.particle), false);
      continue;
    }
    const BondSection tie = tie_section(c);
    add(c.particle, s, tie.normal_stiffness(), tie.bending_stiffness(),
        c.stiffness_length * c.stiffness_length + norm2(c.contact_offset), true);
  }
  const auto limit_of = [](double inertia, const Dof& dof) {
    const double zeta = dof.damping / (2.0 * std::sqrt(inertia * dof.stiffness));
    return (std::sqrt(1.0 + zeta * zeta) - zeta) * std::sqrt(inertia / dof.stiffness);
  };
  translation_limit.assign(n, std::numeric_limits<double>::infinity());
  rotation_limit.assign(n, std::numeric_limits<double>::infinity());
  for (std::size_t k = 0; k < n; ++k) {
    if (p.prescribed[k]) continue;
    // The floor: the sphere on a wall at no overlap (a = L = R, DESIGN.md §4; a Hertz contact at its
    // stable_step_overlap).
    WallContact on_wall;
    on_wall.particle = static_cast<std::int32_t>(k);
    on_wall.area_radius = on_wall.stiffness_length = p.radius[k];
    const ContactStiffness wall = wall_stiffness(on_wall, 0.0);
    const double arm2 = p.radius[k] * p.radius[k];
    const Dof t = translation[k].stiffness > std::max(wall.kn, wall.ks)
                      ? translation[k]
                      : Dof{std::max(wall.kn, wall.ks), std::max(wall.cn, wall.cs)};
    const Dof r = rotation[k].stiffness > wall.ks * arm2 ? rotation[k] : Dof{wall.ks * arm2, wall.cs * arm2};
    translation_limit[k] = limit_of(p.mass[k], t);
    rotation_limit[k] = limit_of(p.inertia[k], r);
  }
}

double DemSystem::stable_limit() const {
  std::vector<double> translation, rotation;
  sphere_stable_limits(translation, rotation);
  double limit = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < translation.size(); ++k) limit = std::min({limit, translation[k], rotation[k]});
  return limit;
}

// Density scaling by the stable step (EngineParams::density_scaling_quantile): a sphere whose translation or
// rotation limits the step below the quantile's sphere gets the mass or moment of inertia that brings that limit
// up to it. The limit f sqrt(M / K) grows at least as sqrt(M) (the damping correction f grows as M does, its
// ratio C / (2 sqrt(M K)) falling), so scaling M by (target / limit)^2 reaches the target; but a heavier sphere
// also raises the dashpots of its contacts (c = 2 beta sqrt(m_c k)), which shortens its neighbours' damped limits,
// so the pass is repeated on the spheres still below the target (a few passes; each raises fewer).
void DemSystem::scale_masses_to_step_quantile(double quantile) {
  constexpr int kPasses = 4;
  std::vector<double> translation, rotation;
  sphere_stable_limits(translation, rotation);
  std::vector<double> limits;
  for (std::size_t k = 0; k < translation.size(); ++k)
    if (!particles_.prescribed[k]) limits.push_back(std::min(translation[k], rotation[k]));
  if (limits.empty()) return;
  const auto at = limits.begin() + static_cast<std::ptrdiff_t>(quantile * static_cast<double>(limits.size() - 1));
  std::nth_element(limits.begin(), at, limits.end());
  const double target = *at;
  Particles& p = particles_;
  const auto raise = [target](double limit, double& mass_or_inertia, double& inverse) {
    if (!(limit < target)) return false;
    mass_or_inertia *= (target / limit) * (target / limit);
    inverse = 1.0 / mass_or_inertia;
    return true;
  };
  for (int pass = 0; pass < kPasses; ++pass) {
    if (pass > 0) sphere_stable_limits(translation, rotation);
    bool raised = false;
    for (std::size_t k = 0; k < translation.size(); ++k) {
      if (p.prescribed[k]) continue;
      raised |= raise(translation[k], p.mass[k], p.inv_mass[k]);
      raised |= raise(rotation[k], p.inertia[k], p.inv_inertia[k]);
    }
    if (!raised) return;
  }
}

void DemSystem::initialize() {
  rebuild_neighbours();
  compute_forces(0.0, false);
  if (params_.density_scaling_quantile > 0.0) scale_masses_to_step_quantile(params_.density_scaling_quantile);
  stable_dt_ = smallest_stable_dt_ = stable_limit();
  if (!std::isfinite(stable_dt_) && params_.time_step == 0.0)
    throw InputError("every sphere moves prescribed: give time_step, there is no stable limit to derive it from");
  if (params_.time_step > 0.0) {
    if (params_.time_step > stable_dt_ && !params_.time_step_beyond_estimate)
      throw InputError(
          fmt::format("time_step {:.6g} exceeds the stable limit {:.6g} (stiffest contact, lightest sphere, "
                      "damping correction)",
                      params_.time_step, stable_dt_));
    dt_ = params_.time_step;
  } else {
    dt_ = params_.time_step_safety * stable_dt_;
  }
  initialized_ = true;
}

void DemSystem::set_linear_dashpots(bool on) {
  if (on == linear_dashpots_) return;
  LinearContactParams& bonded = params_.bonded_linear;
  LinearContactParams& wall = params_.contact.of<LinearContactLaw>();
  if (!on)
    dashpot_ratios_ = {bonded.normal_damping_ratio, bonded.shear_damping_ratio, wall.normal_damping_ratio, wall.shear_damping_ratio};
  bonded.normal_damping_ratio = on ? dashpot_ratios_[0] : 0.0;
  bonded.shear_damping_ratio = on ? dashpot_ratios_[1] : 0.0;
  wall.normal_damping_ratio = on ? dashpot_ratios_[2] : 0.0;
  wall.shear_damping_ratio = on ? dashpot_ratios_[3] : 0.0;
  linear_dashpots_ = on;
}

void DemSystem::retime() {
  stable_dt_ = stable_limit();
  if (params_.time_step == 0.0) dt_ = params_.time_step_safety * stable_dt_;
}

void DemSystem::step() {
  if (!initialized_) throw InputError("DemSystem::step called before initialize");
  Particles& p = particles_;
  const double dt = dt_, half = 0.5 * dt_;
  const auto n_i = static_cast<std::int64_t>(p.size());
  double max_shift2 = 0.0, max_move2 = 0.0;
  int non_finite = 0;
#pragma omp parallel for schedule(static) reduction(max                      \
                                                    : max_shift2, max_move2) \
    reduction(|                                                              \
              : non_finite) if (n_i >= kParallelThreshold)
  for (std::int64_t k = 0; k < n_i; ++k) {
    if (!p.prescribed[k]) {
      p.velocity[k] += (half * p.inv_mass[k]) * p.force[k];
      p.angular_velocity[k] += (half * p.inv_inertia[k]) * p.torque[k];
      p.rotation[k] += dt * p.angular_velocity[k];
    }
    const Vec3 move = dt * p.velocity[k];
    p.position[k] += move;
    const double move2 = norm2(move);
    const double shift2 = norm2(p.position[k] - reference_positions_[k]);
    non_finite |= !std::isfinite(move2 + shift2);
    max_move2 = std::max(max_move2, move2);
    max_shift2 = std::max(max_shift2, shift2);
    begin_sphere_loads(static_cast<std::size_t>(k));  // the force pass below reads the drifted state
  }
  if (non_finite) throw RunError(fmt::format("blow-up at step {}: a sphere reached a non-finite state", step_ + 1));
  const double blowup_move = 0.5 * min_radius_;
  if (max_move2 > blowup_move * blowup_move)
    throw RunError(
        fmt::format("blow-up at step {} (t = {:.6g}): a sphere moved {:.3g} in one step, more than half the "
                    "smallest radius; check the parameters or reduce time_step",
                    step_ + 1, time_, std::sqrt(max_move2)));
  double max_wall_shift = 0.0;
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    walls_[w].point += dt * walls_[w].velocity;
    max_wall_shift = std::max(max_wall_shift, norm(walls_[w].point - reference_wall_points_[w]));
  }
  time_ += dt;
  ++step_;
  // Pairs approach by at most twice the largest displacement, sphere and wall by their sum: within the
  // skin every pair that can touch before the next rebuild is already in the lists.
  const double max_shift = std::sqrt(max_shift2);
  if (2.0 * max_shift > skin_ || max_shift + max_wall_shift > skin_) rebuild_neighbours();
  if (compute_forces(dt, true)) throw RunError(fmt::format("blow-up at step {}: non-finite velocity", step_));
}

void DemSystem::stop_motion() {
  Particles& p = particles_;
  for (std::size_t k = 0; k < p.size(); ++k)
    if (!p.prescribed[k]) p.velocity[k] = {}, p.angular_velocity[k] = {};
}

double DemSystem::kinetic_energy() const {
  const Particles& p = particles_;
  double e = 0;
  for (std::size_t k = 0; k < p.size(); ++k)
    if (!p.prescribed[k]) e += 0.5 * (p.mass[k] * norm2(p.velocity[k]) + p.inertia[k] * norm2(p.angular_velocity[k]));
  return e;
}

double DemSystem::elastic_energy() const {
  const Particles& p = particles_;
  double e = 0;
  for (std::size_t k = 0; k < bonds_.size(); ++k) {
    const Bond b = bond_record(k);
    const double gap = norm(branch(b.pair)) - p.radius[b.pair.i] - p.radius[b.pair.j];
    const double overlap = std::max(0.0, b.reference_gap - gap);
    e += LinearContactLaw::energy(params_.bonded_linear, b.linear, overlap, b.linear_history);
    if (b.state == BondState::kIntact) e += parallel_bond_energy(b.section, b.history);
  }
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    if (!contacts_.active[k]) continue;
    const Contact c = contact_record(k);
    const double gap = norm(branch(c.pair)) - p.radius[c.pair.i] - p.radius[c.pair.j];
    e += contact_energy(contact_shape(c.pair, c.stiffness_length), std::max(0.0, params_.contact_reference_gap - gap),
                        c.history);
  }
  for (const WallContact& c : wall_contacts_) {
    if (!c.active) continue;
    const double overlap = std::max(0.0, c.reference_gap - wall_gap(c));
    if (!c.tied) {
      e += contact_energy(wall_shape(c), overlap, c.history);
      continue;
    }
    const BondSection tie = tie_section(c);
    e += LinearContactLaw::energy(params_.bonded_linear, tie_springs(c), overlap, c.history);
    e += 0.5 * (c.tie_normal_force * c.tie_normal_force / tie.normal_stiffness() +
                norm2(c.bending_moment) / tie.bending_stiffness());
  }
  return e;
}

}  // namespace demfem::dem
