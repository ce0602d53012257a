#pragma once
// Linear contact model with Coulomb slip and viscous dashpots (PFC5+ "linear", dem-model.md §1.3,
// §1.4): the sphere-wall contact, every contact created during loading, and the linear group of a
// parallel-bonded contact (which it keeps after the bond breaks).
#include <cmath>
#include <string>

#include "demfem/common/error.hpp"
#include "demfem/dem/laws/contact_law.hpp"
#include "demfem/dem/laws/contact_motion.hpp"

namespace demfem::dem {

struct LinearContactParams {
  double young_modulus = 2e6;         ///< E (Pa): k_n = E A / L with A = pi a^2 (make_linear_springs)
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
template <class T>
struct LinearSpringsT {
  T kn = 0, ks = 0;  ///< N/m
  T cn = 0, cs = 0;  ///< N s/m
};
using LinearSprings = LinearSpringsT<double>;

/// Deformability form k_n = E pi a^2 / L (dem-model.md §1.3; a = min radius, or R for a wall, or the radius
/// of a solid neck's or plate face's area; L = the stiffness length chosen by the engine), k_s = k_n / k*, and
/// the dashpots
/// c = 2 beta sqrt(m_c k) with m_c the contact's reduced mass (dem-model.md §1.4).
template <class T>
LinearSpringsT<T> make_linear_springs(const LinearContactParams& p, const T& area_radius, const T& length,
                                      const T& contact_mass) {
  LinearSpringsT<T> s;
  // One reciprocal and one root: sqrt(m_c k_s) = sqrt(m_c k_n) / sqrt(k*).
  const double inverse_ratio = 1.0 / p.stiffness_ratio;
  s.kn = (p.young_modulus * kPi) * area_radius * area_radius * (1.0 / length);
  s.ks = s.kn * inverse_ratio;
  const T root = lane_sqrt(contact_mass * s.kn);
  s.cn = (2.0 * p.normal_damping_ratio) * root;
  s.cs = (2.0 * p.shear_damping_ratio * std::sqrt(inverse_ratio)) * root;
  return s;
}

/// Viscous dashpots F^d = -c_n v_n n - c_s v_s on piece 2 (PFC dp_mode 0, dem-model.md §1.4); they act
/// while the linear part is active and, for a bonded contact, while the bond is intact.
template <class T>
Vec3T<T> linear_dashpot_force(const LinearSpringsT<T>& s, const ContactMotionT<T>& m) {
  return (-s.cn * m.normal_velocity) * m.normal - s.cs * m.shear_velocity;
}

/// One step of the linear model while it is active (surface gap <= reference gap); returns F^l + F^d on
/// piece 2:
///   F_n^l = k_n * overlap with overlap = g_ref - g_c >= 0 (absolute mode, no tension),
///   F_s^l <- F_s^l - k_s Delta delta_s, capped at mu F_n^l (slip),
///   F^d = -c_n v_n n - c_s v_s (full dashpots, PFC dp_mode 0)          [dem-model.md §1.4]
/// With slip_limits_total_force the cap applies to F_s^l + F_s^d and uses |F_n^l + F_n^d|, and the stored
/// spring force is reset so that spring + dashpot equals the capped force (the peers' convention).
/// The slip branch is a per-lane select: lanes that do not slip keep their trial force bit for bit.
template <class T>
Vec3T<T> linear_contact_step(const LinearContactParams& p, const LinearSpringsT<T>& s, const T& overlap,
                             ContactHistoryT<T>& h, const ContactMotionT<T>& m) {
  const T normal_force = select(overlap > 0.0, s.kn * overlap, T(0.0));
  Vec3T<T> shear = carry_into_contact_plane(h.shear_force, m) - (s.ks * m.dt) * m.shear_velocity;
  const T normal_dashpot = -s.cn * m.normal_velocity;
  const Vec3T<T> shear_dashpot = -s.cs * m.shear_velocity;
  if (p.slip_limits_total_force) {
    const T limit = p.friction * lane_abs(normal_force + normal_dashpot);
    const Vec3T<T> total = shear + shear_dashpot;
    const T total2 = norm2(total);
    const auto slips = total2 > limit * limit;
    if (lane_any(slips)) shear = select(slips, total * (limit / lane_sqrt(total2)) - shear_dashpot, shear);
  } else {
    // Without a Coulomb limit (mu = 0, or no normal force) the spring keeps no shear; otherwise the division
    // and root of the cap run only for a pack in which some lane slips, which is rare.
    const T limit = p.friction * normal_force;
    shear = select(limit > 0.0, shear, Vec3T<T>{});
    const T shear2 = norm2(shear);
    const auto slips = shear2 > limit * limit;  // never where the shear was just cleared
    if (lane_any(slips)) shear = select(slips, shear * (limit / lane_sqrt(shear2)), shear);
  }
  h.shear_force = shear;
  return (normal_force + normal_dashpot) * m.normal + shear + shear_dashpot;
}

/// Strain energy stored in the linear springs.
inline double linear_contact_energy(const LinearSprings& s, double normal_force, const ContactHistory& h) {
  double e = 0;
  if (s.kn > 0) e += 0.5 * normal_force * normal_force / s.kn;
  if (s.ks > 0) e += 0.5 * norm2(h.shear_force) / s.ks;
  return e;
}

/// The linear law as a contact law (contact_law.hpp): k_n = E pi a^2 / L, constant in the overlap.
struct LinearContactLaw {
  static constexpr const char* kName = "linear";
  static constexpr const char* kKeyPrefix = "contact";
  using Params = LinearContactParams;
  template <class T>
  using Springs = LinearSpringsT<T>;

  static std::vector<LawField<Params>> fields() {
    return {{"young_modulus", &Params::young_modulus, true},
            {"stiffness_ratio", &Params::stiffness_ratio},
            {"friction", &Params::friction}};
  }
  template <class T>
  static Springs<T> springs(const Params& p, const ContactShapeT<T>& shape) {
    return make_linear_springs(p, shape.area_radius, shape.stiffness_length, shape.contact_mass);
  }
  template <class T>
  static Vec3T<T> step(const Params& p, const Springs<T>& s, const T& overlap, ContactHistoryT<T>& h,
                       const ContactMotionT<T>& m) {
    return linear_contact_step(p, s, overlap, h, m);
  }
  static ContactStiffness stiffness(const Params&, const LinearSprings& s, double /*overlap*/) {
    return {s.kn, s.ks, s.cn, s.cs};
  }
  static double energy(const Params&, const LinearSprings& s, double overlap, const ContactHistory& h) {
    return linear_contact_energy(s, s.kn * overlap, h);
  }
  static double wave_modulus(const Params& p) { return p.young_modulus; }
};

}  // namespace demfem::dem
