#include "sidestep/drivers/technaid_can/techimu.hpp"

#include <cstring>

#include "sidestep/drivers/can_frame_kind.hpp"

namespace sidestep::drivers::technaid_can {

namespace {

float get_f32(const std::uint8_t* p) noexcept {
  const std::uint32_t u =
      std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

void put_f32(float f, std::uint8_t* p) noexcept {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  for (int k = 0; k < 4; ++k) p[k] = std::uint8_t(u >> (8 * k));
}

/// The blocks of a mode's sample, in wire order.
enum class Block : std::uint8_t { quaternion, acceleration, gyro, magnetic, dcm };
struct Layout {
  std::array<Block, 3> blocks{};
  int count = 0;
};

Layout layout(Code c) noexcept {
  switch (c) {
    case Code::quaternion:
      return {{Block::quaternion}, 1};
    case Code::quaternion_gyro:
      return {{Block::quaternion, Block::gyro}, 2};
    case Code::quaternion_acc_gyro:
      return {{Block::quaternion, Block::acceleration, Block::gyro}, 3};
    case Code::acceleration:
      return {{Block::acceleration}, 1};
    case Code::gyro:
      return {{Block::gyro}, 1};
    case Code::magnetometer:
      return {{Block::magnetic}, 1};
    case Code::dcm:
      return {{Block::dcm}, 1};
    default:
      return {};
  }
}

std::span<float> block_values(Measurement& m, Block b) noexcept {
  switch (b) {
    case Block::quaternion:
      return m.quaternion_xyzw;
    case Block::acceleration:
      return m.acceleration;
    case Block::gyro:
      return m.rate_of_turn;
    case Block::magnetic:
      return m.magnetic_field;
    case Block::dcm:
      return m.dcm;
  }
  return {};
}

void mark(Measurement& m, Block b) noexcept {
  switch (b) {
    case Block::quaternion:
      m.has_quaternion = true;
      break;
    case Block::acceleration:
      m.has_acceleration = true;
      break;
    case Block::gyro:
      m.has_gyro = true;
      break;
    case Block::magnetic:
      m.has_magnetic_field = true;
      break;
    case Block::dcm:
      m.has_dcm = true;
      break;
  }
}

}  // namespace

bool is_code(std::uint8_t c) noexcept {
  switch (c) {
    case 'A':
    case 'K':
    case 'L':
    case 'E':
    case 'G':
    case 'H':
    case 'O':
    case 's':
    case 'c':
    case 'v':
      return true;
    default:
      return false;
  }
}

bool is_output_mode(Code c) noexcept { return payload_size(c) > 0; }

bool calibrates(Code c) noexcept {
  return c == Code::quaternion || c == Code::quaternion_gyro || c == Code::quaternion_acc_gyro;
}

std::size_t payload_size(Code c) noexcept {
  switch (c) {
    case Code::quaternion:
      return 16;
    case Code::quaternion_gyro:
      return 28;
    case Code::quaternion_acc_gyro:
      return 40;
    case Code::acceleration:
    case Code::gyro:
    case Code::magnetometer:
      return 12;
    case Code::dcm:
      return 36;
    default:
      return 0;
  }
}

const char* to_string(Code c) noexcept {
  switch (c) {
    case Code::quaternion:
      return "quaternion";
    case Code::quaternion_gyro:
      return "quaternion_gyro";
    case Code::quaternion_acc_gyro:
      return "quaternion_acc_gyro";
    case Code::acceleration:
      return "acceleration";
    case Code::gyro:
      return "gyro";
    case Code::magnetometer:
      return "magnetometer";
    case Code::dcm:
      return "dcm";
    case Code::stop:
      return "stop";
    case Code::check:
      return "check";
    case Code::version:
      return "version";
  }
  return "unknown";
}

const char* to_string(DecodeError e) noexcept {
  if (const char* kind = frame_kind_string(e)) return kind;
  switch (e) {
    case DecodeError::bad_id:
      return "bad_id";
    case DecodeError::bad_length:
      return "bad_length";
    case DecodeError::unknown_code:
      return "unknown_code";
    case DecodeError::not_output_mode:
      return "not_output_mode";
    default:  // the frame kinds, above
      break;
  }
  return "unknown";
}

hal::CanFrame encode_command(std::uint8_t nid, Code code) noexcept {
  hal::CanFrame f;
  f.id = nid;
  f.size = 1;
  f.data[0] = static_cast<std::uint8_t>(code);
  return f;
}

hal::CanFrame encode_poll() noexcept {
  hal::CanFrame f;
  f.id = kBroadcastId;
  f.size = 0;
  return f;
}

DecodeError decode_command(const hal::CanFrame& f, Command& out) noexcept {
  out = Command{};
  if (const DecodeError e = classic_data_frame<DecodeError>(f); e != DecodeError::ok) return e;
  if (f.id > kMaxNid && f.id != kBroadcastId) return DecodeError::bad_id;
  out.nid = static_cast<std::uint8_t>(f.id);
  out.broadcast = f.id == kBroadcastId;
  if (out.broadcast && f.size == 0) {
    out.poll = true;
    return DecodeError::ok;
  }
  if (f.size != 1) return DecodeError::bad_length;
  if (!is_code(f.data[0])) return DecodeError::unknown_code;
  out.code = static_cast<Code>(f.data[0]);
  return DecodeError::ok;
}

DecodeError decode_payload(Code mode, std::span<const std::uint8_t> bytes, Measurement& out) noexcept {
  out = Measurement{};
  out.mode = mode;
  const std::size_t n = payload_size(mode);
  if (n == 0) return DecodeError::not_output_mode;
  if (bytes.size() != n) return DecodeError::bad_length;
  const Layout l = layout(mode);
  const std::uint8_t* p = bytes.data();
  for (int b = 0; b < l.count; ++b) {
    for (float& v : block_values(out, l.blocks[b])) {
      v = get_f32(p);
      p += 4;
    }
    mark(out, l.blocks[b]);
  }
  return DecodeError::ok;
}

std::size_t encode_payload(const Measurement& m, std::span<std::uint8_t> out) noexcept {
  const std::size_t n = payload_size(m.mode);
  if (n == 0 || out.size() < n) return 0;
  Measurement copy = m;
  const Layout l = layout(m.mode);
  std::uint8_t* p = out.data();
  for (int b = 0; b < l.count; ++b) {
    for (const float v : block_values(copy, l.blocks[b])) {
      put_f32(v, p);
      p += 4;
    }
  }
  return n;
}

std::size_t split_reply(std::uint8_t nid, std::span<const std::uint8_t> payload,
                        std::span<hal::CanFrame> out) noexcept {
  const std::uint32_t id = reply_id(nid);
  if (id == 0 || payload.size() > kMaxPayload) return 0;
  const std::size_t frames = (payload.size() + 7) / 8;
  if (frames > out.size()) return 0;
  for (std::size_t k = 0; k < frames; ++k) {
    hal::CanFrame f;
    f.id = id;
    const std::size_t from = 8 * k;
    const std::size_t len = payload.size() - from < 8 ? payload.size() - from : 8;
    f.size = static_cast<std::uint8_t>(len);
    std::memcpy(f.data.data(), payload.data() + from, len);
    out[k] = f;
  }
  return frames;
}

Reassembler::Status Reassembler::feed(const hal::CanFrame& f) noexcept {
  if (expected_ == 0) return Status::idle;
  if (done_ || f.size > 8 || have_ + f.size > expected_) {
    // The sample is over (or this frame would overrun it): the frame does
    // not belong to it.
    return Status::overflow;
  }
  std::memcpy(buf_.data() + have_, f.data.data(), f.size);
  have_ += f.size;
  done_ = have_ == expected_;
  return done_ ? Status::complete : Status::partial;
}

}  // namespace sidestep::drivers::technaid_can
