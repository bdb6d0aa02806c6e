#include "sim.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <limits>
#include <memory>

#include "imu_suit.hpp"
#include "laser.hpp"
#include "robot_links.hpp"
#include "sidestep/hal/joint_target.hpp"

#include <filesystem>
#include <fstream>

namespace sidestep::sim {

void human_at(const HumanScript& s, double t, HumanSkeleton<double>& pose, HumanSkeleton<double>& vel) {
  pose = skeleton_from_pose(s.dims, human_pose_at(s, t));
  // Central difference over 1 ms: deterministic and exact enough for v_rel.
  const double h = 1e-3;
  const auto a = skeleton_from_pose(s.dims, human_pose_at(s, t - h));
  const auto b = skeleton_from_pose(s.dims, human_pose_at(s, t + h));
  vel.torso_bottom = (b.torso_bottom - a.torso_bottom) / (2 * h);
  vel.head_top = (b.head_top - a.head_top) / (2 * h);
  for (int i = 0; i < 2; ++i) {
    vel.shoulder[i] = (b.shoulder[i] - a.shoulder[i]) / (2 * h);
    vel.elbow[i] = (b.elbow[i] - a.elbow[i]) / (2 * h);
    vel.hand[i] = (b.hand[i] - a.hand[i]) / (2 * h);
  }
}

VecN<double, 7> settle(const RobotModel<double, 7>& m, VecN<double, 7> q, const V3& target) {
  ControllerModel<double, 7> cm;
  if (!ControllerModel<double, 7>::make(m, AvoidanceParams<double>{}, cm).ok()) return q;
  ControllerState<double> st;
  ControllerData<double, 7> data;
  ObstacleSet<double> none;
  StepInput<double, 7> in;
  StepOutput<double, 7> out;
  in.dt_ns = 1'000'000;
  in.q_rad = q;
  in.goal_m = target;
  for (int k = 0; k < 8000; ++k) {
    in.t_ns = k * in.dt_ns;
    if (control_step(cm, st, data, in, none, out) != StepStatus::ok) break;
    in.q_rad += out.qd_cmd * 0.001;
  }
  return in.q_rad;
}

namespace {

const char* verdict_name(SupervisorVerdict v) {
  switch (v) {
    case SupervisorVerdict::ok:
      return "ok";
    case SupervisorVerdict::slow:
      return "slow";
    case SupervisorVerdict::protective_stop:
      return "protective_stop";
  }
  return "?";
}

}  // namespace

HumanBodyPose<double> human_pose_at(const HumanScript& s, double t) {
  const auto& k = s.keyframes;
  if (t <= k.front().t_s) return k.front().pose;
  if (t >= k.back().t_s) return k.back().pose;
  std::size_t i = 1;
  while (k[i].t_s < t) ++i;
  // Cubic Hermite per channel, Catmull-Rom tangents: C1, moving through
  // interior keyframes; zero tangent at the ends and where a channel holds
  // (equal neighbouring values), so standing still stays still.
  auto channels = [](const HumanBodyPose<double>& p) {
    return std::array<double, 10>{p.x_m,          p.y_m,        p.floor_z_m,       p.yaw_rad,       p.left.elevation,
                                  p.left.azimuth, p.left.elbow, p.right.elevation, p.right.azimuth, p.right.elbow};
  };
  const auto a = channels(k[i - 1].pose), b = channels(k[i].pose);
  const double t0 = k[i - 1].t_s, t1 = k[i].t_s, h = t1 - t0, u = (t - t0) / h;
  auto tangent = [&](std::size_t j, int c) {
    if (j == 0 || j + 1 >= k.size()) return 0.0;
    const auto prev = channels(k[j - 1].pose), here = channels(k[j].pose), next = channels(k[j + 1].pose);
    if (here[c] == prev[c] || here[c] == next[c]) return 0.0;
    if ((here[c] - prev[c]) * (next[c] - here[c]) < 0) return 0.0;  // a turning point: no overshoot
    return (next[c] - prev[c]) / (k[j + 1].t_s - k[j - 1].t_s);
  };
  const double h00 = 2 * u * u * u - 3 * u * u + 1, h10 = u * u * u - 2 * u * u + u;
  const double h01 = -2 * u * u * u + 3 * u * u, h11 = u * u * u - u * u;
  std::array<double, 10> v{};
  for (int c = 0; c < 10; ++c) {
    v[c] = h00 * a[c] + h10 * h * tangent(i - 1, c) + h01 * b[c] + h11 * h * tangent(i, c);
  }
  HumanBodyPose<double> p;
  p.x_m = v[0];
  p.y_m = v[1];
  p.floor_z_m = v[2];
  p.yaw_rad = v[3];
  p.left = {v[4], v[5], v[6]};
  p.right = {v[7], v[8], v[9]};
  return p;
}

RobotCapsuleSet<double> robot_start_capsules(const Scenario& s) {
  RobotCapsuleSet<double> caps;
  if (s.path.empty()) return caps;
  const auto model = make_iiwa<double>(s.variant, s.flange, Frame<double>::translation(s.tool_m));
  KinematicsData<double, 7> kin;
  forward_kinematics(model.chain, settle(model, s.q0_rad, s.path.front().start_m), kin);
  place_robot_capsules(model, kin, caps);
  return caps;
}

double start_clearance_m(const RobotCapsuleSet<double>& robot, const HumanScript& person) {
  if (robot.empty()) return std::numeric_limits<double>::infinity();  // no robot: nothing to come close to
  HumanSkeleton<double> hp, hv;
  human_at(person, 0.0, hp, hv);
  ObstacleSet<double> obstacles;
  (void)append_human_capsules(hp, hv, HumanDimensions<double>{}, 0, obstacles);
  SetDistance<double, kMaxRobotCapsules> md;
  return min_distance(robot, obstacles, md) == DistanceStatus::ok ? md.closest.distance
                                                                  : std::numeric_limits<double>::infinity();
}

double start_speed_mps(const HumanScript& person) {
  HumanSkeleton<double> hp, hv;
  human_at(person, 0.0, hp, hv);
  double v = std::max(hv.torso_bottom.norm(), hv.head_top.norm());
  for (int side = 0; side < 2; ++side) {
    v = std::max({v, hv.shoulder[side].norm(), hv.elbow[side].norm(), hv.hand[side].norm()});
  }
  return v;
}

StartRule start_rule(const Scenario& s) {
  StartRule rule;
  rule.d_cr_m = s.params.d_cr_m;
  if (s.path.empty()) return rule;
  const auto model = make_iiwa<double>(s.variant, s.flange, Frame<double>::translation(s.tool_m));
  Path<double, 16> path;
  for (const auto& seg : s.path) (void)path.push(seg);
  CellConfig<double> cc = s.cell;
  cc.strategy = CellStrategy::avoid;
  cc.estimate = boards::estimate_bounds(s, boards::PersonSensor::truth);
  auto cell = std::make_unique<CellController<double, 7, 16>>();
  if (!cell->make(model, s.params, cc, path).ok()) return rule;
  const std::int64_t dt_ns = std::llround(1e9 / s.rate_hz);
  rule.s_p_rest_m = cell->protective_separation_at_rest(0.0, dt_ns);
  rule.s_p_per_speed_s = cell->protective_separation_at_rest(1.0, dt_ns) - rule.s_p_rest_m;
  rule.robot = robot_start_capsules(s);
  return rule;
}

namespace {

/// Summary::fixture_margin_m for one pose: each robot capsule beyond each
/// fixture's clearance, and the TCP beyond a workpiece's surface (the
/// tool's capsule may touch the workpiece it works on).
double fixture_margin(const RobotModel<double, 7>& model, const FixtureSet<double>& set,
                      const KinematicsData<double, 7>& kin) {
  RobotCapsuleSet<double> caps;
  place_robot_capsules(model, kin, caps);
  double m = 1e9;
  for (int k = 0; k < set.count; ++k) {
    const Fixture<double>& f = set.items[k];
    for (int c = 0; c < caps.size(); ++c) {
      if (f.workpiece && c == caps.size() - 1) continue;
      m = std::min(m, segment_fixture_distance(caps[c].a, caps[c].b, f).distance - caps[c].radius - f.clearance_m);
    }
    if (f.workpiece) m = std::min(m, segment_fixture_distance(kin.tcp.p, kin.tcp.p, f).distance);
  }
  return m;
}

/// Summary::path_bound_time_s (or, `through_ca`, task_bound_time_s), one
/// cycle at a time.
class PathBound {
 public:
  explicit PathBound(bool through_ca) : through_ca_(through_ca) {}
  /// Moves the reference tool over this cycle, or holds it where the point
  /// it would reach is within `clearance` of a person (`through_ca`: only on
  /// a CA-off segment and at the path's end).
  void step(const Path<double, 16>& path, const ObstacleSet<double>& people, double radius, double clearance, double dt,
            double t_end) {
    if (done_s_ >= 0 || path.size() == 0) return;
    int seg = seg_;
    double arc = arc_ + path[seg].speed_mps * dt;
    while (seg < path.size() && arc >= path[seg].length_m()) {
      arc -= path[seg].length_m();
      if (++seg < path.size()) arc *= path[seg].speed_mps / path[seg - 1].speed_mps;  // the next segment's speed
    }
    const Vec3<double> p = seg < path.size() ? path[seg].at(arc) : path[path.size() - 1].end_m;
    const Capsule<double> tool{p, p, radius};
    const bool waits_for_people = !through_ca_ || seg >= path.size() || !path[seg].avoidance_enabled;
    for (int j = 0; waits_for_people && j < people.size(); ++j) {
      CapsuleDistance<double> d;
      if (capsule_distance(tool, people[j], d) != DistanceStatus::ok || d.distance < clearance) return;  // waits
    }
    seg_ = seg;
    arc_ = arc;
    if (seg_ >= path.size()) done_s_ = t_end;
  }
  [[nodiscard]] double done_s() const { return done_s_; }

