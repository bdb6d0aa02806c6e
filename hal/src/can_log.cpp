// sidestep hal: candump log lines, and the log reader and writer.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "posix_io.hpp"
#include "sidestep/hal/can_log.hpp"

namespace sidestep::hal {

namespace {

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

constexpr char kHex[] = "0123456789ABCDEF";

constexpr std::uint32_t kCanErrFlag = 0x20000000U;

}  // namespace

const char* to_string(CanLogError e) noexcept {
  switch (e) {
    case CanLogError::ok:
      return "ok";
    case CanLogError::no_timestamp:
      return "no time stamp";
    case CanLogError::bad_timestamp:
      return "bad time stamp";
    case CanLogError::no_interface:
      return "no interface name";
    case CanLogError::bad_id:
      return "bad identifier";
    case CanLogError::bad_separator:
      return "no '#' after the identifier";
    case CanLogError::bad_data:
      return "bad data bytes";
    case CanLogError::too_long:
      return "too many data bytes";
    case CanLogError::bad_flags:
      return "bad CAN FD flags";
    case CanLogError::bad_dlc:
      return "bad remote-frame DLC";
  }
  return "?";
}

CanLogError parse_candump_line(std::string_view line, CanLogRecord& out) noexcept {
  out = {};
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  std::size_t i = 0;
  if (line.empty() || line[0] != '(') return CanLogError::no_timestamp;
  ++i;
  std::int64_t seconds = 0;
  std::size_t digits = 0;
  for (; i < line.size() && line[i] >= '0' && line[i] <= '9'; ++i, ++digits) {
    if (digits == 10) return CanLogError::bad_timestamp;
    seconds = seconds * 10 + (line[i] - '0');
  }
  if (digits == 0 || i >= line.size() || line[i] != '.') return CanLogError::bad_timestamp;
  // Nanoseconds since the epoch must fit an int64: up to the year 2262.
  if (seconds > 9'223'372'035) return CanLogError::bad_timestamp;
  ++i;
  std::int64_t micros = 0;
  for (std::size_t k = 0; k < 6; ++k, ++i) {
    if (i >= line.size() || line[i] < '0' || line[i] > '9') return CanLogError::bad_timestamp;
    micros = micros * 10 + (line[i] - '0');
  }
  if (i + 1 >= line.size() || line[i] != ')' || line[i + 1] != ' ') return CanLogError::bad_timestamp;
  i += 2;
  out.frame.t_ns = seconds * 1'000'000'000 + micros * 1000;

  const std::size_t name_begin = i;
  // An interface name is printable ASCII without spaces (a NUL would cut it short).
  while (i < line.size() && line[i] > ' ' && line[i] <= '~') ++i;
  if (i < line.size() && line[i] != ' ') return CanLogError::no_interface;
  const std::size_t name_size = i - name_begin;
  if (name_size == 0 || name_size > kCanLogInterfaceMax || i >= line.size()) return CanLogError::no_interface;
  std::memcpy(out.interface_name.data(), line.data() + name_begin, name_size);
  ++i;

  const std::size_t id_begin = i;
  std::uint32_t id = 0;
  while (i < line.size() && hex_value(line[i]) >= 0) id = (id << 4) | static_cast<std::uint32_t>(hex_value(line[i++]));
  const std::size_t id_digits = i - id_begin;
  if (id_digits != 3 && id_digits != 8) return CanLogError::bad_id;
  if (i >= line.size() || line[i] != '#') return CanLogError::bad_separator;
  ++i;
  CanFrame& f = out.frame;
  if (id_digits == 3) {
    if (id > kCanSffMask) return CanLogError::bad_id;
    f.id = id;
  } else if ((id & kCanErrFlag) != 0) {
    if ((id & ~(kCanErrFlag | kCanErrMask)) != 0) return CanLogError::bad_id;
    f.error = true;
    f.id = id & kCanErrMask;
  } else {
    if (id > kCanEffMask) return CanLogError::bad_id;
    f.extended = true;
    f.id = id;
  }

  if (i < line.size() && (line[i] == 'R' || line[i] == 'r') && !f.error) {
    f.remote = true;
    ++i;
    if (i < line.size()) {
      const int dlc = hex_value(line[i]);
      if (dlc < 0 || dlc > 8 || i + 1 != line.size()) return CanLogError::bad_dlc;
      f.size = static_cast<std::uint8_t>(dlc);
    }
    return CanLogError::ok;
  }
  std::size_t max = 8;
  if (i < line.size() && line[i] == '#') {
    if (f.error) return CanLogError::bad_flags;
    ++i;
    const int flags = i < line.size() ? hex_value(line[i]) : -1;
    if (flags < 0) return CanLogError::bad_flags;
    ++i;
    f.fd = true;
    f.brs = (flags & 1) != 0;
    f.esi = (flags & 2) != 0;
    max = 64;
  }
  std::size_t n = 0;
  while (i < line.size()) {
    if (line[i] == '.') {
      ++i;
      continue;
    }
    const int hi = hex_value(line[i]);
    const int lo = i + 1 < line.size() ? hex_value(line[i + 1]) : -1;
    if (hi < 0 || lo < 0) return CanLogError::bad_data;
    if (n == max) return CanLogError::too_long;
    f.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
    i += 2;
  }
  f.size = static_cast<std::uint8_t>(n);
  if (f.fd && !is_can_fd_size(n)) return CanLogError::too_long;
  if (f.error && n != 8) return CanLogError::bad_data;
  return CanLogError::ok;
}

std::size_t format_candump_line(const CanLogRecord& rec, std::span<char> out) noexcept {
  const CanFrame& f = rec.frame;
  if (!valid_can_frame(f) || f.t_ns < 0 || f.t_ns / 1'000'000'000 > 9'223'372'035) return 0;  // what the parser reads
  const std::size_t name_size = ::strnlen(rec.interface_name.data(), rec.interface_name.size());
  if (name_size == 0 || name_size > kCanLogInterfaceMax) return 0;
  std::array<char, kCanLogLineMax> b{};
  std::size_t n = 0;
  auto put_number = [&](std::uint64_t v, int width) {
    char digits[24];
    int d = 0;
    do {
      digits[d++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    for (int k = d; k < width; ++k) b[n++] = '0';
    while (d > 0) b[n++] = digits[--d];
  };
  auto put_hex = [&](std::uint32_t v, int digits) {
    for (int k = digits - 1; k >= 0; --k) b[n++] = kHex[(v >> (4 * k)) & 0xF];
  };
  b[n++] = '(';
  put_number(static_cast<std::uint64_t>(f.t_ns / 1'000'000'000), 10);
  b[n++] = '.';
  put_number(static_cast<std::uint64_t>(f.t_ns % 1'000'000'000 / 1000), 6);
  b[n++] = ')';
  b[n++] = ' ';
  std::memcpy(b.data() + n, rec.interface_name.data(), name_size);
  n += name_size;
  b[n++] = ' ';
  if (f.error) {
    put_hex(f.id | kCanErrFlag, 8);
  } else {
    put_hex(f.id, f.extended ? 8 : 3);
  }
  b[n++] = '#';
  if (f.remote) {
    b[n++] = 'R';
    if (f.size != 0) b[n++] = kHex[f.size];
  } else {
    if (f.fd) {
      b[n++] = '#';
      // CANFD_FDF (4) marks every CAN FD frame the kernel hands out, and candump prints it.
      b[n++] = kHex[4 | (f.brs ? 1 : 0) | (f.esi ? 2 : 0)];
    }
    for (std::size_t k = 0; k < f.size; ++k) put_hex(f.data[k], 2);
  }
  b[n++] = '\n';
  if (n > out.size()) return 0;
  std::memcpy(out.data(), b.data(), n);
  return n;
}

// ---- CanLogReader ----

IoResult CanLogReader::open(const char* path) noexcept {
  close();
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    return {e == ENOENT ? IoStatus::unreachable : IoStatus::error, 0, e};
  }
  fd_ = fd;
  begin_ = end_ = 0;
  eof_ = skipping_ = false;
  line_ = 0;
  state_ = BusState::active;
  stats_ = {};
  return {IoStatus::ok, 0, 0};
}

void CanLogReader::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool CanLogReader::next_line(std::string_view& line, IoResult& failure) noexcept {
  for (;;) {
    const char* start = buf_.data() + begin_;
    const void* nl = std::memchr(start, '\n', end_ - begin_);
    if (nl != nullptr) {
      const auto size = static_cast<std::size_t>(static_cast<const char*>(nl) - start);
      begin_ += size + 1;
      ++line_;
      if (skipping_) {  // the tail of an over-long line
        skipping_ = false;
        ++stats_.invalid;
        last_error_ = CanLogError::too_long;
        continue;
      }
      line = {start, size};
      return true;
    }
    if (eof_) {
      if (begin_ == end_ && !skipping_) {
        failure = {IoStatus::closed, 0, 0};
        return false;
      }
      // A last line without its newline.
      line = {start, end_ - begin_};
      begin_ = end_;
      ++line_;
      if (skipping_) {
        skipping_ = false;
        ++stats_.invalid;
        last_error_ = CanLogError::too_long;
        continue;
      }
      return true;
    }
    if (begin_ > 0) {
      std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
      end_ -= begin_;
      begin_ = 0;
    }
    if (end_ == buf_.size()) {  // no newline in a full buffer: skip to the next one
      skipping_ = true;
      end_ = 0;
    }
    const ssize_t n = ::read(fd_, buf_.data() + end_, buf_.size() - end_);
    if (n < 0) {
      if (errno == EINTR) continue;
      failure = detail::from_errno(errno);
      return false;
    }
    if (n == 0) eof_ = true;
    end_ += static_cast<std::size_t>(n);
  }
}

IoResult CanLogReader::read(CanFrame& out, std::int64_t timeout_ns) noexcept {
  (void)timeout_ns;  // a file is always ready
  if (fd_ < 0) return {IoStatus::not_open, 0, 0};
  for (;;) {
    std::string_view line;
    IoResult failure{};
    if (!next_line(line, failure)) return failure;
    if (line.empty()) continue;
    CanLogRecord rec;
    const CanLogError e = parse_candump_line(line, rec);
    if (e != CanLogError::ok) {
      ++stats_.invalid;
      last_error_ = e;
      continue;
    }
    if (!can_filter_pass({filters_.data(), filter_count_}, rec.frame)) {
      ++stats_.filtered;
      continue;
    }
    last_ = rec;
    out = rec.frame;
    account_received(out, state_, stats_);
    return {IoStatus::ok, 1, 0};
  }
}

IoResult CanLogReader::write(const CanFrame& frame, std::int64_t timeout_ns) noexcept {
  (void)frame;
  (void)timeout_ns;
  ++stats_.rejected;
  return {IoStatus::not_open, 0, EBADF};
}

IoResult CanLogReader::set_filters(std::span<const CanFilter> filters) noexcept {
  if (filters.size() > kMaxCanFilters) return {IoStatus::error, 0, EINVAL};
  std::copy(filters.begin(), filters.end(), filters_.begin());
  filter_count_ = filters.size();
  return {IoStatus::ok, 0, 0};
}

// ---- CanLogWriter ----

IoResult CanLogWriter::open(const char* path, const char* interface_name) noexcept {
  close();
  if (interface_name == nullptr) return {IoStatus::error, 0, EINVAL};
  const std::size_t n = std::strlen(interface_name);
  if (n == 0 || n > kCanLogInterfaceMax || std::strchr(interface_name, ' ') != nullptr) {
    return {IoStatus::error, 0, EINVAL};
  }
  const int fd = ::open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return detail::from_errno(errno);
  interface_name_ = {};
  std::memcpy(interface_name_.data(), interface_name, n);
  fd_ = fd;
  stats_ = {};
  return {IoStatus::ok, 0, 0};
}

void CanLogWriter::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

IoResult CanLogWriter::read(CanFrame& out, std::int64_t timeout_ns) noexcept {
  (void)out;
  (void)timeout_ns;
  return {fd_ < 0 ? IoStatus::not_open : IoStatus::timeout, 0, 0};
}

IoResult CanLogWriter::write(const CanFrame& frame, std::int64_t timeout_ns) noexcept {
  (void)timeout_ns;
  if (fd_ < 0) return {IoStatus::not_open, 0, 0};
  CanLogRecord rec{frame, interface_name_};
  if (rec.frame.t_ns == 0) rec.frame.t_ns = clock_->now_ns();
  std::array<char, kCanLogLineMax> line{};
  const std::size_t n = format_candump_line(rec, line);
  if (n == 0) {
    ++stats_.rejected;
    return {IoStatus::error, 0, EINVAL};
  }
  std::size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(fd_, line.data() + done, n - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      return detail::from_errno(errno);
    }
    done += static_cast<std::size_t>(w);
  }
  ++stats_.sent;
  return {IoStatus::ok, 1, 0};
}

IoResult CanLogWriter::set_filters(std::span<const CanFilter> filters) noexcept {
  return {filters.size() > kMaxCanFilters ? IoStatus::error : IoStatus::ok, 0, 0};
}

}  // namespace sidestep::hal
