#pragma once
// Hertz-Mindlin contact law (contact_law.hpp): Hertz's normal force on two elastic spheres, Mindlin's no-slip
// tangential stiffness applied incrementally with a Coulomb cap, and viscous dashpots on the tangent
// stiffnesses. The closed forms (Johnson, Contact Mechanics, 1985, §4.2 and §7.2), for an overlap delta and
// the effective radius R* (R1 R2 / (R1 + R2); a wall: the sphere's radius):
//   F_n = 4/3 E* sqrt(R*) delta^1.5,     k_n = dF_n/d delta = 2 E* sqrt(R* delta),
//   k_s = 8 G* sqrt(R* delta),           F_s <- F_s - k_s Delta delta_s, |F_s| <= mu F_n,
//   c = 2 sqrt(5/6) beta sqrt(k m_c) on each tangent stiffness,
// with E* and G* of two spheres (and a wall) of one material:
//   1/E* = 2 (1 - nu^2) / E,   1/G* = 4 (2 - nu)(1 + nu) / E.
// beta relates to a restitution coefficient e by beta = -ln e / sqrt(ln^2 e + pi^2); with these dashpots the
// law is LIGGGHTS's `model hertz tangential history` (Tsuji et al. 1992 damping) for normal motion. Its
// tangential spring is incremental (PFC's hertz model, Mindlin-Deresiewicz without the unloading correction),
// where LIGGGHTS multiplies an accumulated shear displacement by the current k_s.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "demfem/common/error.hpp"
#include "demfem/dem/laws/contact_law.hpp"
#include "demfem/dem/laws/contact_motion.hpp"

namespace demfem::dem {

struct HertzMindlinParams {
  double young_modulus = 2e6;  ///< E of the spheres' (and walls') material, Pa
  double poisson_ratio = 0.25;  ///< nu
  double friction = 0.0;       ///< mu: Coulomb limit |F_s| <= mu F_n
  double damping_ratio = 0.5;  ///< beta of c = 2 sqrt(5/6) beta sqrt(k m_c), normal and tangential
  /// Hertz contacts stiffen as they press in: the stable step is estimated at the overlap of each contact, but
  /// at least at this fraction of its effective radius (and a sphere with no contact at that overlap on a wall),
  /// so that a contact just touching does not leave the step unbounded.
  double stable_step_overlap = 0.01;

  void validate(const std::string& prefix) const {
    require_positive(prefix + "_young_modulus", young_modulus);
    if (!(poisson_ratio > -1.0 && poisson_ratio < 0.5))
      throw InputError(prefix + "_poisson_ratio must lie in (-1, 0.5)");
    require_non_negative(prefix + "_friction", friction);
    require_non_negative(prefix + "_damping_ratio", damping_ratio);
    require_positive(prefix + "_stable_step_overlap", stable_step_overlap);
  }
  double effective_modulus() const { return young_modulus / (2.0 * (1.0 - poisson_ratio * poisson_ratio)); }
  double effective_shear_modulus() const {
    return young_modulus / (4.0 * (2.0 - poisson_ratio) * (1.0 + poisson_ratio));
  }
};

struct HertzMindlinLaw {
  static constexpr const char* kName = "hertz_mindlin";
  static constexpr const char* kKeyPrefix = "hertz";
  using Params = HertzMindlinParams;
  /// A Hertz contact's springs depend on its overlap: what it keeps is R* and m_c.
  template <class T>
  struct Springs {
    T effective_radius = 0;
    T contact_mass = 0;
  };

  static std::vector<LawField<Params>> fields() {
    return {{"young_modulus", &Params::young_modulus, true},
            {"poisson_ratio", &Params::poisson_ratio},
            {"friction", &Params::friction},
            {"damping_ratio", &Params::damping_ratio},
            {"stable_step_overlap", &Params::stable_step_overlap}};
  }
  template <class T>
  static Springs<T> springs(const Params&, const ContactShapeT<T>& shape) {
    return {shape.effective_radius, shape.contact_mass};
  }

  template <class T>
  static Vec3T<T> step(const Params& p, const Springs<T>& s, const T& overlap, ContactHistoryT<T>& h,
                       const ContactMotionT<T>& m) {
    const T depth = select(overlap > 0.0, overlap, T(0.0));
    const T contact_radius = lane_sqrt(s.effective_radius * depth);  // the radius of the contact circle
    const T normal_stiffness = (2.0 * p.effective_modulus()) * contact_radius;
    const T shear_stiffness = (8.0 * p.effective_shear_modulus()) * contact_radius;
    const T normal_force = (2.0 / 3.0) * normal_stiffness * depth;
    const double dashpot = 2.0 * std::sqrt(5.0 / 6.0) * p.damping_ratio;
    const T normal_dashpot = -(dashpot * lane_sqrt(normal_stiffness * s.contact_mass)) * m.normal_velocity;
    const Vec3T<T> shear_dashpot = -(dashpot * lane_sqrt(shear_stiffness * s.contact_mass)) * m.shear_velocity;
    Vec3T<T> shear = carry_into_contact_plane(h.shear_force, m) - (shear_stiffness * m.dt) * m.shear_velocity;
    const T limit = p.friction * normal_force;
    shear = select(limit > 0.0, shear, Vec3T<T>{});
    const T shear2 = norm2(shear);
    const auto slips = shear2 > limit * limit;
    if (lane_any(slips)) shear = select(slips, shear * (limit / lane_sqrt(shear2)), shear);
    h.shear_force = shear;
    return (normal_force + normal_dashpot) * m.normal + shear + shear_dashpot;
  }

  static ContactStiffness stiffness(const Params& p, const Springs<double>& s, double overlap) {
    const double depth = std::max(overlap, p.stable_step_overlap * s.effective_radius);
    const double contact_radius = std::sqrt(s.effective_radius * depth);
    const double kn = 2.0 * p.effective_modulus() * contact_radius;
    const double ks = 8.0 * p.effective_shear_modulus() * contact_radius;
    const double dashpot = 2.0 * std::sqrt(5.0 / 6.0) * p.damping_ratio;
    return {kn, ks, dashpot * std::sqrt(kn * s.contact_mass), dashpot * std::sqrt(ks * s.contact_mass)};
  }
  /// 8/15 E* sqrt(R*) delta^2.5 in the normal spring, |F_s|^2 / (2 k_s) in the tangential one.
  static double energy(const Params& p, const Springs<double>& s, double overlap, const ContactHistory& h) {
    if (overlap <= 0.0) return 0.0;
    const double contact_radius = std::sqrt(s.effective_radius * overlap);
    const double ks = 8.0 * p.effective_shear_modulus() * contact_radius;
    return 8.0 / 15.0 * p.effective_modulus() * contact_radius * overlap * overlap + 0.5 * norm2(h.shear_force) / ks;
  }
  static double wave_modulus(const Params& p) { return p.young_modulus; }
};

}  // namespace demfem::dem
