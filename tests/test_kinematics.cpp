// Kinematics against Orocos KDL (an independent implementation), central
// finite differences, and the check values of the iiwa reference sheet.
#include <gtest/gtest.h>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>

#include <cstdio>
#include <random>

#include "sidestep/core/sidestep.hpp"

namespace {

using sidestep::IiwaFlange;
using sidestep::IiwaVariant;
using Model = sidestep::RobotModel<double, 7>;
using Q = sidestep::VecN<double, 7>;

constexpr std::uint64_t kSeed = 424242;
constexpr int kConfigs = 10000;

/// The chain rebuilt for KDL. Each segment's joint turns about
/// RotX(alpha_{i-1}) z, and its tip is RotX(alpha_{i-1}) TransZ(d_i), so the
/// tip of segment i is exactly frame i of the modified-DH convention. A last
/// fixed segment carries the tool.
KDL::Chain to_kdl(const Model& m) {
  KDL::Chain chain;
  for (int i = 0; i < 7; ++i) {
    const double al = m.chain.alpha_prev_rad(i);
    const KDL::Vector axis(0, -std::sin(al), std::cos(al));
    const KDL::Joint joint(KDL::Vector::Zero(), axis, KDL::Joint::RotAxis);
    const KDL::Frame tip(KDL::Rotation::RotX(al), KDL::Rotation::RotX(al) * KDL::Vector(0, 0, m.chain.d_m(i)));
    chain.addSegment(KDL::Segment(joint, tip));
  }
  const auto& t = m.chain.tool;
  KDL::Rotation R(t.R(0, 0), t.R(0, 1), t.R(0, 2), t.R(1, 0), t.R(1, 1), t.R(1, 2), t.R(2, 0), t.R(2, 1), t.R(2, 2));
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), KDL::Frame(R, KDL::Vector(t.p.x(), t.p.y(), t.p.z()))));
  return chain;
}

double frame_error(const sidestep::Frame<double>& f, const KDL::Frame& k) {
  double e = 0;
  for (int r = 0; r < 3; ++r) {
    e = std::max(e, std::abs(f.p[r] - k.p(r)));
    for (int c = 0; c < 3; ++c) e = std::max(e, std::abs(f.R(r, c) - k.M(r, c)));
  }
  return e;
}

sidestep::Frame<double> some_tool() {
  sidestep::Frame<double> tool;
  tool.R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  tool.p = Eigen::Vector3d(0.01, -0.02, 0.15);
  return tool;
}

Q random_q(std::mt19937_64& rng, const Model& m) {
  Q q;
  for (int i = 0; i < 7; ++i) {
    q[i] = std::uniform_real_distribution<double>(m.q_min_rad[i] - 0.5, m.q_max_rad[i] + 0.5)(rng);
  }
  return q;
}

class KinematicsVsKdl : public ::testing::TestWithParam<IiwaVariant> {};

