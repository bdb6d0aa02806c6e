// sidestep drivers: the SICK Flexi Soft FX0-GCAN gateway, the CANopen
// slave through which the safety controller's logic reaches the cell
// (operating instructions 8012664; ../shared/reference/protocols.md).
//
// The gateway's process data are four TxPDOs of 8 bytes (0x180, 0x280,
// 0x380, 0x480 + its node id; by default TxPDO1 carries the logic results
// 0-3 in bytes 0-3 and the inputs of modules 1-4 in bytes 4-7) and four
// RxPDOs of 8 bytes from the master (0x200 ... 0x500 + node id). Which bit
// means what is the safety logic's, so the board names it (BitRef); this
// file reads the bits and checks a map. Pure functions: nothing here reads
// a bus or a clock (the master session, session.hpp, does).
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/canopen/canopen.hpp"

namespace sidestep::drivers::flexisoft_gcan {

inline constexpr int kPdos = 4;      ///< TxPDO1-4, RxPDO1-4
inline constexpr int kPdoBytes = 8;  ///< every gateway PDO is 8 bytes
inline constexpr std::int64_t kNever = -1;

/// One bit of the gateway's TxPDOs: TxPDO `pdo` (1-4), byte 0-7, bit 0-7
/// (bit 0 the least significant).
struct BitRef {
  std::uint8_t pdo = 1;
  std::uint8_t byte = 0;
  std::uint8_t bit = 0;
  [[nodiscard]] constexpr bool valid() const noexcept {
    return pdo >= 1 && pdo <= kPdos && byte < kPdoBytes && bit < 8;
  }
  [[nodiscard]] constexpr bool operator==(const BitRef&) const noexcept = default;
};

/// The meanings the cell reads. The two stops are active low (a 0 stops);
/// acknowledge acts on its rising edge; reduced speed while 1.
struct BitMap {
  BitRef emergency_stop{1, 0, 0};
  BitRef protective_stop{1, 0, 1};
  BitRef acknowledge{1, 0, 2};
  bool has_reduced_speed = false;
  BitRef reduced_speed{1, 0, 3};
};

enum class Meaning : std::uint8_t { none, emergency_stop, protective_stop, acknowledge, reduced_speed };
[[nodiscard]] const char* to_string(Meaning m) noexcept;

enum class MapError : std::uint8_t { ok, out_of_range, shared_bit };
[[nodiscard]] const char* to_string(MapError e) noexcept;

/// The first meaning whose bit is out of range or shared with another one
/// (`which`); ok when every bit is valid and distinct.
[[nodiscard]] MapError check(const BitMap& map, Meaning& which) noexcept;

/// The gateway's TxPDOs as the master last received each, and when (on
/// the bus's clock; kNever before the first).
struct ProcessImage {
  std::array<std::array<std::uint8_t, kPdoBytes>, kPdos> data{};
  std::array<std::int64_t, kPdos> t_ns{kNever, kNever, kNever, kNever};
  [[nodiscard]] bool bit(BitRef r) const noexcept {
    return r.valid() && ((data[r.pdo - 1U][r.byte] >> r.bit) & 1U) != 0;
  }
  /// When TxPDO `pdo` (1-4) last came (kNever: not yet).
  [[nodiscard]] std::int64_t received(std::uint8_t pdo) const noexcept {
    return pdo >= 1 && pdo <= kPdos ? t_ns[pdo - 1U] : kNever;
  }
};

enum class PdoError : std::uint8_t {
  ok,
  not_ours,    ///< not a TxPDO of the gateway's node (another kind, another node)
  remote,      ///< an RTR for the PDO, not its data
  bad_length,  ///< a gateway PDO is 8 bytes: anything else is refused, the image unchanged
};
[[nodiscard]] const char* to_string(PdoError e) noexcept;

/// Takes one decoded frame into `image` if it is a TxPDO of `node`.
[[nodiscard]] PdoError take_tpdo(const canopen::Message& m, std::uint8_t node, std::int64_t t_ns,
                                 ProcessImage& image) noexcept;

/// The safety word a map reads from an image: the bits, and the age of the
/// oldest TxPDO that carries one of them (kNever: one has not come yet).
struct Word {
  bool emergency_stop_ok = false;
  bool protective_stop_ok = false;
  bool acknowledge = false;
  bool reduced_speed = false;
  std::int64_t oldest_ns = kNever;  ///< the receive time of the oldest PDO the map reads
};
[[nodiscard]] Word read_word(const ProcessImage& image, const BitMap& map) noexcept;

}  // namespace sidestep::drivers::flexisoft_gcan
