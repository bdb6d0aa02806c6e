#include "emulator.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <thread>

namespace sidestep::drivers::kuka_kst {

std::string java_double_to_string(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "Infinity" : "-Infinity";
  if (v == 0) return std::signbit(v) ? "-0.0" : "0.0";
  // Shortest round-trip digits, then Java's layout.
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific);
  std::string s(buf, r.ptr);
  const bool neg = s[0] == '-';
  if (neg) s.erase(0, 1);
  const std::size_t e = s.find('e');
  const int exp10 = std::atoi(s.c_str() + e + 1);
  std::string digits = s.substr(0, e);
  digits.erase(std::remove(digits.begin(), digits.end(), '.'), digits.end());
  std::string out = neg ? "-" : "";
  const double a = std::fabs(v);
  if (a >= 1e-3 && a < 1e7) {
    if (exp10 >= 0) {
      const std::size_t int_len = static_cast<std::size_t>(exp10) + 1;
      if (digits.size() <= int_len) {
        out += digits + std::string(int_len - digits.size(), '0') + ".0";
      } else {
        out += digits.substr(0, int_len) + "." + digits.substr(int_len);
      }
    } else {
      out += "0." + std::string(static_cast<std::size_t>(-exp10 - 1), '0') + digits;
    }
  } else {
    out += digits.substr(0, 1) + "." + (digits.size() > 1 ? digits.substr(1) : "0") + "E" + std::to_string(exp10);
  }
  return out;
}

Server::Server(const ServerConfig& cfg, const hal::Clock& clock)
    : cfg_(cfg), clock_(clock), listener_(clock), client_(clock), q_(cfg.q0_rad), target_(cfg.q0_rad) {}

bool Server::listen(std::uint16_t port) { return listener_.listen("127.0.0.1", port).ok(); }

void Server::reply(const std::string& text, std::int64_t now_ns) {
  ++stats_.replies;
  out_.emplace_back(now_ns + cfg_.reply_delay_ns, text + "\n");
  flush(now_ns);
}

void Server::reply_values(const double* v, int n, std::int64_t now_ns) {
  std::string s;
  for (int i = 0; i < n; ++i) s += java_double_to_string(v[i]) + "_";
  reply(s, now_ns);
}

void Server::flush(std::int64_t now_ns) {
  while (!out_.empty() && out_.front().first <= now_ns && client_.is_open()) {
    const std::string& s = out_.front().second;
    (void)client_.write_all(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()),
                            100'000'000);
    out_.pop_front();
  }
}

bool Server::parse_values(const std::string& line, std::size_t from, double* out, int max, int& n) {
  // Java: split on '_' and Double.parseDouble each token after the command word.
  n = 0;
  std::size_t start = from;
  while (start < line.size()) {
    std::size_t end = line.find('_', start);
    if (end == std::string::npos) end = line.size();
    const std::string tok = line.substr(start, end - start);
    start = end + 1;
    if (tok.empty()) continue;  // Java's split drops empty trailing tokens; an empty one inside would throw: rare
    char* stop = nullptr;
    const double v = std::strtod(tok.c_str(), &stop);
    if (stop == tok.c_str() || *stop != '\0') return false;  // NumberFormatException
    if (n < max) out[n] = v;
    ++n;
  }
  return true;
}

