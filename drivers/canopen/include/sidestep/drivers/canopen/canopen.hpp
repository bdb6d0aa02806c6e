// sidestep drivers: CANopen (CiA 301) frames of the predefined connection
// set, decoded from and encoded to hal::CanFrame. Pure functions: the
// decoder reads one frame and returns an error value for a frame that is
// not valid CANopen (never a partial message taken for good); the encoders
// are its inverse, checked byte for byte against a real conformance run
// (tests/data/canopen). Sessions (an SDO client, a heartbeat consumer, the
// Flexi Soft gateway's PDOs) build on this.
//
// Identifiers (11-bit COB-IDs, node-id 1..127):
//   0x000 NMT, 0x080 SYNC, 0x080+n EMCY, 0x100 TIME,
//   0x180/0x280/0x380/0x480+n TPDO1-4 (device to bus), 0x200/0x300/0x400/0x500+n RPDO1-4,
//   0x580+n SDO response (server to client), 0x600+n SDO request,
//   0x700+n NMT error control (boot-up, heartbeat, node guarding), 0x7E4/0x7E5 LSS.
// All multi-byte fields are little-endian on the wire.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/hal/can_bus.hpp"

namespace sidestep::drivers::canopen {

enum class Kind : std::uint8_t {
  nmt,                 ///< network management command (0x000)
  sync,                ///< SYNC (0x080), with or without its counter
  emcy,                ///< emergency (0x080 + node)
  time,                ///< TIME stamp (0x100)
  tpdo,                ///< transmit PDO 1-4 (produced by the node)
  rpdo,                ///< receive PDO 1-4 (consumed by the node)
  sdo_request,         ///< client to server (0x600 + node)
  sdo_response,        ///< server to client (0x580 + node)
  heartbeat,           ///< boot-up, heartbeat or a node-guarding reply (0x700 + node)
  node_guard_request,  ///< RTR on 0x700 + node
  lss,                 ///< layer setting services (0x7E4 / 0x7E5), not decoded further
  unassigned,          ///< an 11-bit identifier outside the predefined connection set
};

enum class DecodeError : std::uint8_t {
  ok,
  not_data_frame,  ///< an error frame
  fd_frame,        ///< CAN FD: CANopen FD (CiA 1301) is not supported
  extended_id,     ///< the predefined connection set is 11-bit
  remote_frame,    ///< RTR where CANopen has none (only TPDOs and node guarding)
  bad_length,      ///< the wrong number of data bytes for the kind
  bad_node,        ///< node-id 0 where a node is needed
  bad_command,     ///< an NMT command or SDO command specifier that does not exist
  bad_state,       ///< a heartbeat state that does not exist
  bad_counter,     ///< a SYNC counter outside 1..240
};

enum class NmtCommand : std::uint8_t {
  start = 0x01,
  stop = 0x02,
  enter_preoperational = 0x80,
  reset_node = 0x81,
  reset_communication = 0x82,
};

enum class NmtState : std::uint8_t { boot_up = 0x00, stopped = 0x04, operational = 0x05, preoperational = 0x7F };

/// The SDO service, the same for a request and its response (the command
/// specifier's values differ by direction: ccs and scs in CiA 301).
enum class SdoService : std::uint8_t {
  download_segment,
  initiate_download,
  initiate_upload,
  upload_segment,
  abort,
  block_download,
  block_upload,
};

struct Sdo {
  SdoService service = SdoService::abort;
  std::uint8_t command = 0;  ///< the raw command specifier (byte 0 bits 7-5)
  // Initiate and abort: the object.
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  // Initiate download request / initiate upload response.
  bool expedited = false;
  bool size_indicated = false;
  std::uint32_t size = 0;   ///< expedited: the data bytes (1-4); segmented: the announced total
  std::uint32_t value = 0;  ///< expedited: the data, little-endian, unused bytes zero
  // Abort.
  std::uint32_t abort_code = 0;
  // Segments: the toggle bit, the last-segment flag and the segment's data.
  bool toggle = false;
  bool last = false;
  std::uint8_t segment_size = 0;
  std::array<std::uint8_t, 7> segment{};
};

struct Message {
  Kind kind = Kind::unassigned;
  std::uint8_t node = 0;  ///< the node the COB-ID names (0: none, as NMT, SYNC and TIME)
  bool remote = false;    ///< an RTR (a TPDO request)
  // NMT.
  NmtCommand nmt_command = NmtCommand::start;
  std::uint8_t nmt_target = 0;  ///< 0: all nodes
  // Heartbeat / node guarding.
  NmtState state = NmtState::boot_up;
  bool toggle = false;  ///< the node-guarding toggle bit (bit 7)
  // SYNC.
  bool has_counter = false;
  std::uint8_t sync_counter = 0;
  // EMCY.
  std::uint16_t error_code = 0;
  std::uint8_t error_register = 0;
  std::array<std::uint8_t, 5> manufacturer{};
  // PDO: its number, 1-4; the data are in `data`.
  std::uint8_t pdo = 0;
  // SDO.
  Sdo sdo{};
  // TIME: milliseconds after midnight and days since 1984-01-01.
  std::uint32_t time_ms = 0;
  std::uint16_t time_days = 0;
  // The frame's data, for every kind.
  std::uint8_t size = 0;
  std::array<std::uint8_t, 8> data{};
};

/// Decodes one frame. On an error `out` is unspecified.
[[nodiscard]] DecodeError decode(const hal::CanFrame& frame, Message& out) noexcept;

[[nodiscard]] const char* to_string(Kind k) noexcept;
[[nodiscard]] const char* to_string(DecodeError e) noexcept;
[[nodiscard]] const char* to_string(NmtCommand c) noexcept;
[[nodiscard]] const char* to_string(NmtState s) noexcept;
[[nodiscard]] const char* to_string(SdoService s) noexcept;

// ---- encoders (node-ids 1..127; 0 in `nmt` addresses all nodes) ----

[[nodiscard]] hal::CanFrame encode_nmt(NmtCommand command, std::uint8_t target_node) noexcept;
/// SYNC without a counter (`counter` 0) or with one (1..240).
[[nodiscard]] hal::CanFrame encode_sync(std::uint8_t counter = 0) noexcept;
[[nodiscard]] hal::CanFrame encode_heartbeat(std::uint8_t node, NmtState state) noexcept;
[[nodiscard]] hal::CanFrame encode_emcy(std::uint8_t node, std::uint16_t error_code, std::uint8_t error_register,
                                        const std::array<std::uint8_t, 5>& manufacturer) noexcept;
[[nodiscard]] hal::CanFrame encode_sdo_upload_request(std::uint8_t node, std::uint16_t index,
                                                      std::uint8_t subindex) noexcept;
/// An expedited download of `size` (1-4) bytes of `value`, little-endian.
[[nodiscard]] hal::CanFrame encode_sdo_download_expedited(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                                          std::uint32_t value, std::uint8_t size) noexcept;
/// The server's answers: an expedited upload of `size` (1-4) bytes, and a download confirmed.
[[nodiscard]] hal::CanFrame encode_sdo_upload_response(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                                       std::uint32_t value, std::uint8_t size) noexcept;
[[nodiscard]] hal::CanFrame encode_sdo_download_response(std::uint8_t node, std::uint16_t index,
                                                         std::uint8_t subindex) noexcept;
[[nodiscard]] hal::CanFrame encode_sdo_abort(std::uint8_t node, bool from_server, std::uint16_t index,
                                             std::uint8_t subindex, std::uint32_t abort_code) noexcept;
/// Segmented upload: the server's initiate response announcing `size`
/// bytes, the client's segment request (its toggle bit), and the server's
/// segment of up to 7 bytes (`last`: the transfer's final segment).
[[nodiscard]] hal::CanFrame encode_sdo_upload_response_segmented(std::uint8_t node, std::uint16_t index,
                                                                 std::uint8_t subindex, std::uint32_t size) noexcept;
[[nodiscard]] hal::CanFrame encode_sdo_upload_segment_request(std::uint8_t node, bool toggle) noexcept;
[[nodiscard]] hal::CanFrame encode_sdo_upload_segment(std::uint8_t node, bool toggle, const std::uint8_t* data,
                                                      std::uint8_t size, bool last) noexcept;
/// A PDO (`tpdo`: produced by `node`; else consumed by it), number 1-4, up to 8 bytes.
[[nodiscard]] hal::CanFrame encode_pdo(std::uint8_t node, std::uint8_t number, bool tpdo, const std::uint8_t* data,
                                       std::uint8_t size) noexcept;

}  // namespace sidestep::drivers::canopen
