// sidestep core: the cell's logic around the control law, one cycle at a
// time. Every cell (the simulation, an industrial PC) runs this same code:
//   - what the controller assumes about people it cannot see (the person
//     policy below: unknown is not empty),
//   - the goal point along the path, held while the person is in the safety
//     zone (the paper's automotive algorithm) or while guarding,
//   - the guard on CA-off (working) segments,
//   - the control law (control_step),
//   - the supervisor (core/supervisor.hpp, ISO/TS 15066 speed and
//     separation monitoring) on the law's command, every cycle. With
//     avoidance it holds any motion towards a person inside S_p(0) and
//     slows one inside S_p; the stop strategy (the industrial baseline) is
//     the supervisor alone, with ISO 13855's approach speeds, latched,
//   - the stops (person policy, supervisor, refused step) as one speed
//     override ramped over stop_ramp_s.
// Pure, noexcept, allocation-free; time comes in as integer nanoseconds.
//
// The person policy. Each cycle the board reports what its sensor says:
//   people   a fresh observation, the obstacle set holds the person(s);
//   empty    a fresh observation that saw nobody;
//   no_data  nothing fresh (late scan, link down).
// The policy is per body: the obstacle set tags each capsule with the body
// it belongs to (CapsuleSet::body, a tracker's person id; the capsules
// tagged kNoBody count as one body of their own). A body that was seen and
// is no longer reported (missing from `people`, or `empty`, or `no_data`)
// is kept, as last seen, with every capsule's radius inflated by
// person_speed_mps x the time since it was last seen: wherever they walked
// since, they are inside. The others stay fresh. After person_timeout_ns
// the cell stops (ramped), unless trust_empty_scan is set and the sensor
// reports `empty` (for example a safety-rated protective field that proves
// the area empty); then that body is forgotten and work resumes. A stop for
// a lost person lasts until a fresh observation holds at least as many
// bodies as were known when the person was lost (everybody is accounted
// for again; for one person: they are seen again), or the operator calls
// acknowledge_clear(). With nobody remembered, `empty` is accepted (the
// cell starts with its area clear, and a person entering crosses the
// sensor's field); `no_data` for longer than sensor_timeout_ns stops the
// cell until data returns. The cell keeps at most kMaxCellBodies bodies and
// kMaxObstacles capsules, fresh and remembered together; more stops the
// cell (too_many_obstacles) with what fits given to the law, because a
// person it cannot hold is not a person it may forget.
#pragma once

#include <cstdint>

#include "sidestep/core/control_law.hpp"
#include "sidestep/core/path.hpp"
#include "sidestep/core/shaping.hpp"
#include "sidestep/core/supervisor.hpp"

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

enum class StopReason : unsigned char {
  none,
  person_lost,         ///< a person was seen and is unknown for longer than person_timeout
  no_sensor_data,      ///< the sensor delivered nothing fresh for longer than sensor_timeout
  step_error,          ///< the law refused its input (the command is zero: hold)
  protective_stop,     ///< the supervisor: d_min below the protective separation distance S_p(0)
  too_many_obstacles,  ///< more bodies or capsules, fresh and remembered, than the cell holds
};

/// The bodies the person policy keeps apart (fresh and remembered).
inline constexpr int kMaxCellBodies = 8;

enum class SensorReport : unsigned char { people, empty, no_data };

