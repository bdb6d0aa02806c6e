#include "technaid_can/emulator/emulator.hpp"

#include <cmath>
#include <limits>

namespace sidestep::drivers::technaid_can {

Emulator::Emulator(const EmulatorConfig& cfg, hal::CanBus& device_side, const hal::Clock& clock) noexcept
    : cfg_(cfg), bus_(device_side), clock_(clock) {
  if (cfg_.imu_count > kMaxImus) cfg_.imu_count = kMaxImus;
}

void Emulator::set_quaternion(std::size_t i, const std::array<float, 4>& xyzw) noexcept {
  if (i < cfg_.imu_count) imus_[i].q = xyzw;
}

bool Emulator::calibrating(std::size_t i) const noexcept {
  return i < cfg_.imu_count && clock_.now_ns() < imus_[i].calibrated_at_ns;
}

Measurement Emulator::measurement(std::size_t i) const noexcept {
  Measurement m;
  const Imu& u = imus_[i < kMaxImus ? i : 0];
  m.mode = u.mode;
  const float x = u.q[0], y = u.q[1], z = u.q[2], w = u.q[3];
  m.quaternion_xyzw = u.q;
  m.acceleration = {0.F, 0.F, 9.81F};
  m.rate_of_turn = {0.01F * float(i), -0.02F, 0.03F};
  m.magnetic_field = {0.21F, 0.F, -0.43F};
  // The rotation matrix of the quaternion, row by row.
  m.dcm = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
           2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
           2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
  return m;
}

void Emulator::write(const hal::CanFrame& f) noexcept {
  ++frames_;
  if (cfg_.drop_frame_every > 0 && frames_ % std::uint64_t(cfg_.drop_frame_every) == 0) {
    ++stats_.dropped_frames;
    return;
  }
  if (bus_.write(f, 0).ok()) {
    ++stats_.frames_sent;
  } else {
    ++stats_.write_errors;
  }
}

void Emulator::reply(std::size_t i) noexcept {
  Imu& u = imus_[i];
  const EmulatedImu& e = cfg_.imus[i];
  if (e.absent || !is_output_mode(u.mode) || clock_.now_ns() < u.calibrated_at_ns) return;
  if (e.silent_after_polls >= 0 && u.polls >= e.silent_after_polls) return;
  ++u.polls;
  for (std::size_t j = 0; j < u.held_count; ++j) write(u.held[j]);
  u.held_count = 0;
  Measurement m = measurement(i);
  ++stats_.samples_sent;
  if (cfg_.nan_every > 0 && stats_.samples_sent % std::uint64_t(cfg_.nan_every) == 0) {
    m.quaternion_xyzw[1] = std::numeric_limits<float>::quiet_NaN();
    m.acceleration[1] = std::numeric_limits<float>::quiet_NaN();
    m.rate_of_turn[1] = std::numeric_limits<float>::quiet_NaN();
    m.magnetic_field[1] = std::numeric_limits<float>::quiet_NaN();
    m.dcm[1] = std::numeric_limits<float>::quiet_NaN();
    ++stats_.nan_samples;
  }
  std::array<std::uint8_t, kMaxPayload> bytes{};
  const std::size_t n = encode_payload(m, bytes);
  std::array<hal::CanFrame, kMaxReplyFrames> frames{};
  const std::size_t k = split_reply(e.nid, std::span<const std::uint8_t>(bytes.data(), n), frames);
  const bool late = k > 1 && cfg_.late_tail_every > 0 && stats_.samples_sent % std::uint64_t(cfg_.late_tail_every) == 0;
  for (std::size_t j = 0; j < k; ++j) {
    if (late && j > 0) {
      u.held[u.held_count++] = frames[j];
    } else {
      write(frames[j]);
    }
  }
  if (late) ++stats_.late_tails;
  if (cfg_.extra_frame_every > 0 && stats_.samples_sent % std::uint64_t(cfg_.extra_frame_every) == 0) {
    ++stats_.extra_frames;
    write(frames[0]);
  }
}

void Emulator::answer(const Command& c, std::int64_t now) noexcept {
  ++stats_.commands;
  if (c.poll) {
    ++stats_.polls;
    for (std::size_t i = 0; i < cfg_.imu_count; ++i) reply(i);
    return;
  }
  if (c.code == Code::check) ++checks_;
  for (std::size_t i = 0; i < cfg_.imu_count; ++i) {
    const EmulatedImu& e = cfg_.imus[i];
    if (e.absent || (!c.broadcast && c.nid != e.nid)) continue;
    Imu& u = imus_[i];
    switch (c.code) {
      case Code::check: {
        if (checks_ <= cfg_.unanswered_checks) break;
        hal::CanFrame f;
        f.id = reply_id(e.nid);
        f.size = 1;
        f.data[0] = static_cast<std::uint8_t>(Code::check);
        write(f);
        ++stats_.checks_answered;
        break;
      }
      case Code::stop:
        u.mode = Code::stop;
        break;
      case Code::version:
        break;  // the reply's layout is not in the reference
      default:
        u.mode = c.code;
        u.polls = 0;
        u.calibrated_at_ns = now + (calibrates(c.code) ? cfg_.calibration_ns : 0);
        break;
    }
  }
}

void Emulator::poll(std::int64_t timeout_ns) noexcept {
  hal::CanFrame f;
  std::int64_t wait = timeout_ns;
  while (bus_.read(f, wait).ok()) {
    wait = 0;
    if (f.error) continue;
    Command c;
    if (decode_command(f, c) != DecodeError::ok) {
      ++stats_.bad_frames;
      continue;
    }
    answer(c, clock_.now_ns());
  }
}

}  // namespace sidestep::drivers::technaid_can
