// SocketCanBus on a real kernel CAN stack (can, can-raw, vcan): run inside
// a small VM by tests/vm/socketcan_vm.sh, since this workstation's kernel
// has no AF_CAN. Frames of every kind between two sockets, filters,
// deadlines, error frames and the bus state, kernel-side drops counted,
// no heap per frame, and can-utils as an independent peer: frames that
// `cansend` injects reach our reader, frames we write appear in `candump`'s
// output byte for byte (against hand-written can-utils lines), and its
// output parses back through our log reader.
//
// Outside the VM (no AF_CAN, or no vcan0) these tests skip with the reason;
// the one that runs everywhere checks that opening is an error value.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <linux/can.h>
#include <net/if.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <memory>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "sidestep/hal/alloc_counter.hpp"
#include "technaid_can/emulator/emulator.hpp"
#include "xsens_mti_can/emulator/emulator.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/can_log.hpp"
#include "support/can_frames.hpp"

extern char** environ;

using namespace sidestep::hal;

namespace {
// The real clock, named: every hal object takes its clock explicitly.
const sidestep::hal::Clock& kRealClock = sidestep::hal::monotonic_clock();

constexpr std::int64_t kMs = 1'000'000;
const char* const kIface = "vcan0";

bool kernel_has_can() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

#define REQUIRE_VCAN()                                                                       \
  do {                                                                                       \
    if (!kernel_has_can()) GTEST_SKIP() << "this kernel has no AF_CAN: runs in the VM test"; \
    SocketCanBus probe{kRealClock};                                                          \
    if (!probe.open(kIface).ok()) GTEST_SKIP() << "no " << kIface << " here";                \
  } while (0)

using sidestep::test::same_can_frame;
CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes, bool extended = false) {
  return sidestep::test::can_frame(id, bytes, extended);
}

/// The frames of the peer checks and their can-utils text (written by hand
/// from can-utils' format, not by our formatter). The kernel marks every
/// CAN FD frame with CANFD_FDF (4), and candump prints it in the flags
/// nibble: `##4` plain, `##5` with the bit-rate switch.
struct Sample {
  CanFrame frame;
  const char* text;
};
std::vector<Sample> samples() {
  std::vector<Sample> s;
  s.push_back({frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF}), "123#DEADBEEF"});
  s.push_back({frame(0x704, {0x7F}), "704#7F"});
  s.push_back({frame(0x000, {}), "000#"});
  s.push_back({frame(0x1ABCDEF0, {0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08}, true), "1ABCDEF0#0102030405060708"});
  CanFrame r = frame(0x705, {});
  r.remote = true;
  s.push_back({r, "705#R"});
  CanFrame fd = frame(0x456, {});
  fd.fd = true;
  fd.size = 12;
  for (std::uint8_t i = 0; i < 12; ++i) fd.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  s.push_back({fd, "456##4A0A1A2A3A4A5A6A7A8A9AAAB"});
  CanFrame brs = frame(0x00000457, {0x11, 0x22}, true);
  brs.fd = true;
  brs.brs = true;
  s.push_back({brs, "00000457##51122"});
  return s;
}

