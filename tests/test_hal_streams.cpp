// hal byte streams over real descriptors: TCP on loopback, a pty pair (the
// serial case, termios applied), a FIFO and a socketpair (no termios: the
// raw-RFCOMM case), timeouts, peer close, refused connects, back-off, and
// no heap use in the read/write path.
#include <fcntl.h>
#include <pty.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "sidestep/hal/alloc_counter.hpp"
#include "sidestep/hal/byte_stream.hpp"

using namespace sidestep::hal;

namespace {
// The real clock, named: every hal object takes its clock explicitly.
const sidestep::hal::Clock& kRealClock = sidestep::hal::monotonic_clock();
constexpr std::int64_t kMs = 1'000'000;

std::span<const std::uint8_t> bytes_of(const char* s) {
  return {reinterpret_cast<const std::uint8_t*>(s), std::strlen(s)};
}

/// A listener, a client connected to it and the accepted server side.
struct Loopback {
  TcpListener listener{kRealClock};
  TcpClient client{kRealClock};
  FdStream server{kRealClock};
  bool up() {
    return listener.listen("127.0.0.1", 0).ok() && listener.port() != 0 &&
           client.connect("127.0.0.1", listener.port(), 1000 * kMs).ok() && listener.accept(server, 1000 * kMs).ok();
  }
};

std::string read_exactly(ByteStream& s, std::size_t n, std::int64_t timeout_ns) {
  std::string out;
  std::array<std::uint8_t, 256> buf{};
  const std::int64_t end = MonotonicClock{}.now_ns() + timeout_ns;
  while (out.size() < n && MonotonicClock{}.now_ns() < end) {
    const auto r = s.read_some(std::span<std::uint8_t>(buf.data(), std::min(buf.size(), n - out.size())),
                               end - MonotonicClock{}.now_ns());
    if (!r.ok()) break;
    out.append(reinterpret_cast<const char*>(buf.data()), r.bytes);
  }
  return out;
}
}  // namespace

