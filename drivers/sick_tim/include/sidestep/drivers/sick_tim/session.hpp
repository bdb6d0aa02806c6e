// The SOPAS session with a SICK TiM scanner: an explicit state machine for
// connect, configure, stream and reconnect, driven by poll(). It talks over
// any hal::ByteStream that can reopen itself (a TcpClient with its target
// set: TCP 2112; a SerialStream for the scanners' USB/serial port), and
// every deadline reads the clock it is given (a ManualClock in tests and in
// the simulation). Nothing allocates after construction (TcpClient::connect
// resolves the host name, which may allocate; use a numeric address in a
// cell).
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/counter_gap.hpp"
#include "sidestep/drivers/freshness.hpp"
#include "sidestep/drivers/link_state.hpp"
#include "sidestep/drivers/sick_tim/cola.hpp"
#include "sidestep/drivers/sick_tim/lmdscandata.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::sick_tim {

/// Where to connect is the stream's business (TcpClient::set_target).
struct SessionConfig {
  Cola cola = Cola::b;                  ///< the encoding to talk (and to select with EIHstCola)
  std::uint8_t access_level = 3;        ///< SetAccessMode level (3: authorised client)
  std::uint32_t password = 0xF4724744;  ///< the level-3 password hash of TiM5xx
  std::int64_t connect_timeout_ns = 1'000'000'000;
  std::int64_t reply_timeout_ns = 1'000'000'000;    ///< per start-up request
  std::int64_t stale_after_ns = 250'000'000;        ///< no scan for this long: stale (15 Hz: ~4 periods)
  std::int64_t reconnect_after_ns = 2'000'000'000;  ///< no scan for this long while streaming: reconnect
  std::int64_t backoff_initial_ns = 100'000'000;
  std::int64_t backoff_max_ns = 2'000'000'000;
  bool stream = true;  ///< false: configure only, then poll with request_scan()
};

enum class State : std::uint8_t {
  disconnected,  ///< waiting for the next connection attempt (back-off)
  configuring,   ///< connected; sending the start-up requests one by one
  streaming,     ///< configured; scans expected
  stopped,       ///< stop() done; poll() does nothing
};

[[nodiscard]] const char* to_string(State s) noexcept;

/// The session's events: the stream sessions' one set (drivers/common/link_state.hpp).
using Event = LinkEvent;

struct SessionStats {
  std::uint64_t connect_attempts = 0, connects = 0, disconnects = 0;
  std::uint64_t reply_timeouts = 0, rejected = 0;
  std::uint64_t scans = 0;            ///< parsed and delivered
  std::uint64_t parse_errors = 0;     ///< LMDscandata telegrams that failed to parse
  std::uint64_t other_telegrams = 0;  ///< frames that are neither a pending reply nor a scan
  std::uint64_t scans_missed = 0;     ///< gaps in the scan counter
  std::uint64_t stale_events = 0;
  std::uint64_t stall_reconnects = 0;
};

class Session {
 public:
  Session(const SessionConfig& cfg, hal::ByteStream& link, const hal::Clock& clock) noexcept;

  /// One step of the state machine: connects when due, sends the next
  /// start-up request, waits up to `timeout_ns` for bytes and handles them.
  /// Returns at the first event, or `none` after the timeout.
  [[nodiscard]] Event poll(std::int64_t timeout_ns) noexcept;

  /// Asks for one scan (sRN LMDscandata); it arrives through poll() as a
  /// `scan` event with scan().polled set. False if not connected/configured.
  [[nodiscard]] bool request_scan() noexcept;
  /// Stops streaming (sEN LMDscandata 0, waiting up to the reply timeout)
  /// and closes the connection.
  void stop() noexcept;

  [[nodiscard]] State state() const noexcept { return state_; }
  [[nodiscard]] const Scan& scan() const noexcept { return scan_; }
  [[nodiscard]] std::int64_t last_scan_ns() const noexcept { return fresh_.last_ns(); }
  /// True at `now_ns` (the session's clock) when no scan arrived for
  /// stale_after_ns, or none yet (drivers/common's FreshnessWatch).
  [[nodiscard]] bool stale(std::int64_t now_ns) const noexcept { return fresh_.stale(now_ns); }
  [[nodiscard]] const SessionStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const DeframerStats& framing() const noexcept { return deframer_.stats(); }
  /// What the last `rejected`, `reply_timeout` or `disconnected` was about.
  [[nodiscard]] const char* last_error() const noexcept { return last_error_.data(); }
  [[nodiscard]] hal::IoResult last_io() const noexcept { return last_io_; }
  /// The error of the last telegram that failed to parse.
  [[nodiscard]] ParseError last_parse_error() const noexcept { return last_parse_; }

 private:
  struct Step {
    const char* command;     ///< e.g. "sMN SetAccessMode"
    const char* reply_type;  ///< e.g. "sAN"
    const char* reply_name;  ///< e.g. "SetAccessMode"
    std::array<Arg, 2> args;
    std::uint8_t nargs;
    int expect;  ///< required first reply value, or -1: any
  };
  [[nodiscard]] Event try_connect(std::int64_t now) noexcept;
  [[nodiscard]] bool send(const Step& s) noexcept;
  [[nodiscard]] Event handle_frame(std::span<const std::uint8_t> payload, std::int64_t now) noexcept;
  [[nodiscard]] Event drop(const char* why, std::int64_t now) noexcept;
  [[nodiscard]] Event next_step(std::int64_t now) noexcept;
  void set_error(const char* a, const char* b = "") noexcept;

  SessionConfig cfg_;
  hal::ByteStream& link_;
  const hal::Clock& clock_;
  hal::Reconnector reconnector_;
  State state_ = State::disconnected;
  std::array<Step, 6> steps_{};
  int nsteps_ = 0, step_ = 0;
  bool step_sent_ = false;
  std::int64_t step_deadline_ns_ = 0;
  std::int64_t stream_start_ns_ = 0;
  FreshnessWatch fresh_;  ///< the scans' freshness: stale before the first, the event once per gap
  /// The scan counter; a jump of more than 1000 scans is a restart.
  CounterGap<std::uint16_t> counter_{1000};
  SessionStats stats_{};
  hal::IoResult last_io_{};
  ParseError last_parse_ = ParseError::ok;
  std::array<char, 128> last_error_{};
  std::array<std::uint8_t, 4096> rx_{};
  std::size_t rx_off_ = 0, rx_len_ = 0;
  std::array<std::uint8_t, 512> tx_{};
  Deframer deframer_;
  Scan scan_{}, work_{};
};

}  // namespace sidestep::drivers::sick_tim
