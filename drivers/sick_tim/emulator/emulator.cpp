#include "sick_tim/emulator/emulator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <fstream>
#include <iterator>

#include "sidestep/drivers/hex.hpp"
#include "sidestep/hal/byte_stream.hpp"

namespace sidestep::drivers::sick_tim {

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes text(const char* s) { return Bytes(s, s + std::strlen(s)); }

/// The encoding of a connection, from its first frame start: 02 02 02 02
/// is CoLa B, 02 and anything else CoLa A. False until enough bytes came.
/// Bytes before the first STX are garbage either way.
bool detect_cola(const Bytes& buf, Cola& c) {
  const auto stx = std::find(buf.begin(), buf.end(), std::uint8_t{0x02});
  if (stx == buf.end()) return false;
  const auto left = buf.end() - stx;
  for (std::ptrdiff_t i = 1; i < 4; ++i) {
    if (i >= left) return false;
    if (stx[i] != 0x02) {
      c = Cola::a;
      return true;
    }
  }
  c = Cola::b;
  return true;
}

}  // namespace

Emulator::Emulator(EmulatorConfig cfg, const hal::Clock& clock)
    : cfg_(std::move(cfg)), clock_(clock), listener_(clock), client_(std::make_unique<hal::FdStream>(clock)) {}

Emulator::~Emulator() { stop(); }

std::uint16_t Emulator::listen(std::uint16_t port) {
  if (!listener_.listen("127.0.0.1", port).ok()) return 0;
  port_ = listener_.port();
  return port_;
}

std::uint16_t Emulator::start(std::uint16_t port) {
  if (listen(port) == 0) return 0;
  stop_ = false;
  thread_ = std::thread([this] {
    while (!stop_) poll(2'000'000);
    end_connection();
    listener_.close();
  });
  return port_;
}

void Emulator::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

std::vector<std::string> Emulator::requests() const {
  std::lock_guard<std::mutex> g(m_);
  return requests_;
}

bool Emulator::publish(const Scan& s) {
  if (!streaming_) return false;
  std::lock_guard<std::mutex> g(m_);
  queue_.push_back(s);
  return true;
}

bool Emulator::wait_streaming(double timeout_s) {
  const auto timeout_ns = static_cast<std::int64_t>(timeout_s * 1e9);
  const std::int64_t end = clock_.now_ns() + timeout_ns;
  for (std::int64_t i = 0; !streaming_ && (clock_.can_wait() ? clock_.now_ns() < end : i < timeout_ns / 1'000'000);
       ++i) {
    if (thread_.joinable()) {
      clock_.sleep_until_ns(clock_.now_ns() + 1'000'000);
    } else {
      poll(1'000'000);
    }
  }
  return streaming_;
}

