#pragma once
// Parallel bond (Potyondy & Cundall 2004 as PFC5+ "linearpbond" defines it; dem-model.md §1.2,
// §1.3, §1.4, §1.5): a cemented disc of radius R̄ between two spheres carrying force and moment,
// accumulated incrementally from a force-free reference state, and breaking in tension or shear.
#include <algorithm>
#include <cstdint>
#include <string>
#include <type_traits>

#include "demfem/common/error.hpp"
#include "demfem/dem/laws/contact_motion.hpp"

namespace demfem::dem {

struct ParallelBondParams {
  double young_modulus = 2e6;        ///< Ē* (Pa): k̄_n = Ē* / L
  double stiffness_ratio = 1.0;      ///< κ̄* = k̄_n / k̄_s
  double tensile_strength = 40e7;    ///< σ̄_c (Pa)
  double cohesion = 50e7;            ///< c̄ (Pa)
  double friction_angle = 0.0;       ///< φ̄ (degrees)
  double radius_multiplier = 1.0;    ///< λ: R̄ = λ min(R1, R2)
  double moment_contribution = 1.0;  ///< β̄ in [0, 1]

  void validate() const {
    require_positive("bond_young_modulus", young_modulus);
    require_positive("bond_stiffness_ratio", stiffness_ratio);
    require_positive("bond_tensile_strength", tensile_strength);
    require_positive("bond_cohesion", cohesion);
    require_non_negative("bond_friction_angle", friction_angle);
    if (friction_angle >= 90.0) throw InputError("bond_friction_angle must be below 90 degrees");
    require_positive("bond_radius_multiplier", radius_multiplier);
    require_non_negative("bond_moment_contribution", moment_contribution);
    if (moment_contribution > 1.0) throw InputError("bond_moment_contribution must lie in [0, 1]");
  }
};

/// Cross-section and stiffnesses of one bond, fixed at creation.
template <class T>
struct BondSectionT {
  T radius = 0;         ///< R̄
  T area = 0;           ///< Ā = pi R̄^2
  T inertia = 0;        ///< Ī = pi R̄^4 / 4
  T polar_inertia = 0;  ///< J̄ = pi R̄^4 / 2
  T kn = 0, ks = 0;     ///< k̄_n = Ē*/L, k̄_s = k̄_n/κ̄* (stress per length)
  // Factors of the stress check, kept so the step loop divides nothing: 1/Ā, R̄/Ī, R̄/J̄.
  T inverse_area = 0, bending_stress_factor = 0, twist_stress_factor = 0;

  T normal_stiffness() const { return kn * area; }          ///< N/m
  T shear_stiffness() const { return ks * area; }           ///< N/m
  T twist_stiffness() const { return ks * polar_inertia; }  ///< N m/rad
  T bending_stiffness() const { return kn * inertia; }      ///< N m/rad
};
using BondSection = BondSectionT<double>;

/// Section of a bond whose contact area has radius a with stiffness length L (dem-model.md §1.2-§1.3):
/// R̄ = λ a, k̄_n = Ē*/L, k̄_s = k̄_n/κ̄*. Ball-ball PFC takes a = min(R1, R2); a bond on a neck of the solid
/// takes the neck's area (meshing/solid_network.hpp). The engine stores a and L and derives the section
/// every step, which moves fewer bytes than loading it.
template <class T>
BondSectionT<T> make_bond_section(const ParallelBondParams& p, const T& area_radius, const T& length) {
  BondSectionT<T> b;
  b.radius = p.radius_multiplier * area_radius;
  b.area = kPi * b.radius * b.radius;
  b.inertia = 0.25 * b.area * b.radius * b.radius;
  b.polar_inertia = 2.0 * b.inertia;
  // Two reciprocals instead of five divisions, the slowest vector operations of the packed force pass:
  // 1/Ā = 1/(pi R̄^2), R̄/Ī = 4/(pi R̄^3), R̄/J̄ = 2/(pi R̄^3).
  const T inverse_radius = 1.0 / b.radius;
  b.inverse_area = (1.0 / kPi) * inverse_radius * inverse_radius;
  b.bending_stress_factor = 4.0 * b.inverse_area * inverse_radius;
  b.twist_stress_factor = 2.0 * b.inverse_area * inverse_radius;
  b.kn = p.young_modulus * (1.0 / length);
  b.ks = b.kn * (1.0 / p.stiffness_ratio);
  return b;
}

/// Per-bond history on piece 2: F̄_n (compression positive), F̄_s, M̄_t (about the normal), M̄_b.
template <class T>
struct BondHistoryT {
  T normal_force = 0;
  Vec3T<T> shear_force;
  T twist_moment = 0;
  Vec3T<T> bending_moment;
};
using BondHistory = BondHistoryT<double>;

template <class T>
struct BondLoadT {
  Vec3T<T> force;   ///< F̄ on piece 2
  Vec3T<T> moment;  ///< M̄ on piece 2
};

/// Incremental update (P&C04 eqs. 3-4; dem-model.md §1.4):
///   F̄_n -= k̄_n Ā Δδ_n,  F̄_s -= k̄_s Ā Δδ_s,  M̄_t -= k̄_s J̄ Δθ_t,  M̄_b -= k̄_n Ī Δθ_b.
template <class T>
BondLoadT<T> parallel_bond_step(const BondSectionT<T>& b, BondHistoryT<T>& h, const ContactMotionT<T>& m) {
  h.normal_force -= b.normal_stiffness() * m.normal_increment();
  h.shear_force = carry_into_contact_plane(h.shear_force, m) - b.shear_stiffness() * m.shear_increment();
  h.twist_moment -= b.twist_stiffness() * m.twist_increment();
  h.bending_moment = carry_into_contact_plane(h.bending_moment, m) - b.bending_stiffness() * m.bending_increment();
  return {h.normal_force * m.normal + h.shear_force, h.twist_moment * m.normal + h.bending_moment};
}

/// Strength limits in the form the per-step check uses (tan φ̄ evaluated once, not per bond and step).
struct BondStrength {
  double tensile = 0, cohesion = 0, tan_friction = 0, moment_contribution = 1;

