// sidestep core: the cell's logic around the control law, one cycle at a
// time. Every cell (the simulation, an industrial PC) runs this same code.
// The cell composes its parts, each with its own configuration and
// validate() (core/config_check.hpp), in this order every cycle:
//   - the person policy (core/person_policy.hpp): what the controller
//     assumes about people it cannot see (unknown is not empty),
//   - the working guard (core/working_guard.hpp) on CA-off segments,
//   - the control law (control_step, core/control_law.hpp),
//   - the supervisor's gate (core/supervisor_gate.hpp, ISO/TS 15066 speed
//     and separation monitoring) on the law's command,
//   - the safety controller's word (core/safety_io.hpp): its stop bits,
//     its link, its acknowledge button and its reduced speed,
//   - the stop ramp (core/stop_ramp.hpp): every stop (safety controller,
//     person policy, supervisor, refused step) as one ramped speed override,
//   - the shaper (core/shaping.hpp) within the robot's acceleration and
//     jerk bounds,
//   - the goal drive (core/goal_drive.hpp): the goal point along the path,
//     held while the person is in the safety zone (the paper's automotive
//     algorithm) or while guarding.
// Pure, noexcept, allocation-free; time comes in as integer nanoseconds.
#pragma once

#include <cstdint>
#include <limits>

#include "sidestep/core/cell_common.hpp"
#include "sidestep/core/control_law.hpp"
#include "sidestep/core/fixtures.hpp"
#include "sidestep/core/goal_drive.hpp"
#include "sidestep/core/path.hpp"
#include "sidestep/core/person_policy.hpp"
#include "sidestep/core/restart_latch.hpp"
#include "sidestep/core/safety_io.hpp"
#include "sidestep/core/shaping.hpp"
#include "sidestep/core/stop_ramp.hpp"
#include "sidestep/core/supervisor.hpp"
#include "sidestep/core/supervisor_gate.hpp"
#include "sidestep/core/working_guard.hpp"