TEST_P(KinematicsVsKdl, EveryFrameAndEveryPointJacobianAgree) {
  const Model m = sidestep::make_iiwa<double>(GetParam(), IiwaFlange::media_flange_touch_pneumatic, some_tool());
  const KDL::Chain chain = to_kdl(m);
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainJntToJacSolver jac_solver(chain);
  std::mt19937_64 rng(kSeed + static_cast<int>(GetParam()));
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  double worst_fk = 0, worst_jac = 0, worst_eef = 0;
  sidestep::KinematicsData<double, 7> kin;
  KDL::JntArray qk(7);
  KDL::Frame fk_frame;
  KDL::Jacobian jk(7);
  for (int n = 0; n < kConfigs; ++n) {
    const Q q = random_q(rng, m);
    for (int i = 0; i < 7; ++i) qk(i) = q[i];
    sidestep::forward_kinematics(m.chain, q, kin);
    // Frames 1..7 are the tips of KDL segments 0..6; the TCP is segment 7's.
    for (int i = 1; i <= 7; ++i) {
      ASSERT_GE(fk.JntToCart(qk, fk_frame, i), 0);
      const double e = frame_error(kin.frame[i], fk_frame);
      worst_fk = std::max(worst_fk, e);
      ASSERT_LE(e, 1e-12) << "seed " << kSeed << " config " << n << " frame " << i;
    }
    ASSERT_GE(fk.JntToCart(qk, fk_frame, 8), 0);
    ASSERT_LE(frame_error(kin.tcp, fk_frame), 1e-12);
    // A random point on every link: J_cp against KDL's Jacobian of that
    // segment with its reference point moved to the point.
    for (int link = 1; link <= 7; ++link) {
      const Eigen::Vector3d local(u(rng), u(rng), u(rng));
      const Eigen::Vector3d p = kin.frame[link].apply(local);
      sidestep::Mat3N<double, 7> J;
      sidestep::point_jacobian(kin, link, p, J);
      ASSERT_GE(jac_solver.JntToJac(qk, jk, link), 0);
      ASSERT_GE(fk.JntToCart(qk, fk_frame, link), 0);
      jk.changeRefPoint(KDL::Vector(p.x(), p.y(), p.z()) - fk_frame.p);
      for (int c = 0; c < 7; ++c) {
        for (int r = 0; r < 3; ++r) {
          const double e = std::abs(J(r, c) - jk(r, c));
          worst_jac = std::max(worst_jac, e);
          ASSERT_LE(e, 1e-12) << "config " << n << " link " << link << " (" << r << "," << c << ")";
        }
        if (c >= link) {
          ASSERT_EQ(J.col(c).norm(), 0.0);
        }
      }
    }
    sidestep::Mat6N<double, 7> Je;
    sidestep::eef_jacobian(kin, Je);
    ASSERT_GE(jac_solver.JntToJac(qk, jk), 0);
    for (int c = 0; c < 7; ++c) {
      for (int r = 0; r < 6; ++r) {
        const double e = std::abs(Je(r, c) - jk(r, c));
        worst_eef = std::max(worst_eef, e);
        ASSERT_LE(e, 1e-12) << "config " << n;
      }
    }
    sidestep::Mat3N<double, 7> Jp;
    sidestep::eef_position_jacobian(kin, Jp);
    ASSERT_EQ(Jp, Je.topRows<3>());
  }
  std::printf("  %d configs: worst |FK - KDL| %.3e, |J_cp - KDL| %.3e, |J_e - KDL| %.3e\n", kConfigs, worst_fk,
              worst_jac, worst_eef);
}

INSTANTIATE_TEST_SUITE_P(BothIiwaModels, KinematicsVsKdl,
                         ::testing::Values(IiwaVariant::lbr_iiwa_7_r800, IiwaVariant::lbr_iiwa_14_r820));

TEST(Kinematics, JacobiansMatchCentralFiniteDifferences) {
  const Model m = sidestep::make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::none, some_tool());
  std::mt19937_64 rng(kSeed);
  const double h = 1e-6;
  double worst = 0;
  sidestep::KinematicsData<double, 7> kin, kp, km;
  for (int n = 0; n < 1000; ++n) {
    const Q q = random_q(rng, m);
    sidestep::forward_kinematics(m.chain, q, kin);
    sidestep::Mat6N<double, 7> Je;
    sidestep::eef_jacobian(kin, Je);
    const int link = 1 + n % 7;
    const Eigen::Vector3d local(0.05, -0.1, 0.2);
    sidestep::Mat3N<double, 7> J;
    sidestep::point_jacobian(kin, link, kin.frame[link].apply(local), J);
    for (int i = 0; i < 7; ++i) {
      Q qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      sidestep::forward_kinematics(m.chain, qp, kp);
      sidestep::forward_kinematics(m.chain, qm, km);
      const Eigen::Vector3d dp = (kp.tcp.p - km.tcp.p) / (2 * h);
      const Eigen::Vector3d dl = (kp.frame[link].apply(local) - km.frame[link].apply(local)) / (2 * h);
      // Angular velocity from the rotation difference: vee(R+ R-^T) / 2h
      const Eigen::AngleAxisd aa(kp.tcp.R * km.tcp.R.transpose());
      const Eigen::Vector3d w = aa.axis() * aa.angle() / (2 * h);
      const double e =
          std::max({(dp - Je.col(i).head<3>()).norm(), (w - Je.col(i).tail<3>()).norm(), (dl - J.col(i)).norm()});
      worst = std::max(worst, e);
      ASSERT_LE(e, 1e-8) << "config " << n << " joint " << i;
    }
  }
  std::printf("  1000 configs: worst |J - finite difference| %.3e\n", worst);
}