  explicit BondStrength(const ParallelBondParams& p)
      : tensile(p.tensile_strength),
        cohesion(p.cohesion),
        tan_friction(std::tan(p.friction_angle * 3.14159265358979323846 / 180.0)),
        moment_contribution(p.moment_contribution) {}
};

/// Peak stresses at the bond periphery and the current shear strength (dem-model.md §1.5):
///   σ̄ = -F̄_n/Ā + β̄ |M̄_b| R̄/Ī,   τ̄ = |F̄_s|/Ā + β̄ |M̄_t| R̄/J̄,
///   τ̄_c = c̄ - σ tan φ̄ with σ = -F̄_n/Ā (tension positive) capped at σ̄_c.
struct BondStress {
  double tensile = 0;
  double shear = 0;
  double shear_strength = 0;
};

inline BondStress parallel_bond_stress(const BondStrength& p, const BondSection& b, const BondHistory& h) {
  const double mean_tension = -h.normal_force / b.area;
  BondStress s;
  s.tensile = mean_tension + p.moment_contribution * norm(h.bending_moment) * b.radius / b.inertia;
  s.shear =
      norm(h.shear_force) / b.area + p.moment_contribution * std::abs(h.twist_moment) * b.radius / b.polar_inertia;
  s.shear_strength = p.cohesion - std::min(mean_tension, p.tensile) * p.tan_friction;
  return s;
}

/// PFC pb_state values: 0 never bonded, 1 broken in tension, 2 broken in shear, 3 intact.
enum class BondState : std::uint8_t { kNone = 0, kBrokenTension = 1, kBrokenShear = 2, kIntact = 3 };

/// Which lanes fail (dem-model.md §1.5): in tension when σ̄ >= σ̄_c, else in shear when τ̄ >= τ̄_c, decided
/// without square roots for the step loop: with σ̄ = a + c |M̄_b| the test σ̄ >= σ̄_c is
/// c^2 |M̄_b|^2 >= (σ̄_c - a)^2 when σ̄_c > a, and likewise for τ̄ = |F̄_s|/Ā + d |M̄_t| against τ̄_c.
template <class Mask>
struct BondFailure {
  Mask tension, shear;  ///< shear only where not tension
};

template <class T>
auto parallel_bond_failure(const BondStrength& p, const BondSectionT<T>& b, const BondHistoryT<T>& h) {
  const T mean_tension = -h.normal_force * b.inverse_area;
  const T tensile_margin = p.tensile - mean_tension;
  const T bending = p.moment_contribution * b.bending_stress_factor;
  const auto tension =
      (tensile_margin <= 0.0) || (bending * bending * norm2(h.bending_moment) >= tensile_margin * tensile_margin);
  const T shear_margin = p.cohesion - lane_min(mean_tension, T(p.tensile)) * p.tan_friction -
                         p.moment_contribution * lane_abs(h.twist_moment) * b.twist_stress_factor;
  const auto shear =
      !tension && ((shear_margin <= 0.0) || (norm2(h.shear_force) >= shear_margin * shear_margin * b.area * b.area));
  return BondFailure<std::decay_t<decltype(shear)>>{tension, shear};
}

/// The state a bond leaves this step in.
inline BondState parallel_bond_verdict(const BondStrength& p, const BondSection& b, const BondHistory& h) {
  const BondFailure<bool> failure = parallel_bond_failure(p, b, h);
  return failure.tension ? BondState::kBrokenTension : failure.shear ? BondState::kBrokenShear : BondState::kIntact;
}

inline double parallel_bond_energy(const BondSection& b, const BondHistory& h) {
  return 0.5 *
         (h.normal_force * h.normal_force / b.normal_stiffness() + norm2(h.shear_force) / b.shear_stiffness() +
          h.twist_moment * h.twist_moment / b.twist_stiffness() + norm2(h.bending_moment) / b.bending_stiffness());
}

}  // namespace demfem::dem
