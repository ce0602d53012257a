#pragma once
// Shared set-up of the two-sphere tests: sphere 0 at the origin, sphere 1 on the +x axis.
#include "demfem/dem/system.hpp"

namespace demfem::dem::test_support {

/// Parameters with every dashpot off, so springs can be checked in isolation.
inline EngineParams undamped_params() {
  EngineParams p;
  for (LinearContactParams* l : {&p.bonded_linear, &p.contact.of<LinearContactLaw>()})
    l->normal_damping_ratio = l->shear_damping_ratio = 0.0;
  return p;
}

inline DemSystem two_spheres(const EngineParams& params, double gap, double radius = 1.0) {
  return DemSystem(params, {{0, 0, 0, radius}, {2 * radius + gap, 0, 0, radius}});
}

}  // namespace demfem::dem::test_support