TEST(Kinematics, ReferenceCheckValuesAtZero) {
  const Q zero = Q::Zero();
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(sidestep::make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::none).chain, zero,
                               kin);
  EXPECT_NEAR(kin.frame[7].p.z(), 1.266, 1e-15);
  EXPECT_NEAR(kin.frame[7].p.head<2>().norm(), 0.0, 1e-15);
  sidestep::forward_kinematics(sidestep::make_iiwa<double>(IiwaVariant::lbr_iiwa_14_r820, IiwaFlange::none).chain, zero,
                               kin);
  EXPECT_NEAR(kin.frame[7].p.z(), 1.306, 1e-15);
  sidestep::forward_kinematics(
      sidestep::make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::media_flange_electric).chain, zero, kin);
  EXPECT_NEAR(kin.tcp.p.z(), 1.266 + 0.035, 1e-15);
  sidestep::forward_kinematics(
      sidestep::make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::media_flange_touch_pneumatic).chain, zero,
      kin);
  EXPECT_NEAR(kin.tcp.p.z(), 1.266 + 0.061, 1e-15);
}

TEST(Kinematics, LimitsOfBothModels) {
  const auto m7 = sidestep::make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::none);
  const auto m14 = sidestep::make_iiwa<double>(IiwaVariant::lbr_iiwa_14_r820, IiwaFlange::none);
  const double deg = M_PI / 180;
  EXPECT_NEAR(m7.q_max_rad[0], 170 * deg, 1e-15);
  EXPECT_NEAR(m7.q_min_rad[6], -175 * deg, 1e-15);
  EXPECT_NEAR(m7.qd_max_radps[3], 130 * deg, 1e-15);
  EXPECT_NEAR(m14.qd_max_radps[3], 75 * deg, 1e-15);
  EXPECT_NEAR(m14.qd_max_radps[6], 135 * deg, 1e-15);
}

TEST(Kinematics, RobotCapsulesSitOnTheArm) {
  const auto m = sidestep::make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::none,
                                             sidestep::Frame<double>::translation({0, 0, 0.1}));
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(m.chain, Q(Q::Zero()), kin);
  sidestep::RobotCapsuleSet<double> caps;
  sidestep::place_robot_capsules(m, kin, caps);
  ASSERT_EQ(caps.size(), 3);
  EXPECT_TRUE(caps[0].a.isApprox(Eigen::Vector3d(0, 0, 0.34)));  // shoulder
  EXPECT_TRUE(caps[0].b.isApprox(Eigen::Vector3d(0, 0, 0.74)));  // elbow
  EXPECT_TRUE(caps[1].b.isApprox(Eigen::Vector3d(0, 0, 1.14)));  // wrist
  EXPECT_TRUE(caps[2].a.isApprox(Eigen::Vector3d(0, 0, 1.14)));
  EXPECT_TRUE(caps[2].b.isApprox(Eigen::Vector3d(0, 0, 1.366)));  // TCP: flange + 0.1 m tool
}

TEST(Kinematics, FloatAgreesWithDouble) {
  const auto md = sidestep::make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::none);
  const auto mf = sidestep::make_iiwa<float>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::none);
  std::mt19937_64 rng(kSeed);
  sidestep::KinematicsData<double, 7> kd;
  sidestep::KinematicsData<float, 7> kf;
  for (int n = 0; n < 1000; ++n) {
    const Q q = random_q(rng, md);
    sidestep::forward_kinematics(md.chain, q, kd);
    sidestep::forward_kinematics(mf.chain, sidestep::VecN<float, 7>(q.cast<float>()), kf);
    ASSERT_LE((kf.tcp.p.cast<double>() - kd.tcp.p).norm(), 1e-5);
  }
}

}  // namespace
