#pragma once
// What a contact law sees of one contact in one step: the contact plane and the relative motion of
// piece 2 with respect to piece 1 at the contact point (dem-model.md §1.4). Built by the engine
// for ball-ball and ball-wall contacts alike, so every law is a function of this and its history.
#include "demfem/dem/vec3.hpp"

namespace demfem::dem {

/// T is double, or a SIMD pack holding one contact per lane (vec3.hpp).
template <class T>
struct ContactMotionT {
  Vec3T<T> normal;          ///< unit normal from piece 1 to piece 2
  T gap = 0;                ///< surface gap g_c = d - (R1 + R2) (ball-wall: distance - R)
  T normal_velocity = 0;    ///< v . n of piece 2 relative to piece 1 at the contact point (> 0: opening)
  Vec3T<T> shear_velocity;  ///< the in-plane part of that relative velocity
  Vec3T<T> angular_velocity;  ///< omega_2 - omega_1
  double dt = 0;              ///< increment time; 0 evaluates forces without advancing history
  // Turn of the contact plane since the last step: the least rotation taking the previous normal n0 onto
  // n (axis k = n0 x n, cos c = n0 . n), then the pair's mean spin about n times dt.
  Vec3T<T> tilt_axis;
  T tilt_cos = 1.0;
  T tilt_scale = 0.5;  ///< 1 / (1 + c)
  T spin_angle = 0.0;

  /// Splits the relative contact-point velocity into its normal and in-plane parts and measures the turn
  /// of the contact plane from previous_normal.
  static ContactMotionT from(const Vec3T<T>& normal, const Vec3T<T>& previous_normal, const T& gap,
                             const Vec3T<T>& velocity, const Vec3T<T>& angular_velocity, const T& spin, double dt) {
    ContactMotionT m;
    m.normal = normal;
    m.gap = gap;
    m.normal_velocity = dot(velocity, normal);
    m.shear_velocity = velocity - m.normal_velocity * normal;
    m.angular_velocity = angular_velocity;
    m.dt = dt;
    m.tilt_axis = cross(previous_normal, normal);
    m.tilt_cos = dot(previous_normal, normal);
    m.tilt_scale = T(1.0) / (T(1.0) + m.tilt_cos);
    m.spin_angle = spin * dt;
    return m;
  }

  /// Delta delta_n: positive when the pieces move apart (PFC sign convention, dem-model.md §1.4).
  T normal_increment() const { return normal_velocity * dt; }
  Vec3T<T> shear_increment() const { return shear_velocity * dt; }
  T twist_increment() const { return dot(angular_velocity, normal) * dt; }
  Vec3T<T> bending_increment() const { return (angular_velocity - dot(angular_velocity, normal) * normal) * dt; }
};

using ContactMotion = ContactMotionT<double>;

/// Carries a stored in-plane vector (shear force, bending moment) into the current contact plane: PFC
/// stores these in contact-plane coordinates (dem-model.md §1.4), so a global-frame code turns them with
/// the plane, here exactly by Rodrigues' formula R v = c v + k x v + k (k . v) / (1 + c) for the tilt, then
/// by the spin angle phi about n (cos phi ~ 1 - phi^2/2, sin phi ~ phi), then strips the round-off
/// component along n.
template <class T>
Vec3T<T> carry_into_contact_plane(const Vec3T<T>& stored, const ContactMotionT<T>& m) {
  Vec3T<T> v = m.tilt_cos * stored + cross(m.tilt_axis, stored) + (dot(m.tilt_axis, stored) * m.tilt_scale) * m.tilt_axis;
  const T phi = m.spin_angle;
  v = (1.0 - 0.5 * phi * phi) * v + phi * cross(m.normal, v);
  return v - dot(v, m.normal) * m.normal;
}

}  // namespace demfem::dem
