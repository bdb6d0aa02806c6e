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

void Deframer::compact() noexcept {
  if (head_ == 0) return;
  const std::size_t n = tail_ - head_;
  if (n > 0) std::memmove(buf_.data(), buf_.data() + head_, n);
  head_ = 0;
  tail_ = n;
}

std::size_t Deframer::push(std::span<const std::uint8_t> in) noexcept {
  if (tail_ + in.size() > buf_.size()) compact();
  std::size_t room = buf_.size() - tail_;
  if (room == 0) {
    // Full and no frame can complete (every frame fits the buffer by
    // construction): the buffered bytes are garbage. Drop them.
    stats_.garbage_bytes += tail_ - head_;
    head_ = tail_ = 0;
    room = buf_.size();
  }
  const std::size_t n = in.size() < room ? in.size() : room;
  if (n > 0) std::memcpy(buf_.data() + tail_, in.data(), n);
  tail_ += n;
  return n;
}

bool Deframer::next(std::span<const std::uint8_t>& payload) noexcept {
  return cola_ == Cola::a ? next_a(payload) : next_b(payload);
}

bool Deframer::next_b(std::span<const std::uint8_t>& payload) noexcept {
  for (;;) {
    // Find 02 02 02 02.
    std::size_t i = head_;
    while (i + 4 <= tail_ && !(buf_[i] == kStx && buf_[i + 1] == kStx && buf_[i + 2] == kStx && buf_[i + 3] == kStx)) {
      ++i;
    }
    if (i + 4 > tail_) {
      // Keep a possible partial marker (up to three 02s) at the end.
      std::size_t keep = 0;
      while (keep < 3 && tail_ - keep > head_ && buf_[tail_ - keep - 1] == kStx) ++keep;
      stats_.garbage_bytes += (tail_ - keep) - head_;
      head_ = tail_ - keep;
      return false;
    }
    stats_.garbage_bytes += i - head_;
    head_ = i;
    if (tail_ - head_ < 8) return false;
    const std::uint32_t len = be32(&buf_[head_ + 4]);
    if (len == 0 || len > max_payload_) {
      ++stats_.bad_length;
      head_ += 1;  // resynchronise just past this marker's first byte
      stats_.garbage_bytes += 1;
      continue;
    }
    if (tail_ - head_ < 8 + std::size_t(len) + 1) return false;
    const std::span<const std::uint8_t> body(&buf_[head_ + 8], len);
    if (xor_checksum(body) != buf_[head_ + 8 + len]) {
      ++stats_.checksum_errors;
      head_ += 1;
      stats_.garbage_bytes += 1;
      continue;
    }
    payload = body;
    head_ += 8 + std::size_t(len) + 1;
    ++stats_.frames;
    return true;
  }
}

bool Deframer::next_a(std::span<const std::uint8_t>& payload) noexcept {
  for (;;) {
    std::size_t i = head_;
    while (i < tail_ && buf_[i] != kStx) ++i;
    stats_.garbage_bytes += i - head_;
    head_ = i;
    if (head_ >= tail_) return false;
    // Scan the body for ETX; a control byte or a new STX ends it early.
    std::size_t j = head_ + 1;
    bool restart = false;
    while (j < tail_) {
      const std::uint8_t b = buf_[j];
      if (b == kEtx) break;
      if (b == kStx) {
        ++stats_.truncated;
        stats_.garbage_bytes += j - head_;
        head_ = j;
        restart = true;
        break;
      }
      if (b < 0x20 || b > 0x7e) {
        ++stats_.bad_bytes;
        stats_.garbage_bytes += j + 1 - head_;
        head_ = j + 1;
        restart = true;
        break;
      }
      if (j - head_ > max_payload_) {
        ++stats_.oversize;
        stats_.garbage_bytes += j - head_;
        head_ = j;
        restart = true;
        break;
      }
      ++j;
    }
    if (restart) continue;
    if (j >= tail_) return false;  // incomplete; wait for more
    if (j == head_ + 1) {          // STX ETX: an empty frame
      ++stats_.bad_bytes;
      stats_.garbage_bytes += 2;
      head_ = j + 1;
      continue;
    }
    payload = std::span<const std::uint8_t>(&buf_[head_ + 1], j - head_ - 1);
    head_ = j + 1;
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
