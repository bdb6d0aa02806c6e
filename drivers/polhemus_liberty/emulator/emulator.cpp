#include "emulator.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace sidestep::drivers::polhemus_liberty {

namespace {
constexpr std::int64_t kWriteTimeout = 100'000'000;

/// The output list a Liberty has from the factory, `O*,2,4,1`, without its
/// CR LF (a layout item of the ASCII format): position and Euler angles.
OutputList factory_list() noexcept {
  OutputList l;
  l.items[l.count++] = Item::position;
  l.items[l.count++] = Item::euler;
  return l;
}
}  // namespace

Emulator::Emulator(const EmulatorConfig& cfg, hal::ByteStream& device_side, const hal::Clock& clock) noexcept
    : cfg_(cfg), link_(device_side), clock_(clock), list_(factory_list()) {
  binary_ = !cfg.ascii_at_start;
  continuous_ = cfg.continuous_at_start;
  rate_hz_ = cfg.rate_hz > 0 ? cfg.rate_hz : 240;
  start_ns_ = next_frame_ns_ = clock.now_ns();
  for (auto& q : q_) q = {1, 0, 0, 0};
}

void Emulator::set_pose(int s, const std::array<double, 3>& position_m, const std::array<double, 4>& q_wxyz) noexcept {
  if (s < 1 || s > kMaxStations) return;
  position_[static_cast<std::size_t>(s - 1)] = position_m;
  q_[static_cast<std::size_t>(s - 1)] = q_wxyz;
}

void Emulator::refuse(const Command& c) noexcept {
  ++stats_.refused;
  Record r;
  r.station = static_cast<std::uint8_t>(c.kind == Command::Kind::output_list && c.station > 0 ? c.station : 1);
  r.command = c.letter;
  r.error = 0x01;
  // An error record carries the current list's payload, zeroed.
  const std::size_t n = encode_record(r, list_, tx_);
  if (n > 0 && !link_.write_all({tx_.data(), n}, kWriteTimeout).ok()) ++stats_.write_errors;
}

void Emulator::act(const Command& c, std::int64_t now) noexcept {
  ++stats_.commands;
  if (!c.valid) {
    refuse(c);
    return;
  }
  switch (c.kind) {
    case Command::Kind::poll:
      if (continuous_) {
        continuous_ = false;  // P ends the continuous output
      } else {
        ++frame_;
        send_frame('P', now);
      }
      return;
    case Command::Kind::continuous:
      continuous_ = true;
      next_frame_ns_ = now;
      return;
    case Command::Kind::format:
      binary_ = c.value == 1;
      return;
    case Command::Kind::units:
      return;  // the emulator speaks inches only; U1 is accepted and ignored (the driver never sends it)
    case Command::Kind::output_list:
      if (cfg_.reject_output_list || c.list.payload_size() == 0) {
        refuse(c);
        return;
      }
      list_ = c.list;  // one list for every station (the driver sends O*)
      return;
    case Command::Kind::rate:
      if (c.value == 3) {
        rate_hz_ = 120;
      } else if (c.value == 4) {
        rate_hz_ = 240;
      } else {
        refuse(c);
      }
      return;
    case Command::Kind::other:
      refuse(c);
      return;
  }
}

void Emulator::send_station(int s, char command, std::int64_t now) noexcept {
  ++records_;
  const auto i = static_cast<std::size_t>(s - 1);
  const auto ms = static_cast<std::uint32_t>((now - start_ns_) / 1'000'000);
  if (!binary_) {
    // An ASCII record: station, position in inches, then the rest of the list as text.
    char line[128];
    const int n = std::snprintf(line, sizeof line, "%2d %8.3f %8.3f %8.3f %8.4f %8.4f %8.4f %8.4f\r\n", s,
                                position_[i][0] / kMetresPerInch, position_[i][1] / kMetresPerInch,
                                position_[i][2] / kMetresPerInch, q_[i][0], q_[i][1], q_[i][2], q_[i][3]);
    if (!link_.write_all({reinterpret_cast<const std::uint8_t*>(line), static_cast<std::size_t>(n)}, kWriteTimeout)
             .ok()) {
      ++stats_.write_errors;
    }
    ++stats_.ascii_lines;
    return;
  }
  Record r;
  r.station = static_cast<std::uint8_t>(s);
  r.command = command;
  r.has_position = r.has_quaternion = r.has_timestamp = r.has_frame_count = true;
  r.position_m = position_[i];
  r.quaternion_wxyz = q_[i];
  r.euler_deg = {0, 0, 0};
  r.timestamp_ms = ms;
  r.frame_count = frame_;
  std::size_t n = encode_record(r, list_, tx_);
  if (n == 0) return;
  if (cfg_.corrupt_every > 0 && records_ % static_cast<std::uint64_t>(cfg_.corrupt_every) == 0) {
    // The high byte (sign and exponent) of the quaternion's largest
    // component: the record is no longer a unit quaternion. (A flipped
    // low mantissa bit would pass unseen: the records have no checksum.)
    std::size_t at = kHeaderSize;
    for (std::size_t k = 0; k < list_.count && list_.items[k] != Item::quaternion; ++k)
      at += binary_size(list_.items[k]);
    std::size_t big = 0;
    for (std::size_t k = 1; k < 4; ++k) {
      if (std::fabs(q_[i][k]) > std::fabs(q_[i][big])) big = k;
    }
    if (at + 16 <= n) {
      tx_[at + 4 * big + 3] ^= 0x20;
      ++stats_.corrupted;
    }
  }
  if (cfg_.garbage_every > 0 && records_ % static_cast<std::uint64_t>(cfg_.garbage_every) == 0) {
    const std::uint8_t noise[5] = {0x00, 'L', 'Y', 0x00, 0x13};  // station 0: not a header
    (void)link_.write_all(noise, kWriteTimeout);
  }
  if (!link_.write_all({tx_.data(), n}, kWriteTimeout).ok()) {
    ++stats_.write_errors;
    return;
  }
  ++stats_.records_sent;
}

void Emulator::send_frame(char command, std::int64_t now) noexcept {
  if (cfg_.skip_every > 0 && frame_ % static_cast<std::uint32_t>(cfg_.skip_every) == 0) {
    ++stats_.skipped;
    return;
  }
  for (int s = 1; s <= kMaxStations; ++s) {
    if ((cfg_.stations >> (s - 1)) & 1U) send_station(s, command, now);
  }
}

void Emulator::poll(std::int64_t timeout_ns) noexcept {
  const hal::IoResult r = link_.read_some(rx_, timeout_ns);
  const std::int64_t now = clock_.now_ns();
  if (r.ok()) {
    Command c;
    for (std::size_t k = 0; k < r.bytes; ++k) {
      if (reader_.push(rx_[k], c)) act(c, now);
    }
  }
  if (!continuous_) return;
  const std::int64_t period = 1'000'000'000 / rate_hz_;
  for (int k = 0; k < 10 && now >= next_frame_ns_; ++k) {  // at most 10 behind: a stalled owner does not flood
    ++frame_;
    send_frame('C', now);
    next_frame_ns_ += period;
  }
  if (now >= next_frame_ns_) next_frame_ns_ = now + period;
}

}  // namespace sidestep::drivers::polhemus_liberty
