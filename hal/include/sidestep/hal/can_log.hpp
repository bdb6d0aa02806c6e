// sidestep hal: candump log files (can-utils' `candump -l` / `-L` format),
// so that a session on a real bus can be recorded and replayed on a
// workstation through the CanBus seam.
//
// One frame a line: `(SECONDS.MICROSECONDS) IFACE FRAME`, where FRAME is
//   `123#DEADBEEF`        CAN 2.0, 3 hex digits: an 11-bit identifier
//   `12345678#00`         8 hex digits: a 29-bit identifier
//   `123#R` / `123#R4`    a remote frame (with its DLC when not 0)
//   `123##5DEADBEEF`      CAN FD, the flags nibble (1 BRS, 2 ESI, 4 FDF: written always, as
//                         candump does on current kernels; read either way) then the data
//   `20000080#00000000..` an error frame (CAN_ERR_FLAG 0x20000000 with the class bits)
// Data bytes may be separated by dots (`12.34`); hex is read in either case
// and written upper case, as candump writes it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "sidestep/hal/can_bus.hpp"

namespace sidestep::hal {

enum class CanLogError : std::uint8_t {
  ok,
  no_timestamp,   ///< no `(seconds.micro)` at the start
  bad_timestamp,  ///< not digits, the fraction not six digits, or past 9223372035 s (ns overflow int64)
  no_interface,   ///< missing, longer than 15 characters, or not printable ASCII
  bad_id,         ///< not 3 or 8 hex digits, or the value does not fit
  bad_separator,  ///< no `#` after the identifier
  bad_data,       ///< odd hex digits, a non-hex character, trailing text
  too_long,       ///< more than 8 bytes (64 for CAN FD), or not a CAN FD length
  bad_flags,      ///< the CAN FD flags nibble is missing or not hex
  bad_dlc,        ///< a remote frame's DLC is not 0-8
};

[[nodiscard]] const char* to_string(CanLogError e) noexcept;

inline constexpr std::size_t kCanLogInterfaceMax = 15;  ///< IFNAMSIZ - 1
/// The longest line format_candump_line writes (CAN FD, 64 bytes), newline included.
inline constexpr std::size_t kCanLogLineMax = 1 + 20 + 2 + kCanLogInterfaceMax + 1 + 8 + 3 + 128 + 1;

struct CanLogRecord {
  CanFrame frame;                                              ///< `frame.t_ns`: the time stamp, ns
  std::array<char, kCanLogInterfaceMax + 1> interface_name{};  ///< NUL-terminated
};

/// Parses one line (without its newline; a trailing CR is allowed). Pure:
/// on an error `out` is unspecified and must not be used.
[[nodiscard]] CanLogError parse_candump_line(std::string_view line, CanLogRecord& out) noexcept;

/// Writes `rec` as one line with its newline; returns the characters
/// written, or 0 when `out` is too small or the frame is not valid
/// (`valid_can_frame`) or the time stamp negative.
[[nodiscard]] std::size_t format_candump_line(const CanLogRecord& rec, std::span<char> out) noexcept;

/// Replays a candump log as a CanBus: `read` hands out the next frame that
/// passes the filters (error frames update `state()`), with `t_ns` the
/// log's time stamp; bad lines are skipped and counted (`stats().invalid`,
/// `bad_lines`), and the end of the file is `closed`. Lines longer than its
/// buffer are bad lines. `write` is refused (`not_open`): a log is read-only.
class CanLogReader final : public CanBus {
 public:
  CanLogReader() noexcept = default;
  ~CanLogReader() override { close(); }
  CanLogReader(const CanLogReader&) = delete;
  CanLogReader& operator=(const CanLogReader&) = delete;

  /// Opens `path`; `unreachable` (ENOENT) when there is no such file.
  [[nodiscard]] IoResult open(const char* path) noexcept;
  void close() noexcept;
  /// The interface name of the last frame read.
  [[nodiscard]] const char* interface_name() const noexcept { return last_.interface_name.data(); }
  /// 1-based line number of the last line read.
  [[nodiscard]] std::uint64_t line() const noexcept { return line_; }
  [[nodiscard]] std::uint64_t bad_lines() const noexcept { return stats_.invalid; }
  [[nodiscard]] CanLogError last_error() const noexcept { return last_error_; }

  [[nodiscard]] IoResult read(CanFrame& out, std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] IoResult write(const CanFrame& frame, std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] IoResult set_filters(std::span<const CanFilter> filters) noexcept override;
  [[nodiscard]] BusState state() const noexcept override { return state_; }
  [[nodiscard]] bool fd_enabled() const noexcept override { return true; }
  [[nodiscard]] const CanStats& stats() const noexcept override { return stats_; }

 private:
  int fd_ = -1;
  std::array<char, 4096> buf_{};
  std::size_t begin_ = 0;
  std::size_t end_ = 0;
  bool eof_ = false;
  bool skipping_ = false;  // inside a line longer than the buffer
  std::uint64_t line_ = 0;
  CanLogRecord last_{};
  CanLogError last_error_ = CanLogError::ok;
  std::array<CanFilter, kMaxCanFilters> filters_{};
  std::size_t filter_count_ = 0;
  BusState state_ = BusState::active;
  CanStats stats_{};
  // The next whole line, or false at the end of the file / on an error.
  bool next_line(std::string_view& line, IoResult& failure) noexcept;
};

/// Records frames as a candump log: `write` appends one line, stamped with
/// the frame's `t_ns` when it is set (a frame read from a bus) and the
/// writer's clock otherwise. `read` always times out. Writes go straight to
/// the file (one write(2) a line), so a crash loses no frame already written.
class CanLogWriter final : public CanBus {
 public:
  /// `clock`: the time stamps of frames without one (the process's
  /// CLOCK_REALTIME in candump; here any Clock the caller gives).
  explicit CanLogWriter(const Clock& clock) noexcept : clock_(&clock) {}
  ~CanLogWriter() override { close(); }
  CanLogWriter(const CanLogWriter&) = delete;
  CanLogWriter& operator=(const CanLogWriter&) = delete;

  /// Creates or truncates `path`; lines name `interface_name` (at most 15 characters).
  [[nodiscard]] IoResult open(const char* path, const char* interface_name) noexcept;
  void close() noexcept;

  [[nodiscard]] IoResult read(CanFrame& out, std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] IoResult write(const CanFrame& frame, std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] IoResult set_filters(std::span<const CanFilter> filters) noexcept override;
  [[nodiscard]] BusState state() const noexcept override { return BusState::active; }
  [[nodiscard]] bool fd_enabled() const noexcept override { return true; }
  [[nodiscard]] const CanStats& stats() const noexcept override { return stats_; }

 private:
  const Clock* clock_;
  int fd_ = -1;
  std::array<char, kCanLogInterfaceMax + 1> interface_name_{};
  CanStats stats_{};
};

}  // namespace sidestep::hal