namespace sidestep {

enum class CellStrategy : unsigned char {
  avoid,  ///< sidestep: bend the path around the person
  stop,   ///< the industrial baseline: no avoidance, the supervisor alone (ISO/TS 15066 SSM)
};

/// What the cell does this cycle.
enum class CellMode : unsigned char {
  avoid,    ///< CA segment: the law with repulsion
  guard,    ///< CA-off segment, person within the guard: repulsion on, goal held
  working,  ///< CA-off segment: attraction only
  stopped,  ///< a stop (see StopReason) is ramping the speed down or holds it at 0
};

[[nodiscard]] constexpr const char* to_string(CellMode m) noexcept {
  switch (m) {
    case CellMode::avoid:
      return "avoid";
    case CellMode::guard:
      return "guard";
    case CellMode::working:
      return "working";
    case CellMode::stopped:
      return "stopped";
  }
  return "?";
}

/// The cell's configuration: one part per concept. Units in the names;
/// times in ns.
template <typename S>
struct CellConfig {
  CellStrategy strategy = CellStrategy::avoid;
  GoalDriveConfig<S> goal{};
  WorkingGuardConfig<S> guard{};
  StopRampConfig<S> stop{};
  PersonPolicyConfig<S> person{};
  EstimateBounds<S> estimate{};
  /// The last line (core/supervisor_gate.hpp), after the law, every cycle.
  /// Its stopping time is the longer of supervisor.stopping_time_s and the
  /// stop ramp, set by make(); T_r is the estimate's latency plus one
  /// period plus supervisor.extra_reaction_time_s; Z_d is estimate.error_m.
  bool supervisor_enabled = true;
  SupervisorConfig<S> supervisor{};
  /// Shape the command within the robot model's acceleration and jerk
  /// bounds (core/shaping.hpp), last, after the supervisor and the stops.
  /// make() adds the shaper's lag to the supervisor's reaction time and
  /// its braking time to the stopping time, so that the supervisor's S_p
  /// holds for the shaped command.
  bool shape_command = true;
  /// The cell program's restart rule (core/restart_latch.hpp): start held
  /// until the inputs are fresh, latch every stop until acknowledge().
  /// Off: a stop lifts with its cause (the simulation's paper figures).
  bool latch_stops = false;
  /// The safety controller's process data (used when CellInput::safety is configured).
  SafetyIoConfig<S> safety{};
  /// The cell's static fixtures (core/fixtures.hpp): no robot capsule is
  /// commanded into a fixture's clearance, the TCP never into a workpiece.
  /// Not people: the person policy, the guard and the supervisor never see
  /// them. The damper's time is at least the cycle's period.
  FixtureSet<S> fixtures{};
};

/// Every part's validate(), in one place: the cell and the board loader
/// call this.
template <typename S>
[[nodiscard]] CellCheck<S> validate(const CellConfig<S>& c) noexcept {
  for (const CellCheck<S> part : {validate(c.guard), validate(c.stop), validate(c.person), validate(c.estimate),
                                  validate(c.supervisor), validate(c.goal), validate(c.safety)}) {
    if (!part.ok()) return part;
  }
  int index = -1;
  if (const FixtureError e = validate(c.fixtures, S(0), index); e != FixtureError::none) {
    CellCheck<S> bad;
    bad.field = CellField::fixture;
    bad.rule = to_string(e);
    bad.element = index;
    return bad;
  }
  return {};
}

/// A configuration error of the cell: which field, its value and the rule,
/// or the controller model's own check.
template <typename S>
struct CellDiagnostic {
  CellField field = CellField::none;
  S value = S(0);
  const char* rule = "";
  Diagnostic<S> controller{};
  [[nodiscard]] bool ok() const noexcept { return field == CellField::none && controller.ok(); }
};

template <typename S, int N>
struct CellInput {
  std::int64_t t_ns = 0;                     ///< time now (ns), >= 0, never decreasing
  std::int64_t dt_ns = 0;                    ///< cycle period (ns), > 0
  VecN<S, N> q_rad = VecN<S, N>::Zero();     ///< measured joint positions
  VecN<S, N> qd_radps = VecN<S, N>::Zero();  ///< measured (or last commanded) joint speeds
  SensorReport report = SensorReport::no_data;
  /// A stop from outside the core's own rules: a lost robot link
  /// (robot_link), a signal or the end of a timed run (requested). The
  /// ramp starts in this cycle.
  StopReason stop_request = StopReason::none;
  /// What the person source could not fit into `observed` (bodies or
  /// capsules; its set was full). Any is a stop (too_many_obstacles), as
  /// the person policy's own overflow: a person the cell cannot hold is not
  /// one it may forget. Counted into PersonPolicyOutput::capsules_dropped.
  int source_dropped = 0;
  /// The safety controller's process data and link (core/safety_io.hpp);
  /// not configured: the cell has none.
  SafetyIoInput safety{};
  /// The observation's age at t_ns (ns; its sample's arrival): beyond the
  /// estimate's latency bound (EstimateBounds::latency_ns, which d_cr
  /// already covers), the person policy grows its bodies by how far they
  /// could have walked and counts their timeout from the sample.
  std::int64_t observed_age_ns = 0;
  /// How long a sensor of the person estimate has been stale
  /// (BodyEstimate::stale_sensor_ns): its segment is a reach sphere, which
  /// bounds the person; past the person policy's timeout the cell stops
  /// (sensor_lost): a sensor does not stay lost unnoticed.
  std::int64_t sensor_stale_ns = 0;
};

template <typename S, int N>
struct CellOutput {
  VecN<S, N> qd_cmd = VecN<S, N>::Zero();  ///< joint speeds to command (rad/s), after the override
  CellMode mode = CellMode::avoid;
  StopReason stop_reason = StopReason::none;
  S override_ratio = S(1);  ///< the speed override applied (1: none, 0: stopped)
  bool goal_held = false;   ///< the goal point waited this cycle
  int segment = 0;          ///< the goal's segment during the cycle
  S guard_m = S(0);         ///< the working guard's distance this cycle (0: guard off)
  /// On a working segment: the distance (m) from the path ahead of the goal
  /// to the nearest obstacle (infinity elsewhere); below guard_m the goal
  /// waits.
  S path_ahead_m = std::numeric_limits<S>::infinity();
  Vec3<S> goal_m = Vec3<S>::Zero();  ///< the goal point on the path (the law's, but with a detour)
  /// The workpiece the law's attraction went round this cycle (-1: none;
  /// attraction_goal in core/fixtures.hpp): the law aimed in front of the
  /// goal's face, not at the goal.
  int detour = -1;
  StepStatus status = StepStatus::ok;
  StepOutput<S, N> law{};            ///< the law's values (d_min, closest pair, gamma, beta, ...)
  SupervisorOutput<S> supervisor{};  ///< the last line's verdict and S_p's terms
  /// The share of the law's command the supervisor kept (1: it did not
  /// act; with avoidance |gated| / |law's|, the gate having removed what
  /// closes a pair within S_p; the stop baseline: its scale).
  S supervisor_scale = S(1);
  /// The gate changed the command for a person's sake (SupervisorGate::
  /// people_bound): supervisor_scale also falls below 1 where only a
  /// fixture's limit bound it.
  bool supervisor_acted = false;
  /// The factor that took the gated command back into the law's joint
  /// limits (1: it was within; law::scale_into_joint_limits): the gate's
  /// projection can move a joint faster than the law let it.
  S limits_scale = S(1);
  VecN<S, N> qd_target = VecN<S, N>::Zero();  ///< the command before the shaper (the gated law x override)
  bool shaped = false;                        ///< the shaper's bounds acted (qd_cmd != qd_target)
  /// The person policy's verdict (core/person_policy.hpp): the people the
  /// law was given, fresh (age 0) or remembered (radii inflated), and the
  /// stop it called for. stop_reason reports a refused step (step_error)
  /// before it.
  PersonPolicyOutput<S> people{};
  /// The safety controller's verdict; when its acknowledge bit rose, what
  /// the acknowledgement did (safety_ack).
  SafetyIoVerdict<S> safety{};
  RestartAck safety_ack = RestartAck::nothing_latched;
  FixtureReport<S> fixtures{};  ///< the nearest fixture pair and how many limits were built
};

/// The cell: path, goal point, mode, person policy and law. Build it once
/// (it holds the path, the model and the step's workspace), then call step
/// every cycle.
template <typename S, int N, int PathCap = 16>
class CellController {
 public:
  CellController() = default;