void Server::handle(const std::string& line, std::int64_t now_ns) {
  ++stats_.lines;
  if (cfg_.drop_after_lines >= 0 && static_cast<std::int64_t>(stats_.lines) > cfg_.drop_after_lines) {
    client_.close();
    return;
  }
  if (cfg_.stall_after_lines >= 0 && static_cast<std::int64_t>(stats_.lines) > cfg_.stall_after_lines) stalled_ = true;
  if (stalled_ || !reader_alive_) return;

  const auto starts = [&](const char* w) { return line.rfind(w, 0) == 0; };
  const auto target_command = [&](std::size_t word_len) -> bool {
    double v[kJoints];
    int n = 0;
    if (!parse_values(line, word_len, v, kJoints, n)) {
      reader_alive_ = false;  // the reader thread dies silently
      ++stats_.malformed;
      return false;
    }
    if (servo_pending_ || !servo_) ++stats_.targets_lost;
    for (int i = 0; i < std::min(n, kJoints); ++i) {
      const auto k = static_cast<std::size_t>(i);
      stats_.max_target_step_rad =
          std::max(stats_.max_target_step_rad, have_target_ ? std::fabs(v[i] - target_[k]) : 0.0);
      target_[k] = v[i];  // missing ones leave the old target
    }
    have_target_ = true;
    ++stats_.targets;
    return true;
  };
  const double zeros[kJoints] = {};

  if (starts("jpJP_")) {
    if (target_command(5)) reply_values(q_.data(), kJoints, now_ns);
  } else if (starts("jpMT_") || starts("jpExT_")) {
    if (target_command(line.find('_') + 1)) reply_values(zeros, kJoints, now_ns);
  } else if (starts("jp_")) {
    if (target_command(3)) reply("done", now_ns);
  } else if (starts("jf_")) {
    (void)target_command(3);
  } else if (starts("getJointsPositions")) {
    reply_values(q_.data(), kJoints, now_ns);
  } else if (starts("stopDirectServoJoints")) {
    reply("done", now_ns);  // before the servo loop has ended
    servo_ = servo_pending_ = false;
  } else if (line == "end") {
    flush(now_ns + cfg_.reply_delay_ns);
    client_.close();
    ended_ = true;
  } else if (starts("startDirectServoJoints") || starts("TFtrans") || starts("Torques_") || line == "Eef_pos" ||
             line == "Eef_force" || line == "Eef_moment") {
    if (servo_ || servo_pending_) {  // the main thread is in the servo loop
      ++stats_.unanswered_main;
      return;
    }
    if (starts("startDirectServoJoints")) {
      reply("done", now_ns);
      servo_pending_ = true;
      servo_start_ns_ = now_ns + cfg_.servo_start_delay_ns;
    } else if (starts("TFtrans")) {
      double v[7];
      int n = 0;
      const bool ok = parse_values(line, 8, v, 7, n) && n >= 6 && !cfg_.nak_tool;
      reply(ok ? "done" : "nak", now_ns);
      if (!ok) {
        flush(now_ns + cfg_.reply_delay_ns);
        client_.close();
        ended_ = true;
      }
    } else {
      reply_values(zeros, line == "Eef_pos" ? 6 : line.rfind("Eef_", 0) == 0 ? 3 : kJoints, now_ns);
    }
  } else {
    ++stats_.unknown;  // no reply at all
  }
}

void Server::servo_to(std::int64_t now_ns) {
  if (servo_pending_ && now_ns >= servo_start_ns_) {
    servo_pending_ = false;
    servo_ = true;
    target_ = q_;  // the server copies the current position into the target
    servo_clock_ns_ = servo_start_ns_;
  }
  if (!servo_) {
    servo_clock_ns_ = now_ns;
    return;
  }
  while (servo_clock_ns_ + 1'000'000 <= now_ns) {
    servo_clock_ns_ += 1'000'000;
    for (std::size_t i = 0; i < kJoints; ++i) {
      const double d = target_[i] - q_[i];
      double step = std::copysign(0.07 * (1.0 - std::exp(-(d / 0.0525) * (d / 0.0525))), d);
      const double vmax = cfg_.limits.qd_max_radps[i] * 1e-3;
      step = std::clamp(step, -vmax, vmax);
      if (std::fabs(step) > std::fabs(d)) step = d;
      q_[i] += step;
    }
    ++stats_.servo_steps;
  }
}

void Server::poll(std::int64_t now_ns, std::int64_t timeout_ns) {
  if (!client_.is_open() && !ended_) {
    if (!listener_.accept(client_, timeout_ns).ok()) {
      servo_to(now_ns);
      return;
    }
    timeout_ns = 0;
  }
  std::uint8_t buf[1024];
  for (;;) {
    if (!client_.is_open()) break;
    const hal::IoResult r = client_.read_some(buf, timeout_ns);
    if (!r.ok()) {
      if (r.status == hal::IoStatus::closed) client_.close();  // the server's loop spins on; only end ends it
      break;
    }
    timeout_ns = 0;
    for (std::size_t i = 0; i < r.bytes; ++i) {
      const char c = static_cast<char>(buf[i]);
      if (c == '\n' && last_was_cr_) {  // CRLF: the CR ended the line already
        last_was_cr_ = false;
        continue;
      }
      last_was_cr_ = c == '\r';
      if (c == '\n' || c == '\r') {
        if (rx_.empty()) {
          ++stats_.empty_lines;
        } else {
          servo_to(now_ns);
          handle(rx_, now_ns);
        }
        rx_.clear();
      } else {
        rx_ += c;
      }
    }
  }
  servo_to(now_ns);
  flush(now_ns);
}

void Server::run(std::int64_t duration_ns, const std::atomic<bool>& stop) {
  const std::int64_t start = clock_.now_ns();
  while (!stop.load(std::memory_order_relaxed) && clock_.now_ns() - start < duration_ns) {
    poll(clock_.now_ns(), 1'000'000);
  }
}

}  // namespace sidestep::drivers::kuka_kst
