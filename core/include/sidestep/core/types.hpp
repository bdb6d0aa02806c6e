// sidestep core: common fixed-size types and small numeric helpers.
//
// Units: metres, seconds, radians throughout. Every Cartesian quantity is
// expressed in the robot base frame unless its name says otherwise
// (`*_local` = in a link frame).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

namespace sidestep {

template <typename S>
using Vec2 = Eigen::Matrix<S, 2, 1>;
template <typename S>
using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S>
using Vec6 = Eigen::Matrix<S, 6, 1>;
template <typename S>
using Mat3 = Eigen::Matrix<S, 3, 3>;
template <typename S, int N>
using VecN = Eigen::Matrix<S, N, 1>;
template <typename S, int N>
using Mat3N = Eigen::Matrix<S, 3, N>;
template <typename S, int N>
using Mat6N = Eigen::Matrix<S, 6, N>;

/// Largest coordinate or radius magnitude (m) that the geometry accepts.
/// A robot cell is a few metres across; anything beyond this is treated as
/// corrupt input and reported, never computed with (squares of it stay far
/// from overflow in float as well as in double).
template <typename S>
inline constexpr S kMaxCoordinate_m = S(1.0e6);

/// A rigid transform: position p and rotation R (columns are the axes of the
/// child frame expressed in the parent frame).
template <typename S>
struct Frame {
  Mat3<S> R = Mat3<S>::Identity();
  Vec3<S> p = Vec3<S>::Zero();

  [[nodiscard]] static Frame identity() noexcept { return Frame{}; }
  [[nodiscard]] static Frame translation(const Vec3<S>& t) noexcept {
    Frame f;
    f.p = t;
    return f;
  }
  /// this * other
  [[nodiscard]] Frame operator*(const Frame& o) const noexcept {
    Frame f;
    f.R.noalias() = R * o.R;
    f.p.noalias() = R * o.p;
    f.p += p;
    return f;
  }
  /// Maps a point given in this frame into the parent frame.
  [[nodiscard]] Vec3<S> apply(const Vec3<S>& x) const noexcept {
    Vec3<S> y;
    y.noalias() = R * x;
    y += p;
    return y;
  }
};

/// x clamped to [0, 1]; NaN gives 0.
template <typename S>
[[nodiscard]] constexpr S clamp01(S x) noexcept {
  return x > S(0) ? (x < S(1) ? x : S(1)) : S(0);
}

template <typename S, int R, int C>
[[nodiscard]] bool all_finite(const Eigen::Matrix<S, R, C>& m) noexcept {
  for (int i = 0; i < m.size(); ++i) {
    if (!std::isfinite(m.data()[i])) return false;
  }
  return true;
}

template <typename S>
[[nodiscard]] bool finite_and_within(const Vec3<S>& v, S bound) noexcept {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(v[i]) || std::abs(v[i]) > bound) return false;
  }
  return true;
}

/// Nanoseconds to seconds in S. Durations only (differences of times):
/// a shift's absolute time does not fit a float's 24-bit mantissa.
template <typename S>
[[nodiscard]] constexpr S seconds(std::int64_t ns) noexcept {
  return S(ns) / S(1e9);
}

}  // namespace sidestep