  /// Checks the configuration (validate()) and the controller model; on
  /// success the cell is ready at the start of the path.
  [[nodiscard]] CellDiagnostic<S> make(const RobotModel<S, N>& robot, const AvoidanceParams<S>& params,
                                       const CellConfig<S>& cfg, const Path<S, PathCap>& path) noexcept {
    *this = CellController{};
    CellDiagnostic<S> d;
    if (const CellCheck<S> c = validate(cfg); !c.ok()) {
      d.field = c.field;
      d.value = c.value;
      d.rule = c.rule;
      return d;
    }
    if (path.size() == 0) {
      d.field = CellField::path;
      d.rule = "must have a segment";
      return d;
    }
    d.controller = ControllerModel<S, N>::make(robot, params, model_);
    if (!d.controller.ok()) return d;
    cfg_ = cfg;
    // The cell stops the robot by its ramp; a robot that needs longer says so.
    cfg_.supervisor.stopping_time_s = std::max(cfg.supervisor.stopping_time_s, cfg.stop.ramp_s);
    // The stop baseline monitors no speed: ISO 13855's approach speeds.
    if (cfg.strategy == CellStrategy::stop) cfg_.supervisor.iso13855_human_speed = true;
    bounds_.qd_max_radps = robot.qd_max_radps;
    bounds_.qdd_max_radps2 = robot.qdd_max_radps2;
    bounds_.qddd_max_radps3 = robot.qddd_max_radps3;
    if (cfg.shape_command) {
      // The shaped command brakes at qdd_max at most and starts braking up
      // to lag_s late: S_p must cover both.
      cfg_.supervisor.stopping_time_s = std::max(cfg_.supervisor.stopping_time_s, bounds_.full_stop_s());
      cfg_.supervisor.extra_reaction_time_s += bounds_.lag_s();
    }
    SupervisorGateSetup<S> gs;
    gs.enabled = cfg.supervisor_enabled;
    gs.avoid = cfg.strategy == CellStrategy::avoid;
    gs.terms = cfg_.supervisor;
    gs.shaper_lag_s = bounds_.lag_s();
    gs.person_speed_mps = cfg.person.speed_mps;
    gs.estimate = cfg.estimate;
    gs.critical_m = params.d_cr_m;
    gate_ = SupervisorGate<S, N>(gs);
    people_ = PersonPolicy<S>(cfg.person);
    latch_ = RestartLatch(cfg.latch_stops);
    safety_ = SafetyIoMonitor<S>(cfg.safety);
    guard_ = WorkingGuard<S>(cfg.guard);
    ramp_ = StopRamp<S>(cfg.stop);
    if (cfg.latch_stops) ramp_.hold();
    path_ = path;
    drive_.accel_mps2 = cfg.goal.accel_mps2;
    return d;
  }

