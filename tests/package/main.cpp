// Uses the installed core: the iiwa 7 check value and one capsule distance.
#include <sidestep/core/sidestep.hpp>

#include <cmath>
#include <cstdio>

int main() {
  const auto m = sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(m.chain, sidestep::VecN<double, 7>::Zero().eval(), kin);
  sidestep::CapsuleDistance<double> r;
  const auto st = sidestep::capsule_distance<double>({{0, 0, 0}, {0, 0, 1}, 0.1}, {{1, 0, 0}, {1, 0, 1}, 0.2}, r);
  std::printf("flange z %.3f m, distance %.3f m\n", kin.frame[7].p.z(), r.distance);
  const bool ok = st == sidestep::DistanceStatus::ok && std::abs(kin.frame[7].p.z() - 1.266) < 1e-12 &&
                  std::abs(r.distance - 0.7) < 1e-12;
  return ok ? 0 : 1;
}
