#include "sidestep/drivers/sick_tim/cola.hpp"

#include "sidestep/drivers/hex.hpp"

#include <cstring>

namespace sidestep::drivers::sick_tim {

namespace {
constexpr std::uint8_t kStx = 0x02, kEtx = 0x03;

std::uint32_t be32(const std::uint8_t* p) noexcept {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}
}  // namespace

std::uint8_t xor_checksum(std::span<const std::uint8_t> bytes) noexcept {
  std::uint8_t x = 0;
  for (const std::uint8_t b : bytes) x ^= b;
  return x;
}

std::size_t Deframer::push(std::span<const std::uint8_t> in) noexcept {
  if (win_.full()) {
    // Full and no frame can complete (every frame fits the buffer by
    // construction): the buffered bytes are garbage. Drop them.
    stats_.garbage_bytes += win_.size();
    win_.clear();
  }
  return win_.push(in);
}

bool Deframer::next(std::span<const std::uint8_t>& payload) noexcept {
  return cola_ == Cola::a ? next_a(payload) : next_b(payload);
}

bool Deframer::next_b(std::span<const std::uint8_t>& payload) noexcept {
  for (;;) {
    // Find 02 02 02 02.
    const std::size_t n = win_.size();
    std::size_t i = 0;
    while (i + 4 <= n && !(win_[i] == kStx && win_[i + 1] == kStx && win_[i + 2] == kStx && win_[i + 3] == kStx)) {
      ++i;
    }
    if (i + 4 > n) {
      // Keep a possible partial marker (up to three 02s) at the end.
      std::size_t keep = 0;
      while (keep < 3 && n - keep > 0 && win_[n - keep - 1] == kStx) ++keep;
      stats_.garbage_bytes += n - keep;
      win_.consume(n - keep);
      return false;
    }
    stats_.garbage_bytes += i;
    win_.consume(i);
    if (win_.size() < 8) return false;
    const std::uint32_t len = be32(win_.data() + 4);
    if (len == 0 || len > max_payload_) {
      ++stats_.bad_length;
      win_.consume(1);  // resynchronise just past this marker's first byte
      stats_.garbage_bytes += 1;
      continue;
    }
    if (win_.size() < 8 + std::size_t(len) + 1) return false;
    const std::span<const std::uint8_t> body = win_.view(8, len);
    if (xor_checksum(body) != win_[8 + len]) {
      ++stats_.checksum_errors;
      win_.consume(1);
      stats_.garbage_bytes += 1;
      continue;
    }
    payload = body;
    win_.consume(8 + std::size_t(len) + 1);  // the bytes stay in place until the next push
    ++stats_.frames;
    return true;
  }
}

bool Deframer::next_a(std::span<const std::uint8_t>& payload) noexcept {
  for (;;) {
    std::size_t i = 0;
    while (i < win_.size() && win_[i] != kStx) ++i;
    stats_.garbage_bytes += i;
    win_.consume(i);
    if (win_.empty()) return false;
    // Scan the body for ETX; a control byte or a new STX ends it early.
    std::size_t j = 1;
    bool restart = false;
    while (j < win_.size()) {
      const std::uint8_t b = win_[j];
      if (b == kEtx) break;
      if (b == kStx) {
        ++stats_.truncated;
        stats_.garbage_bytes += j;
        win_.consume(j);
        restart = true;
        break;
      }
      if (b < 0x20 || b > 0x7e) {
        ++stats_.bad_bytes;
        stats_.garbage_bytes += j + 1;
        win_.consume(j + 1);
        restart = true;
        break;
      }
      if (j > max_payload_) {
        ++stats_.oversize;
        stats_.garbage_bytes += j;
        win_.consume(j);
        restart = true;
        break;
      }
      ++j;
    }
    if (restart) continue;
    if (j >= win_.size()) return false;  // incomplete; wait for more
    if (j == 1) {                        // STX ETX: an empty frame
      ++stats_.bad_bytes;
      stats_.garbage_bytes += 2;
      win_.consume(2);
      continue;
    }
    payload = win_.view(1, j - 1);
    win_.consume(j + 1);
    ++stats_.frames;
    return true;
  }
}

std::size_t frame_payload(Cola c, std::span<const std::uint8_t> payload, std::span<std::uint8_t> out) noexcept {
  if (c == Cola::a) {
    if (out.size() < payload.size() + 2) return 0;
    out[0] = kStx;
    if (!payload.empty()) std::memcpy(out.data() + 1, payload.data(), payload.size());
    out[payload.size() + 1] = kEtx;
    return payload.size() + 2;
  }
  if (out.size() < payload.size() + 9) return 0;
  const auto n = static_cast<std::uint32_t>(payload.size());
  out[0] = out[1] = out[2] = out[3] = kStx;
  out[4] = std::uint8_t(n >> 24);
  out[5] = std::uint8_t(n >> 16);
  out[6] = std::uint8_t(n >> 8);
  out[7] = std::uint8_t(n);
  if (!payload.empty()) std::memcpy(out.data() + 8, payload.data(), payload.size());
  out[8 + payload.size()] = xor_checksum(payload);
  return payload.size() + 9;
}

std::size_t encode_command(Cola c, std::string_view command, std::span<const Arg> args,
                           std::span<std::uint8_t> out) noexcept {
  std::array<std::uint8_t, 256> body{};
  std::size_t n = 0;
  auto put = [&](std::uint8_t b) noexcept {
    if (n < body.size()) body[n] = b;
    ++n;
  };
  for (const char ch : command) put(static_cast<std::uint8_t>(ch));
  for (const Arg& a : args) {
    if (c == Cola::a) {
      put(' ');
      char digits[8];
      const std::size_t k = format_hex(a.value, digits);
      for (std::size_t i = 0; i < k; ++i) put(static_cast<std::uint8_t>(digits[i]));
    } else {
      if (&a == args.data()) put(' ');  // one space between the name and binary data
      for (int b = a.width - 1; b >= 0; --b) put(std::uint8_t(a.value >> (8 * b)));
    }
  }
  if (n > body.size()) return 0;
  return frame_payload(c, std::span<const std::uint8_t>(body.data(), n), out);
}

bool split_telegram(std::span<const std::uint8_t> p, Telegram& out) noexcept {
  if (p.size() < 4 || p[0] != 's' || p[3] != ' ') {
    if (!(p.size() == 3 && p[0] == 's')) return false;
  }
  out.type = std::string_view(reinterpret_cast<const char*>(p.data()), 3);
  out.name = {};
  out.args = {};
  if (p.size() <= 4) return out.type[1] >= 'A' && out.type[1] <= 'Z';
  std::size_t i = 4;
  if (out.type == "sFA") {  // an error reply: what follows is the error code
    out.args = p.subspan(4);
    return true;
  }
  while (i < p.size() && p[i] != ' ') {
    const std::uint8_t b = p[i];
    if (!((b >= 'A' && b <= 'Z') || (b >= 'a' && b <= 'z') || (b >= '0' && b <= '9') || b == '_')) return false;
    ++i;
  }
  if (i == 4) return false;
  out.name = std::string_view(reinterpret_cast<const char*>(p.data() + 4), i - 4);
  if (i < p.size()) out.args = p.subspan(i + 1);
  return true;
}

}  // namespace sidestep::drivers::sick_tim
