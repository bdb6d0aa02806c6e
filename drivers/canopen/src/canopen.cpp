// sidestep drivers: CANopen frames (CiA 301 predefined connection set).
#include "sidestep/drivers/canopen/canopen.hpp"

#include <algorithm>

namespace sidestep::drivers::canopen {

namespace {

std::uint16_t u16(const std::uint8_t* p) noexcept { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

hal::CanFrame frame(std::uint32_t id, std::uint8_t size) noexcept {
  hal::CanFrame f;
  f.id = id & hal::kCanSffMask;
  f.size = size;
  return f;
}

// The command specifier (byte 0 bits 7-5) of a request (ccs) and of a
// response (scs), per service; 7 exists in neither.
constexpr std::array<SdoService, 7> kRequestService{SdoService::download_segment,
                                                    SdoService::initiate_download,
                                                    SdoService::initiate_upload,
                                                    SdoService::upload_segment,
                                                    SdoService::abort,
                                                    SdoService::block_upload,
                                                    SdoService::block_download};
constexpr std::array<SdoService, 7> kResponseService{SdoService::upload_segment,  SdoService::download_segment,
                                                     SdoService::initiate_upload, SdoService::initiate_download,
                                                     SdoService::abort,           SdoService::block_download,
                                                     SdoService::block_upload};

DecodeError decode_sdo(bool request, const std::uint8_t* d, Sdo& s) noexcept {
  s = {};
  s.command = static_cast<std::uint8_t>(d[0] >> 5);
  if (s.command == 7) return DecodeError::bad_command;
  s.service = (request ? kRequestService : kResponseService)[s.command];
  switch (s.service) {
    case SdoService::initiate_download:
    case SdoService::initiate_upload:
    case SdoService::abort:
    case SdoService::block_download:
    case SdoService::block_upload:
      s.index = u16(d + 1);
      s.subindex = d[3];
      break;
    default:
      break;
  }
  // Where byte 0 carries n / e / s: an initiate download request and an
  // initiate upload response.
  const bool initiate_with_data =
      (request && s.service == SdoService::initiate_download) || (!request && s.service == SdoService::initiate_upload);
  if (initiate_with_data) {
    s.expedited = (d[0] & 0x02) != 0;
    s.size_indicated = (d[0] & 0x01) != 0;
    if (s.expedited) {
      s.size = s.size_indicated ? 4U - ((d[0] >> 2) & 0x03U) : 4U;
      std::uint8_t bytes[4]{};
      std::copy(d + 4, d + 4 + s.size, bytes);
      s.value = u32(bytes);
    } else if (s.size_indicated) {
      s.size = u32(d + 4);
    }
  }
  if (s.service == SdoService::abort) s.abort_code = u32(d + 4);
  const bool segment_with_data =
      (request && s.service == SdoService::download_segment) || (!request && s.service == SdoService::upload_segment);
  if (segment_with_data) {
    s.toggle = (d[0] & 0x10) != 0;
    s.last = (d[0] & 0x01) != 0;
    s.segment_size = static_cast<std::uint8_t>(7 - ((d[0] >> 1) & 0x07));
    std::copy(d + 1, d + 1 + s.segment_size, s.segment.begin());
  } else if (s.service == SdoService::download_segment || s.service == SdoService::upload_segment) {
    s.toggle = (d[0] & 0x10) != 0;  // the segment's confirmation / request: the toggle alone
  }
  return DecodeError::ok;
}

}  // namespace

DecodeError decode(const hal::CanFrame& f, Message& m) noexcept {
  m = {};
  if (f.error) return DecodeError::not_data_frame;
  if (f.fd) return DecodeError::fd_frame;
  if (f.extended) return DecodeError::extended_id;
  if (f.size > 8 || f.id > hal::kCanSffMask) return DecodeError::bad_length;
  m.remote = f.remote;
  m.size = f.remote ? 0 : f.size;
  std::copy(f.data.begin(), f.data.begin() + m.size, m.data.begin());
  const std::uint32_t function = f.id >> 7;
  const auto node = static_cast<std::uint8_t>(f.id & 0x7F);
  const std::uint8_t* d = m.data.data();
  auto need = [&](std::uint8_t size) {
    return f.remote ? DecodeError::remote_frame : m.size == size ? DecodeError::ok : DecodeError::bad_length;
  };

  if (f.id == 0x7E4 || f.id == 0x7E5) {
    m.kind = Kind::lss;
    return f.remote ? DecodeError::remote_frame : DecodeError::ok;
  }
  switch (function) {
    case 0x0:
      if (node != 0) break;
      m.kind = Kind::nmt;
      if (const DecodeError e = need(2); e != DecodeError::ok) return e;
      switch (d[0]) {
        case 0x01:
        case 0x02:
        case 0x80:
        case 0x81:
        case 0x82:
          m.nmt_command = static_cast<NmtCommand>(d[0]);
          break;
        default:
          return DecodeError::bad_command;
      }
      m.nmt_target = d[1];
      return d[1] > 127 ? DecodeError::bad_node : DecodeError::ok;
    case 0x1:
      if (node == 0) {
        m.kind = Kind::sync;
        if (f.remote) return DecodeError::remote_frame;
        if (m.size > 1) return DecodeError::bad_length;
        m.has_counter = m.size == 1;
        m.sync_counter = m.has_counter ? d[0] : 0;
        return m.has_counter && (d[0] == 0 || d[0] > 240) ? DecodeError::bad_counter : DecodeError::ok;
      }
      m.kind = Kind::emcy;
      m.node = node;
      if (const DecodeError e = need(8); e != DecodeError::ok) return e;
      m.error_code = u16(d);
      m.error_register = d[2];
      std::copy(d + 3, d + 8, m.manufacturer.begin());
      return DecodeError::ok;
    case 0x2:
      if (node != 0) break;
      m.kind = Kind::time;
      if (const DecodeError e = need(6); e != DecodeError::ok) return e;
      m.time_ms = u32(d) & 0x0FFFFFFFU;
      m.time_days = u16(d + 4);
      return DecodeError::ok;
    case 0x3:
    case 0x4:
    case 0x5:
    case 0x6:
    case 0x7:
    case 0x8:
    case 0x9:
    case 0xA:
      m.kind = function % 2 == 1 ? Kind::tpdo : Kind::rpdo;
      m.pdo = static_cast<std::uint8_t>((function - 1) / 2);
      m.node = node;
      if (node == 0) return DecodeError::bad_node;
      // A TPDO may be requested by RTR; an RPDO may not.
      return f.remote && m.kind == Kind::rpdo ? DecodeError::remote_frame : DecodeError::ok;
    case 0xB:
    case 0xC:
      m.kind = function == 0xB ? Kind::sdo_response : Kind::sdo_request;
      m.node = node;
      if (node == 0) return DecodeError::bad_node;
      if (const DecodeError e = need(8); e != DecodeError::ok) return e;
      return decode_sdo(m.kind == Kind::sdo_request, d, m.sdo);
    case 0xE:
      m.node = node;
      if (node == 0) return DecodeError::bad_node;
      if (f.remote) {
        m.kind = Kind::node_guard_request;
        return DecodeError::ok;
      }
      m.kind = Kind::heartbeat;
      if (const DecodeError e = need(1); e != DecodeError::ok) return e;
      m.toggle = (d[0] & 0x80) != 0;
      switch (d[0] & 0x7F) {
        case 0x00:
        case 0x04:
        case 0x05:
        case 0x7F:
          m.state = static_cast<NmtState>(d[0] & 0x7F);
          return DecodeError::ok;
        default:
          return DecodeError::bad_state;
      }
    default:
      break;
  }
  m.kind = Kind::unassigned;
  m.node = 0;
  return DecodeError::ok;
}

const char* to_string(Kind k) noexcept {
  switch (k) {
    case Kind::nmt:
      return "NMT";
    case Kind::sync:
      return "SYNC";
    case Kind::emcy:
      return "EMCY";
    case Kind::time:
      return "TIME";
    case Kind::tpdo:
      return "TPDO";
    case Kind::rpdo:
      return "RPDO";
    case Kind::sdo_request:
      return "SDO request";
    case Kind::sdo_response:
      return "SDO response";
    case Kind::heartbeat:
      return "heartbeat";
    case Kind::node_guard_request:
      return "node guarding request";
    case Kind::lss:
      return "LSS";
    case Kind::unassigned:
      return "unassigned";
  }
  return "?";
}

const char* to_string(DecodeError e) noexcept {
  switch (e) {
    case DecodeError::ok:
      return "ok";
    case DecodeError::not_data_frame:
      return "an error frame";
    case DecodeError::fd_frame:
      return "a CAN FD frame";
    case DecodeError::extended_id:
      return "a 29-bit identifier";
    case DecodeError::remote_frame:
      return "a remote frame where CANopen has none";
    case DecodeError::bad_length:
      return "wrong data length";
    case DecodeError::bad_node:
      return "bad node-id";
    case DecodeError::bad_command:
      return "unknown command";
    case DecodeError::bad_state:
      return "unknown NMT state";
    case DecodeError::bad_counter:
      return "SYNC counter outside 1..240";
  }
  return "?";
}

const char* to_string(NmtCommand c) noexcept {
  switch (c) {
    case NmtCommand::start:
      return "start";
    case NmtCommand::stop:
      return "stop";
    case NmtCommand::enter_preoperational:
      return "enter pre-operational";
    case NmtCommand::reset_node:
      return "reset node";
    case NmtCommand::reset_communication:
      return "reset communication";
  }
  return "?";
}

const char* to_string(NmtState s) noexcept {
  switch (s) {
    case NmtState::boot_up:
      return "boot-up";
    case NmtState::stopped:
      return "stopped";
    case NmtState::operational:
      return "operational";
    case NmtState::preoperational:
      return "pre-operational";
  }
  return "?";
}

const char* to_string(SdoService s) noexcept {
  switch (s) {
    case SdoService::download_segment:
      return "download segment";
    case SdoService::initiate_download:
      return "initiate download";
    case SdoService::initiate_upload:
      return "initiate upload";
    case SdoService::upload_segment:
      return "upload segment";
    case SdoService::abort:
      return "abort";
    case SdoService::block_download:
      return "block download";
    case SdoService::block_upload:
      return "block upload";
  }
  return "?";
}

hal::CanFrame encode_nmt(NmtCommand command, std::uint8_t target_node) noexcept {
  hal::CanFrame f = frame(0x000, 2);
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = target_node;
  return f;
}

hal::CanFrame encode_sync(std::uint8_t counter) noexcept {
  hal::CanFrame f = frame(0x080, counter == 0 ? 0 : 1);
  f.data[0] = counter;
  return f;
}

hal::CanFrame encode_heartbeat(std::uint8_t node, NmtState state) noexcept {
  hal::CanFrame f = frame(0x700U + node, 1);
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

hal::CanFrame encode_emcy(std::uint8_t node, std::uint16_t error_code, std::uint8_t error_register,
                          const std::array<std::uint8_t, 5>& manufacturer) noexcept {
  hal::CanFrame f = frame(0x080U + node, 8);
  put_u16(f.data.data(), error_code);
  f.data[2] = error_register;
  std::copy(manufacturer.begin(), manufacturer.end(), f.data.begin() + 3);
  return f;
}

namespace {
hal::CanFrame sdo(std::uint32_t base, std::uint8_t node, std::uint8_t byte0, std::uint16_t index,
                  std::uint8_t subindex) noexcept {
  hal::CanFrame f = frame(base + node, 8);
  f.data[0] = byte0;
  put_u16(f.data.data() + 1, index);
  f.data[3] = subindex;
  return f;
}
hal::CanFrame sdo_expedited(std::uint32_t base, std::uint8_t node, std::uint8_t command, std::uint16_t index,
                            std::uint8_t subindex, std::uint32_t value, std::uint8_t size) noexcept {
  size = std::clamp<std::uint8_t>(size, 1, 4);
  const auto byte0 = static_cast<std::uint8_t>((command << 5) | ((4 - size) << 2) | 0x03);
  hal::CanFrame f = sdo(base, node, byte0, index, subindex);
  std::uint8_t bytes[4]{};
  put_u32(bytes, value);
  std::copy(bytes, bytes + size, f.data.begin() + 4);
  return f;
}
}  // namespace

hal::CanFrame encode_sdo_upload_request(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) noexcept {
  return sdo(0x600, node, 2 << 5, index, subindex);
}

hal::CanFrame encode_sdo_download_expedited(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                            std::uint32_t value, std::uint8_t size) noexcept {
  return sdo_expedited(0x600, node, 1, index, subindex, value, size);
}

hal::CanFrame encode_sdo_upload_response(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                         std::uint32_t value, std::uint8_t size) noexcept {
  return sdo_expedited(0x580, node, 2, index, subindex, value, size);
}

hal::CanFrame encode_sdo_download_response(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) noexcept {
  return sdo(0x580, node, 3 << 5, index, subindex);
}

hal::CanFrame encode_sdo_abort(std::uint8_t node, bool from_server, std::uint16_t index, std::uint8_t subindex,
                               std::uint32_t abort_code) noexcept {
  hal::CanFrame f = sdo(from_server ? 0x580 : 0x600, node, 4 << 5, index, subindex);
  put_u32(f.data.data() + 4, abort_code);
  return f;
}

hal::CanFrame encode_sdo_upload_response_segmented(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                                   std::uint32_t size) noexcept {
  hal::CanFrame f = sdo(0x580, node, (2 << 5) | 0x01, index, subindex);  // scs 2, e = 0, s = 1
  put_u32(f.data.data() + 4, size);
  return f;
}

hal::CanFrame encode_sdo_upload_segment_request(std::uint8_t node, bool toggle) noexcept {
  hal::CanFrame f = frame(0x600U + node, 8);
  f.data[0] = static_cast<std::uint8_t>((3 << 5) | (toggle ? 0x10 : 0));
  return f;
}

hal::CanFrame encode_sdo_upload_segment(std::uint8_t node, bool toggle, const std::uint8_t* data, std::uint8_t size,
                                        bool last) noexcept {
  size = std::min<std::uint8_t>(size, 7);
  hal::CanFrame f = frame(0x580U + node, 8);
  // scs 0, the toggle, n = the bytes that hold no data, c = the last segment.
  f.data[0] = static_cast<std::uint8_t>((toggle ? 0x10 : 0) | ((7 - size) << 1) | (last ? 0x01 : 0));
  if (data != nullptr) std::copy(data, data + size, f.data.begin() + 1);
  return f;
}

hal::CanFrame encode_pdo(std::uint8_t node, std::uint8_t number, bool tpdo, const std::uint8_t* data,
                         std::uint8_t size) noexcept {
  number = std::clamp<std::uint8_t>(number, 1, 4);
  size = std::min<std::uint8_t>(size, 8);
  hal::CanFrame f = frame((tpdo ? 0x080U : 0x100U) + 0x100U * number + node, size);
  if (data != nullptr) std::copy(data, data + size, f.data.begin());
  return f;
}

}  // namespace sidestep::drivers::canopen