/// The cell's configuration. Units in the names; times in ns.
template <typename S>
struct CellConfig {
  CellStrategy strategy = CellStrategy::avoid;
  /// The automotive algorithm: on a CA segment the goal waits while the
  /// person is in the safety zone. Off: the goal keeps moving.
  bool hold_goal_in_safety_zone = false;
  /// Guard on CA-off segments: below this d_min avoidance switches on and
  /// the goal waits; it switches off above guard + guard_hysteresis. <= 0: off.
  S working_guard_m = S(0.25);
  /// The guard distance grows with the closing speed, as d0 does: it
  /// engages below working_guard_m + working_guard_growth_s x closing speed
  /// (a hand at 2 m/s: 0.85 m), so that repulsion has time to act.
  S working_guard_growth_s = S(0.3);
  S guard_hysteresis_m = S(0.1);
  S stop_ramp_s = S(0.2);  ///< speed override ramp, both ways (every stop)
  /// The goal point (docs/control-law.md, "The goal point"). Its speed
  /// changes by at most goal_accel_mps2 and it brakes to stop at the path's
  /// end (<= 0: at once, the paper's goal). It enters and moves along a
  /// CA-off segment only with the TCP within working_entry_m of it, waiting
  /// at the boundary or where it is (<= 0: it does not wait).
  S goal_accel_mps2 = S(1.0);
  S working_entry_m = S(0.002);
  /// The person policy (see the header comment).
  S person_speed_mps = S(1.6);                     ///< how fast an unseen person may move (ISO 13855 walking speed)
  std::int64_t person_timeout_ns = 1'000'000'000;  ///< keep a lost person this long, then stop
  std::int64_t sensor_timeout_ns = 500'000'000;    ///< nothing fresh this long (nobody remembered): stop
  bool trust_empty_scan = false;                   ///< `empty` proves the area empty (a protective field)
  /// The human estimate's bounds, for d_cr_effective (StepInput): its
  /// position error bound (0: ground truth; the laser tracker and the IMU
  /// chain document theirs in docs/control-law.md) and its age when the
  /// command is computed (sensor to command). The law adds one control
  /// period itself.
  S estimate_error_m = S(0);
  std::int64_t estimate_latency_ns = 0;
  /// The last line (core/supervisor.hpp), after the law, every cycle. Its
  /// stopping time is the longer of supervisor.stopping_time_s and this
  /// cell's stop ramp (stop_ramp_s), set by make(); T_r is the estimate's latency plus one period plus
  /// supervisor.extra_reaction_time_s; Z_d is estimate_error_m.
  bool supervisor_enabled = true;
  SupervisorConfig<S> supervisor{};
  /// Shape the command within the robot model's acceleration and jerk
  /// bounds (core/shaping.hpp), last, after the supervisor and the stops.
  /// make() adds the shaper's lag to the supervisor's reaction time and
  /// its braking time to the stopping time, so that the supervisor's S_p
  /// holds for the shaped command.
  bool shape_command = true;
};

enum class CellField : unsigned char {
  none,
  working_guard,
  working_guard_growth,
  guard_hysteresis,
  stop_ramp,
  person_speed,
  person_timeout,
  sensor_timeout,
  estimate_error,
  estimate_latency,
  supervisor,
  path,
  goal,  ///< goal_accel_mps2 or working_entry_m: not finite
};

/// A configuration error of the cell: which field, and its value.
template <typename S>
struct CellDiagnostic {
  CellField field = CellField::none;
  S value = S(0);
  Diagnostic<S> controller{};  ///< the model's own check
  [[nodiscard]] bool ok() const noexcept { return field == CellField::none && controller.ok(); }
};

template <typename S, int N>
struct CellInput {
  std::int64_t t_ns = 0;                     ///< time now (ns), >= 0, never decreasing
  std::int64_t dt_ns = 0;                    ///< cycle period (ns), > 0
  VecN<S, N> q_rad = VecN<S, N>::Zero();     ///< measured joint positions
  VecN<S, N> qd_radps = VecN<S, N>::Zero();  ///< measured (or last commanded) joint speeds
  SensorReport report = SensorReport::no_data;
};

template <typename S, int N>
struct CellOutput {
  VecN<S, N> qd_cmd = VecN<S, N>::Zero();  ///< joint speeds to command (rad/s), after the override
  CellMode mode = CellMode::avoid;
  StopReason stop_reason = StopReason::none;
  S override_ratio = S(1);           ///< the speed override applied (1: none, 0: stopped)
  bool goal_held = false;            ///< the goal point waited this cycle
  int segment = 0;                   ///< the goal's segment during the cycle
  S guard_m = S(0);                  ///< the working guard's distance this cycle (0: guard off)
  Vec3<S> goal_m = Vec3<S>::Zero();  ///< the goal point given to the law
  StepStatus status = StepStatus::ok;
  StepOutput<S, N> law{};                     ///< the law's values (d_min, closest pair, gamma, beta, ...)
  SupervisorOutput<S> supervisor{};           ///< the last line's verdict and S_p's terms
  S supervisor_scale = S(1);                  ///< the scale the supervisor applied (1: it did not act)
  VecN<S, N> qd_target = VecN<S, N>::Zero();  ///< the command before the shaper (law x override x scale)
  bool shaped = false;                        ///< the shaper's bounds acted (qd_cmd != qd_target)
  /// The people the law was given: fresh (age 0), remembered (age > 0,
  /// radii inflated by inflation_m) or none. With several bodies: whether
  /// any is remembered, and the oldest one's age and inflation.
  bool person_remembered = false;
  std::int64_t person_age_ns = 0;
  S inflation_m = S(0);
  int bodies_fresh = 0;       ///< bodies in this cycle's observation
  int bodies_remembered = 0;  ///< bodies kept from earlier observations
  int capsules_dropped = 0;   ///< capsules that did not fit (too_many_obstacles)
  /// The stop the person policy called for this cycle (none, person_lost,
  /// no_sensor_data, too_many_obstacles). stop_reason reports a refused
  /// step (step_error) before it.
  StopReason person_stop = StopReason::none;
};

