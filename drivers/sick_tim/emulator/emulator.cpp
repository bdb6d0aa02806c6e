#include "emulator.hpp"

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

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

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

Emulator::Emulator(EmulatorConfig cfg) : cfg_(std::move(cfg)) {}

Emulator::~Emulator() { stop(); }

std::uint16_t Emulator::start(std::uint16_t port) {
  if (!listener_.listen("127.0.0.1", port).ok()) return 0;
  port_ = listener_.port();
  stop_ = false;
  thread_ = std::thread([this] {
    while (!stop_) {
      hal::FdStream client(hal::monotonic_clock());
      const auto r = listener_.accept(client, 50'000'000);
      if (!r.ok()) continue;
      ++connections;
      if (cfg_.faults.refuse) continue;  // closes on scope exit
      serve(client);
      streaming_ = false;
    }
    listener_.close();
  });
  return port_;
}

void Emulator::stop() {
  stop_ = true;
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::vector<std::string> Emulator::requests() const {
  std::lock_guard<std::mutex> g(m_);
  return requests_;
}

bool Emulator::publish(const Scan& s) {
  if (!streaming_) return false;
  {
    std::lock_guard<std::mutex> g(m_);
    queue_.push_back(s);
  }
  cv_.notify_all();
  return true;
}

bool Emulator::wait_streaming(double timeout_s) {
  const double end = now_s() + timeout_s;
  while (!streaming_ && now_s() < end) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return streaming_;
}

bool Emulator::send_framed(hal::FdStream& out, const std::uint8_t* frame, std::size_t size) {
  bool ok = true;
  const std::size_t chunk = cfg_.faults.split_chunk > 0 ? cfg_.faults.split_chunk : size;
  for (std::size_t off = 0; off < size && ok; off += chunk) {
    const std::size_t n = std::min(chunk, size - off);
    ok = out.write_all(std::span<const std::uint8_t>(frame + off, n), 1'000'000'000).ok();
    if (cfg_.faults.split_chunk > 0) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return ok;
}

bool Emulator::send_frame(hal::FdStream& out, Cola c, const Bytes& payload, bool corrupt) {
  Bytes frame(payload.size() + 9);
  frame.resize(frame_payload(c, payload, frame));
  if (corrupt) {
    if (c == Cola::b)
      frame.back() ^= 0x5a;  // a wrong checksum
    else if (frame.size() > 40)
      frame[frame.size() / 2] = 'G';  // not a hex digit
  }
  return send_framed(out, frame.data(), frame.size());
}

bool Emulator::send_scan(hal::FdStream& out, Cola c, Scan s) {
  const double t = now_s();
  if (cfg_.renumber) {
    ++counter_;
    s.telegram_counter = counter_;
    s.scan_counter = counter_;
    s.time_since_startup_us = static_cast<std::uint32_t>(std::fmod(t, 4000.0) * 1e6);
    s.time_of_transmission_us = s.time_since_startup_us + 400;
  }
  Bytes payload(80000);
  payload.resize(encode_lmdscandata(c, s, payload));
  ++total_scans_;
  const bool corrupt = cfg_.faults.corrupt_every > 0 && total_scans_ % cfg_.faults.corrupt_every == 0;
  if (cfg_.faults.garbage_every > 0 && total_scans_ % cfg_.faults.garbage_every == 0) {
    static constexpr std::uint8_t junk[] = {0x13, 0x37, 0x02, 0x02, 0x41, 0x03, 0xff};
    (void)out.write_all(junk, 1'000'000'000);
  }
  if (corrupt) ++corrupted_sent;
  const bool ok = send_frame(out, c, payload, corrupt);
  if (ok) ++scans_sent;
  return ok;
}

void Emulator::answer(hal::FdStream& fd, Cola c, std::span<const std::uint8_t> p, bool& streaming, Cola& stream_cola) {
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
    (void)send_framed(fd, out, n);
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
    (void)send_frame(fd, c, text("sWA EIHstCola "), false);
  } else if (t.type == "sRN" && name == "FirmwareVersion") {
    if (c == Cola::b) {
      Bytes pl = text("sRA FirmwareVersion ");
      const char* v = "V2.60";
      pl.push_back(0);
      pl.push_back(5);
      pl.insert(pl.end(), v, v + 5);
      (void)send_frame(fd, c, pl, false);
    } else {
      (void)send_frame(fd, c, text("sRA FirmwareVersion 5 V2.60"), false);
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
    streaming = on == 1;
    stream_cola = c;
    streaming_ = streaming;
  } else if (t.type == "sRN" && name == "LMDscandata") {
    Scan s = cfg_.scans.empty() ? Scan{} : cfg_.scans[std::size_t(total_scans_) % cfg_.scans.size()];
    s.polled = true;
    (void)send_scan(fd, c, s);
  } else {
    reply("sFA", {Arg{5, 2}});  // "method or variable unknown"
  }
}

void Emulator::serve(hal::FdStream& s) {
  // Requests go through the driver's own deframer, in the encoding the
  // client opened with (the first frame start tells).
  auto deframer = std::make_unique<Deframer>(Cola::b, 4096);
  bool cola_known = false;
  Bytes before;  // bytes up to the first complete frame start
  std::uint8_t buf[4096];
  bool streaming = cfg_.faults.stream_on_connect;
  Cola stream_cola = cfg_.stream_cola_default;
  streaming_ = streaming;
  const double period = 1.0 / cfg_.rate_hz;
  double next_scan = now_s();
  int sent_here = 0;
  const bool first = connections == 1;
  bool stalled = false;
  while (!stop_) {
    const auto r = s.read_some(buf, 2'000'000);
    if (r.status == hal::IoStatus::closed || r.status == hal::IoStatus::error) break;
    if (r.ok()) {
      std::span<const std::uint8_t> chunk(buf, r.bytes);
      if (!cola_known) {
        before.insert(before.end(), buf, buf + r.bytes);
        Cola c;
        if (detect_cola(before, c)) {
          cola_known = true;
          deframer->set_cola(c);
          chunk = std::span<const std::uint8_t>(before);
        } else {
          chunk = {};
        }
      }
      std::span<const std::uint8_t> payload;
      while (!chunk.empty()) {
        chunk = chunk.subspan(deframer->push(chunk));
        while (deframer->next(payload)) answer(s, deframer->cola(), payload, streaming, stream_cola);
      }
      while (deframer->next(payload)) answer(s, deframer->cola(), payload, streaming, stream_cola);
    }
    if (!streaming) continue;
    if (cfg_.manual) {
      std::unique_lock<std::mutex> g(m_);
      while (!queue_.empty()) {
        Scan sc = queue_.front();
        queue_.pop_front();
        g.unlock();
        (void)send_scan(s, stream_cola, sc);
        g.lock();
      }
      continue;
    }
    const double t = now_s();
    if (t < next_scan || cfg_.scans.empty()) continue;
    next_scan += period;
    if (next_scan < t) next_scan = t + period;
    if (!send_scan(s, stream_cola, cfg_.scans[std::size_t(total_scans_) % cfg_.scans.size()])) break;
    ++sent_here;
    if (first && cfg_.faults.drop_after_scans >= 0 && sent_here >= cfg_.faults.drop_after_scans) break;
    if (first && !stalled && cfg_.faults.stall_after_scans >= 0 && sent_here >= cfg_.faults.stall_after_scans) {
      stalled = true;
      const double until = now_s() + cfg_.faults.stall_s;
      while (!stop_ && now_s() < until) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        // Keep reading (and dropping) what the client sends; stop if it leaves.
        const auto rr = s.read_some(buf, 0);
        if (rr.status == hal::IoStatus::closed || rr.status == hal::IoStatus::error) return;
      }
      next_scan = now_s();
    }
  }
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