TEST(HalTcp, LoopbackRoundTripTimeoutAndClose) {
  Loopback lo;
  ASSERT_TRUE(lo.up());
  TcpClient& c = lo.client;
  FdStream& server = lo.server;

  ASSERT_TRUE(c.write_all(bytes_of("hello scanner"), 100 * kMs).ok());
  EXPECT_EQ(read_exactly(server, 13, 1000 * kMs), "hello scanner");
  ASSERT_TRUE(server.write_all(bytes_of("sAN"), 100 * kMs).ok());
  EXPECT_EQ(read_exactly(c, 3, 1000 * kMs), "sAN");

  // Nothing to read: a timeout value after about the time asked for.
  std::array<std::uint8_t, 16> buf{};
  const auto t0 = MonotonicClock{}.now_ns();
  const auto r = c.read_some(buf, 30 * kMs);
  const auto waited = MonotonicClock{}.now_ns() - t0;
  EXPECT_EQ(r.status, IoStatus::timeout);
  EXPECT_GE(waited, 29 * kMs);
  EXPECT_LT(waited, 500 * kMs);
  // Zero timeout: returns at once.
  EXPECT_EQ(c.read_some(buf, 0).status, IoStatus::timeout);

  // The peer closes: `closed`, not an error and not a hang.
  server.close();
  EXPECT_EQ(c.read_some(buf, 1000 * kMs).status, IoStatus::closed);
  // Writing into a closed connection eventually reports it (no SIGPIPE).
  IoResult w{};
  for (int i = 0; i < 50 && w.status != IoStatus::closed; ++i) {
    w = c.write_all(bytes_of("x"), 10 * kMs);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(w.status, IoStatus::closed);
  c.close();
  EXPECT_FALSE(c.is_open());
  EXPECT_EQ(c.read_some(buf, 0).status, IoStatus::not_open);
}

TEST(HalTcp, RefusedAndUnresolvable) {
  // A port nobody listens on: bind, read the port, close.
  std::uint16_t port;
  {
    TcpListener l{kRealClock};
    ASSERT_TRUE(l.listen("127.0.0.1", 0).ok());
    port = l.port();
  }
  TcpClient c{kRealClock};
  EXPECT_EQ(c.connect("127.0.0.1", port, 500 * kMs).status, IoStatus::refused);
  EXPECT_FALSE(c.is_open());
  EXPECT_EQ(c.connect("no-such-host.invalid", 2112, 500 * kMs).status, IoStatus::unreachable);
  TcpListener bad{kRealClock};
  EXPECT_FALSE(bad.listen("not-an-address", 0).ok());
}

TEST(HalTcp, AcceptTimesOut) {
  TcpListener l{kRealClock};
  ASSERT_TRUE(l.listen("127.0.0.1", 0).ok());
  FdStream s{kRealClock};
  EXPECT_EQ(l.accept(s, 20 * kMs).status, IoStatus::timeout);
  EXPECT_FALSE(s.is_open());
}

TEST(HalSerial, PtyPairGetsTermiosAndCarriesBytes) {
  int master = -1, slave = -1;
  char name[128];
  ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
  ::close(slave);  // the stream opens it by path, as it would /dev/ttyUSB0
  SerialStream s{kRealClock};
  ASSERT_TRUE(s.open(name, 115200).ok());
  EXPECT_TRUE(s.is_tty());
  termios t{};
  ASSERT_EQ(tcgetattr(s.fd(), &t), 0);
  EXPECT_EQ(cfgetospeed(&t), speed_t(B115200));
  EXPECT_EQ(t.c_lflag & ICANON, 0u);  // raw: no line discipline
  EXPECT_EQ(t.c_lflag & ECHO, 0u);
  FdStream m(master, kRealClock);
  // Binary bytes, including what a cooked tty would eat (CR, ^C, ^D, XON).
  const std::uint8_t frame[] = {0xFA, 0xFF, 0x30, 0x00, 0xD1, 0x0D, 0x03, 0x04, 0x11, 0x00};
  ASSERT_TRUE(m.write_all(frame, 100 * kMs).ok());
  const std::string got = read_exactly(s, sizeof frame, 1000 * kMs);
  ASSERT_EQ(got.size(), sizeof frame);
  EXPECT_EQ(std::memcmp(got.data(), frame, sizeof frame), 0);
  ASSERT_TRUE(s.write_all(bytes_of("GoToMeasurement"), 100 * kMs).ok());
  EXPECT_EQ(read_exactly(m, 15, 1000 * kMs), "GoToMeasurement");
  std::array<std::uint8_t, 8> buf{};
  EXPECT_EQ(s.read_some(buf, 20 * kMs).status, IoStatus::timeout);
  // The device goes away (the master closes): an end of stream.
  m.close();
  EXPECT_EQ(s.read_some(buf, 1000 * kMs).status, IoStatus::closed);
}

TEST(HalSerial, NonTtyGetsNoTermios) {
  // A FIFO stands in for a descriptor on which termios fails (ENOTTY), like
  // a raw RFCOMM socket: it opens and carries bytes all the same.
  const std::string path = ::testing::TempDir() + "sidestep-fifo-" + std::to_string(::getpid());
  ::unlink(path.c_str());
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  SerialStream s{kRealClock};
  ASSERT_TRUE(s.open(path.c_str(), 115200).ok());
  EXPECT_FALSE(s.is_tty());
  const int w = ::open(path.c_str(), O_WRONLY | O_NONBLOCK);
  ASSERT_GE(w, 0);
  FdStream writer(w, kRealClock);
  ASSERT_TRUE(writer.write_all(bytes_of("abc"), 100 * kMs).ok());
  EXPECT_EQ(read_exactly(s, 3, 1000 * kMs), "abc");
  ::unlink(path.c_str());
  SerialStream missing{kRealClock};
  EXPECT_FALSE(missing.open("/dev/does-not-exist-sidestep", 115200).ok());
  // An unsupported baud rate on a real tty is an error value.
  int master = -1, slave = -1;
  char name[128];
  ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
  SerialStream odd{kRealClock};
  EXPECT_EQ(odd.open(name, 12345).status, IoStatus::error);
  ::close(master);
  ::close(slave);
}

TEST(HalStream, SocketpairAsAdoptedStream) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
  FdStream a(sv[0], kRealClock), b(sv[1], kRealClock);
  ASSERT_TRUE(a.write_all(bytes_of("rfcomm"), 100 * kMs).ok());
  EXPECT_EQ(read_exactly(b, 6, 1000 * kMs), "rfcomm");
}

TEST(HalStream, ReadWritePathAllocatesNothing) {
  Loopback lo;
  ASSERT_TRUE(lo.up());
  TcpClient& c = lo.client;
  FdStream& server = lo.server;
  std::array<std::uint8_t, 64> buf{};
  const std::uint8_t msg[32] = {1, 2, 3};
  alloc_count_start();
  std::size_t got = 0;
  for (int i = 0; i < 100; ++i) {
    (void)server.write_all(msg, 100 * kMs);
    const auto r = c.read_some(buf, 100 * kMs);
    got += r.bytes;
    (void)c.read_some(buf, 0);  // a timeout path too
  }
  const auto n = alloc_count_stop();
  EXPECT_EQ(n, 0);
  EXPECT_GE(got, 32u * 90);
}

TEST(HalBackoff, DoublesToTheBoundAndResets) {
  Backoff b(100 * kMs, 1000 * kMs);
  EXPECT_EQ(b.next(), 100 * kMs);
  EXPECT_EQ(b.next(), 200 * kMs);
  EXPECT_EQ(b.next(), 400 * kMs);
  EXPECT_EQ(b.next(), 800 * kMs);
  EXPECT_EQ(b.next(), 1000 * kMs);
  EXPECT_EQ(b.next(), 1000 * kMs);
  b.reset();
  EXPECT_EQ(b.next(), 100 * kMs);
}

