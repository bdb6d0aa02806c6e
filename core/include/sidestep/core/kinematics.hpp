// sidestep core: serial chain kinematics, modified (Craig) Denavit-Hartenberg.
//
// Frame i (i = 1..N) is attached to link i; joint i rotates about z_i.
//   T_{i-1,i}(q_i) = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i + theta_i) TransZ(d_i)
// Frame 0 is the robot base (the `base` transform maps it into the cell; the
// built-in models leave it at identity, so "world" = robot base frame).
// The flange is frame N; the TCP is frame N * tool.
// All joints are revolute (every chain this project ships is).
#pragma once

#include "sidestep/core/types.hpp"

namespace sidestep {

template <typename S, int N>
class ChainModel {
  static_assert(N > 0, "a chain needs at least one joint");

 public:
  /// Sets row i (0-based; joint i+1) of the DH table. The trigonometry of
  /// the constant alpha is computed here once, not in every cycle, which is
  /// why the table is only written through this call.
  void set_dh(int i, S alpha_prev_rad, S a_prev_m, S d_m, S theta_offset_rad) noexcept {
    alpha_prev_[i] = alpha_prev_rad;
    cos_alpha_[i] = std::cos(alpha_prev_rad);
    sin_alpha_[i] = std::sin(alpha_prev_rad);
    a_prev_[i] = a_prev_m;
    d_[i] = d_m;
    theta_offset_[i] = theta_offset_rad;
  }
  [[nodiscard]] S alpha_prev_rad(int i) const noexcept { return alpha_prev_[i]; }
  [[nodiscard]] S cos_alpha_prev(int i) const noexcept { return cos_alpha_[i]; }
  [[nodiscard]] S sin_alpha_prev(int i) const noexcept { return sin_alpha_[i]; }
  [[nodiscard]] S a_prev_m(int i) const noexcept { return a_prev_[i]; }
  [[nodiscard]] S d_m(int i) const noexcept { return d_[i]; }
  [[nodiscard]] S theta_offset_rad(int i) const noexcept { return theta_offset_[i]; }

  Frame<S> base{};  ///< robot base in the world frame
  Frame<S> tool{};  ///< TCP in the flange frame

 private:
  std::array<S, N> alpha_prev_{};  ///< alpha_{i-1}
  std::array<S, N> cos_alpha_{};
  std::array<S, N> sin_alpha_{};
  std::array<S, N> a_prev_{};        ///< a_{i-1}
  std::array<S, N> d_{};             ///< d_i
  std::array<S, N> theta_offset_{};  ///< theta_i, added to q_i
};

/// Workspace written by forward_kinematics: every frame in the world.
template <typename S, int N>
struct KinematicsData {
  std::array<Frame<S>, N + 1> frame{};  ///< frame[0] = base, frame[N] = flange
  Frame<S> tcp{};
};

/// The modified-DH link transform, from cos/sin of alpha_{i-1} and theta_i.
template <typename S>
[[nodiscard]] Frame<S> mdh_transform(S ca, S sa, S a_prev, S ct, S st, S d) noexcept {
  Frame<S> f;
  f.R << ct, -st, S(0),       //
      st * ca, ct * ca, -sa,  //
      st * sa, ct * sa, ca;
  f.p << a_prev, -sa * d, ca * d;
  return f;
}

template <typename S, int N>
void forward_kinematics(const ChainModel<S, N>& model, const VecN<S, N>& q, KinematicsData<S, N>& data) noexcept {
  data.frame[0] = model.base;
  for (int i = 0; i < N; ++i) {
    const S theta = q[i] + model.theta_offset_rad(i);
    data.frame[i + 1] =
        data.frame[i] * mdh_transform(model.cos_alpha_prev(i), model.sin_alpha_prev(i), model.a_prev_m(i),
                                      std::cos(theta), std::sin(theta), model.d_m(i));
  }
  data.tcp = data.frame[N] * model.tool;
}

/// Positional Jacobian (3 x N) of the world point p rigidly attached to link
/// `link` (0 = base .. N). Column i-1 (joint i) is z_i x (p - o_i) for
/// i <= link and zero beyond: joints after the link do not move the point.
template <typename S, int N>
void point_jacobian(const KinematicsData<S, N>& data, int link, const Vec3<S>& p, Mat3N<S, N>& J) noexcept {
  J.setZero();
  const int last = link < N ? link : N;
  for (int i = 1; i <= last; ++i) {
    const Frame<S>& f = data.frame[i];
    J.col(i - 1) = f.R.col(2).cross(p - f.p);
  }
}

/// Positional Jacobian of the TCP.
template <typename S, int N>
void eef_position_jacobian(const KinematicsData<S, N>& data, Mat3N<S, N>& J) noexcept {
  point_jacobian(data, N, data.tcp.p, J);
}

/// Geometric Jacobian of the TCP (6 x N): linear velocity on top, angular
/// velocity below, both in the world frame.
template <typename S, int N>
void eef_jacobian(const KinematicsData<S, N>& data, Mat6N<S, N>& J) noexcept {
  for (int i = 1; i <= N; ++i) {
    const Frame<S>& f = data.frame[i];
    const Vec3<S> z = f.R.col(2);
    J.template block<3, 1>(0, i - 1) = z.cross(data.tcp.p - f.p);
    J.template block<3, 1>(3, i - 1) = z;
  }
}

}  // namespace sidestep
