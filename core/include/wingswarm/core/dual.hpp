#pragma once
// Forward-mode automatic differentiation with a fixed number of directions.
//
// Dual<T, N> carries a value and N directional derivatives, all of type T; nesting
// (Dual<Dual<double, N>, N>) gives second derivatives. The flight model is written once as a
// template on its scalar and evaluated with double for values, with Dual<double, n> on small
// blocks of inputs for exact Jacobians, and nested duals for exact Hessians. Fixed sizes keep
// everything on the stack and let the compiler unroll the derivative loops.

#include <array>
#include <cmath>

namespace wingswarm::core {

template <class T, int N>
struct Dual {
  T v;                  ///< value
  std::array<T, N> d;   ///< derivatives along the N seed directions

  /// Uninitialized (like double): every operation below writes all of v and d.
  Dual() = default;
  constexpr Dual(double value) : v(value), d{} {}  // NOLINT(google-explicit-constructor): constants mix in freely
  constexpr Dual(const T& value, const std::array<T, N>& derivatives) : v(value), d(derivatives) {}

  /// A variable: value x, derivative 1 along direction i.
  static Dual variable(const T& x, int i) {
    Dual r(x, std::array<T, N>{});
    r.d[static_cast<std::size_t>(i)] = T(1.0);
    return r;
  }

  Dual& operator+=(const Dual& o) {
    v += o.v;
    for (int i = 0; i < N; ++i) d[i] += o.d[i];
    return *this;
  }
  Dual& operator-=(const Dual& o) {
    v -= o.v;
    for (int i = 0; i < N; ++i) d[i] -= o.d[i];
    return *this;
  }
  Dual& operator*=(const Dual& o) {
    for (int i = 0; i < N; ++i) d[i] = d[i] * o.v + v * o.d[i];
    v *= o.v;
    return *this;
  }
  Dual& operator*=(double s) {
    v *= s;
    for (int i = 0; i < N; ++i) d[i] *= s;
    return *this;
  }
};

/// The value part, through any nesting depth.
inline double value_of(double x) { return x; }
template <class T, int N>
double value_of(const Dual<T, N>& x) {
  return value_of(x.v);
}

// Chain rule for a scalar function: result value fx, derivative dfx (both of type T).
template <class T, int N>
Dual<T, N> chain(const Dual<T, N>& x, const T& fx, const T& dfx) {
  Dual<T, N> r;
  r.v = fx;
  for (int i = 0; i < N; ++i) r.d[i] = dfx * x.d[i];
  return r;
}

template <class T, int N>
Dual<T, N> operator-(const Dual<T, N>& a) {
  Dual<T, N> r;
  r.v = -a.v;
  for (int i = 0; i < N; ++i) r.d[i] = -a.d[i];
  return r;
}
template <class T, int N>
Dual<T, N> operator+(Dual<T, N> a, const Dual<T, N>& b) {
  return a += b;
}
template <class T, int N>
Dual<T, N> operator-(Dual<T, N> a, const Dual<T, N>& b) {
  return a -= b;
}
template <class T, int N>
Dual<T, N> operator*(const Dual<T, N>& a, const Dual<T, N>& b) {
  Dual<T, N> r;
  r.v = a.v * b.v;
  for (int i = 0; i < N; ++i) r.d[i] = a.d[i] * b.v + a.v * b.d[i];
  return r;
}
template <class T, int N>
Dual<T, N> operator/(const Dual<T, N>& a, const Dual<T, N>& b) {
  const T inv = T(1.0) / b.v;
  Dual<T, N> r;
  r.v = a.v * inv;
  for (int i = 0; i < N; ++i) r.d[i] = (a.d[i] - r.v * b.d[i]) * inv;
  return r;
}

// Mixed operations with plain doubles (no derivative).
template <class T, int N>
Dual<T, N> operator+(Dual<T, N> a, double b) {
  a.v += b;
  return a;
}
template <class T, int N>
Dual<T, N> operator+(double b, Dual<T, N> a) {
  a.v += b;
  return a;
}
template <class T, int N>
Dual<T, N> operator-(Dual<T, N> a, double b) {
  a.v -= b;
  return a;
}
template <class T, int N>
Dual<T, N> operator-(double b, const Dual<T, N>& a) {
  Dual<T, N> r = -a;
  r.v += b;
  return r;
}
template <class T, int N>
Dual<T, N> operator*(Dual<T, N> a, double s) {
  return a *= s;
}
template <class T, int N>
Dual<T, N> operator*(double s, Dual<T, N> a) {
  return a *= s;
}
template <class T, int N>
Dual<T, N> operator/(Dual<T, N> a, double s) {
  return a *= (1.0 / s);
}
template <class T, int N>
Dual<T, N> operator/(double s, const Dual<T, N>& b) {
  return Dual<T, N>(s) / b;
}

using std::atan2;
using std::cos;
using std::sin;
using std::sqrt;
using std::tan;

template <class T, int N>
Dual<T, N> sqrt(const Dual<T, N>& x) {
  const T s = sqrt(x.v);
  return chain(x, s, T(0.5) / s);
}
template <class T, int N>
Dual<T, N> sin(const Dual<T, N>& x) {
  return chain(x, T(sin(x.v)), T(cos(x.v)));
}
template <class T, int N>
Dual<T, N> cos(const Dual<T, N>& x) {
  return chain(x, T(cos(x.v)), T(-sin(x.v)));
}
template <class T, int N>
Dual<T, N> tan(const Dual<T, N>& x) {
  const T t = tan(x.v);
  return chain(x, t, T(1.0) + t * t);
}
template <class T, int N>
Dual<T, N> atan2(const Dual<T, N>& y, const Dual<T, N>& x) {
  const T r2 = x.v * x.v + y.v * y.v;
  Dual<T, N> r;
  r.v = atan2(y.v, x.v);
  for (int i = 0; i < N; ++i) r.d[i] = (x.v * y.d[i] - y.v * x.d[i]) / r2;
  return r;
}

}  // namespace wingswarm::core