/// Spawns `argv` with stdout to a pipe (out_fd), or to /dev/null.
pid_t spawn(const std::vector<std::string>& args, int* out_fd) {
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  int p[2] = {-1, -1};
  if (out_fd != nullptr) {
    if (::pipe(p) != 0) return -1;
    posix_spawn_file_actions_adddup2(&actions, p[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, p[0]);
  }
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (out_fd != nullptr) {
    ::close(p[1]);
    *out_fd = p[0];
  }
  return rc == 0 ? pid : -1;
}

bool on_path(const char* tool) {
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/bin:/usr/bin";
  for (std::size_t b = 0; b <= dirs.size();) {
    const std::size_t e = std::min(dirs.find(':', b), dirs.size());
    if (::access((dirs.substr(b, e - b) + "/" + tool).c_str(), X_OK) == 0) return true;
    b = e + 1;
  }
  return false;
}

/// candump -L on vcan0 as a witness: started, and listening once a marker
/// frame `writer` sends shows up in its output; `text` is what it printed
/// since (late markers included).
class Candump {
 public:
  explicit Candump(CanBus& writer) {
    pid_ = spawn({"candump", "-L", kIface}, &out_);
    if (pid_ <= 0) return;
    pipe_ = std::make_unique<FdStream>(out_, kRealClock);
    for (int i = 0; i < 100 && text.find("7FF#") == std::string::npos; ++i) {
      if (!writer.write(frame(0x7FF, {}), 100 * kMs).ok()) return;
      read(50 * kMs);
    }
    listening_ = text.find("7FF#") != std::string::npos;
    text.clear();
  }
  ~Candump() { stop(); }
  Candump(const Candump&) = delete;
  Candump& operator=(const Candump&) = delete;
  [[nodiscard]] bool listening() const { return listening_; }
  void read(std::int64_t timeout_ns) {
    std::array<std::uint8_t, 65536> buf{};
    const IoResult r = pipe_->read_some(buf, timeout_ns);
    if (r.ok()) text.append(reinterpret_cast<const char*>(buf.data()), r.bytes);
  }
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  std::string text;

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  std::unique_ptr<FdStream> pipe_;
  bool listening_ = false;
};

/// Runs sidestep-imu with `args` to its end (at most 20 s), its stdout
/// collected; the exit status, or -1 if it did not exit normally.
int run_imu_tool(const std::vector<std::string>& args, std::string& text) {
  std::vector<std::string> argv{"sidestep-imu"};
  argv.insert(argv.end(), args.begin(), args.end());
  int out = -1;
  const pid_t pid = spawn(argv, &out);
  if (pid <= 0) return -1;
  FdStream pipe(out, kRealClock);
  MonotonicClock clock;
  const std::int64_t start = clock.now_ns();
  while (clock.now_ns() - start < 20'000 * kMs) {
    std::array<std::uint8_t, 4096> buf{};
    const IoResult r = pipe.read_some(buf, 100 * kMs);
    if (r.ok()) text.append(reinterpret_cast<const char*>(buf.data()), r.bytes);
    if (r.status == IoStatus::closed) break;
  }
  int status = -1;
  if (::waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

}  // namespace

TEST(SocketCan, OpeningIsAnErrorValueWithoutCanOrInterface) {
  SocketCanBus bus{kRealClock};
  CanFrame f;
  EXPECT_EQ(bus.read(f, 0).status, IoStatus::not_open);
  EXPECT_EQ(bus.write(frame(0x1, {}), 0).status, IoStatus::not_open);
  const IoResult r = bus.open("nosuchcan7");
  EXPECT_FALSE(r.ok());
  if (kernel_has_can()) {
    EXPECT_EQ(r.status, IoStatus::unreachable);
    EXPECT_EQ(r.sys_errno, ENODEV);
  } else {
    EXPECT_EQ(r.status, IoStatus::error);
    EXPECT_EQ(r.sys_errno, EAFNOSUPPORT);
  }
  EXPECT_EQ(bus.open("an-interface-name-far-too-long").status, IoStatus::unreachable);
  EXPECT_FALSE(bus.is_open());
}

TEST(SocketCan, EveryFrameKindBetweenTwoSockets) {
  REQUIRE_VCAN();
  SocketCanBus a{kRealClock}, b{kRealClock};
  ASSERT_TRUE(a.open(kIface).ok());
  ASSERT_TRUE(b.open(kIface).ok());
  EXPECT_TRUE(a.fd_enabled()) << "the VM sets vcan0's MTU to 72 (CAN FD)";
  for (const Sample& s : samples()) {
    const std::int64_t t0 = monotonic_clock().now_ns();
    ASSERT_TRUE(a.write(s.frame, 100 * kMs).ok()) << s.text;
    CanFrame got;
    ASSERT_TRUE(b.read(got, 1000 * kMs).ok()) << s.text;
    EXPECT_TRUE(same_can_frame(got, s.frame)) << s.text;
    EXPECT_GE(got.t_ns, t0);
    EXPECT_LE(got.t_ns, monotonic_clock().now_ns());
    EXPECT_EQ(a.read(got, 0).status, IoStatus::timeout) << "the writer does not receive its own frame";
  }
  EXPECT_EQ(a.stats().sent, samples().size());
  EXPECT_EQ(b.stats().received, samples().size());
  CanFrame bad = frame(0x123, {});
  bad.size = 9;
  const IoResult r = a.write(bad, 0);
  EXPECT_EQ(r.status, IoStatus::error);
  EXPECT_EQ(r.sys_errno, EINVAL);
  EXPECT_EQ(a.stats().rejected, 1U);
}

TEST(SocketCan, TheReceiveTimeIsWhenTheKernelTookTheFrameNotWhenItWasRead) {
  REQUIRE_VCAN();
  SocketCanBus a{kRealClock}, b{kRealClock};
  ASSERT_TRUE(a.open(kIface).ok());
  ASSERT_TRUE(b.open(kIface).ok());
  const std::int64_t t0 = monotonic_clock().now_ns();
  ASSERT_TRUE(a.write(frame(0x211, {1, 2}), 100 * kMs).ok());
  const std::int64_t t1 = monotonic_clock().now_ns();
  monotonic_clock().sleep_until_ns(t1 + 60 * kMs);  // a reader that was late
  CanFrame got;
  ASSERT_TRUE(b.read(got, 1000 * kMs).ok());
  const std::int64_t t2 = monotonic_clock().now_ns();
  EXPECT_GE(got.t_ns, t0 - kMs);  // the wall and monotonic clocks read a moment apart
  EXPECT_LE(got.t_ns, t1 + kMs);
  EXPECT_GE(t2 - got.t_ns, 55 * kMs);
}

TEST(SocketCan, KernelFiltersAndDeadlines) {
  REQUIRE_VCAN();
  SocketCanBus a{kRealClock}, b{kRealClock};
  ASSERT_TRUE(a.open(kIface).ok());
  ASSERT_TRUE(b.open(kIface).ok());
  const CanFilter filters[] = {{0x580, 0x780, false, false}, {0x1ABCDEF0, 0x1FFFFFFF, true, false}};
  ASSERT_TRUE(b.set_filters(filters).ok());
  for (const CanFrame& f : {frame(0x584, {1}), frame(0x604, {2}), frame(0x5FF, {3}), frame(0x584, {4}, true),
                            frame(0x1ABCDEF0, {5}, true)}) {
    ASSERT_TRUE(a.write(f, 100 * kMs).ok());
  }
  CanFrame got;
  std::vector<std::uint8_t> seen;
  while (b.read(got, 50 * kMs).ok()) seen.push_back(got.data[0]);
  EXPECT_EQ(seen, (std::vector<std::uint8_t>{1, 3, 5}));
  const CanFilter not_584[] = {{0x584, 0x7FF, false, true}};
  ASSERT_TRUE(b.set_filters(not_584).ok());
  ASSERT_TRUE(a.write(frame(0x584, {6}), 100 * kMs).ok());
  ASSERT_TRUE(a.write(frame(0x585, {7}), 100 * kMs).ok());
  ASSERT_TRUE(b.read(got, 500 * kMs).ok());
  EXPECT_EQ(got.data[0], 7);
  ASSERT_TRUE(b.set_filters({}).ok());

  const std::int64_t t0 = monotonic_clock().now_ns();
  EXPECT_EQ(b.read(got, 30 * kMs).status, IoStatus::timeout);
  EXPECT_GE(monotonic_clock().now_ns() - t0, 30 * kMs);
  ManualClock manual;
  SocketCanBus m(manual);
  ASSERT_TRUE(m.open(kIface).ok());
  const std::int64_t t1 = monotonic_clock().now_ns();
  EXPECT_EQ(m.read(got, 10'000 * kMs).status, IoStatus::timeout);  // the deadline is in the manual clock's time
  EXPECT_LT(monotonic_clock().now_ns() - t1, 1000 * kMs);
  std::thread writer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    (void)a.write(frame(0x701, {0x05}), 100 * kMs);
  });
  ASSERT_TRUE(b.read(got, 5000 * kMs).ok());
  writer.join();
  EXPECT_EQ(got.id, 0x701U);
}

TEST(SocketCan, ErrorFramesSetTheBusState) {
  REQUIRE_VCAN();
  SocketCanBus b{kRealClock};
  ASSERT_TRUE(b.open(kIface).ok());
  // vcan has no controller to report errors: a raw socket sends the error
  // frames a controller would (our own write refuses them), and the kernel
  // delivers them to sockets that asked for errors (CAN_RAW_ERR_FILTER).
  const int raw = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  ASSERT_GE(raw, 0);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(if_nametoindex(kIface));
  ASSERT_EQ(::bind(raw, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  auto send_error = [&](std::uint32_t classes, std::uint8_t controller) {
    can_frame k{};
    k.can_id = CAN_ERR_FLAG | classes;
    k.len = 8;
    k.data[1] = controller;
    return ::send(raw, &k, sizeof k, 0) == static_cast<ssize_t>(sizeof k);
  };
  ASSERT_TRUE(send_error(can_err::controller, can_err::controller_tx_warning));
  ASSERT_TRUE(send_error(can_err::controller, can_err::controller_tx_passive));
  ASSERT_TRUE(send_error(can_err::bus_off, 0));
  CanFrame got;
  ASSERT_TRUE(b.read(got, 1000 * kMs).ok());
  EXPECT_TRUE(got.error);
  EXPECT_EQ(b.state(), BusState::warning);
  ASSERT_TRUE(b.read(got, 1000 * kMs).ok());
  EXPECT_EQ(b.state(), BusState::passive);
  ASSERT_TRUE(b.read(got, 1000 * kMs).ok());
  EXPECT_EQ(b.state(), BusState::bus_off);
  EXPECT_EQ(got.id, can_err::bus_off);
  ASSERT_TRUE(send_error(can_err::restarted, 0));
  ASSERT_TRUE(b.read(got, 1000 * kMs).ok());
  EXPECT_EQ(b.state(), BusState::active);
  EXPECT_EQ(b.stats().error_frames, 4U);
  EXPECT_EQ(b.stats().bus_off, 1U);
  EXPECT_EQ(b.stats().received, 0U);
  ::close(raw);
}

TEST(SocketCan, KernelDropsAreCountedAndNothingAllocates) {
  REQUIRE_VCAN();
  SocketCanBus a{kRealClock}, b{kRealClock};
  ASSERT_TRUE(a.open(kIface).ok());
  ASSERT_TRUE(b.open(kIface).ok());
  constexpr int kFrames = 3000;  // far more than a socket's receive queue holds
  alloc_count_start();
  for (int i = 0; i < kFrames; ++i) {
    ASSERT_TRUE(
        a.write(frame(0x200, {static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(i >> 8)}), 1000 * kMs).ok());
  }
  CanFrame got;
  std::uint64_t n = 0;
  int last = -1;
  bool ordered = true;
  while (b.read(got, 100 * kMs).ok()) {
    const int v = got.data[0] | (got.data[1] << 8);
    ordered = ordered && v > last;
    last = v;
    ++n;
  }
  EXPECT_EQ(alloc_count_stop(), 0);
  EXPECT_TRUE(ordered);
  EXPECT_LT(n, static_cast<std::uint64_t>(kFrames)) << "the receive queue should have overflowed";
  // The kernel reports its drop count with the next frame it queues
  // (SO_RXQ_OVFL): the frames already queued predate the drops.
  ASSERT_TRUE(a.write(frame(0x201, {}), 1000 * kMs).ok());
  ASSERT_TRUE(b.read(got, 1000 * kMs).ok());
  EXPECT_EQ(got.id, 0x201U);
  EXPECT_GT(b.stats().dropped, 0U);
  EXPECT_EQ(n + b.stats().dropped, static_cast<std::uint64_t>(kFrames));
  std::printf("kernel drops: %llu of %d frames counted through SO_RXQ_OVFL\n",
              static_cast<unsigned long long>(b.stats().dropped), kFrames);
}

TEST(SocketCanPeer, CansendFramesReachOurReader) {
  REQUIRE_VCAN();
  if (!on_path("cansend")) GTEST_SKIP() << "can-utils' cansend is not on PATH";
  SocketCanBus b{kRealClock};
  ASSERT_TRUE(b.open(kIface).ok());
  for (const Sample& s : samples()) {
    const pid_t pid = spawn({"cansend", kIface, s.text}, nullptr);
    ASSERT_GT(pid, 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << s.text;
    CanFrame got;
    ASSERT_TRUE(b.read(got, 2000 * kMs).ok()) << s.text;
    EXPECT_TRUE(same_can_frame(got, s.frame)) << s.text;
  }
}

TEST(SocketCanPeer, OurFramesAppearInCandumpByteForByte) {
  REQUIRE_VCAN();
  if (!on_path("candump")) GTEST_SKIP() << "can-utils' candump is not on PATH";
  SocketCanBus a{kRealClock};
  ASSERT_TRUE(a.open(kIface).ok());
  Candump dump(a);
  ASSERT_TRUE(dump.listening()) << "candump never started";
  std::string& text = dump.text;
  const std::vector<Sample> s = samples();
  for (const Sample& x : s) ASSERT_TRUE(a.write(x.frame, 100 * kMs).ok());
  for (int i = 0; i < 100 && std::count(text.begin(), text.end(), '\n') < static_cast<long>(s.size()); ++i) {
    dump.read(50 * kMs);
  }
  dump.stop();
  std::vector<std::string> lines;
  for (std::size_t b = 0, e; (e = text.find('\n', b)) != std::string::npos; b = e + 1) {
    const std::string line = text.substr(b, e - b);
    if (line.find(" 7FF#") == std::string::npos) lines.push_back(line);  // late markers
  }
  ASSERT_EQ(lines.size(), s.size()) << text;
  for (std::size_t i = 0; i < s.size(); ++i) {
    // After the time stamp: the interface and the frame, exactly.
    const std::string tail = lines[i].substr(lines[i].find(") ") + 2);
    EXPECT_EQ(tail, std::string(kIface) + " " + s[i].text);
    // candump's own line through our log parser gives the frame back.
    CanLogRecord rec;
    ASSERT_EQ(parse_candump_line(lines[i], rec), CanLogError::ok) << lines[i];
    EXPECT_TRUE(same_can_frame(rec.frame, s[i].frame)) << lines[i];
    // And our writer's line matches candump's after the time stamp.
    CanLogRecord ours{s[i].frame, {}};
    std::snprintf(ours.interface_name.data(), ours.interface_name.size(), "%s", kIface);
    std::array<char, kCanLogLineMax> buf{};
    const std::size_t n = format_candump_line(ours, buf);
    const std::string mine(buf.data(), n);
    EXPECT_EQ(mine.substr(mine.find(") ") + 2), tail + "\n");
  }
}

// The Tech-IMU session and its device emulator on two sockets of the real
// kernel's vcan0 (the emulator in its own thread, both on the monotonic
// clock), with candump as an independent witness of the session's frames.
TEST(SocketCanDevices, TechImuSuitOverVcan) {
  REQUIRE_VCAN();
  if (!on_path("candump")) GTEST_SKIP() << "can-utils' candump is not on PATH";
  namespace tc = sidestep::drivers::technaid_can;
  MonotonicClock clock;
  SocketCanBus host(clock), device(clock);
  ASSERT_TRUE(host.open(kIface).ok());
  ASSERT_TRUE(device.open(kIface).ok());
  Candump dump(host);
  ASSERT_TRUE(dump.listening()) << "candump never started";
  CanFrame drain;
  while (device.read(drain, 0).ok()) {
  }

  tc::SessionConfig sc;
  tc::EmulatorConfig ec;
  for (int i = 0; i < 5; ++i) {
    sc.imus[std::size_t(i)] = tc::ImuConfig{std::uint8_t(i + 1), tc::Code::quaternion};
    ec.imus[std::size_t(i)].nid = std::uint8_t(i + 1);
  }
  sc.imu_count = ec.imu_count = 5;
  sc.calibration_ns = ec.calibration_ns = 300 * kMs;
  sc.poll_period_ns = 20 * kMs;  // a TCG-emulated VM is slow; the defaults are 10 and 8 ms
  sc.reply_window_ns = 15 * kMs;
  tc::Emulator emulator(ec, device, clock);
  for (std::size_t i = 0; i < 5; ++i) emulator.set_quaternion(i, {0.F, 0.6F, 0.F, 0.8F});
  std::atomic<bool> stop{false};
  std::thread imus([&] {
    while (!stop) emulator.poll(5 * kMs);
  });
  tc::Session session(sc, host, clock);
  std::size_t samples = 0, exact = 0;
  std::int64_t streaming_at = -1;
  const std::int64_t start = clock.now_ns();
  while (clock.now_ns() - start < 4000 * kMs && (streaming_at < 0 || clock.now_ns() - streaming_at < 1000 * kMs)) {
    const tc::Event e = session.poll(5 * kMs);
    if (e == tc::Event::streaming) streaming_at = clock.now_ns();
    if (e == tc::Event::sample) {
      ++samples;
      const std::array<float, 4> want{0.F, 0.6F, 0.F, 0.8F};
      exact += std::memcmp(session.sample().m.quaternion_xyzw.data(), want.data(), 16) == 0;
    }
  }
  stop = true;
  imus.join();
  for (int i = 0; i < 20; ++i) dump.read(20 * kMs);
  dump.stop();
  const std::string& text = dump.text;
  ASSERT_GE(streaming_at, 0) << tc::to_string(session.state());
  // 1 s at 50 Hz, five IMUs: 250 samples, less what a slow (emulated, loaded) VM makes late.
  EXPECT_GE(samples, 150U);
  EXPECT_EQ(exact, samples);
  const tc::SessionStats& st = session.stats();
  EXPECT_EQ(st.checks_sent, 1U);
  EXPECT_EQ(st.bad_values + st.overflow_frames + st.other_frames + st.write_failures, 0U);
  EXPECT_EQ(emulator.stats().bad_frames, 0U);
  for (std::size_t i = 0; i < 5; ++i) EXPECT_TRUE(session.imu(i).present);
  // candump saw our frames as protocols.md spells them: the check to the
  // broadcast id, `s` and `A` to each IMU, the polls with no data; and the
  // IMUs' answers on NID + 16 as little-endian float32 x, y | z, w
  // (0.6 = 3F19999A, 0.8 = 3F4CCCCD).
  for (const char* line :
       {" vcan0 03F#63\n", " vcan0 001#73\n", " vcan0 005#73\n", " vcan0 001#41\n", " vcan0 005#41\n", " vcan0 03F#\n",
        " vcan0 011#000000009A99193F\n", " vcan0 015#00000000CDCC4C3F\n"}) {
    EXPECT_NE(text.find(line), std::string::npos) << line;
  }
  std::printf("Tech-IMU over vcan0: %zu samples in 1 s of streaming, %llu polls, %llu late frames, %llu no reply\n",
              samples, static_cast<unsigned long long>(st.polls_sent), static_cast<unsigned long long>(st.late_frames),
              static_cast<unsigned long long>(st.no_reply));
}

// The commissioning tool as a process on vcan0 against the emulator (in
// the VM the harness puts a static sidestep-imu on PATH): it reports the
// IMUs that answer, calibrates, polls, prints JSON lines and exits 0.
TEST(SocketCanDevices, ImuToolReadsTechImusOverVcan) {
  REQUIRE_VCAN();
  if (!on_path("sidestep-imu")) GTEST_SKIP() << "sidestep-imu is not on PATH";
  namespace tc = sidestep::drivers::technaid_can;
  MonotonicClock clock;
  SocketCanBus device(clock);
  ASSERT_TRUE(device.open(kIface).ok());
  tc::EmulatorConfig ec;
  for (int i = 0; i < 3; ++i) ec.imus[std::size_t(i)].nid = std::uint8_t(i + 1);
  ec.imu_count = 3;
  ec.calibration_ns = 300 * kMs;
  tc::Emulator emulator(ec, device, clock);
  for (std::size_t i = 0; i < 3; ++i) emulator.set_quaternion(i, {0.F, 0.6F, 0.F, 0.8F});
  std::atomic<bool> stop{false};
  std::thread imus([&] {
    while (!stop) emulator.poll(5 * kMs);
  });
  std::string text;
  const int status = run_imu_tool({"can:vcan0", "--device", "technaid", "--nid", "1,2,3,9", "--calibration", "0.3",
                                   "--count", "30", "--json", "--timeout", "3"},
                                  text);
  stop = true;
  imus.join();
  EXPECT_EQ(status, 0) << text;
  std::size_t lines = 0;
  for (std::size_t b = 0, e; (e = text.find('\n', b)) != std::string::npos; b = e + 1) {
    const nlohmann::json j = nlohmann::json::parse(text.substr(b, e - b));
    const int nid = j.at("sensor").get<int>();
    EXPECT_TRUE(nid >= 1 && nid <= 3) << nid;  // 9 never answers
    const std::vector<double> q = j.at("quaternion").get<std::vector<double>>();
    ASSERT_EQ(q.size(), 4U);
    EXPECT_EQ(q[0], double(0.8F));  // [w, x, y, z]
    EXPECT_EQ(q[1], 0.0);
    EXPECT_EQ(q[2], double(0.6F));
    EXPECT_EQ(q[3], 0.0);
    ++lines;
  }
  EXPECT_EQ(lines, 30U);
}

// The MTi-600 CAN output on vcan0: the emulator sends, the commissioning
// tool listens as a process and prints the samples as JSON lines.
TEST(SocketCanDevices, ImuToolReadsAnMtiOverVcan) {
  REQUIRE_VCAN();
  if (!on_path("sidestep-imu")) GTEST_SKIP() << "sidestep-imu is not on PATH";
  namespace mc = sidestep::drivers::xsens_mti_can;
  MonotonicClock clock;
  SocketCanBus device(clock);
  ASSERT_TRUE(device.open(kIface).ok());
  mc::Emulator emulator(mc::EmulatorConfig{}, device, clock);
  const std::array<double, 4> q{0.8, 0.0, 0.6, 0.0};
  emulator.set_quaternion(q);
  std::atomic<bool> stop{false};
  std::thread mti([&] {
    while (!stop) {
      emulator.poll();
      clock.sleep_until_ns(clock.now_ns() + kMs);
    }
  });
  std::string text;
  const int status =
      run_imu_tool({"can:vcan0", "--device", "mti-can", "--count", "20", "--json", "--timeout", "3"}, text);
  stop = true;
  mti.join();
  EXPECT_EQ(status, 0) << text;
  const auto raw = mc::Emulator::raw_quaternion(q);
  std::size_t lines = 0;
  std::uint32_t last_time = 0;
  for (std::size_t b = 0, e; (e = text.find('\n', b)) != std::string::npos; b = e + 1) {
    const nlohmann::json j = nlohmann::json::parse(text.substr(b, e - b));
    const std::vector<double> got = j.at("quaternion").get<std::vector<double>>();
    ASSERT_EQ(got.size(), 4U);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(got[std::size_t(k)], raw[std::size_t(k)] / 32768.0);
    EXPECT_EQ(j.at("status").get<std::uint32_t>(), 3U);
    const std::uint32_t t = j.at("sample_time_us").get<std::uint32_t>();
    if (lines > 0) {
      EXPECT_EQ(t - last_time, 10'000U);
    }
    last_time = t;
    ++lines;
  }
  EXPECT_EQ(lines, 20U);
}