/// The cell: path, goal point, mode, person policy and law. Build it once
/// (it holds the path, the model and the step's workspace), then call step
/// every cycle.
template <typename S, int N, int PathCap = 16>
class CellController {
 public:
  CellController() = default;

  /// Checks the configuration and the controller model; on success the
  /// cell is ready at the start of the path.
  [[nodiscard]] CellDiagnostic<S> make(const RobotModel<S, N>& robot, const AvoidanceParams<S>& params,
                                       const CellConfig<S>& cfg, const Path<S, PathCap>& path) noexcept {
    *this = CellController{};
    CellDiagnostic<S> d;
    auto bad = [&d](CellField f, S v) noexcept {
      d.field = f;
      d.value = v;
      return d;
    };
    auto finite_nonneg = [](S v) noexcept { return std::isfinite(v) && v >= S(0); };
    if (!std::isfinite(cfg.working_guard_m)) return bad(CellField::working_guard, cfg.working_guard_m);
    if (!finite_nonneg(cfg.working_guard_growth_s)) {
      return bad(CellField::working_guard_growth, cfg.working_guard_growth_s);
    }
    if (!finite_nonneg(cfg.estimate_error_m)) return bad(CellField::estimate_error, cfg.estimate_error_m);
    if (cfg.estimate_latency_ns < 0) return bad(CellField::estimate_latency, S(cfg.estimate_latency_ns));
    {
      const SupervisorConfig<S>& sv = cfg.supervisor;
      const S terms[] = {sv.extra_reaction_time_s, sv.stopping_time_s,       sv.intrusion_m,
                         sv.robot_uncertainty_m,   sv.human_speed_floor_mps, sv.resume_margin_m};
      for (const S v : terms) {
        if (!finite_nonneg(v)) return bad(CellField::supervisor, v);
      }
    }
    if (!finite_nonneg(cfg.guard_hysteresis_m)) return bad(CellField::guard_hysteresis, cfg.guard_hysteresis_m);
    if (!(cfg.stop_ramp_s > S(0)) || !std::isfinite(cfg.stop_ramp_s)) return bad(CellField::stop_ramp, cfg.stop_ramp_s);
    if (!(cfg.person_speed_mps > S(0)) || !std::isfinite(cfg.person_speed_mps)) {
      return bad(CellField::person_speed, cfg.person_speed_mps);
    }
    if (cfg.person_timeout_ns <= 0) return bad(CellField::person_timeout, S(cfg.person_timeout_ns));
    if (cfg.sensor_timeout_ns <= 0) return bad(CellField::sensor_timeout, S(cfg.sensor_timeout_ns));
    for (const S v : {cfg.goal_accel_mps2, cfg.working_entry_m}) {
      if (!std::isfinite(v)) return bad(CellField::goal, v);
    }
    if (path.size() == 0) return bad(CellField::path, S(0));
    d.controller = ControllerModel<S, N>::make(robot, params, model_);
    if (!d.controller.ok()) return d;
    cfg_ = cfg;
    // The cell stops the robot by its ramp; a robot that needs longer says so.
    cfg_.supervisor.stopping_time_s = std::max(cfg.supervisor.stopping_time_s, cfg.stop_ramp_s);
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
    path_ = path;
    drive_.accel_mps2 = cfg.goal_accel_mps2;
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
      t_last_data_ns_ = in.t_ns;
      started_ = true;
    }
    const StopReason person_stop = resolve_person(in, observed, out);
    out.person_stop = person_stop;
    const S dt_s = seconds<S>(in.dt_ns);

