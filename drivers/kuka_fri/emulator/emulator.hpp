// The robot side of FRI on loopback, for tests, the simulation and the
// tool's tests: a KUKA controller's FRI session in miniature. Every send
// period it sends a monitoring message; the session steps from
// MONITORING_WAIT through MONITORING_READY and COMMANDING_WAIT to
// COMMANDING_ACTIVE as the client answers; the connection quality follows
// the answers (missing or late ones degrade it over a window) and below
// GOOD a commanding session drops back to MONITORING_READY, where it stays
// until restart_commanding() (the robot application restarting its
// overlay). A joint-position integrator with the iiwa's limits stands in
// for the robot: in COMMANDING_ACTIVE it takes each commanded position,
// refusing (and dropping the session for) a step beyond the speed limit or
// a position beyond the limits, as the controller would. Faults, seeded:
// lost, duplicated, reordered and late monitoring datagrams; a jump of the
// measured position.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <random>

#include "sidestep/drivers/joint_limits.hpp"
#include "sidestep/drivers/kuka_fri/codec.hpp"
#include "sidestep/hal/clock.hpp"
#include "sidestep/hal/datagram.hpp"

namespace sidestep::drivers::kuka_fri {

inline constexpr int kMaxQualityWindow = 1000;

struct ControllerConfig {
  Framing framing = Framing::bare;
  std::uint32_t send_period_ms = 5;  ///< 1, 2, 5 or 10
  std::uint32_t receive_multiplier = 1;
  JointLimits<kJoints> limits{};
  std::array<double, kJoints> q0_rad{};
  int ready_after = 5;      ///< answers in MONITORING_WAIT before MONITORING_READY
  int active_after = 5;     ///< answers in COMMANDING_WAIT before COMMANDING_ACTIVE
  bool command = true;      ///< the application asks for commanding once READY
  int quality_window = 10;  ///< answers looked at for the quality, 1 to kMaxQualityWindow
  // Faults: probability per monitoring message.
  double loss = 0, duplicate = 0, reorder = 0, late = 0;
  std::uint64_t seed = 1;
};

struct ControllerStats {
  std::uint64_t sent = 0;             ///< monitoring messages (each counter value once)
  std::uint64_t commands = 0;         ///< command datagrams decoded
  std::uint64_t answers_on_time = 0;  ///< reflecting the message that expected them, before the next period
  std::uint64_t late_answers = 0;     ///< reflecting an older message
  std::uint64_t missed = 0;           ///< expected answers that did not come in time
  std::uint64_t max_missed_run = 0;   ///< the longest run of them one after another in COMMANDING_ACTIVE
  std::uint64_t decode_errors = 0;
  std::uint64_t refused = 0;  ///< commanded steps beyond the speed limit or positions beyond the limits
  std::uint64_t drops = 0;    ///< commanding sessions dropped to MONITORING_READY
  std::uint64_t lost = 0, duplicated = 0, reordered = 0, delayed = 0;
  std::uint64_t commanded_steps = 0;   ///< periods in COMMANDING_ACTIVE that moved the robot by a command
  std::uint64_t overruns = 0;          ///< run(): woken more than half a period late (the host, not the protocol)
  std::int64_t max_round_trip_ns = 0;  ///< a monitoring message sent to its answer received
};

class Controller {
 public:
  Controller(const ControllerConfig& cfg, hal::Datagram& link, const hal::Clock& clock) noexcept;

  /// One send period at `now_ns`: takes the answers that arrived, updates
  /// quality, session and robot, sends the next monitoring message.
  void step(std::int64_t now_ns) noexcept;
  /// step() every send period on the clock, until `stop` or `duration_ns`
  /// (a thread's body; the clock must be able to wait).
  void run(std::int64_t duration_ns, const std::atomic<bool>& stop) noexcept;

