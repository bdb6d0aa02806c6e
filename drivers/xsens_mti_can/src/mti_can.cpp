#include "sidestep/drivers/xsens_mti_can/mti_can.hpp"

#include <cmath>

#include "sidestep/drivers/can_frame_kind.hpp"

namespace sidestep::drivers::xsens_mti_can {

namespace {

std::uint32_t be32(const std::uint8_t* p) noexcept {
  return std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | std::uint32_t(p[3]);
}
std::uint16_t be16(const std::uint8_t* p) noexcept { return std::uint16_t(std::uint16_t(p[0]) << 8 | p[1]); }
void put32(std::uint32_t v, std::uint8_t* p) noexcept {
  for (int k = 0; k < 4; ++k) p[k] = std::uint8_t(v >> (24 - 8 * k));
}
void put16(std::uint16_t v, std::uint8_t* p) noexcept {
  p[0] = std::uint8_t(v >> 8);
  p[1] = std::uint8_t(v);
}

/// The DLC of each message; 0 for an identifier that is none.
std::size_t size_of(std::uint32_t id) noexcept {
  switch (static_cast<Id>(id)) {
    case Id::sample_time:
    case Id::status_word:
      return 4;
    case Id::group_counter:
    case Id::temperature:
      return 2;
    case Id::quaternion:
      return 8;
    case Id::euler:
    case Id::rate_of_turn:
    case Id::acceleration:
    case Id::magnetic_field:
      return 6;
  }
  return 0;
}

/// The flag of a message's field in a sample (nullptr: SampleTime, which
/// opens a sample).
bool* has(Sample& s, Id id) noexcept {
  switch (id) {
    case Id::group_counter:
      return &s.has_group_counter;
    case Id::status_word:
      return &s.has_status;
    case Id::quaternion:
      return &s.has_quaternion;
    case Id::euler:
      return &s.has_euler;
    case Id::rate_of_turn:
      return &s.has_rate_of_turn;
    case Id::acceleration:
      return &s.has_acceleration;
    case Id::magnetic_field:
      return &s.has_magnetic_field;
    case Id::temperature:
      return &s.has_temperature;
    case Id::sample_time:
      break;
  }
  return nullptr;
}

}  // namespace

const char* to_string(DecodeError e) noexcept {
  if (const char* kind = frame_kind_string(e)) return kind;
  switch (e) {
    case DecodeError::unknown_id:
      return "unknown_id";
    case DecodeError::bad_length:
      return "bad_length";
    default:  // the frame kinds, above
      break;
  }
  return "unknown";
}

const char* to_string(Event e) noexcept {
  switch (e) {
    case Event::none:
      return "none";
    case Event::sample:
      return "sample";
    case Event::stale:
      return "stale";
  }
  return "unknown";
}

DecodeError decode(const hal::CanFrame& f, Message& out) noexcept {
  out = Message{};
  if (const DecodeError e = classic_data_frame<DecodeError>(f); e != DecodeError::ok) return e;
  const std::size_t n = f.id <= hal::kCanSffMask ? size_of(f.id) : 0;
  if (n == 0) return DecodeError::unknown_id;
  if (f.size != n) return DecodeError::bad_length;
  out.id = static_cast<Id>(f.id);
  const std::uint8_t* p = f.data.data();
  switch (out.id) {
    case Id::sample_time:
      out.sample_time_us = be32(p);
      break;
    case Id::status_word:
      out.status_word = be32(p);
      break;
    case Id::group_counter:
      out.group_counter = be16(p);
      break;
    default:
      for (std::size_t k = 0; k < n / 2; ++k) out.raw[k] = static_cast<std::int16_t>(be16(p + 2 * k));
      break;
  }
  return DecodeError::ok;
}

hal::CanFrame encode(const Message& m) noexcept {
  hal::CanFrame f;
  f.id = static_cast<std::uint32_t>(m.id);
  f.size = static_cast<std::uint8_t>(size_of(f.id));
  std::uint8_t* p = f.data.data();
  switch (m.id) {
    case Id::sample_time:
      put32(m.sample_time_us, p);
      break;
    case Id::status_word:
      put32(m.status_word, p);
      break;
    case Id::group_counter:
      put16(m.group_counter, p);
      break;
    default:
      for (std::size_t k = 0; k < f.size / 2U; ++k) put16(static_cast<std::uint16_t>(m.raw[k]), p + 2 * k);
      break;
  }
  return f;
}

Assembler::Result Assembler::feed(const Message& m, std::int64_t t_ns) noexcept {
  if (m.id == Id::sample_time) {
    const bool closed = have_open_;
    if (closed) done_ = open_;
    open_ = Sample{};
    open_.sample_time_us = m.sample_time_us;
    open_.t_ns = t_ns;
    have_open_ = true;
    return closed ? Result::sample : Result::none;
  }
  if (!have_open_) return Result::orphan;
  bool* flag = has(open_, m.id);
  if (flag == nullptr || *flag) return Result::duplicate;
  *flag = true;
  switch (m.id) {
    case Id::group_counter:
      open_.group_counter = m.group_counter;
      break;
    case Id::status_word:
      open_.status_word = m.status_word;
      break;
    case Id::quaternion:
      for (int k = 0; k < 4; ++k) open_.quaternion_wxyz[k] = m.raw[k] * kQuaternionScale;
      break;
    case Id::euler:
      for (int k = 0; k < 3; ++k) open_.euler_deg[k] = m.raw[k] * kEulerScaleDeg;
      break;
    case Id::rate_of_turn:
      for (int k = 0; k < 3; ++k) open_.rate_of_turn_radps[k] = m.raw[k] * kRateScale;
      break;
    case Id::acceleration:
      for (int k = 0; k < 3; ++k) open_.acceleration_mps2[k] = m.raw[k] * kAccScale;
      break;
    case Id::magnetic_field:
      for (int k = 0; k < 3; ++k) open_.magnetic_field_raw[k] = m.raw[k];
      break;
    case Id::temperature:
      open_.temperature_c = m.raw[0] * kTempScale;
      break;
    case Id::sample_time:
      break;
  }
  return Result::none;
}

bool Assembler::flush() noexcept {
  if (!have_open_) return false;
  done_ = open_;
  have_open_ = false;
  return true;
}

Session::Session(const SessionConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept
    : cfg_(cfg), bus_(bus), clock_(clock), fresh_(cfg.stale_after_ns) {}

Event Session::take(const Sample& s) noexcept {
  if (s.has_quaternion) {
    double n2 = 0;
    for (const double v : s.quaternion_wxyz) n2 += v * v;
    if (std::abs(std::sqrt(n2) - 1.0) > 0.05) {
      ++stats_.implausible;
      return Event::none;
    }
  }
  if (have_time_ && cfg_.period_us > 0) {
    const std::uint32_t step = s.sample_time_us - last_time_us_;  // wraps with the u32 counter
    if (step > cfg_.period_us + cfg_.period_us / 2) stats_.missed += (step + cfg_.period_us / 2) / cfg_.period_us - 1;
  }
  have_time_ = true;
  last_time_us_ = s.sample_time_us;
  sample_ = s;
  fresh_.sample(clock_.now_ns());
  ++stats_.samples;
  return Event::sample;
}

Event Session::poll(std::int64_t timeout_ns) noexcept {
  std::int64_t wait = timeout_ns;
  for (;;) {
    if (fresh_.became_stale(clock_.now_ns())) {
      ++stats_.stale_events;
      return Event::stale;
    }
    hal::CanFrame f;
    if (!bus_.read(f, wait).ok()) return Event::none;
    wait = 0;
    if (f.error) {
      ++stats_.error_frames;
      continue;
    }
    ++stats_.frames;
    Message m;
    const DecodeError e = decode(f, m);
    if (e == DecodeError::unknown_id) {
      ++stats_.other_ids;
      continue;
    }
    if (e != DecodeError::ok) {
      ++stats_.decode_errors;
      continue;
    }
    switch (assembler_.feed(m, f.t_ns)) {
      case Assembler::Result::orphan:
        ++stats_.orphans;
        break;
      case Assembler::Result::duplicate:
        ++stats_.duplicates;
        break;
      case Assembler::Result::sample: {
        const Event ev = take(assembler_.sample());
        if (ev != Event::none) return ev;
        break;
      }
      case Assembler::Result::none:
        break;
    }
  }
}

}  // namespace sidestep::drivers::xsens_mti_can
