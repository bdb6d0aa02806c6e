// The KST server's side on loopback (tests, the simulation, the tool's
// tests): the Java MatlabToolboxServer of KST 1.7 as shared/data/kst/
// FACTS.md describes it. One client. Lines end at LF, CR or CRLF; empty
// lines are ignored. The reader ("BG") answers at once, also while servo
// runs: jp_ -> done, jf_ -> nothing, jpJP_ -> 7 measured positions,
// jpMT_ / jpExT_ -> 7 torques, getJointsPositions -> 7 positions,
// stopDirectServoJoints -> done (before the servo has stopped), end ->
// close. Main-thread commands (startDirectServoJoints, TFtrans_, Torques_*,
// Eef_*) are answered only when no servo runs, and dropped during servo.
// startDirectServoJoints answers done first; the servo starts
// servo_start_delay_ns later and copies the current position into the
// target, so a target sent in between is lost, as on the robot. A token
// Double.parseDouble would refuse kills the reader silently (no reply ever
// again, the connection stays open, the servo keeps its last target).
// Unknown commands get no reply. The servo loop steps every 1 ms by
// sign(d) 0.07 (1 - exp(-(d/0.0525)^2)) rad, d = target - q, within the
// iiwa's speed limits. Numbers are written as Java's Double.toString does
// for the common cases (shortest round trip; exponent form below 1e-3).
//
// Single-threaded: poll(now, timeout) accepts, reads, answers and runs the
// servo up to `now`, so a lockstep driver on a ManualClock and a thread on
// the real clock (run()) both work. Faults: drop the connection, stall
// (stop answering, stay connected), delay replies, refuse connections,
// nak the tool frame. A test tool: it may allocate.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <string>

#include "sidestep/drivers/joint_limits.hpp"
#include "sidestep/drivers/kuka_kst/wire.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::kuka_kst {

struct ServerConfig {
  JointLimits<kJoints> limits{};
  std::array<double, kJoints> q0_rad{};
  std::int64_t servo_start_delay_ns = 20'000'000;  ///< done of startDirectServoJoints to the servo's start
  // Faults.
  std::int64_t drop_after_lines = -1;   ///< close the connection after this many lines (-1: never)
  std::int64_t stall_after_lines = -1;  ///< stop answering after this many lines, stay connected
  std::int64_t reply_delay_ns = 0;      ///< every reply leaves this much later
  bool nak_tool = false;                ///< answer TFtrans_ with nak (and end, as the server does)
};

struct ServerStats {
  std::uint64_t lines = 0, empty_lines = 0, targets = 0, replies = 0;
  std::uint64_t unanswered_main = 0;  ///< main-thread commands dropped during servo
  std::uint64_t unknown = 0;
  std::uint64_t targets_lost = 0;  ///< overwritten by the servo start
  std::uint64_t servo_steps = 0;
  std::uint64_t malformed = 0;     ///< lines that killed the reader
  double max_target_step_rad = 0;  ///< largest change between consecutive targets
};

class Server {
 public:
  Server(const ServerConfig& cfg, const hal::Clock& clock);
  /// Listens on 127.0.0.1 (port 0: any); false if it cannot.
  [[nodiscard]] bool listen(std::uint16_t port = 0);
  [[nodiscard]] std::uint16_t port() const noexcept { return listener_.port(); }
  /// Stops listening (later connects are refused).
  void refuse() noexcept { listener_.close(); }
  /// The operator starts the robot application again after it ended (`end`):
  /// the server accepts a new connection (the robot stays where it is).
  void restart_application() noexcept { ended_ = false; }

  /// Accepts, reads and answers for up to `timeout_ns` (on the server's
  /// link clock), then runs the servo loop up to `now_ns`.
  void poll(std::int64_t now_ns, std::int64_t timeout_ns);
  /// poll() on the real clock until `stop` or `duration_ns`.
  void run(std::int64_t duration_ns, const std::atomic<bool>& stop);

  [[nodiscard]] const std::array<double, kJoints>& q_rad() const noexcept { return q_; }
  [[nodiscard]] const std::array<double, kJoints>& target_rad() const noexcept { return target_; }
  [[nodiscard]] bool servoing() const noexcept { return servo_; }
  [[nodiscard]] bool reader_alive() const noexcept { return reader_alive_; }
  [[nodiscard]] bool connected() const noexcept { return client_.is_open(); }
  [[nodiscard]] bool ended() const noexcept { return ended_; }
  [[nodiscard]] const ServerStats& stats() const noexcept { return stats_; }

 private:
  void handle(const std::string& line, std::int64_t now_ns);
  void reply(const std::string& text, std::int64_t now_ns);
  void reply_values(const double* v, int n, std::int64_t now_ns);
  [[nodiscard]] bool parse_values(const std::string& line, std::size_t from, double* out, int max, int& n);
  void servo_to(std::int64_t now_ns);
  void flush(std::int64_t now_ns);

  ServerConfig cfg_;
  const hal::Clock& clock_;
  hal::TcpListener listener_;
  hal::FdStream client_;
  std::string rx_;
  bool last_was_cr_ = false;
  std::deque<std::pair<std::int64_t, std::string>> out_;
  std::array<double, kJoints> q_{}, target_{};
  bool servo_ = false, servo_pending_ = false, reader_alive_ = true, ended_ = false, stalled_ = false;
  bool have_target_ = false;
  std::int64_t servo_start_ns_ = 0, servo_clock_ns_ = -1;
  ServerStats stats_{};
};

/// Java's Double.toString for a finite double, the forms the server writes
/// (`0.0`, `-1.2217304763960306`, `1.0E-4`, `-0.0`), and `NaN` / `Infinity`.
[[nodiscard]] std::string java_double_to_string(double v);

}  // namespace sidestep::drivers::kuka_kst