TEST(HalTcp, ReconnectWithBoundedBackoffOnTheCallersClock) {
  std::uint16_t port;
  {
    TcpListener l{kRealClock};
    ASSERT_TRUE(l.listen("127.0.0.1", 0).ok());
    port = l.port();
  }
  ManualClock clock;  // the test drives time
  TcpClient c(clock);
  Reconnector r(Backoff(100 * kMs, 400 * kMs));
  EXPECT_EQ(r.attempt(c, clock.now_ns(), 100 * kMs).status, IoStatus::not_open);  // no target yet
  c.set_target("127.0.0.1", port);
  r = Reconnector(Backoff(100 * kMs, 400 * kMs));
  // Nobody listens: each failed attempt pushes the next one out, 100, 200, 400, 400 ms.
  std::vector<std::int64_t> gaps;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(r.due(clock.now_ns()));
    EXPECT_EQ(r.attempt(c, clock.now_ns(), 100 * kMs).status, IoStatus::refused);
    gaps.push_back(r.next_attempt_ns() - clock.now_ns());
    // Not due before then: no attempt is made.
    clock.advance_ns(gaps.back() - 1);
    EXPECT_FALSE(r.due(clock.now_ns()));
    EXPECT_EQ(r.attempt(c, clock.now_ns(), 100 * kMs).status, IoStatus::timeout);
    clock.advance_ns(1);
  }
  EXPECT_EQ(gaps, (std::vector<std::int64_t>{100 * kMs, 200 * kMs, 400 * kMs, 400 * kMs}));
  // The device comes up on that port: the next due attempt connects.
  TcpListener l{kRealClock};
  ASSERT_TRUE(l.listen("127.0.0.1", port).ok());
  EXPECT_TRUE(r.attempt(c, clock.now_ns(), 1000 * kMs).ok());
  EXPECT_TRUE(c.is_open());
  // The connection fails later: closed, and the back-off continues until
  // the caller says the link proved good.
  r.failed(c, clock.now_ns());
  EXPECT_FALSE(c.is_open());
  EXPECT_EQ(r.next_attempt_ns() - clock.now_ns(), 400 * kMs);
  r.succeeded();
  r.failed(c, clock.now_ns());
  EXPECT_EQ(r.next_attempt_ns() - clock.now_ns(), 100 * kMs);
}

TEST(HalStreams, DeadlinesReadTheInjectedClock) {
  // On a ManualClock a read with an hour's timeout does not block: the
  // deadline is in the clock's time, which only its owner moves. What is
  // already there is read.
  ManualClock clock;
  Loopback lo;
  ASSERT_TRUE(lo.up());
  lo.client.set_clock(clock);
  std::uint8_t buf[16] = {1, 2, 3, 4};
  const MonotonicClock wall;
  const std::int64_t t0 = wall.now_ns();
  EXPECT_EQ(lo.client.read_some(buf, 3600'000 * kMs).status, IoStatus::timeout);
  EXPECT_LT(wall.now_ns() - t0, 100 * kMs);
  ASSERT_TRUE(lo.server.write_all(std::span<const std::uint8_t>(buf, 4), 100 * kMs).ok());
  IoResult r;
  const std::int64_t end = wall.now_ns() + 1000 * kMs;
  do {
    r = lo.client.read_some(buf, 3600'000 * kMs);
  } while (r.status == IoStatus::timeout && wall.now_ns() < end);
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.bytes, 4u);
  // On the monotonic clock the same timeout is a real wait.
  lo.client.set_clock(monotonic_clock());
  const std::int64_t t1 = wall.now_ns();
  EXPECT_EQ(lo.client.read_some(buf, 150 * kMs).status, IoStatus::timeout);
  EXPECT_GE(wall.now_ns() - t1, 150 * kMs);
}

TEST(HalStreams, CloseGracefullyOnANonSocketJustCloses) {
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  FdStream w(p[1], kRealClock);
  FdStream rd(p[0], kRealClock);
  w.close_gracefully(1000 * kMs);
  EXPECT_FALSE(w.is_open());
  std::uint8_t b;
  EXPECT_EQ(rd.read_some(std::span<std::uint8_t>(&b, 1), 100 * kMs).status, IoStatus::closed);
}

TEST(HalTcp, CloseGracefullyDeliversEverythingThenEndOfStream) {
  Loopback lo;
  ASSERT_TRUE(lo.up());
  TcpClient& c = lo.client;
  FdStream& server = lo.server;
  std::vector<std::uint8_t> big(200000, 0x5a);
  // The peer reads everything, then sees the end of the stream, and closes.
  std::thread peer([&] {
    std::size_t got = 0;
    std::array<std::uint8_t, 4096> buf{};
    for (;;) {
      const auto r = server.read_some(buf, 2000 * kMs);
      if (!r.ok()) {
        EXPECT_EQ(r.status, IoStatus::closed);
        break;
      }
      got += r.bytes;
    }
    EXPECT_EQ(got, big.size());
    server.close();
  });
  ASSERT_TRUE(c.write_all(big, 2000 * kMs).ok());
  const auto t0 = MonotonicClock{}.now_ns();
  c.close_gracefully(2000 * kMs);
  EXPECT_LT(MonotonicClock{}.now_ns() - t0, 1500 * kMs);  // returned on the peer's close, not the timeout
  EXPECT_FALSE(c.is_open());
  peer.join();
}
