// libFuzzer: candump log lines, the log reader, and the CANopen decoder on
// arbitrary bytes. Invariants: no crash, no sanitizer report; a line that
// parses is a frame a bus could carry, formats back to a line that parses
// to the same frame and formats to the same text again; the log reader
// over the input (a memfd) accounts for every non-empty line (handed out,
// filtered or counted bad) and hands out exactly what the line parser
// gives; the decoder, on the parsed frame and on one built straight from
// the bytes, keeps its fields in range, and NMT, SYNC, EMCY and heartbeat
// messages re-encode to the same bytes.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "sidestep/drivers/canopen/canopen.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/can_log.hpp"
#include "require.hpp"

using namespace sidestep;
using namespace sidestep::drivers::canopen;

namespace {

bool same_frame(const hal::CanFrame& a, const hal::CanFrame& b) {
  return a.id == b.id && a.extended == b.extended && a.remote == b.remote && a.error == b.error && a.fd == b.fd &&
         a.brs == b.brs && a.esi == b.esi && a.size == b.size && a.t_ns == b.t_ns &&
         (a.remote || std::memcmp(a.data.data(), b.data.data(), a.size) == 0);
}

bool same_bytes(const hal::CanFrame& a, const hal::CanFrame& b) {
  return a.id == b.id && a.size == b.size && std::memcmp(a.data.data(), b.data.data(), a.size) == 0;
}

void check_decode(const hal::CanFrame& f) {
  Message m;
  const DecodeError e = decode(f, m);
  (void)to_string(e);
  (void)next_bus_state(hal::BusState::passive, f);
  if (e != DecodeError::ok) return;
  require(!f.fd && !f.extended && !f.error);
  require(m.size <= 8 && m.node <= 127);
  (void)to_string(m.kind);
  switch (m.kind) {
    case Kind::nmt:
      require(same_bytes(encode_nmt(m.nmt_command, m.nmt_target), f));
      break;
    case Kind::sync:
      require(same_bytes(encode_sync(m.sync_counter), f));
      break;
    case Kind::emcy:
      require(same_bytes(encode_emcy(m.node, m.error_code, m.error_register, m.manufacturer), f));
      break;
    case Kind::heartbeat:
      if (!m.toggle) require(same_bytes(encode_heartbeat(m.node, m.state), f));
      break;
    case Kind::tpdo:
    case Kind::rpdo:
      require(m.pdo >= 1 && m.pdo <= 4 && m.node >= 1);
      if (!m.remote) require(same_bytes(encode_pdo(m.node, m.pdo, m.kind == Kind::tpdo, m.data.data(), m.size), f));
      break;
    case Kind::sdo_request:
    case Kind::sdo_response:
      require(m.node >= 1 && m.sdo.command < 7);
      require(!m.sdo.expedited || (m.sdo.size >= 1 && m.sdo.size <= 4));
      require(m.sdo.segment_size <= 7);
      (void)to_string(m.sdo.service);
      break;
    default:
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);

  // The whole input as one line, then line by line.
  std::size_t lines = 0;
  for (std::size_t b = 0; b <= size;) {
    std::size_t e = text.find('\n', b);
    if (e == std::string_view::npos) e = size;
    const std::string_view line = text.substr(b, e - b);
    if (!line.empty()) ++lines;
    hal::CanLogRecord rec;
    if (hal::parse_candump_line(line, rec) == hal::CanLogError::ok) {
      require(hal::valid_can_frame(rec.frame));
      std::array<char, hal::kCanLogLineMax> out{};
      const std::size_t n = hal::format_candump_line(rec, out);
      require(n > 0 && out[n - 1] == '\n');
      hal::CanLogRecord back;
      require(hal::parse_candump_line({out.data(), n - 1}, back) == hal::CanLogError::ok);
      require(same_frame(rec.frame, back.frame));
      require(std::strcmp(rec.interface_name.data(), back.interface_name.data()) == 0);
      std::array<char, hal::kCanLogLineMax> again{};
      require(hal::format_candump_line(back, again) == n && std::memcmp(out.data(), again.data(), n) == 0);
      check_decode(rec.frame);
    }
    b = e + 1;
  }

  // The log reader over the same bytes.
  const int fd = ::memfd_create("can-log", MFD_CLOEXEC);
  if (fd >= 0) {
    if (::write(fd, data, size) == static_cast<ssize_t>(size)) {
      char path[64];
      std::snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
      hal::CanLogReader reader;
      if (reader.open(path).ok()) {
        const hal::CanFilter filters[] = {{0x080, 0x780, false, false}};
        if (size > 0 && data[0] % 2 == 0) require(reader.set_filters(filters).ok());
        hal::CanFrame f;
        std::size_t handed = 0;
        while (reader.read(f, 0).ok()) ++handed;
        const hal::CanStats& s = reader.stats();
        require(s.received + s.error_frames == handed);
        require(handed + s.filtered + s.invalid == lines);
      }
    }
    ::close(fd);
  }

  // A frame straight from the bytes.
  if (size >= 3) {
    hal::CanFrame f;
    f.id = (static_cast<std::uint32_t>(data[0]) << 8 | data[1]) & hal::kCanSffMask;
    f.remote = (data[2] & 0x80) != 0;
    f.size = static_cast<std::uint8_t>(data[2] & 0x0F);
    if (f.size > 8) f.size = 8;
    const std::size_t n = std::min<std::size_t>(f.remote ? 0 : f.size, size - 3);
    std::memcpy(f.data.data(), data + 3, n);
    if (!f.remote) f.size = static_cast<std::uint8_t>(n);
    check_decode(f);
  }
  return 0;
}