  /// Waits up to `timeout_ns` (on the link's clock) for one answer and
  /// takes it and whatever else arrived; for a lockstep driver that runs
  /// the client between steps. False on timeout.
  bool await_answer(std::int64_t timeout_ns) noexcept;
  void restart_commanding() noexcept;
  /// The controller leaves COMMANDING_ACTIVE as on a quality fall (the
  /// session back to MONITORING_READY, disarmed until restart_commanding()).
  void drop_session() noexcept;
  /// Adds `dq_rad` to the measured position of joint `joint` once (a fault).
  void inject_jump(int joint, double dq_rad) noexcept;
  /// Stops or resumes sending (a pulled cable: nothing goes out).
  void set_silent(bool silent) noexcept { silent_ = silent; }
  /// The link's faults while running: the probability per monitoring
  /// message that it is lost or arrives late (the quality falls).
  void set_link_faults(double loss, double late) noexcept {
    cfg_.loss = loss;
    cfg_.late = late;
  }

  [[nodiscard]] SessionState session_state() const noexcept { return session_; }
  [[nodiscard]] Quality quality() const noexcept { return quality_; }
  [[nodiscard]] const std::array<double, kJoints>& q_rad() const noexcept { return q_; }
  [[nodiscard]] const ControllerStats& stats() const noexcept { return stats_; }
  [[nodiscard]] std::uint32_t sequence() const noexcept { return sequence_; }
  /// The round trip (monitoring message sent to its answer received, on
  /// time) at percentile `p` (0..1), to the upper edge of its 10 us bin.
  [[nodiscard]] std::int64_t round_trip_percentile_ns(double p) const noexcept;
  /// The largest commanded step seen, as a fraction of the speed limit x period.
  [[nodiscard]] double max_step_ratio() const noexcept { return max_step_ratio_; }

 private:
  void take_answers(std::int64_t first_timeout_ns) noexcept;
  void on_datagram(std::span<const std::uint8_t> d, std::int64_t t_ns) noexcept;
  void on_command(const Command& c) noexcept;
  void update_session() noexcept;
  void send_monitoring(std::int64_t now_ns) noexcept;
  void transmit(std::span<const std::uint8_t> d) noexcept;
  void hold(std::span<const std::uint8_t> d, bool after_next) noexcept;

  ControllerConfig cfg_;
  hal::Datagram& link_;
  const hal::Clock& clock_;
  std::mt19937_64 rng_;
  SessionState session_ = SessionState::monitoring_wait;
  Quality quality_ = Quality::excellent;
  std::array<double, kJoints> q_{}, ipo_{};
  std::uint32_t sequence_ = 0, own_reflected_ = 0;
  std::uint32_t expected_ = 0;  ///< the sequence of the message awaiting an answer
  bool awaiting_ = false, answered_ = false;
  bool have_command_ = false;
  std::array<double, kJoints> command_{};
  int consecutive_ = 0;                                    ///< answers in a row in the current state
  std::uint64_t missed_run_ = 0;                           ///< answers missed in a row
  std::array<std::uint8_t, kMaxQualityWindow> history_{};  ///< the last quality_window answers, 1 = missed (a ring)
  int history_at_ = 0, history_misses_ = 0;
  bool silent_ = false;
  int jump_joint_ = -1;
  double jump_rad_ = 0;
  double max_step_ratio_ = 0;
  ControllerStats stats_{};
  static constexpr std::int64_t kRoundTripBinNs = 10'000;
  static constexpr std::int64_t kRoundTripBins = 1000;  // up to 10 ms
  std::array<std::uint32_t, kRoundTripBins> round_trip_bins_{};
  std::int64_t sent_at_ns_ = 0;
  bool armed_ = false;  ///< commanding asked for (cfg.command, restart_commanding)
  std::array<std::uint8_t, kMaxDatagram> rx_{}, tx_{}, held_buf_{};
  std::size_t held_size_ = 0;
  bool held_ = false, held_after_next_ = false;
};

}  // namespace sidestep::drivers::kuka_fri
