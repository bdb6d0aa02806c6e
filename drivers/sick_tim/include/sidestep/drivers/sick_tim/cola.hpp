// SICK SOPAS framing: CoLa A (ASCII between STX 0x02 and ETX 0x03) and
// CoLa B (02 02 02 02, u32 big-endian payload length, payload, one XOR
// byte over the payload). Pure functions over bytes; no I/O, no heap.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "sidestep/drivers/byte_window.hpp"
#include <string_view>

namespace sidestep::drivers::sick_tim {

enum class Cola : std::uint8_t { a, b };

[[nodiscard]] constexpr const char* to_string(Cola c) noexcept { return c == Cola::a ? "CoLa A" : "CoLa B"; }

/// Everything the deframer threw away, by kind. Bytes are counted once.
struct DeframerStats {
  std::uint64_t frames = 0;           ///< complete, valid frames delivered
  std::uint64_t garbage_bytes = 0;    ///< bytes outside any frame (skipped while resynchronising)
  std::uint64_t checksum_errors = 0;  ///< CoLa B: XOR byte did not match
  std::uint64_t bad_length = 0;       ///< CoLa B: length 0 or above the limit
  std::uint64_t oversize = 0;         ///< CoLa A: no ETX within the limit
  std::uint64_t truncated = 0;        ///< CoLa A: a new STX before the ETX
  std::uint64_t bad_bytes = 0;        ///< CoLa A: a control byte inside a frame
  [[nodiscard]] std::uint64_t errors() const noexcept {
    return checksum_errors + bad_length + oversize + truncated + bad_bytes;
  }
};

/// A streaming deframer. push() arbitrary chunks, then next() until it
/// returns false. It resynchronises after every error by skipping one byte
/// past the bad frame's start, so a good frame right behind a bad one is
/// still found. The payload view stays valid until the next push/next/reset.
class Deframer {
 public:
  static constexpr std::size_t kBufferBytes = 32768;
  static constexpr std::size_t kDefaultMaxPayload = 16384;

  explicit Deframer(Cola c, std::size_t max_payload = kDefaultMaxPayload) noexcept
      : cola_(c), max_payload_(max_payload < kBufferBytes - 16 ? max_payload : kBufferBytes - 16) {}

  /// Copies as much of `in` as fits; returns how many bytes were taken.
  /// (If it returns less than in.size(), drain with next() and push the rest.)
  [[nodiscard]] std::size_t push(std::span<const std::uint8_t> in) noexcept;
  /// The next complete frame's payload (without STX/ETX, length or checksum).
  [[nodiscard]] bool next(std::span<const std::uint8_t>& payload) noexcept;
  /// Forgets buffered bytes (after a reconnect); keeps the counters.
  void reset() noexcept { win_.clear(); }
  void set_cola(Cola c) noexcept {
    cola_ = c;
    reset();
  }
  [[nodiscard]] Cola cola() const noexcept { return cola_; }
  [[nodiscard]] const DeframerStats& stats() const noexcept { return stats_; }
  [[nodiscard]] std::size_t buffered() const noexcept { return win_.size(); }

 private:
  bool next_a(std::span<const std::uint8_t>& payload) noexcept;
  bool next_b(std::span<const std::uint8_t>& payload) noexcept;

  Cola cola_;
  std::size_t max_payload_;
  DeframerStats stats_{};
  ByteWindow<kBufferBytes> win_{};
};

/// XOR of the bytes (the CoLa B checksum).
[[nodiscard]] std::uint8_t xor_checksum(std::span<const std::uint8_t> bytes) noexcept;

/// One numeric argument of a command: in CoLa A an upper-case hex token, in
/// CoLa B `width` big-endian bytes (1, 2 or 4).
struct Arg {
  std::uint32_t value;
  std::uint8_t width;
};

/// Frames `command` ("sMN SetAccessMode", "sEN LMDscandata", ...) with its
/// arguments into `out`. Returns the frame's length, or 0 if it does not fit.
[[nodiscard]] std::size_t encode_command(Cola c, std::string_view command, std::span<const Arg> args,
                                         std::span<std::uint8_t> out) noexcept;

/// Frames an already-encoded payload (CoLa A: the ASCII text; B: the bytes).
[[nodiscard]] std::size_t frame_payload(Cola c, std::span<const std::uint8_t> payload,
                                        std::span<std::uint8_t> out) noexcept;

/// The first two words of a telegram: its type ("sAN", "sEA", "sSN", "sFA",
/// ...) and its name ("SetAccessMode"), and what follows after one space.
struct Telegram {
  std::string_view type, name;
  std::span<const std::uint8_t> args;
};
/// False if the payload does not start with "sXX " and a name.
[[nodiscard]] bool split_telegram(std::span<const std::uint8_t> payload, Telegram& out) noexcept;

}  // namespace sidestep::drivers::sick_tim
