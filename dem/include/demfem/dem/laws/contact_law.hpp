#pragma once
// What a contact law is to the engine (issue 15): the force pass, the wall contacts, the stable time step,
// the elastic energy, the checkpoint, the loading rate and the parameter keys are written against this, so a
// new law is one header and one entry in contact_laws.hpp.
//
// A law L provides
//   L::kName                      the value of the `contact_law` key that selects it
//   L::Params                     its parameters, with validate(prefix) and L::fields(), whose keys in the
//                                 `[dem]` table are L::kKeyPrefix + "_" + the field's key
//   L::Springs<T>                 what a contact's force law needs besides its overlap, derived (never stored)
//                                 from the contact's shape: L::springs(params, ContactShapeT<T>)
//   L::step(params, springs, overlap, ContactHistoryT<T>&, ContactMotionT<T>)
//                                 one step: the force on piece 2, the history advanced; T is double or a pack
//   L::stiffness(params, springs, overlap)   tangent stiffnesses and dashpots (ContactStiffness) for the
//                                 stable step (dem-model.md §1.7)
//   L::energy(params, springs, overlap, history)   strain energy stored in the contact
//   L::wave_modulus(params)       the modulus that sets the P-wave speed of the loading rate (DESIGN.md §4)
// The per-contact history every law keeps is the shear force (ContactHistoryT), stored by the engine in the
// contact plane and carried with it (contact_motion.hpp).
#include <string>
#include <vector>

#include "demfem/dem/laws/contact_motion.hpp"
#include "demfem/dem/vec3.hpp"

namespace demfem::dem {

/// The geometry and inertia of one contact a law's springs follow from. Sphere-sphere: the area radius a is
/// min(R1, R2), the effective radius R* = R1 R2 / (R1 + R2), the contact mass m1 m2 / (m1 + m2); sphere-wall:
/// a = R* = R and the sphere's mass. L is the stiffness length the engine fixed when the contact engaged.
template <class T>
struct ContactShapeT {
  T area_radius = 0;
  T stiffness_length = 1;
  T effective_radius = 0;
  T contact_mass = 0;
};
using ContactShape = ContactShapeT<double>;

/// Per-contact history: the shear force F_s on piece 2, in the current contact plane.
template <class T>
struct ContactHistoryT {
  Vec3T<T> shear_force;
};
using ContactHistory = ContactHistoryT<double>;

/// Tangent stiffnesses (N/m) and dashpot coefficients (N s/m) of one contact at its overlap.
struct ContactStiffness {
  double kn = 0, ks = 0;
  double cn = 0, cs = 0;
};

/// One numeric parameter of a law: its key after the law's prefix, and whether it is a modulus (every modulus
/// scales by one factor in the validation's modulus calibration).
template <class Params>
struct LawField {
  const char* key;
  double Params::*member;
  bool modulus = false;
};

}  // namespace demfem::dem