  [[nodiscard]] bool valid() const noexcept { return model_.valid(); }

  /// One cycle. `observed` is the sensor's obstacle set (read only when
  /// in.report is `people`). Returns the law's status; on an error the
  /// command is zero and the cell holds.
  [[nodiscard]] StepStatus step(const CellInput<S, N>& in, const ObstacleSet<S>& observed,
                                CellOutput<S, N>& out) noexcept {
    out = CellOutput<S, N>{};
    if (!started_) {
      // The goal orientation (keep_orientation) is the TCP's at the start.
      KinematicsData<S, N> k0;
      forward_kinematics(model_.robot().chain, in.q_rad, k0);
      goal_R_ = k0.tcp.R;
      people_.start(in.t_ns);
      started_ = true;
    }
    out.safety = safety_.update(in.safety);
    // The safety controller's acknowledge button, judged as the operator's
    // word between cycles: on the last cycle's causes and inputs.
    if (out.safety.acknowledged) out.safety_ack = latch_.acknowledge();
    people_.resolve(in.t_ns, in.report, observed, obstacles_, out.people,
                    in.observed_age_ns - cfg_.estimate.latency_ns);
    if (in.source_dropped > 0) {
      out.people.capsules_dropped += in.source_dropped;
      out.people.stop = StopReason::too_many_obstacles;
    }
    if (out.people.stop == StopReason::none && in.sensor_stale_ns > cfg_.person.timeout_ns) {
      out.people.stop = StopReason::sensor_lost;
    }
    const S dt_s = seconds<S>(in.dt_ns);

    // The guard of CA-off segments, on the distance of the previous cycle.
    out.segment = goal_.segment;
    const bool avoid = cfg_.strategy == CellStrategy::avoid;
    const bool ca_segment = path_[goal_.segment].avoidance_enabled;
    const bool ca = guard_working_segment(avoid, ca_segment, out);

    StepInput<S, N> si;
    si.t_ns = in.t_ns;
    si.dt_ns = in.dt_ns;
    si.q_rad = in.q_rad;
    si.qd_radps = in.qd_radps;
    si.goal_m = goal_position(path_, goal_);
    si.goal_R = goal_R_;
    si.goal_velocity_mps = goal_velocity(path_, goal_, dt_s, drive_);  // the last cycle's drive
    // The last command was not carried out in full.
    si.freeze_integral = ramp_.override_ratio() < S(1) || supervisor_scale_ < S(1) || shaped_;
    si.avoidance_enabled = avoid && ca;
    si.estimate_error_m = cfg_.estimate.error_m;
    si.latency_ns = cfg_.estimate.latency_ns;
    out.goal_m = si.goal_m;
    aim(si, out.detour);
    out.status = control_step(model_, state_, data_, si, obstacles_, out.law);
    out.mode = si.avoidance_enabled ? (ca_segment ? CellMode::avoid : CellMode::guard) : CellMode::working;
    last_d_min_ = out.law.d_min_m;
    last_closing_mps_ = out.law.closing_mps;
    last_d_cr_eff_ = out.law.d_cr_eff_m;

    // Stops: the person policy, the supervisor (the stop strategy's only
    // rule) and a refused step, all through one ramped override.
    StopReason reason = out.people.stop;
    // The supervisor's scale takes effect at once when it falls. In the stop
    // baseline it comes back over the stop ramp (no step up in speed when it
    // lifts); with avoidance a retreat must never wait for a ramp.
    GateInput<S, N> gi;
    gi.dt_ns = in.dt_ns;
    gi.override_ratio = ramp_.override_ratio();
    gi.status = out.status;
    gi.law = &out.law;
    gi.data = &data_;
    gi.shaper = cfg_.shape_command && shaper_.initialized ? &shaper_ : nullptr;
    gi.people = &people_;
    const int n_fixture = limit_fixtures(in.q_rad, out, dt_s);
    gi.extra = fixture_half_.data();
    gi.n_extra = n_fixture;
    // With avoidance the gate removes what closes a pair within S_p from
    // the command itself; the stop baseline scales the whole command.
    VecN<S, N> qd_gated = out.law.qd_cmd;
    const S verdict_scale = gate_.gate(gi, qd_gated, out.supervisor);
    supervisor_scale_ = avoid ? verdict_scale : ramp_.limit_rise(supervisor_scale_, verdict_scale, dt_s);
    const S scale = supervisor_scale_;
    if (!avoid) {
      qd_gated = out.law.qd_cmd * scale;
      if (n_fixture > 0) (void)project_half_spaces(fixture_half_.data(), n_fixture, qd_gated);
    }
    out.limits_scale = law::scale_into_joint_limits(model_.robot(), model_.params(), in.q_rad, dt_s, qd_gated);
    if (reason == StopReason::none && gate_.stopped()) reason = StopReason::protective_stop;
    if (out.status != StepStatus::ok) reason = StopReason::step_error;
    if (reason == StopReason::none) reason = in.stop_request;
    // The safety controller's word comes first: its reason is the one reported.
    if (out.safety.stop != StopReason::none) reason = out.safety.stop;
    reason = latch_.update(reason, in.report != SensorReport::no_data && out.safety.fresh);
    const S override_ratio = ramp_.update(reason != StopReason::none, dt_s, out.safety.speed_limit);
    out.override_ratio = override_ratio;
    out.stop_reason = reason;
    if (reason != StopReason::none) out.mode = CellMode::stopped;
    out.supervisor_scale = scale;
    out.supervisor_acted = gate_.people_bound();
    out.qd_target = qd_gated * override_ratio;
    out.qd_cmd = out.qd_target;
    if (cfg_.shape_command) {
      (void)shape_command(bounds_, dt_s, out.qd_target, in.qd_radps, shaper_);
      out.qd_cmd = shaper_.qd_radps;
      out.shaped = !(out.qd_cmd == out.qd_target);
    }
    shaped_ = out.shaped;

    // The goal point (core/goal_drive.hpp).
    GoalSituation<S> gsit;
    gsit.avoid = avoid;
    gsit.ca = ca;
    gsit.ca_segment = ca_segment;
    gsit.in_safety_zone = out.law.in_safety_zone;
    gsit.path_ahead_blocked = out.path_ahead_m < out.guard_m;
    gsit.step_ok = out.status == StepStatus::ok;
    gsit.lag_m = out.law.error_m.norm();
    gsit.override_ratio = override_ratio;
    gsit.supervisor_scale = scale;
    const GoalDrive<S> drive = drive_goal(cfg_.goal, gsit, out.goal_held);
    advance_goal(path_, dt_s, drive, goal_);
    drive_ = drive;
    return out.status;
  }