    // The guard of CA-off segments, on the distance of the previous cycle.
    const int seg = goal_.segment;
    out.segment = seg;
    if (cfg_.working_guard_m > S(0)) {
      const S guard = cfg_.working_guard_m + cfg_.working_guard_growth_s * last_closing_mps_;
      out.guard_m = guard;
      if (!guarded_ && last_d_min_ < guard) guarded_ = true;
      if (guarded_ && last_d_min_ > guard + cfg_.guard_hysteresis_m) guarded_ = false;
    }
    const bool avoid = cfg_.strategy == CellStrategy::avoid;
    const bool ca_segment = path_[seg].avoidance_enabled;
    const bool ca = ca_segment || (guarded_ && avoid);

    StepInput<S, N> si;
    si.t_ns = in.t_ns;
    si.dt_ns = in.dt_ns;
    si.q_rad = in.q_rad;
    si.qd_radps = in.qd_radps;
    si.goal_m = goal_position(path_, goal_);
    si.goal_R = goal_R_;
    si.goal_velocity_mps = goal_velocity(path_, goal_, dt_s, drive_);  // the last cycle's drive
    // The last command was not carried out in full.
    si.freeze_integral = override_ < S(1) || supervisor_scale_ < S(1) || shaped_;
    si.avoidance_enabled = avoid && ca;
    si.estimate_error_m = cfg_.estimate_error_m;
    si.latency_ns = cfg_.estimate_latency_ns;
    out.goal_m = si.goal_m;
    out.status = control_step(model_, state_, data_, si, obstacles_, out.law);
    out.mode = si.avoidance_enabled ? (ca_segment ? CellMode::avoid : CellMode::guard) : CellMode::working;
    last_d_min_ = out.law.d_min_m;
    last_closing_mps_ = out.law.closing_mps;

    // Stops: the person policy, the supervisor (the stop strategy's only
    // rule) and a refused step, all through one ramped override.
    StopReason reason = person_stop;
    // The supervisor's scale takes effect at once when it falls. In the stop
    // baseline it comes back over the stop ramp (no step up in speed when it
    // lifts); with avoidance a retreat must never wait for a ramp.
    const S verdict_scale = supervise_step(in, out);
    supervisor_scale_ = avoid ? verdict_scale : std::min(verdict_scale, supervisor_scale_ + dt_s / cfg_.stop_ramp_s);
    const S scale = supervisor_scale_;
    if (reason == StopReason::none && supervisor_stop_) reason = StopReason::protective_stop;
    if (out.status != StepStatus::ok) reason = StopReason::step_error;
    const S ramp = dt_s / cfg_.stop_ramp_s;
    override_ = reason != StopReason::none ? std::max(S(0), override_ - ramp) : std::min(S(1), override_ + ramp);
    out.override_ratio = override_;
    out.stop_reason = reason;
    if (reason != StopReason::none) out.mode = CellMode::stopped;
    out.supervisor_scale = scale;
    out.qd_target = out.law.qd_cmd * (override_ * scale);
    out.qd_cmd = out.qd_target;
    if (cfg_.shape_command) {
      (void)shape_command(bounds_, dt_s, out.qd_target, in.qd_radps, shaper_);
      out.qd_cmd = shaper_.qd_radps;
      out.shaped = !(out.qd_cmd == out.qd_target);
    }
    shaped_ = out.shaped;

