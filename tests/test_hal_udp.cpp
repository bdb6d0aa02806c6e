// hal UDP over real sockets on loopback: a round trip, the peer port learnt
// from the first datagram, a wrong source dropped and counted, an oversize
// datagram counted and never handed out, a closed peer reported through
// ICMP, timeouts, and no heap use per datagram.
#include <gtest/gtest.h>

#include <array>
#include <cstring>

#include "sidestep/hal/alloc_counter.hpp"
#include "sidestep/hal/udp.hpp"

using namespace sidestep::hal;

namespace {
// The real clock, named: every hal object takes its clock explicitly.
const sidestep::hal::Clock& kRealClock = sidestep::hal::monotonic_clock();
constexpr std::int64_t kMs = 1'000'000;

std::span<const std::uint8_t> bytes_of(const char* s) {
  return {reinterpret_cast<const std::uint8_t*>(s), std::strlen(s)};
}

/// Opens `a` on a free loopback port, talking to `peer_port` (0: learn it).
void open_on_loopback(UdpLink& a, std::uint16_t peer_port) {
  UdpConfig c;
  c.local_address = "127.0.0.1";
  c.peer_address = "127.0.0.1";
  c.peer_port = peer_port;
  ASSERT_TRUE(a.open(c).ok());
  ASSERT_NE(a.local_port(), 0);
}
}  // namespace

TEST(HalUdp, RoundTripAndLearntPeerPort) {
  UdpLink robot{kRealClock}, client{kRealClock};
  open_on_loopback(client, 0);                   // FRI client: learns the controller's port
  open_on_loopback(robot, client.local_port());  // controller: sends to the client's port
  EXPECT_EQ(client.peer_port(), 0);
  EXPECT_EQ(client.send(bytes_of("early")).status, IoStatus::not_open);  // nobody to answer yet

  ASSERT_TRUE(robot.send(bytes_of("monitoring 1")).ok());
  std::array<std::uint8_t, 64> buf{};
  std::int64_t t = -1;
  const auto before = monotonic_clock().now_ns();
  auto r = client.receive(buf, 1000 * kMs, t);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(buf.data()), r.bytes), "monitoring 1");
  EXPECT_GE(t, before);  // the receive time comes from the link's clock
  EXPECT_EQ(client.peer_port(), robot.local_port());

  ASSERT_TRUE(client.send(bytes_of("command 1")).ok());
  r = robot.receive(buf, 1000 * kMs, t);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(buf.data()), r.bytes), "command 1");
  EXPECT_EQ(robot.stats().sent, 1u);
  EXPECT_EQ(robot.stats().received, 1u);
  EXPECT_EQ(client.stats().sent, 1u);
  EXPECT_EQ(client.stats().received, 1u);
}

TEST(HalUdp, WrongSourceIsDroppedAndCounted) {
  UdpLink robot{kRealClock}, client{kRealClock}, stranger{kRealClock};
  open_on_loopback(client, 0);
  open_on_loopback(robot, client.local_port());
  open_on_loopback(stranger, client.local_port());
  std::array<std::uint8_t, 64> buf{};
  std::int64_t t = 0;
  ASSERT_TRUE(robot.send(bytes_of("first")).ok());
  ASSERT_TRUE(client.receive(buf, 1000 * kMs, t).ok());  // the peer is now robot's port
  ASSERT_TRUE(stranger.send(bytes_of("not from the robot")).ok());
  ASSERT_TRUE(robot.send(bytes_of("second")).ok());
  const auto r = client.receive(buf, 1000 * kMs, t);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(buf.data()), r.bytes), "second");
  EXPECT_EQ(client.stats().wrong_source, 1u);
  EXPECT_EQ(client.stats().received, 2u);

  // A configured peer port: another port on the same host is a wrong source too.
  UdpLink fixed{kRealClock};
  open_on_loopback(fixed, robot.local_port());
  ASSERT_TRUE(stranger.send(bytes_of("x")).ok());  // stranger talks to client, not fixed
  UdpLink stranger2{kRealClock};
  open_on_loopback(stranger2, fixed.local_port());
  ASSERT_TRUE(stranger2.send(bytes_of("from elsewhere")).ok());
  EXPECT_EQ(fixed.receive(buf, 50 * kMs, t).status, IoStatus::timeout);
  EXPECT_EQ(fixed.stats().wrong_source, 1u);
  EXPECT_EQ(fixed.stats().received, 0u);
}

TEST(HalUdp, OversizeDatagramIsCountedAndNeverHandedOut) {
  UdpLink robot{kRealClock}, client{kRealClock};
  open_on_loopback(client, 0);
  open_on_loopback(robot, client.local_port());
  std::array<std::uint8_t, 1600> big{};
  big.fill(0xAB);
  ASSERT_TRUE(robot.send(big).ok());
  ASSERT_TRUE(robot.send(bytes_of("fits")).ok());
  std::array<std::uint8_t, 1500> buf{};
  std::int64_t t = 0;
  const auto r = client.receive(buf, 1000 * kMs, t);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r.bytes, 4u);
  EXPECT_EQ(std::memcmp(buf.data(), "fits", 4), 0);
  EXPECT_EQ(client.stats().oversize, 1u);
  EXPECT_EQ(client.stats().received, 1u);
  // Exactly the buffer's size is not oversize.
  std::array<std::uint8_t, 1500> exact{};
  ASSERT_TRUE(robot.send(exact).ok());
  EXPECT_EQ(client.receive(buf, 1000 * kMs, t).bytes, 1500u);
  EXPECT_EQ(client.stats().oversize, 1u);
}