  /// A cyclic task: once the goal has finished a closed path (its end is
  /// its start), it starts the path again; false (and nothing changed)
  /// when it has not finished or the path is not closed.
  [[nodiscard]] bool restart_path() noexcept {
    if (!goal_.finished || path_.size() == 0) return false;
    if (!(path_[path_.size() - 1].end_m - path_[0].start_m).isZero(S(1e-9))) return false;
    goal_ = GoalPoint<S>{};
    drive_ = GoalDrive<S>{};
    return true;
  }
  /// The operator confirms that nobody is in the cell: forget a lost person.
  void acknowledge_clear() noexcept { people_.acknowledge_clear(); }
  /// The operator's word to restart after a latched stop (latch_stops):
  /// accepted only when the last cycle called for no stop and had fresh inputs.
  [[nodiscard]] RestartAck acknowledge() noexcept { return latch_.acknowledge(); }
  /// The robot was stopped outside the cell's command (its link dropped
  /// and the controller braked it): the override is 0 at once, the shaper
  /// restarts from the measured speeds, and `why` latches until
  /// acknowledge(), so that a restarted link finds the cell at rest.
  void hold(StopReason why) noexcept {
    ramp_.hold();
    shaper_ = {};
    latch_.force(why);
  }
  /// The stop that holds the cell until acknowledge() (none: running).
  [[nodiscard]] StopReason latched() const noexcept { return latch_.latched(); }

