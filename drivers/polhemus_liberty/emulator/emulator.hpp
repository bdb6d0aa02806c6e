// The device side of a Polhemus Liberty for tests, the tool's tests and
// the simulation: a tracker on the far end of a byte stream (a pty's
// master side, a socket). It reads the host's commands with the driver's
// own CommandReader and acts on them (F, U, O, R, C, P); in continuous
// mode it sends one record per active station per frame at the tracker's
// rate (240 Hz by default), in polled mode one per station for each P. In
// the ASCII format (F0) it sends text lines instead, which a binary reader
// must skip. A command it refuses gets an error record (error byte 0x01:
// the emulator's code; the reference does not list the Liberty's codes),
// naming the command's station, or station 1 for `*` and global commands.
// Faults: continuous (and ASCII) output at start, a refused output list,
// corrupted records (a quaternion's exponent byte flipped), garbage
// between records, skipped frames.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/polhemus_liberty/liberty.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::polhemus_liberty {

struct EmulatorConfig {
  std::uint16_t stations = 0x0001;  ///< active stations: bit k-1 for station k
  int rate_hz = 240;
  bool continuous_at_start = false;  ///< streaming before any command
  bool ascii_at_start = false;       ///< in the ASCII format (F0) before any command
  bool reject_output_list = false;   ///< answer every O with an error record
  int corrupt_every = 0;             ///< flip a quaternion's exponent byte in every Nth record
  int garbage_every = 0;             ///< noise bytes (with a stray 'L' 'Y') before every Nth record
  int skip_every = 0;                ///< every Nth frame is not sent (the frame count still counts)
};

struct EmulatorStats {
  std::uint64_t commands = 0, refused = 0, records_sent = 0, corrupted = 0, skipped = 0, ascii_lines = 0;
  std::uint64_t write_errors = 0;
};

class Emulator {
 public:
  Emulator(const EmulatorConfig& cfg, hal::ByteStream& device_side, const hal::Clock& clock) noexcept;
  /// Reads and acts on the host's commands (waiting up to `timeout_ns`),
  /// then sends the frames due by now.
  void poll(std::int64_t timeout_ns) noexcept;
  /// The pose of station `s` (1-based) in the next records: position in metres, quaternion (w, x, y, z).
  void set_pose(int s, const std::array<double, 3>& position_m, const std::array<double, 4>& q_wxyz) noexcept;
  [[nodiscard]] bool continuous() const noexcept { return continuous_; }
  [[nodiscard]] bool binary() const noexcept { return binary_; }
  [[nodiscard]] int rate_hz() const noexcept { return rate_hz_; }
  [[nodiscard]] const OutputList& output_list() const noexcept { return list_; }
  [[nodiscard]] std::uint32_t frame_count() const noexcept { return frame_; }
  [[nodiscard]] const EmulatorStats& stats() const noexcept { return stats_; }

 private:
  void act(const Command& c, std::int64_t now) noexcept;
  void refuse(const Command& c) noexcept;
  void send_frame(char command, std::int64_t now) noexcept;
  void send_station(int s, char command, std::int64_t now) noexcept;

  EmulatorConfig cfg_;
  hal::ByteStream& link_;
  const hal::Clock& clock_;
  CommandReader reader_;
  OutputList list_;
  bool binary_ = true;
  bool continuous_ = false;
  int rate_hz_ = 240;
  std::int64_t start_ns_ = 0;
  std::int64_t next_frame_ns_ = 0;
  std::uint32_t frame_ = 0;
  std::uint64_t records_ = 0;
  std::array<std::array<double, 3>, kMaxStations> position_{};
  std::array<std::array<double, 4>, kMaxStations> q_{};
  EmulatorStats stats_{};
  std::array<std::uint8_t, 256> rx_{};
  std::array<std::uint8_t, kMaxRecord> tx_{};
};

}  // namespace sidestep::drivers::polhemus_liberty