bool Emulator::send_framed(const std::uint8_t* frame, std::size_t size) {
  if (garbage_mid_ && size > 32) {
    // Random bytes in the middle of the telegram.
    std::uint8_t junk[16];
    for (std::uint8_t& b : junk) {
      noise_ ^= noise_ << 13;
      noise_ ^= noise_ >> 7;
      noise_ ^= noise_ << 17;
      b = static_cast<std::uint8_t>(noise_ >> 24);
    }
    const std::size_t half = size / 2;
    ++garbled_sent;
    return client_->write_all(std::span<const std::uint8_t>(frame, half), 1'000'000'000).ok() &&
           client_->write_all(std::span<const std::uint8_t>(junk, sizeof junk), 1'000'000'000).ok() &&
           client_->write_all(std::span<const std::uint8_t>(frame + half, size - half), 1'000'000'000).ok();
  }
  bool ok = true;
  const std::size_t chunk = cfg_.faults.split_chunk > 0 ? cfg_.faults.split_chunk : size;
  for (std::size_t off = 0; off < size && ok; off += chunk) {
    const std::size_t n = std::min(chunk, size - off);
    ok = client_->write_all(std::span<const std::uint8_t>(frame + off, n), 1'000'000'000).ok();
    // A pause in real time between the chunks, so that they arrive in
    // separate reads (a socket matter, not the scanner's time).
    if (cfg_.faults.split_chunk > 0) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return ok;
}

bool Emulator::send_frame(Cola c, const Bytes& payload, bool corrupt) {
  Bytes frame(payload.size() + 9);
  frame.resize(frame_payload(c, payload, frame));
  if (corrupt) {
    if (c == Cola::b)
      frame.back() ^= 0x5a;  // a wrong checksum
    else if (frame.size() > 40)
      frame[frame.size() / 2] = 'G';  // not a hex digit
  }
  return send_framed(frame.data(), frame.size());
}

bool Emulator::send_scan(Cola c, Scan s) {
  if (cfg_.renumber) {
    ++counter_;
    s.telegram_counter = counter_;
    s.scan_counter = counter_;
    // The scanner's microsecond clock since its start: the emulator's clock.
    const std::int64_t us = clock_.now_ns() / 1000;
    s.time_since_startup_us = static_cast<std::uint32_t>(us % 4'000'000'000LL);
    s.time_of_transmission_us = s.time_since_startup_us + 400;
  }
  Bytes payload(80000);
  payload.resize(encode_lmdscandata(c, s, payload));
  ++total_scans_;
  const bool corrupt = cfg_.faults.corrupt_every > 0 && total_scans_ % cfg_.faults.corrupt_every == 0;
  if (cfg_.faults.garbage_every > 0 && total_scans_ % cfg_.faults.garbage_every == 0) {
    static constexpr std::uint8_t junk[] = {0x13, 0x37, 0x02, 0x02, 0x41, 0x03, 0xff};
    (void)client_->write_all(junk, 1'000'000'000);
  }
  if (corrupt) ++corrupted_sent;
  const bool ok = send_frame(c, payload, corrupt);
  if (ok) ++scans_sent;
  return ok;
}

void Emulator::answer(Cola c, std::span<const std::uint8_t> p) {
  Telegram t;
  if (!split_telegram(p, t)) return;
  const std::string name(t.name);
  {
    std::lock_guard<std::mutex> g(m_);
    requests_.push_back(std::string(t.type) + " " + name);
  }
  for (const auto& ig : cfg_.faults.ignore) {
    if (ig == name) return;
  }
  auto reply = [&](const char* head, std::initializer_list<Arg> args) {
    std::uint8_t out[256];
    const std::size_t n = encode_command(c, head, std::span<const Arg>(args.begin(), args.size()), out);
    (void)send_framed(out, n);
  };
  auto arg_value = [&]() -> long {
    if (t.args.empty()) return -1;
    if (c == Cola::b) return t.args[0];
    const std::string a(t.args.begin(), t.args.end());
    std::uint32_t v = 0;
    return parse_hex(std::string_view(a).substr(0, a.find(' ')), v) ? long(v) : -1;
  };
  if (t.type == "sMN" && name == "SetAccessMode") {
    // The password follows the level: 4 bytes (B) or the second token (A).
    std::uint32_t pw = 0;
    if (c == Cola::b && t.args.size() >= 5) {
      pw = (std::uint32_t(t.args[1]) << 24) | (std::uint32_t(t.args[2]) << 16) | (std::uint32_t(t.args[3]) << 8) |
           t.args[4];
    } else if (c == Cola::a) {
      const std::string a(t.args.begin(), t.args.end());
      const auto sp = a.find(' ');
      if (sp != std::string::npos && !parse_hex(std::string_view(a).substr(sp + 1), pw)) pw = 0;
    }
    const bool ok = !cfg_.faults.reject_login && pw == cfg_.password;
    reply("sAN SetAccessMode", {Arg{ok ? 1u : 0u, 1}});
  } else if (t.type == "sWN" && name == "EIHstCola") {
    // A write's acknowledgement ends with a space, as the real scanner's does.
    (void)send_frame(c, text("sWA EIHstCola "), false);
  } else if (t.type == "sRN" && name == "FirmwareVersion") {
    if (c == Cola::b) {
      Bytes pl = text("sRA FirmwareVersion ");
      const char* v = "V2.60";
      pl.push_back(0);
      pl.push_back(5);
      pl.insert(pl.end(), v, v + 5);
      (void)send_frame(c, pl, false);
    } else {
      (void)send_frame(c, text("sRA FirmwareVersion 5 V2.60"), false);
    }
  } else if (t.type == "sRN" && name == "SCdevicestate") {
    reply("sRA SCdevicestate", {Arg{0, 1}});
  } else if (t.type == "sMN" && name == "LMCstartmeas") {
    reply("sAN LMCstartmeas", {Arg{0, 1}});
  } else if (t.type == "sMN" && name == "Run") {
    reply("sAN Run", {Arg{1, 1}});
  } else if (t.type == "sEN" && name == "LMDscandata") {
    const long on = arg_value();
    reply("sEA LMDscandata", {Arg{on == 1 ? 1u : 0u, 1}});
    streaming_ = on == 1;
    stream_cola_ = c;
    if (streaming_) next_scan_ns_ = clock_.now_ns();
  } else if (t.type == "sRN" && name == "LMDscandata") {
    Scan s = cfg_.scans.empty() ? Scan{} : cfg_.scans[std::size_t(total_scans_) % cfg_.scans.size()];
    s.polled = true;
    (void)send_scan(c, s);
  } else {
    reply("sFA", {Arg{5, 2}});  // "method or variable unknown"
  }
}

void Emulator::begin_connection() {
  // Requests go through the driver's own deframer, in the encoding the
  // client opened with (the first frame start tells).
  deframer_ = std::make_unique<Deframer>(Cola::b, 4096);
  cola_known_ = false;
  before_.clear();
  streaming_ = cfg_.faults.stream_on_connect;
  stream_cola_ = cfg_.stream_cola_default;
  next_scan_ns_ = clock_.now_ns();
  stall_until_ns_ = -1;
  sent_here_ = 0;
  first_ = connections == 1;
  stalled_ = false;
}

void Emulator::end_connection() {
  client_->close();
  streaming_ = false;
}

void Emulator::read_requests(std::int64_t wait_ns) {
  std::uint8_t buf[4096];
  const auto r = client_->read_some(buf, wait_ns);
  if (r.status == hal::IoStatus::closed || r.status == hal::IoStatus::error) {
    end_connection();
    return;
  }
  if (!r.ok() || stall_until_ns_ >= 0) return;  // stalled: what the client sends is dropped
  std::span<const std::uint8_t> chunk(buf, r.bytes);
  if (!cola_known_) {
    before_.insert(before_.end(), buf, buf + r.bytes);
    Cola c;
    if (!detect_cola(before_, c)) return;
    cola_known_ = true;
    deframer_->set_cola(c);
    chunk = std::span<const std::uint8_t>(before_);
  }
  std::span<const std::uint8_t> payload;
  while (!chunk.empty()) {
    chunk = chunk.subspan(deframer_->push(chunk));
    while (deframer_->next(payload)) answer(deframer_->cola(), payload);
  }
}

void Emulator::stream_due() {
  if (cfg_.manual) {
    std::unique_lock<std::mutex> g(m_);
    while (!queue_.empty() && client_->is_open()) {
      Scan sc = queue_.front();
      queue_.pop_front();
      g.unlock();
      (void)send_scan(stream_cola_, sc);
      g.lock();
    }
    return;
  }
  const std::int64_t now = clock_.now_ns();
  if (now < next_scan_ns_ || cfg_.scans.empty()) return;
  const auto period_ns = static_cast<std::int64_t>(1e9 / cfg_.rate_hz);
  next_scan_ns_ += period_ns;
  if (next_scan_ns_ < now) next_scan_ns_ = now + period_ns;
  if (!send_scan(stream_cola_, cfg_.scans[std::size_t(total_scans_) % cfg_.scans.size()])) {
    end_connection();
    return;
  }
  ++sent_here_;
  if (first_ && cfg_.faults.drop_after_scans >= 0 && sent_here_ >= cfg_.faults.drop_after_scans) {
    end_connection();
    return;
  }
  if (first_ && !stalled_ && cfg_.faults.stall_after_scans >= 0 && sent_here_ >= cfg_.faults.stall_after_scans) {
    stalled_ = true;
    stall_until_ns_ = now + static_cast<std::int64_t>(cfg_.faults.stall_s * 1e9);
  }
}

void Emulator::poll(std::int64_t timeout_ns) {
  if (!client_->is_open()) {
    if (!listener_.accept(*client_, timeout_ns).ok()) return;
    ++connections;
    if (cfg_.faults.refuse || clock_.now_ns() < refuse_until_ns_) {
      client_->close();
      return;
    }
    begin_connection();
    return;
  }
  if (drop_requested_.exchange(false)) {
    ++drops;
    refuse_until_ns_ = clock_.now_ns() + refuse_ns_.load();
    end_connection();
    return;
  }
  const std::int64_t now = clock_.now_ns();
  if (stall_until_ns_ >= 0) {
    // Sending nothing, the connection kept open; stop if the client leaves.
    read_requests(std::min(timeout_ns, std::max<std::int64_t>(0, stall_until_ns_ - now)));
    if (clock_.now_ns() < stall_until_ns_) return;
    stall_until_ns_ = -1;
    next_scan_ns_ = clock_.now_ns();
  }
  // Wait for requests at most until the next scan is due.
  std::int64_t wait = timeout_ns;
  bool queued = false;
  {
    std::lock_guard<std::mutex> g(m_);
    queued = !queue_.empty();
  }
  if (streaming_ && ((cfg_.manual && queued) || (!cfg_.manual && !cfg_.scans.empty()))) {
    wait = cfg_.manual ? 0 : std::clamp<std::int64_t>(next_scan_ns_ - now, 0, timeout_ns);
  }
  read_requests(wait);
  if (client_->is_open() && streaming_) stream_due();
}

std::vector<Scan> load_recorded_scans(const std::string& path, Cola c) {
  std::ifstream f(path, std::ios::binary);
  const Bytes data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::vector<Scan> out;
  Deframer d(c);
  auto work = std::make_unique<Scan>();
  std::size_t off = 0;
  while (off < data.size()) {
    off += d.push(std::span<const std::uint8_t>(data.data() + off, data.size() - off));
    std::span<const std::uint8_t> p;
    while (d.next(p)) {
      if (parse_lmdscandata(c, p, *work) == ParseError::ok) out.push_back(*work);
    }
  }
  return out;
}

}  // namespace sidestep::drivers::sick_tim