  [[nodiscard]] const ControllerData<S, N>& data() const noexcept { return data_; }
  [[nodiscard]] const ControllerModel<S, N>& model() const noexcept { return model_; }
  [[nodiscard]] const Path<S, PathCap>& path() const noexcept { return path_; }
  [[nodiscard]] const GoalPoint<S>& goal() const noexcept { return goal_; }
  /// The obstacles the law was given in the last cycle (fresh or remembered).
  [[nodiscard]] const ObstacleSet<S>& obstacles() const noexcept { return obstacles_; }
  /// The configuration as made: the supervisor's terms carry the cell's
  /// stopping time and the shaper's lag.
  [[nodiscard]] const CellConfig<S>& config() const noexcept { return cfg_; }
  /// From the first cycle of a stop to the command at rest, at most: the
  /// stopping time the supervisor's S_p assumes and the shaper's lag (its
  /// reaction-time share), as made.
  [[nodiscard]] S stop_budget_s() const noexcept {
    return cfg_.supervisor.stopping_time_s + (cfg_.shape_command ? bounds_.lag_s() : S(0));
  }
  /// S_p(0) as the supervisor's gate computes it for a fresh person: the
  /// protective separation distance (m) from a person approaching at
  /// human_speed_mps (>= 0) from a robot at rest, at the full stopping time,
  /// for a control period dt_ns; NaN for a non-finite input. With
  /// avoidance the gate keeps it beyond d_cr; the simulation's campaigns
  /// place every person beyond d_cr + it at t = 0.
  [[nodiscard]] S protective_separation_at_rest(S human_speed_mps, std::int64_t dt_ns) const noexcept {
    return gate_.protective_separation_at_rest(human_speed_mps, dt_ns);
  }

 private:
  /// Where the law's attraction aims: the goal, or round a workpiece's
  /// edge (attraction_goal) from where the TCP was at the last cycle. A
  /// detour's aim moves with the TCP: the goal's velocity is not the aim's
  /// and is not fed forward.
  void aim(StepInput<S, N>& si, int& detour) const noexcept {
    detour = -1;
    if (cfg_.fixtures.count == 0 || !data_.kinematics_valid) return;
    si.goal_m = attraction_goal(cfg_.fixtures, data_.kin.tcp.p, si.goal_m, detour);
    if (detour >= 0) si.goal_velocity_mps.setZero();
  }

  /// The fixtures' limits on this cycle's command (fixture_half_), to be
  /// projected onto with the people's; on a workpiece the integral's part
  /// into it is dropped. Returns their number.
  int limit_fixtures(const VecN<S, N>& q_rad, CellOutput<S, N>& out, S dt_s) noexcept {
    const FixtureSet<S>& fx = cfg_.fixtures;
    if (fx.count == 0 || out.status != StepStatus::ok || !data_.kinematics_valid) return 0;
    const bool shaped = cfg_.shape_command && shaper_.initialized;
    const FixturePrediction<S, N> predict{q_rad, out.law.qd_cmd * ramp_.override_ratio(), dt_s};
    const int n =
        fixture_limits(fx, model_.robot(), data_.kin, data_.robot, data_.J_e_pos, ramp_.override_ratio(),
                       std::max(fx.approach_s, dt_s), fixture_half_.data(), out.fixtures,
                       shaped ? shaper_.qd_radps : VecN<S, N>::Zero(), shaped ? bounds_.lag_s() : S(0), &predict);
    if (out.fixtures.tcp_margin_m < kFixtureContact_m<S>) {
      const S into = state_.psi_i.dot(out.fixtures.tcp_normal);
      if (into < S(0)) state_.psi_i -= into * out.fixtures.tcp_normal;
    }
    return n;
  }

  /// The guard of CA-off segments, on the previous cycle's distance, and
  /// the path ahead: on a working segment the goal waits while somebody is
  /// within the guard's distance of where the tool goes next. Returns
  /// whether avoidance is on this cycle.
  bool guard_working_segment(bool avoid, bool ca_segment, CellOutput<S, N>& out) noexcept {
    constexpr S kNone = std::numeric_limits<S>::infinity();
    out.guard_m = guard_.update(last_d_min_, last_closing_mps_, last_d_cr_eff_, ca_segment ? kNone : approach_gap());
    out.path_ahead_m = !ca_segment && out.guard_m > S(0) ? path_ahead_distance() : kNone;
    return ca_segment || (guard_.engaged() && avoid);
  }