 private:
  bool through_ca_ = false;
  int seg_ = 0;
  double arc_ = 0;
  double done_s_ = -1;
};

}  // namespace

RunResult run(const Scenario& s, const RunOptions& opt) {
  RunResult res;
  Summary& sum = res.summary;
  sum.scenario = s.name;
  sum.strategy = opt.strategy == Strategy::avoid ? "avoid" : "stop";
  sum.rate_hz = opt.rate_hz > 0 ? opt.rate_hz : s.rate_hz;
  sum.critical_distance_m = s.params.d_cr_m;
  const std::int64_t dt_ns = std::llround(1e9 / sum.rate_hz);
  const double dt = seconds<double>(dt_ns);

  const auto model = make_iiwa<double>(s.variant, s.flange, Frame<double>::translation(s.tool_m));
  Path<double, 16> path;
  for (const auto& seg : s.path) {
    (void)path.push(seg);
    sum.nominal_time_s += seg.length_m() / seg.speed_mps;
  }
  for (int i = 0; i < path.size(); ++i) {
    for (int k = 0; k <= 20; ++k) res.nominal.push_back(path[i].at(path[i].length_m() * k / 20.0));
  }
  if (!s.humans.empty() && !s.humans.front().keyframes.empty()) {
    res.floor_z_m = s.humans.front().keyframes.front().pose.floor_z_m;
    res.floor_known = true;
  }
  const V3 end = path[path.size() - 1].end_m;
  // The direction of arrival at the path's end (zero for a path of no length).
  const V3 end_dir = path[path.size() - 1].tangent(path[path.size() - 1].length_m());
  bool goal_moved_on_working = false;  // in the last cycle

  // The cell: the same core code a real cell runs (path, goal, modes, stops,
  // the person policy and the law). The sim only feeds it and plays robot.
  CellConfig<double> cc = s.cell;
  cc.strategy = opt.strategy == Strategy::avoid ? CellStrategy::avoid : CellStrategy::stop;
  // d_cr_effective on the person estimate: the bounds of the board's sensor
  // that makes it (the board loader's rule, boards::estimate_bounds).
  const boards::PersonSensor sensor = opt.human_source == HumanSource::truth   ? boards::PersonSensor::truth
                                      : opt.human_source == HumanSource::laser ? boards::PersonSensor::laser
                                      : opt.imu_link == ImuLink::liberty_pty   ? boards::PersonSensor::tracker
                                                                               : boards::PersonSensor::imu_suit;
  cc.estimate = boards::estimate_bounds(s, sensor);
  auto cell = std::make_unique<CellController<double, 7, 16>>();
  if (const CellDiagnostic<double> d = cell->make(model, s.params, cc, path); !d.ok()) {
    sum.failed.push_back("cell: invalid configuration (field " + std::to_string(int(d.field)) + ", status " +
                         std::to_string(int(d.controller.status)) + ")");
    return res;
  }
  sum.robot_link = to_string(opt.robot_link);
  const std::unique_ptr<RobotWorld> robot =
      make_robot_world(opt.robot_link, model, settle(model, s.q0_rad, path[0].start_m), dt);
  if (const std::string err = robot->start(); !err.empty()) {
    sum.failed.push_back(err);
    return res;
  }
  hal::RobotLink<7>& link = robot->link();  // the product's seam: the simulation commands the robot only through it
  hal::JointTargetIntegrator<7> integrate;  // joint speeds to position targets, over the link's period
  hal::RobotState<7> rs;
  (void)link.read_state(rs);
  bool first_read = true;  // the start-up's state is this first cycle's (FRI: one monitoring message per cycle)

  CellOutput<double, 7> out;
  ObstacleSet<double> observed;
  HumanSkeleton<double> hp, hv;
  VecN<double, 7> qd_prev = VecN<double, 7>::Zero();
  VecN<double, 7> cmd_prev = VecN<double, 7>::Zero();  // the robot starts at rest
  VecN<double, 7> cmd_accel_prev = VecN<double, 7>::Zero();
  VecN<double, 7> q_cmd_prev = Eigen::Map<const VecN<double, 7>>(rs.q_rad.data());
  const double reaction_speed = s.criteria.reaction_speed_mps.value_or(0.02);
  const double min_allowed = s.criteria.min_distance_above_m.value_or(s.params.d_cr_m);
  bool below_allowed = false;
  const int steps = static_cast<int>(std::ceil(s.duration_s * sum.rate_hz));

  // The laser path: the controller's human base comes from the driver and
  // the leg perception; the statistics always use the ground truth.
  std::unique_ptr<LaserHuman> laser;
  std::unique_ptr<ImuHuman> imus;  // the IMU suit: the body from five IMUs and the laser's base
  ObstacleSet<double> truth_obstacles;
  if (opt.human_source == HumanSource::laser || opt.human_source == HumanSource::sensors) {
    sum.human_source = opt.human_source == HumanSource::laser ? "laser" : "sensors";
    if (s.humans.size() != 1) {
      sum.failed.push_back(sum.human_source + ": the emulated sensors render one person; this scenario has " +
                           std::to_string(s.humans.size()));
      return res;
    }
    laser = std::make_unique<LaserHuman>(s);
    if (const std::string err = laser->start(); !err.empty()) {
      sum.failed.push_back(err);
      return res;
    }
  }
  if (opt.human_source == HumanSource::sensors) {
    imus = std::make_unique<ImuHuman>(s, cc.estimate.error_m, opt.imu_link);
    if (opt.sensor_dropout_from_s >= 0) imus->set_dropout(opt.sensor_dropout_from_s, opt.sensor_dropout_until_s);
    sum.imu_link = opt.imu_link == ImuLink::xbus_pty      ? "xbus"
                   : opt.imu_link == ImuLink::liberty_pty ? "liberty"
                                                          : "technaid";
    if (const std::string err = imus->start(); !err.empty()) {
      sum.failed.push_back(err);
      return res;
    }
  }

  PathBound path_bound(false), task_bound(true);
  const double tool_radius = model.capsules[model.n_capsules - 1].radius_m;
  for (int k = 0; k <= steps; ++k) {
    const std::int64_t t_ns = k * dt_ns;
    const double t = seconds<double>(t_ns);
    if (!first_read) (void)link.read_state(rs);
    first_read = false;
    const VecN<double, 7> q_true = robot->q_true();  // where the robot is (a real link measures it late)
    CellInput<double, 7> ci;
    ci.t_ns = t_ns;
    ci.dt_ns = dt_ns;
    ci.q_rad = Eigen::Map<const VecN<double, 7>>(rs.q_rad.data());
    ci.qd_radps = Eigen::Map<const VecN<double, 7>>(rs.qd_radps.data());
    ci.report = SensorReport::people;  // ground truth: always a fresh observation
    // Every person is a body of its own (body i: person i), with its own
    // velocities.
    observed.clear();
    for (std::size_t i = 0; i < s.humans.size(); ++i) {
      human_at(s.humans[i], t, hp, hv);
      (void)append_human_capsules(hp, hv, HumanDimensions<double>{}, static_cast<int>(i), observed);
    }
    truth_obstacles = observed;
    path_bound.step(path, truth_obstacles, tool_radius, s.params.d_cr_m, dt, t + dt);
    task_bound.step(path, truth_obstacles, tool_radius, s.params.d_cr_m, dt, t + dt);
    if (laser) {
      const HumanScript& h0 = s.humans.front();
      const HumanBodyPose<double> truth = human_pose_at(h0, t);
      const HumanBodyPose<double> a = human_pose_at(h0, t - 1e-3), b = human_pose_at(h0, t + 1e-3);
      const Vec2<double> v_truth((b.x_m - a.x_m) / 2e-3, (b.y_m - a.y_m) / 2e-3);
      laser->update(t, truth, v_truth);
      Vec2<double> pe, ve;
      const bool have_base = laser->estimate(t, pe, ve);
      if (imus) {
        // The body from the IMUs on the laser's base.
        imus->update(t);
        if (have_base) imus->base(t, pe, ve);
        BodyEstimate<double> body;
        if (have_base) {
          auto& ls = laser->stats();
          ls.errors_m.push_back((pe - Vec2<double>(truth.x_m, truth.y_m)).norm());
          ++ls.steps_estimated;
          if (ls.first_estimate_t_s < 0) ls.first_estimate_t_s = t;
        }
        // The source reports by the core's rule (boards/common's
        // person_sources: people, or no_data when someone wears the suit
        // and cannot be placed; never empty). The person policy keeps the
        // last capsules, inflated, and stops after its timeout.
        ci.report = imus->observe(t, 0, observed, body);
        if (ci.report == SensorReport::people) {
          imus->score(body, truth_obstacles, 0);
        } else if (Vec2<double>(truth.x_m, truth.y_m).norm() < 2.5) {
          ++laser->stats().steps_without;
        }
      } else if (have_base) {
        HumanBodyPose<double> est = truth;
        est.x_m = pe.x();
        est.y_m = pe.y();
        HumanSkeleton<double> he = skeleton_from_pose(h0.dims, est), hve = hv;
        const Vec3<double> dv(ve.x() - v_truth.x(), ve.y() - v_truth.y(), 0.0);
        hve.torso_bottom += dv;
        hve.head_top += dv;
        for (int i = 0; i < 2; ++i) {
          hve.shoulder[i] += dv;
          hve.elbow[i] += dv;
          hve.hand[i] += dv;
        }
        (void)human_capsules(he, hve, HumanDimensions<double>{}, observed);
        ci.report = classify(SourceObservation{laser->fresh(), 1, false});
        auto& ls = laser->stats();
        ls.errors_m.push_back((pe - Vec2<double>(truth.x_m, truth.y_m)).norm());
        ++ls.steps_estimated;
        if (ls.first_estimate_t_s < 0) ls.first_estimate_t_s = t;
      } else {
        // No track: a fresh scan of nobody is `empty`, a stale scanner
        // `no_data` (the core's rule, classify); the cell's person policy
        // decides what each means.
        observed.clear();
        ci.report = classify(SourceObservation{laser->fresh(), 0, false});
        if (Vec2<double>(truth.x_m, truth.y_m).norm() < 2.5) ++laser->stats().steps_without;
      }
    }
    const StepStatus st = cell->step(ci, observed, out);
    if (st != StepStatus::ok) ++sum.step_errors;  // the command is zero: hold
    if (out.people.person_remembered) ++sum.steps_person_remembered;
    if (out.stop_reason == StopReason::person_lost || out.stop_reason == StopReason::no_sensor_data) {
      ++sum.steps_person_stop;
    }
    if (out.supervisor.verdict == SupervisorVerdict::slow) ++sum.steps_supervisor_slow;
    if (out.supervisor_acted || out.stop_reason == StopReason::protective_stop) ++sum.steps_supervisor_acted;
    if (out.limits_scale < 1.0) ++sum.steps_limits_scaled;
    if (out.supervisor.verdict == SupervisorVerdict::protective_stop) {
      ++sum.steps_supervisor_stop;
      if (sum.first_supervisor_stop_s < 0) sum.first_supervisor_stop_s = t;
    }
    // What the step computed at this q: FK, the robot's capsules, J_e.
    const ControllerData<double, 7>& data = cell->data();
    KinematicsData<double, 7> kin_fallback;
    Mat3N<double, 7> J_fallback;
    if (!data.kinematics_valid) {
      forward_kinematics(model.chain, ci.q_rad, kin_fallback);
      eef_position_jacobian(kin_fallback, J_fallback);
    }
    const KinematicsData<double, 7>& kin = data.kinematics_valid ? data.kin : kin_fallback;
    const Mat3N<double, 7>& J = data.kinematics_valid ? data.J_e_pos : J_fallback;
    // The distance that counts: to the real human (the same as the
    // controller's unless the laser path estimates the human).
    double d_true = out.law.d_min_m;
    if (laser || out.people.person_remembered || opt.robot_link != RobotLinkKind::direct) {
      SetDistance<double, kMaxRobotCapsules> md;
      RobotCapsuleSet<double> caps;
      KinematicsData<double, 7> kin_true;
      forward_kinematics(model.chain, q_true, kin_true);
      place_robot_capsules(model, kin_true, caps);
      d_true = min_distance(caps, truth_obstacles, md) == DistanceStatus::ok ? md.closest.distance : -1.0;
    }

    // The command: the law's joint speeds as the next position target, from
    // the robot's last commanded position over its own period (the seam's
    // integrator; a new command epoch starts from the measured position).
    std::array<double, 7> qd_arr{};
    for (int i = 0; i < 7; ++i) qd_arr[static_cast<std::size_t>(i)] = out.qd_cmd[i];
    hal::JointCommand<7> cmd;
    const bool have_cmd =
        integrate.next(rs, qd_arr, link.period_ns(), cmd) != hal::JointTargetIntegrator<7>::Step::refused;
    cmd.t_ns = t_ns;
    const VecN<double, 7> q_cmd = Eigen::Map<const VecN<double, 7>>(cmd.q_rad.data());
    if (!have_cmd || link.send(cmd) != hal::RobotLinkStatus::ok) ++sum.commands_rejected;
    robot->advance(t_ns + dt_ns, dt);
    const VecN<double, 7> qd_real = robot->qd_true();

    // Statistics.
    if (k == 0 && d_true <= 0) sum.failed.push_back("scenario: the start pose is already in contact with the human");
    sum.min_distance_m = std::min(sum.min_distance_m, d_true);
    if (d_true <= 0) sum.contact = true;
    if (d_true < s.params.d_cr_m) {
      ++sum.steps_below_critical;
      // The law's closest pair is the true one unless the controller sees
      // an estimate; its Jacobian is at the robot's closest point.
      const bool towards =
          data.kinematics_valid && out.law.robot_capsule >= 0 && -(data.J_cp * qd_real).dot(out.law.s) > 1e-3;
      if (towards) ++sum.steps_below_critical_robot_approaching;
    }
    if (d_true <= min_allowed) below_allowed = true;
    sum.max_pairs = std::max(sum.max_pairs, out.law.n_pairs);
    sum.pairs_dropped += out.law.pairs_dropped;
    for (int i = 0; i < 7; ++i) {
      const double a_cmd = (out.qd_cmd[i] - cmd_prev[i]) / dt;
      if (model.qdd_max_radps2[i] > 0) {
        sum.max_command_accel_ratio = std::max(sum.max_command_accel_ratio, std::abs(a_cmd) / model.qdd_max_radps2[i]);
      }
      if (model.qddd_max_radps3[i] > 0) {
        sum.max_command_jerk_ratio =
            std::max(sum.max_command_jerk_ratio, std::abs(a_cmd - cmd_accel_prev[i]) / dt / model.qddd_max_radps3[i]);
      }
      cmd_accel_prev[i] = a_cmd;
      cmd_prev[i] = out.qd_cmd[i];
      sum.max_joint_speed_ratio = std::max(sum.max_joint_speed_ratio, std::abs(qd_real[i]) / model.qd_max_radps[i]);
      if (k > 0) {
        sum.max_joint_accel_rad_s2 = std::max(sum.max_joint_accel_rad_s2, std::abs(qd_real[i] - qd_prev[i]) / dt);
        sum.max_command_step_rad = std::max(sum.max_command_step_rad, std::abs(q_cmd[i] - q_cmd_prev[i]));
      }
    }
    const double ee_speed = (J * qd_real).norm();
    if (sum.reaction_distance_m < 0 && ee_speed > reaction_speed && t > 0.5) sum.reaction_distance_m = d_true;
    if (d_true <= sum.min_distance_m) {
      res.human_at_closest.clear();
      for (int j = 0; j < truth_obstacles.size(); ++j) res.human_at_closest.push_back(truth_obstacles[j]);
    }
    if (opt.keep_trace) {
      const auto& law = out.law;
      std::vector<Capsule<double>> robot_caps, people_caps;
      RobotCapsuleSet<double> rc;
      place_robot_capsules(model, kin, rc);
      for (int j = 0; j < rc.size(); ++j) robot_caps.push_back(rc[j]);
      for (int j = 0; j < truth_obstacles.size(); ++j) people_caps.push_back(truth_obstacles[j]);
      res.trace.push_back({t,
                           ci.q_rad,
                           qd_real,
                           kin.tcp.p,
                           out.goal_m,
                           ee_speed,
                           d_true,
                           law.v_rel_mps,
                           law.p_robot,
                           law.p_obstacle,
                           law.robot_capsule,
                           law.obstacle_capsule,
                           out.segment,
                           to_string(out.mode),
                           law.gamma,
                           law.beta,
                           out.goal_held,
                           law.d_cr_eff_m,
                           law.gamma_threat,
                           out.guard_m,
                           verdict_name(out.supervisor.verdict),
                           out.supervisor.terms.s_p_m,
                           out.supervisor_scale,
                           out.path_ahead_m,
                           out.limits_scale,
                           law.v_rep_mod_mps,
                           law.human_speed_towards_mps,
                           law.n_pairs,
                           law.speed_scale,
                           law.position_limited,
                           std::move(robot_caps),
                           std::move(people_caps)});
    }
    // Precision, on the true TCP (a real link measures it a cycle late):
    // past the path's end along the direction of arrival, once the goal is
    // there and while nobody is in the safety zone (a person may push the
    // robot anywhere); off the goal while working (CA off, nobody near)
    // and the goal moving, and where the goal starts (or, after waiting
    // for the TCP, resumes) moving on a working segment.
    KinematicsData<double, 7> kin_now;
    forward_kinematics(model.chain, q_true, kin_now);
    if (cell->goal().finished && !out.law.in_safety_zone) {
      sum.overshoot_m = std::max(sum.overshoot_m, (kin_now.tcp.p - end).dot(end_dir));
    }
    if (s.cell.fixtures.count > 0) {
      const double m = fixture_margin(model, s.cell.fixtures, kin_now);
      sum.fixture_margin_m = std::min(sum.fixture_margin_m, m);
      if (m < -1e-4) ++sum.steps_inside_fixture;
    }
    const bool goal_moves_on_working =
        out.mode == CellMode::working && !path[out.segment].avoidance_enabled && !out.goal_held;
    if (goal_moves_on_working) {
      const double off = (kin_now.tcp.p - out.goal_m).norm();
      sum.working_deviation_m = std::max(sum.working_deviation_m, off);
      if (!goal_moved_on_working) sum.working_entry_m = std::max(sum.working_entry_m, off);
    }
    goal_moved_on_working = goal_moves_on_working;
    if (cell->goal().finished && sum.completion_time_s < 0 &&
        (kin.tcp.p - end).norm() < s.criteria.final_error_at_most_m) {
      sum.completion_time_s = t;
    }
    qd_prev = qd_real;
    q_cmd_prev = q_cmd;
  }
  sum.path_bound_time_s = path_bound.done_s();
  sum.task_bound_time_s = task_bound.done_s();
  KinematicsData<double, 7> kin;
  forward_kinematics(model.chain, robot->q_true(), kin);
  {
    const LinkReport lr = robot->report();
    sum.link_commands = lr.commands_sent;
    sum.link_late = lr.replies_late;
    sum.link_round_trip_max_ms = lr.round_trip_max_ms;
    sum.link_stop_reason = lr.stop_reason;
    sum.link_robot_refused = lr.robot_refused;
  }
  sum.final_error_m = (kin.tcp.p - end).norm();
  sum.goal_reached = cell->goal().finished && sum.final_error_m < s.criteria.final_error_at_most_m;
  if (laser) {
    auto& ls = laser->stats();
    sum.laser_scans = ls.scans;
    sum.laser_scans_lost = ls.scans_lost;
    sum.laser_steps_without_estimate = ls.steps_without;
    sum.laser_first_estimate_s = ls.first_estimate_t_s;
    if (!ls.errors_m.empty()) {
      std::vector<double> e = ls.errors_m;
      std::sort(e.begin(), e.end());
      sum.laser_error_p50_m = e[e.size() / 2];
      sum.laser_error_p95_m = e[std::min(e.size() - 1, e.size() * 95 / 100)];
      sum.laser_error_max_m = e.back();
    }
  }
  if (imus) {
    const ImuSuitStats& is = imus->stats();
    sum.imu_samples = static_cast<long long>(is.samples);
    sum.imu_polls = static_cast<long long>(is.polls);
    sum.imu_no_reply = static_cast<long long>(is.no_reply);
    sum.imu_incomplete = static_cast<long long>(is.incomplete);
    sum.imu_implausible = static_cast<long long>(is.implausible);
    sum.imu_missed = static_cast<long long>(is.missed);
    sum.imu_checksum_errors = static_cast<long long>(is.checksum_errors);
    sum.imu_lockstep_timeouts = static_cast<long long>(is.lockstep_timeouts);
    sum.imu_dropped = static_cast<long long>(is.dropped);
    sum.body_steps = is.steps_estimated;
    sum.body_bound_exceeded = is.bound_exceeded;
    sum.body_chain_bound_exceeded = is.chain_bound_exceeded;
    sum.body_steps_conservative = is.steps_conservative;
    const CalibrationResult<double>& cal = imus->calibration();
    sum.calibration_pose = cal.pose == CalibrationPose::t_pose ? "t_pose" : "n_pose";
    sum.calibration_heading_deg = cal.heading_rad * 180.0 / 3.14159265358979323846;
    sum.calibration_t_s = seconds<double>(cal.t_ns);
    sum.calibration_sensors = cal.sensors_calibrated;
    if (!is.endpoint_errors_m.empty()) {
      std::vector<double> e = is.endpoint_errors_m, b = is.bounds_m;
      std::sort(e.begin(), e.end());
      std::sort(b.begin(), b.end());
      sum.body_error_p50_m = e[e.size() / 2];
      sum.body_error_p95_m = e[std::min(e.size() - 1, e.size() * 95 / 100)];
      sum.body_error_max_m = e.back();
      sum.body_bound_p50_m = b[b.size() / 2];
      sum.body_bound_max_m = b.back();
    }
  }

  // Criteria.
  auto fail = [&](const std::string& why) { sum.failed.push_back(why); };
  if (below_allowed)
    fail("min_distance_above_m: came within " + std::to_string(sum.min_distance_m) + " m (limit " +
         std::to_string(min_allowed) + ")");
  if (sum.contact) fail("contact: a capsule distance reached 0");
  if (s.criteria.min_distance_at_most_m && sum.min_distance_m > *s.criteria.min_distance_at_most_m) {
    fail("min_distance_at_most_m: closest approach " + std::to_string(sum.min_distance_m) +
         " m, the human was never in the way");
  }
  if (s.criteria.goal_reached && !sum.goal_reached)
    fail("goal_reached: final error " + std::to_string(sum.final_error_m) + " m");
  if (s.criteria.completion_time_at_most_s &&
      (sum.completion_time_s < 0 || sum.completion_time_s > *s.criteria.completion_time_at_most_s)) {
    fail("completion_time_at_most_s: " + std::to_string(sum.completion_time_s) + " s");
  }
  if (s.criteria.reaction_distance_m) {
    const auto [lo, hi] = *s.criteria.reaction_distance_m;
    if (sum.reaction_distance_m < lo || sum.reaction_distance_m > hi) {
      fail("reaction_distance_m: reacted at " + std::to_string(sum.reaction_distance_m) + " m");
    }
  }
  if (sum.steps_inside_fixture > 0) {
    fail("fixtures: " + std::to_string(sum.steps_inside_fixture) + " cycles inside a fixture's clearance (margin " +
         std::to_string(sum.fixture_margin_m) + " m)");
  }
  if (s.criteria.overshoot_at_most_m && sum.overshoot_m > *s.criteria.overshoot_at_most_m) {
    fail("overshoot_at_most_m: " + std::to_string(sum.overshoot_m) + " m past the path's end");
  }
  if (s.criteria.working_deviation_at_most_m &&
      std::max(sum.working_deviation_m, sum.working_entry_m) > *s.criteria.working_deviation_at_most_m) {
    fail("working_deviation_at_most_m: " + std::to_string(sum.working_deviation_m) + " m off a CA-off segment (" +
         std::to_string(sum.working_entry_m) + " m on entry)");
  }
  if (sum.max_joint_speed_ratio > 1.0 + 1e-12) fail("max_joint_speed_ratio above 1");
  if (s.cell.shape_command && sum.max_command_accel_ratio > 1.0 + 1e-9) {
    fail("max_command_accel_ratio: " + std::to_string(sum.max_command_accel_ratio) + " of the model's bound");
  }
  if (s.cell.shape_command && sum.max_command_jerk_ratio > 1.0 + 1e-9) {
    fail("max_command_jerk_ratio: " + std::to_string(sum.max_command_jerk_ratio) + " of the model's bound");
  }
  if (sum.step_errors > 0) fail("step_errors: " + std::to_string(sum.step_errors));
  if (sum.commands_rejected > 0) fail("commands_rejected: " + std::to_string(sum.commands_rejected));
  if (sum.link_stop_reason != "none") fail("robot link stopped: " + sum.link_stop_reason);
  if (sum.link_robot_refused > 0) fail("the robot refused " + std::to_string(sum.link_robot_refused) + " targets");
  sum.passed = sum.failed.empty();
  return res;
}

std::string summary_json(const Summary& s) {
  auto opt = [](double v) { return v < 0 ? nlohmann::json(nullptr) : nlohmann::json(v); };  // < 0: none
  nlohmann::json j = {{"scenario", s.scenario},
                      {"strategy", s.strategy},
                      {"rate_hz", s.rate_hz},
                      {"min_distance_m", s.min_distance_m},
                      {"critical_distance_m", s.critical_distance_m},
                      {"steps_below_critical", s.steps_below_critical},
                      {"steps_below_critical_robot_approaching", s.steps_below_critical_robot_approaching},
                      {"contact", s.contact},
                      {"goal_reached", s.goal_reached},
                      {"completion_time_s", opt(s.completion_time_s)},
                      {"nominal_time_s", s.nominal_time_s},
                      {"path_bound_time_s", opt(s.path_bound_time_s)},
                      {"task_bound_time_s", opt(s.task_bound_time_s)},
                      {"final_error_m", s.final_error_m},
                      {"overshoot_m", s.overshoot_m},
                      {"fixture_margin_m", s.fixture_margin_m},
                      {"steps_inside_fixture", s.steps_inside_fixture},
                      {"working_deviation_m", s.working_deviation_m},
                      {"working_entry_m", s.working_entry_m},
                      {"max_joint_speed_ratio", s.max_joint_speed_ratio},
                      {"max_joint_accel_rad_s2", s.max_joint_accel_rad_s2},
                      {"max_command_step_rad", s.max_command_step_rad},
                      {"max_command_accel_ratio", s.max_command_accel_ratio},
                      {"max_command_jerk_ratio", s.max_command_jerk_ratio},
                      {"max_pairs", s.max_pairs},
                      {"pairs_dropped", s.pairs_dropped},
                      {"reaction_distance_m", opt(s.reaction_distance_m)},
                      {"step_errors", s.step_errors},
                      {"commands_rejected", s.commands_rejected},
                      {"steps_person_remembered", s.steps_person_remembered},
                      {"steps_person_stop", s.steps_person_stop},
                      {"steps_supervisor_slow", s.steps_supervisor_slow},
                      {"steps_supervisor_stop", s.steps_supervisor_stop},
                      {"first_supervisor_stop_s", opt(s.first_supervisor_stop_s)},
                      {"steps_supervisor_acted", s.steps_supervisor_acted},
                      {"steps_limits_scaled", s.steps_limits_scaled},
                      {"human_source", s.human_source},
                      {"robot_link", s.robot_link},
                      {"passed", s.passed},
                      {"failed", s.failed}};
  if (s.robot_link != "direct") {
    j["link"] = {{"commands_sent", s.link_commands},
                 {"late_or_missed", s.link_late},
                 {"round_trip_max_ms", s.link_round_trip_max_ms},
                 {"stop_reason", s.link_stop_reason},
                 {"robot_refused", s.link_robot_refused}};
  }
  if (s.laser_scans >= 0) {
    j["laser"] = {{"scans", s.laser_scans},
                  {"scans_lost", s.laser_scans_lost},
                  {"steps_without_estimate_near", s.laser_steps_without_estimate},
                  {"first_estimate_s", opt(s.laser_first_estimate_s)},
                  {"position_error_p50_m", opt(s.laser_error_p50_m)},
                  {"position_error_p95_m", opt(s.laser_error_p95_m)},
                  {"position_error_max_m", opt(s.laser_error_max_m)}};
  }
  if (s.imu_samples >= 0) {
    j["sensors"] = {{"imu_link", s.imu_link},
                    {"imu_samples", s.imu_samples},
                    {"imu_missed", s.imu_missed},
                    {"imu_checksum_errors", s.imu_checksum_errors},
                    {"imu_lockstep_timeouts", s.imu_lockstep_timeouts},
                    {"imu_dropped", s.imu_dropped},
                    {"imu_polls", s.imu_polls},
                    {"imu_no_reply", s.imu_no_reply},
                    {"imu_incomplete", s.imu_incomplete},
                    {"imu_implausible", s.imu_implausible},
                    {"steps_estimated", s.body_steps},
                    {"steps_conservative", s.body_steps_conservative},
                    {"calibration",
                     {{"pose", s.calibration_pose},
                      {"heading_deg", s.calibration_heading_deg},
                      {"t_s", s.calibration_t_s},
                      {"sensors_calibrated", s.calibration_sensors}}},
                    {"endpoint_error_p50_m", opt(s.body_error_p50_m)},
                    {"endpoint_error_p95_m", opt(s.body_error_p95_m)},
                    {"endpoint_error_max_m", opt(s.body_error_max_m)},
                    {"bound_p50_m", opt(s.body_bound_p50_m)},
                    {"bound_max_m", opt(s.body_bound_max_m)},
                    {"bound_exceeded", s.body_bound_exceeded},
                    {"chain_bound_exceeded", s.body_chain_bound_exceeded}};
  }
  return j.dump(2);
}

std::string write_outputs(const RunResult& r, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return "cannot create " + dir + ": " + ec.message();
  std::ofstream csv(dir + "/trace.csv");
  if (!csv) return "cannot write " + dir + "/trace.csv";
  csv << "t_s";
  for (int i = 1; i <= 7; ++i) csv << ",q" << i << "_rad";
  for (int i = 1; i <= 7; ++i) csv << ",qd" << i << "_cmd_radps";
  csv << ",ee_x_m,ee_y_m,ee_z_m,ee_speed_mps,goal_x_m,goal_y_m,goal_z_m,d_min_m,v_rel_mps,"
         "robot_point_x_m,robot_point_y_m,robot_point_z_m,human_point_x_m,human_point_y_m,human_point_z_m,"
         "robot_capsule,human_capsule,segment,mode,gamma,beta,goal_held,d_cr_eff_m,gamma_threat,guard_m,supervisor,s_p_"
         "m,"
         "supervisor_scale,path_ahead_m,limits_scale,v_rep_mps,human_towards_mps,pairs,law_speed_scale,position_"
         "limited\n";
  csv.precision(9);
  for (const auto& row : r.trace) {
    csv << row.t;
    for (int i = 0; i < 7; ++i) csv << ',' << row.q[i];
    for (int i = 0; i < 7; ++i) csv << ',' << row.qd[i];
    csv << ',' << row.ee.x() << ',' << row.ee.y() << ',' << row.ee.z() << ',' << row.ee_speed << ',' << row.goal.x()
        << ',' << row.goal.y() << ',' << row.goal.z() << ',' << row.d_min << ',' << row.v_rel << ',' << row.p_robot.x()
        << ',' << row.p_robot.y() << ',' << row.p_robot.z() << ',' << row.p_human.x() << ',' << row.p_human.y() << ','
        << row.p_human.z() << ',' << row.robot_capsule << ',' << row.human_capsule << ',' << row.segment << ','
        << row.mode << ',' << row.gamma << ',' << row.beta << ',' << int(row.hold) << ',' << row.d_cr_eff << ','
        << row.gamma_threat << ',' << row.guard << ',' << row.supervisor << ',' << row.s_p << ',' << row.speed_scale
        << ',' << row.path_ahead << ',' << row.limits_scale << ',' << row.v_rep << ',' << row.human_towards << ','
        << row.pairs << ',' << row.law_speed_scale << ',' << row.position_limited << '\n';
  }
  std::ofstream caps(dir + "/human_at_closest.csv");
  caps << "ax_m,ay_m,az_m,bx_m,by_m,bz_m,radius_m\n";
  for (const auto& c : r.human_at_closest) {
    caps << c.a.x() << ',' << c.a.y() << ',' << c.a.z() << ',' << c.b.x() << ',' << c.b.y() << ',' << c.b.z() << ','
         << c.radius << '\n';
  }
  // The scene per trace row, for the replay page (boards/sim/replay.py):
  // one line per capsule, the robot's first, then each person's five.
  std::ofstream scene(dir + "/capsules.csv");
  if (!scene) return "cannot write " + dir + "/capsules.csv";
  scene << "t_s,body,index,ax_m,ay_m,az_m,bx_m,by_m,bz_m,radius_m\n";
  scene.precision(6);
  const auto line = [&](double t, const std::string& body, std::size_t index, const Capsule<double>& c) {
    scene << t << ',' << body << ',' << index << ',' << c.a.x() << ',' << c.a.y() << ',' << c.a.z() << ',' << c.b.x()
          << ',' << c.b.y() << ',' << c.b.z() << ',' << c.radius << '\n';
  };
  for (const auto& row : r.trace) {
    for (std::size_t j = 0; j < row.robot.size(); ++j) line(row.t, "robot", j, row.robot[j]);
    for (std::size_t j = 0; j < row.people.size(); ++j) {
      line(row.t, "person" + std::to_string(j / kHumanCapsules + 1), j % kHumanCapsules, row.people[j]);
    }
  }
  nlohmann::json sj;
  sj["floor_z_m"] = r.floor_known ? nlohmann::json(r.floor_z_m) : nlohmann::json(nullptr);
  sj["units"] = "m, s; robot base frame (x forward, y left, z up)";
  std::ofstream(dir + "/scene.json") << sj.dump(2) << '\n';
  std::ofstream nom(dir + "/nominal_path.csv");
  nom << "x_m,y_m,z_m\n";
  for (const auto& p : r.nominal) nom << p.x() << ',' << p.y() << ',' << p.z() << '\n';
  std::ofstream(dir + "/summary.json") << summary_json(r.summary) << '\n';
  return {};
}

}  // namespace sidestep::sim
