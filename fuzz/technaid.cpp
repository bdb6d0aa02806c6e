// libFuzzer: the Tech-IMU codec and session on arbitrary CAN traffic.
// The first bytes choose the session's IMUs (1-5, each a mode of its own)
// and whether the IMU side starts honest; the rest is a script of steps:
// a frame from a peer node (any id, size, flags, data; also correct-looking
// reply frames on a configured IMU's reply id), time moved by 0-255 ms, or
// an error frame (bus-off, restarted, passive).
// Invariants: every frame decodes to a command or an error value, and a
// command re-encodes to the same id and bytes; every payload decodes and
// re-encodes to the same bytes in every mode; the session only ever writes
// frames that decode as commands or the poll; every sample it hands out is
// from a configured IMU, finite, with a quaternion of norm 1 +- 0.05 where
// the mode has one; nothing is handed out while bus-off.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "fuzz_input.hpp"
#include "sidestep/drivers/technaid_can/session.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "require.hpp"

using namespace sidestep;
using namespace sidestep::drivers::technaid_can;

namespace {

constexpr Code kModes[] = {Code::quaternion,
                           Code::quaternion_gyro,
                           Code::quaternion_acc_gyro,
                           Code::acceleration,
                           Code::gyro,
                           Code::magnetometer,
                           Code::dcm};

void check_codec(const hal::CanFrame& f) {
  Command c;
  const DecodeError e = decode_command(f, c);
  (void)to_string(e);
  if (e == DecodeError::ok) {
    const hal::CanFrame back = c.poll ? encode_poll() : encode_command(c.nid, c.code);
    require(back.id == f.id && back.size == f.size);
    require(std::memcmp(back.data.data(), f.data.data(), f.size) == 0);
  }
  // The frame's bytes, repeated, as a payload of every mode.
  std::array<std::uint8_t, kMaxPayload> bytes{};
  for (std::size_t k = 0; k < bytes.size(); ++k) bytes[k] = f.size ? f.data[k % f.size] : std::uint8_t(k);
  for (const Code mode : kModes) {
    const std::size_t n = payload_size(mode);
    Measurement m;
    require(decode_payload(mode, std::span(bytes.data(), n), m) == DecodeError::ok);
    std::array<std::uint8_t, kMaxPayload> back{};
    require(encode_payload(m, back) == n);
    require(std::memcmp(back.data(), bytes.data(), n) == 0);
  }
}

bool finite_all(std::span<const float> v) {
  for (const float x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Input in(data, size);
  SessionConfig cfg;
  cfg.imu_count = 1 + in.byte() % 5;
  for (std::size_t i = 0; i < cfg.imu_count; ++i) {
    cfg.imus[i].nid = std::uint8_t(1 + i);
    cfg.imus[i].mode = kModes[in.byte() % 7];
  }
  cfg.calibration_ns = std::int64_t(in.byte()) * 1'000'000;
  hal::ManualClock clock;
  hal::CanLoopback bus(clock, false);
  hal::CanBus& host = *bus.attach();
  hal::CanBus& peer = *bus.attach();
  Session session(cfg, host, clock);
  require(session.config_error() == ConfigError::none);

  for (int steps = 0; steps < 400 && !in.empty(); ++steps) {
    const std::uint8_t op = in.byte();
    switch (op % 4) {
      case 0: {  // a frame from the peer
        hal::CanFrame f;
        const std::uint8_t kind = in.byte();
        const std::uint8_t imu = in.byte() % std::uint8_t(cfg.imu_count);
        f.id = (kind & 1) ? reply_id(cfg.imus[imu].nid) : ((in.byte() | (in.byte() << 8)) & 0x7FF);
        f.size = std::uint8_t(in.byte() % 9);
        f.remote = (kind & 0x10) != 0 && (kind & 0x20) != 0;
        f.extended = (kind & 0x40) != 0 && (kind & 0x80) != 0;
        if (f.extended) f.id |= std::uint32_t(in.byte()) << 11;
        for (std::size_t k = 0; k < f.size; ++k) f.data[k] = in.byte();
        if ((kind & 2) && f.size == 8) {
          // Half of a unit quaternion: (0, 0) or (0, 1); two of them in a
          // row make (0, 0, 0, 1) or one of norm sqrt(2).
          const float q[2] = {0.F, (kind & 4) ? 1.F : 0.F};
          std::memcpy(f.data.data(), q, sizeof q);
        }
        check_codec(f);
        if (hal::valid_can_frame(f)) (void)peer.write(f, 0);
        break;
      }
      case 1:
        clock.advance_ns(std::int64_t(in.byte()) * 1'000'000);
        break;
      case 2: {
        hal::CanFrame e;
        const std::uint8_t k = in.byte() % 3;
        e.id = k == 0 ? hal::can_err::bus_off : k == 1 ? hal::can_err::restarted : hal::can_err::controller;
        e.size = 8;
        e.data[1] = hal::can_err::controller_tx_passive;
        bus.inject_error(e);
        break;
      }
      default:
        break;
    }
    for (int k = 0; k < 64; ++k) {
      const Event ev = session.poll(0);
      (void)to_string(ev);
      (void)to_string(session.state());
      if (ev == Event::none) break;
      if (ev == Event::sample) {
        require(session.state() == State::streaming);
        const Sample& s = session.sample();
        require(s.index < cfg.imu_count && s.nid == cfg.imus[s.index].nid);
        require(s.m.mode == cfg.imus[s.index].mode);
        require(finite_all(s.m.quaternion_xyzw) && finite_all(s.m.acceleration) && finite_all(s.m.rate_of_turn) &&
                finite_all(s.m.magnetic_field) && finite_all(s.m.dcm));
        if (s.m.has_quaternion) {
          double n2 = 0;
          for (const float v : s.m.quaternion_xyzw) n2 += double(v) * double(v);
          require(std::abs(std::sqrt(n2) - 1.0) <= 0.05);
        }
      }
    }
    // What the session wrote: commands and polls only.
    hal::CanFrame w;
    while (peer.read(w, 0).ok()) {
      if (w.error) continue;
      Command c;
      require(decode_command(w, c) == DecodeError::ok);
    }
  }
  return 0;
}
