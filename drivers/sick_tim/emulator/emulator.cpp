#include "emulator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <fstream>
#include <iterator>

#include "sidestep/hal/byte_stream.hpp"

namespace sidestep::drivers::sick_tim {

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes text(const char* s) { return Bytes(s, s + std::strlen(s)); }

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// One request off the front of `buf`, in whichever encoding it came.
/// Returns false if no complete request is there yet; drops garbage.
bool take_request(Bytes& buf, Bytes& payload, Cola& c) {
  for (;;) {
    auto stx = std::find(buf.begin(), buf.end(), std::uint8_t{0x02});
    buf.erase(buf.begin(), stx);
    if (buf.empty()) return false;
    if (buf.size() >= 4 && buf[1] == 0x02 && buf[2] == 0x02 && buf[3] == 0x02) {
      if (buf.size() < 8) return false;
      const std::uint32_t len = (std::uint32_t(buf[4]) << 24) | (std::uint32_t(buf[5]) << 16) |
                                (std::uint32_t(buf[6]) << 8) | buf[7];
      if (len == 0 || len > 4096) {
        buf.erase(buf.begin());
        continue;
      }
      if (buf.size() < 9 + len) return false;
      payload.assign(buf.begin() + 8, buf.begin() + 8 + len);
      const bool good = xor_checksum(payload) == buf[8 + len];
      buf.erase(buf.begin(), buf.begin() + 9 + len);
      if (!good) continue;
      c = Cola::b;
      return true;
    }
    if (buf.size() >= 2 && buf[1] == 0x02) {  // "02 02" then not a full marker yet
      if (buf.size() < 4) return false;
    }
    auto etx = std::find(buf.begin() + 1, buf.end(), std::uint8_t{0x03});
    if (etx == buf.end()) return false;
    payload.assign(buf.begin() + 1, etx);
    buf.erase(buf.begin(), etx + 1);
    c = Cola::a;
    return true;
  }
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
      hal::FdStream client;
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

bool Emulator::send_frame(hal::FdStream& out, Cola c, const Bytes& payload, bool corrupt) {
  Bytes frame(payload.size() + 9);
  frame.resize(frame_payload(c, payload, frame));
  if (corrupt) {
    if (c == Cola::b) frame.back() ^= 0x5a;  // a wrong checksum
    else if (frame.size() > 40) frame[frame.size() / 2] = 'G';  // not a hex digit
  }
  bool ok = true;
  const std::size_t chunk = cfg_.faults.split_chunk > 0 ? cfg_.faults.split_chunk : frame.size();
  for (std::size_t off = 0; off < frame.size() && ok; off += chunk) {
    const std::size_t n = std::min(chunk, frame.size() - off);
    ok = out.write_all(std::span<const std::uint8_t>(frame.data() + off, n), 1'000'000'000).ok();
    if (cfg_.faults.split_chunk > 0) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return ok;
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

void Emulator::answer(hal::FdStream& fd, Cola c, const Bytes& p, bool& streaming, Cola& stream_cola) {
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
    Bytes out(256);
    out.resize(encode_command(c, head, std::span<const Arg>(args.begin(), args.size()), out));
    // encode_command framed it; unframe to reuse send_frame's fault logic.
    Bytes payload = c == Cola::b ? Bytes(out.begin() + 8, out.end() - 1) : Bytes(out.begin() + 1, out.end() - 1);
    (void)send_frame(fd, c, payload, false);
  };
  auto arg_value = [&]() -> long {
    if (t.args.empty()) return -1;
    if (c == Cola::b) return t.args[0];
    return std::strtol(std::string(t.args.begin(), t.args.end()).c_str(), nullptr, 16);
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
      if (sp != std::string::npos) pw = static_cast<std::uint32_t>(std::strtoul(a.c_str() + sp + 1, nullptr, 16));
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
  Bytes in;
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
    if (r.ok()) in.insert(in.end(), buf, buf + r.bytes);
    Bytes payload;
    Cola c;
    while (take_request(in, payload, c)) answer(s, c, payload, streaming, stream_cola);
    if (!streaming) continue;
    if (cfg_.manual) {
      std::unique_lock<std::mutex> g(m_);
      while (!queue_.empty()) {
        Scan sc = std::move(queue_.front());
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