    // The goal point. On a working segment it moves only with the TCP on
    // it (within working_entry_m): after a guard has pushed the robot off,
    // it waits for the robot to come back, as it waits at the segment's
    // start. It moves no faster than the override and the supervisor let
    // the robot. It does run ahead of a robot held back by a person on a CA
    // segment: that is what leads the robot around them.
    const S lag_m = out.law.error_m.norm();
    const bool waits_for_tcp = cfg_.working_entry_m > S(0) && !ca_segment && lag_m > cfg_.working_entry_m;
    if (avoid) {
      out.goal_held = (cfg_.hold_goal_in_safety_zone && ca && out.law.in_safety_zone) ||  // automotive algorithm
                      (ca && !ca_segment) ||                                              // guarded working segment
                      waits_for_tcp || out.status != StepStatus::ok;
    } else {
      out.goal_held = override_ < S(1) || waits_for_tcp;
    }
    GoalDrive<S> drive;
    drive.rate = (avoid && out.goal_held) || waits_for_tcp ? S(0) : S(1);
    drive.scale = override_ * scale;
    drive.accel_mps2 = cfg_.goal_accel_mps2;
    drive.stop_before_working = cfg_.working_entry_m > S(0) && lag_m > cfg_.working_entry_m;
    advance_goal(path_, dt_s, drive, goal_);
    drive_ = drive;
    return out.status;
  }

  /// The operator confirms that nobody is in the cell: forget a lost person.
  void acknowledge_clear() noexcept {
    n_known_ = 0;
    person_lost_ = false;
    lost_needs_bodies_ = 0;
  }

  [[nodiscard]] const ControllerData<S, N>& data() const noexcept { return data_; }
  [[nodiscard]] const ControllerModel<S, N>& model() const noexcept { return model_; }
  [[nodiscard]] const Path<S, PathCap>& path() const noexcept { return path_; }
  [[nodiscard]] const GoalPoint<S>& goal() const noexcept { return goal_; }
  /// The obstacles the law was given in the last cycle (fresh or remembered).
  [[nodiscard]] const ObstacleSet<S>& obstacles() const noexcept { return obstacles_; }
  [[nodiscard]] const CellConfig<S>& config() const noexcept { return cfg_; }

 private:
  /// The supervisor on this cycle's command (the law's, at the current
  /// override): latches a protective stop, lifts it with resume_margin_m,
  /// and returns the slow-down scale (1 unless `slow`).
  S supervise_step(const CellInput<S, N>& in, CellOutput<S, N>& out) noexcept {
    out.supervisor = SupervisorOutput<S>{};
    out.supervisor.verdict = SupervisorVerdict::ok;
    out.supervisor.speed_scale = S(1);
    out.supervisor.input_valid = true;
    if (!cfg_.supervisor_enabled || out.status != StepStatus::ok || out.law.robot_capsule < 0) {
      supervisor_stop_ = supervisor_stop_ && cfg_.supervisor_enabled && out.law.robot_capsule >= 0;
      return S(1);
    }
    // Every pair the law took (all_pairs), and the closest pair in any case:
    // the command must be clear of each of them.
    const bool avoid = cfg_.strategy == CellStrategy::avoid;
    S scale = S(1);
    bool stop = false;
    bool resume = true;
    bool first = true;
    const bool shaping = cfg_.shape_command && shaper_.initialized;
    const S lag_s = bounds_.lag_s();
    auto check = [&](S separation, const Vec3<S>& s, const Mat3N<S, N>& J, S human_speed, int obstacle) noexcept {
      const Vec3<S> v_cp = J * (out.law.qd_cmd * override_);
      const S commanded_towards = -v_cp.dot(s);
      S towards = commanded_towards;
      if (shaping) {
        // The shaped command follows with a lag: the robot's speed now,
        // and what its acceleration adds before it turns round.
        const S now = -(J * shaper_.qd_radps).dot(s);
        const S accel = -(J * shaper_.qdd_radps2).dot(s);
        towards = std::max(towards, now + std::max(S(0), accel) * lag_s);
      }
      SupervisorInput<S> si;
      si.separation_m = separation;
      // A remembered person's capsules grow at person_speed_mps: that is
      // their approach speed.
      const bool remembered = obstacle >= 0 && obstacle < kMaxObstacles && remembered_capsule_[obstacle];
      si.human_speed_mps = remembered ? std::max(human_speed, cfg_.person_speed_mps) : human_speed;
      si.robot_speed_towards_mps = towards;
      si.stop_fraction = override_;
      si.reaction_time_s = seconds<S>(cfg_.estimate_latency_ns + in.dt_ns);
      si.human_uncertainty_m = cfg_.estimate_error_m;
      SupervisorOutput<S> sv;
      supervise(cfg_.supervisor, si, sv);
      S k = S(1);
      if (avoid) {
        // With avoidance the robot may always move away: a protective stop
        // holds every motion towards the person (the robot terms of S_p),
        // and a robot that retreats goes on (stopping it would only let
        // the person close the gap: the campaigns in docs/scenarios.md).
        if (sv.verdict == SupervisorVerdict::protective_stop) k = commanded_towards > S(0) ? S(0) : S(1);
      } else if (sv.verdict == SupervisorVerdict::protective_stop) {
        stop = true;
      }
      if (sv.verdict == SupervisorVerdict::slow) k = sv.speed_scale;
      // The stop baseline resumes only where S_p at the speed it resumes to
      // (the law's command, the whole stopping time) is clear by
      // resume_margin_m: a stopped robot has a small S_p.
      if (!avoid) {
        SupervisorInput<S> at = si;
        at.robot_speed_towards_mps = -(J * out.law.qd_cmd).dot(s);
        at.stop_fraction = S(1);
        SupervisorOutput<S> at_speed;
        supervise(cfg_.supervisor, at, at_speed);
        resume = resume && at_speed.input_valid && separation >= at_speed.terms.s_p_m + cfg_.supervisor.resume_margin_m;
      }
      // The pair that binds is reported.
      if (first || k < scale ||
          (sv.verdict == SupervisorVerdict::protective_stop &&
           out.supervisor.verdict != SupervisorVerdict::protective_stop)) {
        out.supervisor = sv;
      }
      first = false;
      scale = std::min(scale, k);
    };
    check(out.law.d_min_m, out.law.s, data_.J_cp, out.law.human_speed_towards_mps, out.law.obstacle_capsule);
    const ControllerData<S, N>& d = data_;
    Mat3N<S, N> J;
    for (int k = 0; k < d.n_pairs; ++k) {
      const RepulsionPair<S>& e = d.pairs[k];
      if (e.robot_capsule == out.law.robot_capsule && e.obstacle == out.law.obstacle_capsule) continue;
      point_jacobian(d.kin, model_.robot().capsules[e.robot_capsule].link, e.p_robot, J);
      check(e.d_m, e.s, J, e.human_speed_towards_mps, e.obstacle);
    }
    if (avoid) return scale;
    // The stop baseline: the supervisor alone, latched, ramped.
    if (stop) supervisor_stop_ = true;
    if (supervisor_stop_ && resume) supervisor_stop_ = false;
    return scale;
  }

  /// A body the person policy keeps: its tag, when it was last seen, and
  /// its capsules in memory_ (first, count).
  struct KnownBody {
    int id = kNoBody;
    std::int64_t t_seen_ns = 0;
    int first = 0, count = 0;
  };

  /// The person policy (see the header comment): fills obstacles_ and
  /// returns the stop it calls for.
  StopReason resolve_person(const CellInput<S, N>& in, const ObstacleSet<S>& observed, CellOutput<S, N>& out) noexcept {
    if (in.report != SensorReport::no_data) t_last_data_ns_ = in.t_ns;
    const bool fresh = in.report == SensorReport::people && !observed.empty();
    const bool empty = in.report == SensorReport::empty || (in.report == SensorReport::people && observed.empty());
    // The bodies of this observation, in ascending tag order (stable
    // obstacle indices, for the law's per-pair filters).
    std::array<int, kMaxCellBodies> seen_ids{};
    int n_seen = 0;
    bool overflow = false;
    if (fresh) {
      for (int i = 0; i < observed.size(); ++i) {
        const int id = observed.body(i);
        bool known = false;
        for (int k = 0; k < n_seen; ++k) known = known || seen_ids[k] == id;
        if (known) continue;
        if (n_seen == kMaxCellBodies) {
          overflow = true;
          continue;
        }
        int at = n_seen++;
        for (; at > 0 && seen_ids[at - 1] > id; --at) seen_ids[at] = seen_ids[at - 1];
        seen_ids[at] = id;
      }
      if (person_lost_ && n_seen >= lost_needs_bodies_) {
        person_lost_ = false;  // everybody is accounted for again
        lost_needs_bodies_ = 0;
      }
    }
    // The bodies kept from before and not in this observation: remembered
    // until the timeout, then forgotten (proven empty) or lost.
    std::array<KnownBody, kMaxCellBodies> kept{};
    int n_kept = 0;
    const int n_known_before = n_known_;
    for (int b = 0; b < n_known_; ++b) {
      const KnownBody& k = known_[b];
      bool seen = false;
      for (int j = 0; j < n_seen; ++j) seen = seen || seen_ids[j] == k.id;
      if (seen) continue;
      if (in.t_ns - k.t_seen_ns > cfg_.person_timeout_ns) {
        if (!(empty && cfg_.trust_empty_scan)) {
          person_lost_ = true;
          lost_needs_bodies_ = std::max(lost_needs_bodies_, n_known_before);
        }
        continue;
      }
      if (n_kept + n_seen < kMaxCellBodies) {
        kept[n_kept++] = k;
      } else {
        overflow = true;
      }
    }
    // The new memory and the law's obstacles, body by body in tag order.
    ObstacleSet<S> memory;
    obstacles_.clear();
    remembered_capsule_.fill(false);
    std::array<KnownBody, kMaxCellBodies> next{};
    int n_next = 0;
    int dropped = 0;
    int js = 0, jk = 0;
    while (js < n_seen || jk < n_kept) {
      const bool take_seen = jk >= n_kept || (js < n_seen && seen_ids[js] < kept[jk].id);
      KnownBody nb;
      nb.id = take_seen ? seen_ids[js] : kept[jk].id;
      nb.t_seen_ns = take_seen ? in.t_ns : kept[jk].t_seen_ns;
      nb.first = memory.size();
      const std::int64_t age =
          std::max<std::int64_t>(0, in.t_ns - nb.t_seen_ns);  // a clock step back: the law refuses it
      const S grow = cfg_.person_speed_mps * seconds<S>(age);
      auto keep = [&](const Capsule<S>& c, const Vec3<S>& va, const Vec3<S>& vb) noexcept {
        if (!memory.push(c, va, vb, nb.id)) {
          ++dropped;
          return;
        }
        ++nb.count;
        if (take_seen) {
          (void)obstacles_.push(c, va, vb, nb.id);
        } else {
          Capsule<S> grown = c;
          grown.radius += grow;
          remembered_capsule_[obstacles_.size()] = true;
          (void)obstacles_.push(grown, Vec3<S>::Zero(), Vec3<S>::Zero(), nb.id);  // velocities unknown: zero
        }
      };
      if (take_seen) {
        for (int i = 0; i < observed.size(); ++i) {
          if (observed.body(i) == nb.id) keep(observed[i], observed.vel_a(i), observed.vel_b(i));
        }
        ++js;
        ++out.bodies_fresh;
      } else {
        const KnownBody& k = kept[jk];
        for (int i = k.first; i < k.first + k.count; ++i) keep(memory_[i], memory_.vel_a(i), memory_.vel_b(i));
        ++jk;
        ++out.bodies_remembered;
        out.person_remembered = true;
        if (age >= out.person_age_ns) {
          out.person_age_ns = age;
          out.inflation_m = grow;
        }
      }
      next[n_next++] = nb;
    }
    if (overflow) {
      // Bodies beyond kMaxCellBodies: not kept, but this cycle's law sees
      // them while the cell stops.
      for (int i = 0; i < observed.size(); ++i) {
        bool kept_body = false;
        for (int k = 0; k < n_seen; ++k) kept_body = kept_body || seen_ids[k] == observed.body(i);
        if (kept_body) continue;
        if (!obstacles_.push(observed[i], observed.vel_a(i), observed.vel_b(i), observed.body(i))) ++dropped;
      }
    }
    memory_ = memory;
    known_ = next;
    n_known_ = n_next;
    out.capsules_dropped = dropped;
    if (overflow || dropped > 0) return StopReason::too_many_obstacles;
    if (person_lost_) return StopReason::person_lost;
    if (n_known_ == 0 && in.t_ns - t_last_data_ns_ > cfg_.sensor_timeout_ns) return StopReason::no_sensor_data;
    return StopReason::none;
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
  std::array<bool, kMaxObstacles> remembered_capsule_{};  ///< obstacles_[i] is a remembered person's
  ObstacleSet<S> memory_{};                               ///< every known body as last seen, by known_
  std::array<KnownBody, kMaxCellBodies> known_{};
  int n_known_ = 0;
  std::int64_t t_last_data_ns_ = 0;
  bool person_lost_ = false;
  int lost_needs_bodies_ = 0;  ///< a lost-person stop lifts when a fresh observation holds this many bodies
  bool started_ = false;
  bool guarded_ = false;
  bool supervisor_stop_ = false;
  S supervisor_scale_ = S(1);
  S override_ = S(1);
  MotionBounds<S, N> bounds_{};
  ShaperState<S, N> shaper_{};
  bool shaped_ = false;
  S last_d_min_ = std::numeric_limits<S>::infinity();
  S last_closing_mps_ = S(0);
};

}  // namespace sidestep
