#pragma once
// Small fixed-size 3-vector for the DEM hot loops, and the few lane-generic helpers the contact laws use.
//
// The number type T is `double` everywhere but in the engine's force pass, which runs the same laws on a
// SIMD pack of interactions (T = std::experimental::native_simd<double>, one interaction per lane; see
// dem/src/force_pass.cpp). Laws are therefore written once, as templates over T, with `select` in place of
// branches. Vec3 = Vec3T<double> is a plain aggregate, so arrays of it are contiguous and trivially
// copyable (checkpoints write them as raw bytes).
#include <algorithm>
#include <cmath>

namespace demfem::dem {

inline constexpr double kPi = 3.14159265358979323846;

template <class T>
struct Vec3T {
  T x = 0, y = 0, z = 0;

  constexpr Vec3T& operator+=(const Vec3T& o) {
    x += o.x, y += o.y, z += o.z;
    return *this;
  }
  constexpr Vec3T& operator-=(const Vec3T& o) {
    x -= o.x, y -= o.y, z -= o.z;
    return *this;
  }
  constexpr Vec3T& operator*=(const T& s) {
    x *= s, y *= s, z *= s;
    return *this;
  }
  constexpr T operator[](int axis) const { return axis == 0 ? x : (axis == 1 ? y : z); }
  constexpr T& operator[](int axis) { return axis == 0 ? x : (axis == 1 ? y : z); }

  // Friends, so that a scalar factor converts (an int to double, a double to a broadcast pack).
  friend constexpr Vec3T operator+(Vec3T a, const Vec3T& b) { return a += b; }
  friend constexpr Vec3T operator-(Vec3T a, const Vec3T& b) { return a -= b; }
  friend constexpr Vec3T operator-(const Vec3T& a) { return {-a.x, -a.y, -a.z}; }
  friend constexpr Vec3T operator*(const T& s, Vec3T a) { return a *= s; }
  friend constexpr Vec3T operator*(Vec3T a, const T& s) { return a *= s; }
  friend constexpr T dot(const Vec3T& a, const Vec3T& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
  friend constexpr Vec3T cross(const Vec3T& a, const Vec3T& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
  }
  friend constexpr T norm2(const Vec3T& a) { return dot(a, a); }
};

using Vec3 = Vec3T<double>;

// Lane-generic helpers. The double overloads are plain <cmath>/<algorithm>; for a SIMD pack the generic
// templates find the pack's own where/sqrt/abs/min by argument-dependent lookup.

/// m ? a : b, per lane.
inline double select(bool m, double a, double b) { return m ? a : b; }
template <class Mask, class T>
T select(const Mask& m, const T& a, T b) {
  where(m, b) = a;
  return b;
}
template <class Mask, class T>
Vec3T<T> select(const Mask& m, const Vec3T<T>& a, const Vec3T<T>& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}

/// Whether any lane is set.
inline bool lane_any(bool m) { return m; }
template <class Mask>
bool lane_any(const Mask& m) {
  return any_of(m);
}

inline double lane_sqrt(double v) { return std::sqrt(v); }
template <class T>
T lane_sqrt(const T& v) {
  return sqrt(v);
}
inline double lane_abs(double v) { return std::abs(v); }
template <class T>
T lane_abs(const T& v) {
  return abs(v);
}
inline double lane_min(double a, double b) { return std::min(a, b); }
template <class T>
T lane_min(const T& a, const T& b) {
  return min(a, b);
}

template <class T>
T norm(const Vec3T<T>& a) {
  return lane_sqrt(dot(a, a));
}

}  // namespace demfem::dem
