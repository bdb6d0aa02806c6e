// sidestep drivers: the Polhemus Liberty magnetic tracker's binary output
// (serial RS-232 or its USB tty): the record framing, the output list, the
// record parser and encoder, and the host's ASCII commands with their
// parser (the emulator reads our commands with it). Pure functions and a
// fixed-buffer deframer; the session is in session.hpp.
//
// A binary record (after `F1`): an 8-byte header, 'L' 'Y', u8 station
// (1-based), u8 initiating command (the ASCII letter: 'P' one record, 'C'
// continuous), u8 error (0x00, or the blank 0x20 of the ASCII format: no
// error), u8 reserved, i16 little-endian payload size; then the payload in
// the order of the output list (`O`), every number little-endian. A record
// is at most 1000 bytes. The records carry no checksum: a corrupted byte is
// found only where it breaks the header, the size the output list implies,
// or the plausibility checks of the session (a unit quaternion, a position
// within the tracker's range).
//
// Units on the wire: position in inches (the default; `U1` selects cm,
// which this driver does not use), quaternion W, X, Y, Z (the sensor's
// orientation in the source's frame), timestamp and frame count u32.
// Records as decoded here: position in metres (inches x 0.0254 exactly).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "sidestep/drivers/byte_window.hpp"

namespace sidestep::drivers::polhemus_liberty {

inline constexpr std::size_t kHeaderSize = 8;
inline constexpr std::size_t kMaxRecord = 1000;
inline constexpr std::size_t kMaxPayload = kMaxRecord - kHeaderSize;
/// Stations (sensors) a Liberty has: up to 16 (Liberty 240/16).
inline constexpr int kMaxStations = 16;
inline constexpr double kMetresPerInch = 0.0254;

/// Output-list items (the `O` command).
enum class Item : std::uint8_t {
  space = 0,
  crlf = 1,
  position = 2,
  position_extended = 3,
  euler = 4,
  euler_extended = 5,
  direction_cosines = 6,
  quaternion = 7,
  timestamp = 8,
  frame_count = 9,
  stylus = 10,
  distortion = 11,
  external_sync = 12,
};

/// Bytes an item takes in a binary record; 0 for the two layout items
/// (space, CR LF), which belong to the ASCII format: a binary output list
/// here holds none of them.
[[nodiscard]] std::size_t binary_size(Item i) noexcept;

inline constexpr std::size_t kMaxItems = 16;
struct OutputList {
  std::size_t count = 0;
  std::array<Item, kMaxItems> items{};
  /// The payload size of a record with this list (0 if it holds a layout item).
  [[nodiscard]] std::size_t payload_size() const noexcept;
};

/// The list this driver configures: position, quaternion, timestamp, frame count (36 bytes).
[[nodiscard]] OutputList default_output_list() noexcept;

struct Header {
  std::uint8_t station = 0;  ///< 1-based
  char command = 0;          ///< the initiating command: 'P' or 'C'
  std::uint8_t error = 0;
  std::uint8_t reserved = 0;
  std::int16_t size = 0;  ///< payload bytes
};

/// Whether the error byte means "no error" (0x00 binary, 0x20 ASCII).
[[nodiscard]] constexpr bool no_error(std::uint8_t e) noexcept { return e == 0x00 || e == 0x20; }

struct Frame {
  Header header{};
  std::array<std::uint8_t, kMaxPayload> payload{};
  [[nodiscard]] std::span<const std::uint8_t> data() const noexcept {
    return {payload.data(), static_cast<std::size_t>(header.size)};
  }
};

/// What the deframer counts; every byte pushed is in a frame, dropped as
/// garbage (before an 'L' 'Y', or the start of a header that failed), or
/// still buffered.
struct DeframerStats {
  std::uint64_t frames = 0;
  std::uint64_t frame_bytes = 0;     ///< bytes of the records delivered, header included
  std::uint64_t garbage_bytes = 0;   ///< bytes skipped while looking for 'L' 'Y'
  std::uint64_t header_errors = 0;   ///< a station outside 1..16 or a size outside 0..992: the 'L' dropped, rescanned
  std::uint64_t overflow_bytes = 0;  ///< bytes refused because the buffer was full (push returned fewer)
};

/// Bytes in arbitrary chunks to whole records, in a fixed buffer. After a
/// header error it drops one byte and rescans, so a record that starts
/// inside a broken one is still found; a record cut at the start (a
/// tracker already streaming when we connect) is garbage.
class Deframer : public WindowDeframer<2 * kMaxRecord, DeframerStats> {
 public:
  /// The next whole, valid frame, if one is buffered.
  [[nodiscard]] bool next(Frame& out) noexcept;
};

enum class ParseError : std::uint8_t {
  ok,
  device_error,     ///< the record reports an error (its error byte); no data is taken from it
  bad_size,         ///< the payload's size is not the one the output list implies
  bad_output_list,  ///< the list is empty, too long, or holds a layout item
};
[[nodiscard]] const char* to_string(ParseError e) noexcept;

/// One record, decoded. Fields the output list does not hold stay absent.
struct Record {
  std::uint8_t station = 0;  ///< 1-based
  char command = 0;
  std::uint8_t error = 0;
  bool has_position = false;
  std::array<double, 3> position_m{};  ///< from the wire's float32 inches
  bool has_euler = false;
  std::array<double, 3> euler_deg{};  ///< azimuth, elevation, roll
  bool has_quaternion = false;
  std::array<double, 4> quaternion_wxyz{};
  bool has_timestamp = false;
  std::uint32_t timestamp_ms = 0;
  bool has_frame_count = false;
  std::uint32_t frame_count = 0;
  bool has_distortion = false;
  std::uint32_t distortion = 0;
};

/// Decodes one record's payload by `list`. A record whose error byte is set
/// returns device_error (with station, command and error filled in).
[[nodiscard]] ParseError parse_record(const Frame& f, const OutputList& list, Record& out) noexcept;

/// The device side (emulator, tests, fuzzing): writes one whole record of
/// `r`'s values by `list` (position back to float32 inches); returns its
/// size, 0 when `out` is too small or the list unusable. Items `r` does not
/// hold are written as zeros.
[[nodiscard]] std::size_t encode_record(const Record& r, const OutputList& list, std::span<std::uint8_t> out) noexcept;

// ---- host commands (ASCII) ----
//
// Each writes the command's bytes into `out` and returns their count (0:
// too small). Commands end with a carriage return, except P, which is one
// byte and acts at once.

/// `F1\r`: binary output format (`F0\r`: ASCII).
[[nodiscard]] std::size_t encode_format(bool binary, std::span<std::uint8_t> out) noexcept;
/// `U0\r`: position in inches (`U1\r`: cm).
[[nodiscard]] std::size_t encode_units(bool centimetres, std::span<std::uint8_t> out) noexcept;
/// `O*,2,7,8,9\r`: the output list of every station (`station` 0: `*`).
[[nodiscard]] std::size_t encode_output_list(int station, const OutputList& list, std::span<std::uint8_t> out) noexcept;
/// `R3\r` 120 Hz, `R4\r` 240 Hz (0 for any other rate).
[[nodiscard]] std::size_t encode_rate(int hz, std::span<std::uint8_t> out) noexcept;
/// `C\r`: continuous output.
[[nodiscard]] std::size_t encode_continuous(std::span<std::uint8_t> out) noexcept;
/// `P`: one record per active station; in continuous mode it ends the
/// continuous output (the Liberty's documented way to stop it).
[[nodiscard]] std::size_t encode_poll(std::span<std::uint8_t> out) noexcept;

/// One host command as the device reads it.
struct Command {
  enum class Kind : std::uint8_t { poll, continuous, format, units, output_list, rate, other };
  Kind kind = Kind::other;
  char letter = 0;
  int station = 0;  ///< output_list: 0 for `*`
  int value = 0;    ///< format 0/1, units 0/1, rate 1..4
  OutputList list{};
  bool valid = false;  ///< false: a known letter with arguments out of range (the device answers with an error record)
};

/// The device's command reader: bytes in arbitrary chunks; a P completes at
/// once, other commands at their carriage return. Lines longer than
/// kMaxCommand are dropped whole (counted).
class CommandReader {
 public:
  static constexpr std::size_t kMaxCommand = 64;
  /// Takes one byte; true when it completed a command (in `out`).
  [[nodiscard]] bool push(std::uint8_t byte, Command& out) noexcept;
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }

 private:
  std::array<char, kMaxCommand> line_{};
  std::size_t size_ = 0;
  bool overflow_ = false;
  std::uint64_t dropped_ = 0;
};

/// Parses one command line without its carriage return (also the fuzz
/// entry point). Unknown letters give Kind::other.
[[nodiscard]] Command parse_command(std::span<const char> line) noexcept;

}  // namespace sidestep::drivers::polhemus_liberty