TEST(HalUdp, ClosedPeerIsReportedAsRefused) {
  UdpLink robot{kRealClock}, client{kRealClock};
  open_on_loopback(client, 0);
  open_on_loopback(robot, client.local_port());
  std::array<std::uint8_t, 64> buf{};
  std::int64_t t = 0;
  ASSERT_TRUE(robot.send(bytes_of("hello")).ok());
  ASSERT_TRUE(client.receive(buf, 1000 * kMs, t).ok());
  robot.close();  // the controller's port closes: the kernel answers with ICMP port unreachable
  ASSERT_TRUE(client.send(bytes_of("command")).ok());
  IoResult r = client.receive(buf, 1000 * kMs, t);
  EXPECT_EQ(r.status, IoStatus::refused);
  EXPECT_EQ(client.stats().peer_errors, 1u);
  // The error is taken off the queue: the next receive waits and times out.
  r = client.receive(buf, 20 * kMs, t);
  EXPECT_EQ(r.status, IoStatus::timeout);
}

TEST(HalUdp, TimeoutsOnRealAndManualClocks) {
  UdpLink client{kRealClock};
  open_on_loopback(client, 0);
  std::array<std::uint8_t, 64> buf{};
  std::int64_t t = 0;
  const auto t0 = monotonic_clock().now_ns();
  EXPECT_EQ(client.receive(buf, 30 * kMs, t).status, IoStatus::timeout);
  const auto waited = monotonic_clock().now_ns() - t0;
  EXPECT_GE(waited, 29 * kMs);
  EXPECT_LT(waited, 500 * kMs);
  EXPECT_EQ(client.receive(buf, 0, t).status, IoStatus::timeout);

  // On a clock nobody moves, a receive never blocks, and the time stamp is that clock's.
  ManualClock manual;
  manual.set_ns(42'000);
  UdpLink a(manual), b(kRealClock);
  open_on_loopback(a, 0);
  open_on_loopback(b, a.local_port());
  const auto m0 = monotonic_clock().now_ns();
  EXPECT_EQ(a.receive(buf, 10'000 * kMs, t).status, IoStatus::timeout);
  EXPECT_LT(monotonic_clock().now_ns() - m0, 500 * kMs);
  ASSERT_TRUE(b.send(bytes_of("x")).ok());
  IoResult r{IoStatus::timeout, 0, 0};
  for (int i = 0; i < 1000 && r.status == IoStatus::timeout; ++i)
    r = a.receive(buf, 0, t);  // the loopback delivers within microseconds
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(t, 42'000);
}

TEST(HalUdp, BadAddressesAndClosedLink) {
  UdpLink a{kRealClock};
  UdpConfig c;
  c.local_address = "localhost";  // names are not resolved: numeric IPv4 only
  EXPECT_EQ(a.open(c).status, IoStatus::unreachable);
  c.local_address = "127.0.0.1";
  c.peer_address = "172.31.1.300";
  EXPECT_EQ(a.open(c).status, IoStatus::unreachable);
  std::array<std::uint8_t, 8> buf{};
  std::int64_t t = 0;
  EXPECT_EQ(a.receive(buf, 0, t).status, IoStatus::not_open);
  EXPECT_EQ(a.send(buf).status, IoStatus::not_open);
  UdpLink b{kRealClock};
  open_on_loopback(b, 0);
  c.peer_address = "127.0.0.1";
  c.local_port = b.local_port();  // taken
  EXPECT_EQ(a.open(c).status, IoStatus::error);
}

TEST(HalUdp, NoHeapPerDatagram) {
  UdpLink robot{kRealClock}, client{kRealClock};
  open_on_loopback(client, 0);
  open_on_loopback(robot, client.local_port());
  std::array<std::uint8_t, 256> buf{};
  std::int64_t t = 0;
  ASSERT_TRUE(robot.send(bytes_of("warm-up")).ok());
  ASSERT_TRUE(client.receive(buf, 1000 * kMs, t).ok());
  alloc_count_start();
  int ok = 0;
  for (int i = 0; i < 200; ++i) {
    ok += robot.send(bytes_of("monitoring")).ok();
    ok += client.receive(buf, 1000 * kMs, t).ok();
    ok += client.send(bytes_of("command")).ok();
    ok += robot.receive(buf, 1000 * kMs, t).ok();
  }
  const auto n = alloc_count_stop();
  EXPECT_EQ(ok, 800);
  EXPECT_EQ(n, 0);
}
