#include "emulator.hpp"

#include <algorithm>

namespace sidestep::drivers::xsens_xbus {

Emulator::Emulator(const EmulatorConfig& cfg, hal::ByteStream& device_side, const hal::Clock& clock) noexcept
    : cfg_(cfg), link_(device_side), clock_(clock) {
  measuring_ = cfg.streaming_at_start;
  next_sample_ns_ = clock.now_ns();
}

void Emulator::set_motion(const std::array<double, 4>& q, const std::array<double, 3>& acc,
                          const std::array<double, 3>& gyro) noexcept {
  q_ = q;
  acc_ = acc;
  gyro_ = gyro;
}

void Emulator::send(std::uint8_t m, std::span<const std::uint8_t> payload) noexcept {
  const std::size_t n = encode_frame(m, payload, tx_);
  if (!link_.write_all({tx_.data(), n}, 100'000'000).ok()) ++stats_.write_errors;
}

void Emulator::answer(const Frame& f, std::int64_t now) noexcept {
  ++stats_.commands;
  switch (f.mid) {
    case mid::goto_config:
      // A lost command: the device goes on as it was (streaming, if it was).
      if (++goto_configs_ <= cfg_.unanswered_goto_config) return;
      measuring_ = false;
      send(mid::goto_config_ack, {});
      break;
    case mid::goto_measurement:
      send(mid::goto_measurement_ack, {});
      measuring_ = true;
      next_sample_ns_ = now;
      break;
    case mid::req_did: {
      const std::uint8_t id[4] = {
          static_cast<std::uint8_t>(cfg_.device_id >> 24), static_cast<std::uint8_t>(cfg_.device_id >> 16),
          static_cast<std::uint8_t>(cfg_.device_id >> 8), static_cast<std::uint8_t>(cfg_.device_id)};
      send(mid::device_id, id);
      break;
    }
    case mid::req_fw_rev: {
      const std::uint8_t rev[11] = {1, 8, 2, 0, 0, 0, 37, 0, 1, 0x15, 0x34};  // 1.8.2 build 37 rev 70964
      send(mid::firmware_rev, rev);
      break;
    }
    case mid::set_output_configuration: {
      if (cfg_.reject_output_configuration) {
        const std::uint8_t code = 0x04;  // message not valid
        send(mid::error, {&code, 1});
        return;
      }
      OutputConfiguration c;
      if (parse_output_configuration(f, c) == ParseError::ok) {
        for (std::size_t k = 0; k < c.count; ++k) {
          if ((c.entries[k].xdi & 0xFFF0) == xdi::quaternion && c.entries[k].frequency != 0xFFFF) {
            rate_hz_ = std::max<std::uint16_t>(c.entries[k].frequency, 1);
          }
        }
      }
      send(mid::output_configuration, f.data());  // the device echoes the list it took
      break;
    }
    default: {
      const std::uint8_t code = 0x04;
      send(mid::error, {&code, 1});
      return;
    }
  }
  ++stats_.acks;
}

void Emulator::send_sample() noexcept {
  ++counter_;
  sample_time_fine_ += 10000U / rate_hz_;
  if (silent_) return;  // the device counts on, the host hears nothing
  if (cfg_.skip_every > 0 && counter_ % cfg_.skip_every == 0) {
    ++stats_.skipped;
    return;
  }
  MtData2 d;
  d.has_packet_counter = true;
  d.packet_counter = counter_;
  d.has_sample_time_fine = true;
  d.sample_time_fine = sample_time_fine_;
  d.quaternion.present = true;
  d.quaternion.value = q_;
  d.acceleration.present = true;
  d.acceleration.value = acc_;
  d.rate_of_turn.present = true;
  d.rate_of_turn.value = gyro_;
  d.has_status_word = true;
  d.status_word = 0x00000003;  // self test and filter valid
  std::size_t n = encode_mtdata2(d, tx_);
  if (cfg_.corrupt_every > 0 && counter_ % cfg_.corrupt_every == 0) {
    tx_[n / 2] ^= 0x10;
    ++stats_.corrupted;
  }
  if (cfg_.garbage_every > 0 && counter_ % cfg_.garbage_every == 0) {
    const std::uint8_t noise[3] = {0x00, 0xFA, 0x13};
    (void)link_.write_all(noise, 100'000'000);
  }
  if (!link_.write_all({tx_.data(), n}, 100'000'000).ok()) {
    ++stats_.write_errors;
    return;
  }
  ++stats_.samples_sent;
}

void Emulator::poll(std::int64_t timeout_ns) noexcept {
  const hal::IoResult r = link_.read_some(rx_, timeout_ns);
  const std::int64_t now = clock_.now_ns();
  if (r.ok()) {
    std::size_t off = 0;
    while (off < r.bytes) {
      off += deframer_.push({rx_.data() + off, r.bytes - off});
      while (deframer_.next(frame_)) answer(frame_, now);
    }
  }
  if (!measuring_) return;
  const std::int64_t period = 1'000'000'000 / rate_hz_;
  for (int k = 0; k < 10 && now >= next_sample_ns_; ++k) {  // at most 10 behind: a stalled owner does not flood
    send_sample();
    next_sample_ns_ += period;
  }
  if (now >= next_sample_ns_) next_sample_ns_ = now + period;
}

}  // namespace sidestep::drivers::xsens_xbus
