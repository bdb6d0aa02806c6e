// A SICK TiM on loopback: the device side of the SOPAS protocol, for
// tests, the commissioning tool's tests and the simulation board. It
// answers the start-up requests as the real log (tests/data/sick/
// tim5xx-startup-log.txt) shows, replies in the encoding of each request,
// streams scans at a fixed rate (or when published, in manual mode) and
// injects faults. Requests are read with the driver's own Deframer, in the
// encoding the client opened the connection with.
//
// Like the other emulators it is a state machine stepped by poll() on an
// injected clock: the scan rate, the stall and the scans' time fields are
// that clock's. A test that drives the session in the same thread calls
// listen() and then poll() between the session's polls; a test whose
// client is another process or thread calls start(), which polls from a
// thread of its own (on a clock that can wait). It is a test tool: it
// allocates freely.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "sidestep/drivers/sick_tim/cola.hpp"
#include "sidestep/drivers/sick_tim/lmdscandata.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::sick_tim {

struct EmulatorFaults {
  int drop_after_scans = -1;   ///< close the connection after this many scans (first connection only)
  int stall_after_scans = -1;  ///< then send nothing for stall_s (connection kept open)
  double stall_s = 0;
  int corrupt_every = 0;            ///< corrupt every k-th scan: B flips the checksum, A breaks a token
  std::size_t split_chunk = 0;      ///< send every frame in chunks of this many bytes
  int garbage_every = 0;            ///< put 7 bytes of garbage before every k-th scan
  std::vector<std::string> ignore;  ///< request names left unanswered ("LMCstartmeas", ...)
  bool reject_login = false;        ///< answer SetAccessMode with 0
  bool stream_on_connect = false;   ///< stream without being asked (a scanner left streaming)
  bool refuse = false;              ///< accept and close at once, every time
};

struct EmulatorConfig {
  double rate_hz = 15.0;
  bool manual = false;                 ///< scans go out only through publish()
  bool renumber = true;                ///< overwrite the counters and times of the scans it sends
  Cola stream_cola_default = Cola::b;  ///< encoding of scans when streaming starts without a request
  std::vector<Scan> scans;             ///< cycled through when not manual (at least one unless manual)
  EmulatorFaults faults;
  std::uint32_t password = 0xF4724744;
};

class Emulator {
 public:
  Emulator(EmulatorConfig cfg, const hal::Clock& clock);
  ~Emulator();
  Emulator(const Emulator&) = delete;
  Emulator& operator=(const Emulator&) = delete;

  /// Listens on 127.0.0.1 (port 0: any); returns the port, or 0 on failure.
  std::uint16_t listen(std::uint16_t port = 0);
  /// One step, waiting at most `timeout_ns` on the clock: accepts a client,
  /// answers its requests, sends the scan that is due (or the published
  /// ones, in manual mode), and plays the faults.
  void poll(std::int64_t timeout_ns);
  /// listen() and a thread that polls until stop().
  std::uint16_t start(std::uint16_t port = 0);
  void stop();
  [[nodiscard]] std::uint16_t port() const { return port_; }

  /// Manual mode: sends this scan to the connected client if it streams
  /// (at the next poll). Returns false when nobody streams.
  bool publish(const Scan& s);
  /// Waits until a client has asked for streaming (or the timeout, s, on
  /// the clock; a clock that cannot wait: that many polls of 1 ms).
  bool wait_streaming(double timeout_s);

  // What happened (read after stop(), or racy while running).
  /// Faults while running (from any thread): close the client's
  /// connection at the next poll and refuse (accept and close) every
  /// connection for `refuse_ns` on the clock after it (a pulled cable, put
  /// back), and while set, 16 random bytes in the middle of every scan
  /// telegram (the client's deframer must drop the frame and resync).
  void drop_client(std::int64_t refuse_ns = 0) {
    refuse_ns_ = refuse_ns;
    drop_requested_ = true;
  }
  void set_garbage_mid_telegram(bool on) { garbage_mid_ = on; }
  std::atomic<int> connections{0};
  std::atomic<int> drops{0};
  std::atomic<int> garbled_sent{0};
  std::atomic<int> scans_sent{0};
  std::atomic<int> corrupted_sent{0};
  [[nodiscard]] std::vector<std::string> requests() const;  ///< every request, as "sMN SetAccessMode" ...

 private:
  void begin_connection();
  void end_connection();
  void read_requests(std::int64_t wait_ns);
  void stream_due();
  bool send_framed(const std::uint8_t* frame, std::size_t size);
  bool send_frame(Cola c, const std::vector<std::uint8_t>& payload, bool corrupt);
  void answer(Cola c, std::span<const std::uint8_t> payload);
  bool send_scan(Cola c, Scan s);

  EmulatorConfig cfg_;
  const hal::Clock& clock_;
  hal::TcpListener listener_;
  std::uint16_t port_ = 0;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> streaming_{false};
  std::atomic<bool> drop_requested_{false}, garbage_mid_{false};
  std::atomic<std::int64_t> refuse_ns_{0};
  std::int64_t refuse_until_ns_ = -1;
  std::uint64_t noise_ = 0x9e3779b97f4a7c15ULL;  ///< the garbage's generator (xorshift)
  mutable std::mutex m_;
  std::deque<Scan> queue_;
  std::vector<std::string> requests_;
  int total_scans_ = 0;
  std::uint16_t counter_ = 1000;
  // The connection.
  std::unique_ptr<hal::FdStream> client_;
  std::unique_ptr<Deframer> deframer_;
  bool cola_known_ = false;
  std::vector<std::uint8_t> before_;  ///< bytes up to the first complete frame start
  Cola stream_cola_ = Cola::b;
  std::int64_t next_scan_ns_ = 0;
  std::int64_t stall_until_ns_ = -1;  ///< stalling (sending nothing) until then
  int sent_here_ = 0;
  bool first_ = false;  ///< the first connection: the faults apply
  bool stalled_ = false;
};

/// Every scan of a CoLa B recording (a stream of frames), parsed.
[[nodiscard]] std::vector<Scan> load_recorded_scans(const std::string& path, Cola c = Cola::b);

}  // namespace sidestep::drivers::sick_tim
