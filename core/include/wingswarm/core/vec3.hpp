#pragma once
// A minimal 3-vector and 3x3 matrix on any scalar type (double or Dual), for the flight model's
// templated code. Eigen is used everywhere else; these stay allocation- and expression-free so
// that automatic differentiation through them is cheap.

#include <Eigen/Core>

#include <utility>

namespace wingswarm::core {

template <class S>
struct Vec3 {
  S x{}, y{}, z{};

  Vec3() = default;
  Vec3(S x_, S y_, S z_) : x(std::move(x_)), y(std::move(y_)), z(std::move(z_)) {}
  explicit Vec3(const Eigen::Vector3d& v) : x(v.x()), y(v.y()), z(v.z()) {}

  Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
};

template <class S>
Vec3<S> operator+(Vec3<S> a, const Vec3<S>& b) {
  return a += b;
}
template <class S>
Vec3<S> operator-(Vec3<S> a, const Vec3<S>& b) {
  return a -= b;
}
template <class S, class K>
Vec3<S> operator*(const K& k, const Vec3<S>& a) {
  return {k * a.x, k * a.y, k * a.z};
}
template <class S>
S dot(const Vec3<S>& a, const Vec3<S>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class S>
Vec3<S> cross(const Vec3<S>& a, const Vec3<S>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
/// a x c for a constant vector c.
template <class S>
Vec3<S> cross(const Vec3<S>& a, const Eigen::Vector3d& c) {
  return {a.y * c.z() - a.z * c.y(), a.z * c.x() - a.x * c.z(), a.x * c.y() - a.y * c.x()};
}
/// c x a for a constant vector c.
template <class S>
Vec3<S> cross(const Eigen::Vector3d& c, const Vec3<S>& a) {
  return {c.y() * a.z - c.z() * a.y, c.z() * a.x - c.x() * a.z, c.x() * a.y - c.y() * a.x};
}

/// Row-major 3x3 matrix.
template <class S>
struct Mat3 {
  S m[3][3];
  Vec3<S> operator*(const Vec3<S>& v) const {
    return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
            m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
  }
  Vec3<S> transpose_times(const Vec3<S>& v) const {
    return {m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z,
            m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
            m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z};
  }
};

/// A constant matrix times a vector.
template <class S>
Vec3<S> mul(const Eigen::Matrix3d& a, const Vec3<S>& v) {
  return {a(0, 0) * v.x + a(0, 1) * v.y + a(0, 2) * v.z,
          a(1, 0) * v.x + a(1, 1) * v.y + a(1, 2) * v.z,
          a(2, 0) * v.x + a(2, 1) * v.y + a(2, 2) * v.z};
}

}  // namespace wingswarm::core
