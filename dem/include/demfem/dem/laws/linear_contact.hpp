#pragma once
// Linear contact model with Coulomb slip and viscous dashpots (PFC5+ "linear", dem-model.md §1.3,
// §1.4): the sphere-wall contact, every contact created during loading, and the linear group of a
// parallel-bonded contact (which it keeps after the bond breaks).
#include <string>

#include "demfem/common/error.hpp"
#include "demfem/dem/laws/contact_motion.hpp"

namespace demfem::dem {

struct LinearContactParams {
  double young_modulus = 2e6;         ///< E (Pa): k_n = E A / L with A = pi min(R1,R2)^2
  double stiffness_ratio = 1.0;       ///< k* = k_n / k_s
  double friction = 0.0;              ///< mu: Coulomb limit |F_s| <= mu F_n
  double normal_damping_ratio = 0.5;  ///< beta_n: c_n = 2 beta_n sqrt(m_c k_n)
  double shear_damping_ratio = 0.5;   ///< beta_s: c_s = 2 beta_s sqrt(m_c k_s)
  /// false (PFC): the Coulomb limit mu F_n^l caps the shear spring, the dashpot acts on top.
  /// true (LAMMPS/LIGGGHTS gran/hooke/history): mu |F_n^l + F_n^d| caps spring + dashpot together.
  bool slip_limits_total_force = false;

  /// Throws InputError naming `<prefix>_<field>` for a non-finite or out-of-range value.
  void validate(const std::string& prefix) const {
    require_positive(prefix + "_young_modulus", young_modulus);
    require_positive(prefix + "_stiffness_ratio", stiffness_ratio);
    require_non_negative(prefix + "_friction", friction);
    require_non_negative("normal_damping_ratio", normal_damping_ratio);
    require_non_negative("shear_damping_ratio", shear_damping_ratio);
  }
};

/// Stiffnesses and dashpot coefficients of one contact, fixed when the contact is created.
struct LinearSprings {
  double kn = 0, ks = 0;  ///< N/m
  double cn = 0, cs = 0;  ///< N s/m
};

/// Deformability form k_n = E pi r^2 / L (dem-model.md §1.3; r = min radius, or R for a wall;
/// L = the stiffness length chosen by the engine), k_s = k_n / k*, and the dashpots
/// c = 2 beta sqrt(m_c k) with m_c the contact's reduced mass (dem-model.md §1.4).
inline LinearSprings make_linear_springs(const LinearContactParams& p, double area_radius, double length,
                                         double contact_mass) {
  constexpr double pi = 3.14159265358979323846;
  LinearSprings s;
  s.kn = p.young_modulus * pi * area_radius * area_radius / length;
  s.ks = s.kn / p.stiffness_ratio;
  s.cn = 2.0 * p.normal_damping_ratio * std::sqrt(contact_mass * s.kn);
  s.cs = 2.0 * p.shear_damping_ratio * std::sqrt(contact_mass * s.ks);
  return s;
}

/// Per-contact history: the linear shear force F_s^l on piece 2, in the current contact plane.
struct LinearHistory {
  Vec3 shear_force;
};

struct LinearContactLoad {
  double normal_force = 0;  ///< F_n^l >= 0, compression positive
  bool slipping = false;
  Vec3 force;  ///< F^l + F^d on piece 2
};

/// Viscous dashpots F^d = -c_n v_n n - c_s v_s on piece 2 (PFC dp_mode 0, dem-model.md §1.4); they act
/// while the linear part is active and, for a bonded contact, while the bond is intact.
inline Vec3 linear_dashpot_force(const LinearSprings& s, const ContactMotion& m) {
  return (-s.cn * m.normal_velocity) * m.normal - s.cs * m.shear_velocity;
}

/// One step of the linear model while it is active (surface gap <= reference gap):
///   F_n^l = k_n * overlap with overlap = g_ref - g_c >= 0 (absolute mode, no tension),
///   F_s^l <- F_s^l - k_s Delta delta_s, capped at mu F_n^l (slip),
///   F^d = -c_n v_n n - c_s v_s (full dashpots, PFC dp_mode 0)          [dem-model.md §1.4]
/// With slip_limits_total_force the cap applies to F_s^l + F_s^d and uses |F_n^l + F_n^d|, and the stored
/// spring force is reset so that spring + dashpot equals the capped force (the peers' convention).
inline LinearContactLoad linear_contact_step(const LinearContactParams& p, const LinearSprings& s, double overlap,
                                             LinearHistory& h, const ContactMotion& m) {
  LinearContactLoad load;
  load.normal_force = overlap > 0.0 ? s.kn * overlap : 0.0;
  Vec3 shear = carry_into_contact_plane(h.shear_force, m) - (s.ks * m.dt) * m.shear_velocity;
  const double normal_dashpot = -s.cn * m.normal_velocity;
  const Vec3 shear_dashpot = -s.cs * m.shear_velocity;
  if (p.slip_limits_total_force) {
    const double limit = p.friction * std::abs(load.normal_force + normal_dashpot);
    const Vec3 total = shear + shear_dashpot;
    const double total2 = norm2(total);
    if (total2 > limit * limit) {
      shear = total * (limit / std::sqrt(total2)) - shear_dashpot;
      load.slipping = true;
    }
  } else {
    const double limit = p.friction * load.normal_force;
    const double shear2 = norm2(shear);
    if (shear2 > limit * limit) {
      shear *= limit / std::sqrt(shear2);
      load.slipping = true;
    }
  }
  h.shear_force = shear;
  load.force = (load.normal_force + normal_dashpot) * m.normal + shear + shear_dashpot;
  return load;
}

/// Strain energy stored in the linear springs.
inline double linear_contact_energy(const LinearSprings& s, double normal_force, const LinearHistory& h) {
  double e = 0;
  if (s.kn > 0) e += 0.5 * normal_force * normal_force / s.kn;
  if (s.ks > 0) e += 0.5 * norm2(h.shear_force) / s.ks;
  return e;
}

}  // namespace demfem::dem