  /// The guard's look at every obstacle, not only the closest pair: the
  /// least, over obstacle and robot capsules, of their distance (the robot's
  /// capsules of the last cycle) less the guard's growth_s x the speed at
  /// which the obstacle's closest point approaches the robot (its endpoint
  /// velocities interpolated there, along the separation; a remembered
  /// person's capsule also grows at the person policy's speed). A walker
  /// closing from beyond a nearer, still hand engages the guard as early as
  /// if they were the closest. An obstacle whose distance cannot be taken
  /// engages it (-infinity).
  [[nodiscard]] S approach_gap() const noexcept {
    const RobotCapsuleSet<S>& robot = data_.robot;
    S gap = std::numeric_limits<S>::infinity();
    CapsuleDistance<S> d;
    for (int j = 0; j < obstacles_.size(); ++j) {
      const S grows = people_.remembered(j) ? cfg_.person.speed_mps : S(0);
      for (int i = 0; i < robot.size(); ++i) {
        if (capsule_distance(robot[i], obstacles_[j], d) != DistanceStatus::ok) {
          return -std::numeric_limits<S>::infinity();
        }
        const S approach = std::max(obstacles_.point_velocity(j, d.t).dot(d.direction), S(0)) + grows;
        gap = std::min(gap, d.distance - guard_.growth_s() * approach);
      }
    }
    return gap;
  }

  /// The path ahead of the goal, as close as it comes to an obstacle (m):
  /// the tool capsule swept along the goal's segment over the cell's stop
  /// budget at the segment's speed (a chord, its radius grown by the arc's
  /// sagitta, so the chord's capsule holds the arc's). An obstacle whose
  /// distance cannot be taken counts as touching it.
  [[nodiscard]] S path_ahead_distance() const noexcept {
    const PathSegment<S>& seg = path_[goal_.segment];
    const RobotModel<S, N>& robot = model_.robot();
    Capsule<S> sweep;
    sweep.a = seg.at(goal_.arc_m);
    sweep.b = seg.at(goal_.arc_m + seg.speed_mps * stop_budget_s());
    sweep.radius = robot.n_capsules > 0 ? robot.capsules[robot.n_capsules - 1].radius_m : S(0);
    if (seg.type == SegmentType::arc) {
      const S r = (seg.start_m - seg.centre_m).norm();
      const S half = (sweep.b - sweep.a).norm() / S(2);
      sweep.radius += r - std::sqrt(std::max(r * r - half * half, S(0)));
    }
    S nearest = std::numeric_limits<S>::infinity();
    CapsuleDistance<S> d;
    for (int j = 0; j < obstacles_.size(); ++j) {
      if (capsule_distance(sweep, obstacles_[j], d) != DistanceStatus::ok) return S(0);
      nearest = std::min(nearest, d.distance);
    }
    return nearest;
  }

  ControllerModel<S, N> model_{};
  ControllerState<S> state_{};
  ControllerData<S, N> data_{};
  CellConfig<S> cfg_{};
  Path<S, PathCap> path_{};
  GoalPoint<S> goal_{};
  GoalDrive<S> drive_{};  ///< how the goal moved in the last cycle
  Mat3<S> goal_R_ = Mat3<S>::Identity();
  ObstacleSet<S> obstacles_{};
  PersonPolicy<S> people_{};
  WorkingGuard<S> guard_{};
  SupervisorGate<S, N> gate_{};
  std::array<HalfSpace<S, N>, kMaxFixtureLimits> fixture_half_{};
  StopRamp<S> ramp_{};
  RestartLatch latch_{};
  SafetyIoMonitor<S> safety_{};
  bool started_ = false;
  S supervisor_scale_ = S(1);
  MotionBounds<S, N> bounds_{};
  ShaperState<S, N> shaper_{};
  bool shaped_ = false;
  S last_d_min_ = std::numeric_limits<S>::infinity();
  S last_closing_mps_ = S(0);
  S last_d_cr_eff_ = S(0);
};

}  // namespace sidestep
