// sidestep-imu, the IMU commissioning tool, run as a process against the
// MTi emulator on the master side of a real pty: its JSON keys and values,
// corrupted frames never printed but counted on stderr, and clear non-zero
// exits (no such port, a device that rejects the configuration, a silent
// device).
#include <gtest/gtest.h>
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/tool_run.hpp"
#include "polhemus_liberty/emulator/emulator.hpp"
#include "xsens_xbus/emulator/emulator.hpp"

using namespace sidestep;
using namespace sidestep::drivers::xsens_xbus;

namespace {

using sidestep::test::ToolRun;
ToolRun run_tool(const std::string& args) { return sidestep::test::run_tool(SIDESTEP_IMU_TOOL, args); }

/// An emulated device (an MTi, a Liberty) on a pty, polled in its own
/// thread on the real clock.
template <class Emu, class Config>
class PtyDevice {
 public:
  explicit PtyDevice(const Config& cfg, bool answer = true) {
    int slave = -1;
    EXPECT_EQ(openpty(&master_, &slave, name_, nullptr, nullptr), 0);
    // Keep the slave open so the master never reads a hang-up between tool runs.
    slave_ = slave;
    stream_ = std::make_unique<hal::FdStream>(master_, hal::monotonic_clock());
    emulator_ = std::make_unique<Emu>(cfg, *stream_, hal::monotonic_clock());
    thread_ = std::thread([this, answer] {
      std::array<std::uint8_t, 256> sink{};
      while (!stop_) {
        if (answer) {
          emulator_->poll(1'000'000);
        } else {
          (void)stream_->read_some(sink, 1'000'000);  // a device that hears and never answers
        }
      }
    });
  }
  ~PtyDevice() {
    stop_ = true;
    thread_.join();
    ::close(slave_);
  }
  [[nodiscard]] const char* path() const { return name_; }
  [[nodiscard]] Emu& emulator() { return *emulator_; }

 private:
  int master_ = -1, slave_ = -1;
  char name_[128]{};
  std::unique_ptr<hal::FdStream> stream_;
  std::unique_ptr<Emu> emulator_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};
using Device = PtyDevice<Emulator, EmulatorConfig>;
namespace liberty = sidestep::drivers::polhemus_liberty;
using LibertyDevice = PtyDevice<liberty::Emulator, liberty::EmulatorConfig>;

}  // namespace

TEST(ImuTool, JsonLinesAndCorruptFramesCounted) {
  EmulatorConfig cfg;
  cfg.corrupt_every = 5;
  Device dev(cfg);
  const ToolRun r = run_tool(std::string(dev.path()) + " --device xbus --count 20 --json --rate 200");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 20U) << r.err;
  long last = -1;
  double last_t = -1;
  for (const std::string& line : r.lines) {
    const nlohmann::json j = nlohmann::json::parse(line);
    EXPECT_EQ(j["sensor"], "037003F8");
    ASSERT_TRUE(j["packet_counter"].is_number());
    const long c = j["packet_counter"];
    EXPECT_NE(c % 5, 0) << "a corrupted frame was printed";
    EXPECT_GT(c, last);
    last = c;
    EXPECT_TRUE(j["sample_time_fine"].is_number());
    EXPECT_GE(j["t_s"].get<double>(), last_t);
    last_t = j["t_s"];
    ASSERT_EQ(j["quaternion"].size(), 4U);
    EXPECT_EQ(j["quaternion"][0], 1.0);  // the emulator's default: identity
    EXPECT_EQ(j["status"], 3);
  }
  // The 20 lines span about 25 counter values: 4 or 5 of them corrupted.
  EXPECT_NE(r.err.find("checksum errors"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(" 0 checksum errors"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("20 samples"), std::string::npos) << r.err;
}

TEST(ImuTool, TextLines) {
  Device dev(EmulatorConfig{});
  const ToolRun r = run_tool(std::string(dev.path()) + " --count 3");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 3U);
  EXPECT_NE(r.lines[0].find("037003F8"), std::string::npos);
  EXPECT_NE(r.lines[0].find("q (+1.000000"), std::string::npos) << r.lines[0];
}

TEST(ImuTool, ClearExits) {
  EXPECT_EQ(run_tool("/dev/nonexistent-imu --count 1").status, 2);
  EXPECT_EQ(run_tool("--count 1").status != 0, true);  // no port: usage
  {
    const ToolRun r = run_tool("/dev/null --device technaid");  // a CAN device on a serial port
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("can:IFACE"), std::string::npos) << r.err;
  }
  {
    const ToolRun r = run_tool("/dev/null --device mti-can");  // a CAN device on a serial port
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("can:IFACE"), std::string::npos) << r.err;
  }
  {
    const ToolRun r = run_tool("can:sidestep-none0 --device mti-can");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("cannot open can:sidestep-none0"), std::string::npos) << r.err;
  }
  {
    const ToolRun r = run_tool("can:vcan0 --device liberty");
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("serial port"), std::string::npos) << r.err;
  }
  {
    const ToolRun r = run_tool("/dev/null --device liberty --rate 100");
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("120 or 240"), std::string::npos) << r.err;
  }
  EXPECT_EQ(run_tool("/dev/nonexistent-tracker --device liberty --count 1").status, 2);
  {
    const ToolRun r = run_tool("can:vcan0 --device technaid --nid 1,17");  // 1 replies on 17
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("id_collision"), std::string::npos) << r.err;
  }
  {
    // No such interface (or, on this workstation's kernel, no SocketCAN at
    // all): a clear error and exit 2. The tool's streaming run is in the
    // SocketCAN VM test (test_socketcan.cpp).
    const ToolRun r = run_tool("can:sidestep-none0 --device technaid --nid 1");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("cannot open can:sidestep-none0"), std::string::npos) << r.err;
  }
  {
    EmulatorConfig cfg;
    cfg.reject_output_configuration = true;
    Device dev(cfg);
    const ToolRun r = run_tool(std::string(dev.path()) + " --count 1 --timeout 1");
    EXPECT_EQ(r.status, 3) << r.err;
    EXPECT_NE(r.err.find("error 0x04"), std::string::npos) << r.err;
  }
  {
    Device silent(EmulatorConfig{}, false);
    const ToolRun r = run_tool(std::string(silent.path()) + " --count 1 --timeout 0.5");
    EXPECT_EQ(r.status, 4) << r.err;
    EXPECT_NE(r.err.find("no sample"), std::string::npos) << r.err;
  }
}

TEST(ImuTool, LibertyJsonLines) {
  liberty::EmulatorConfig cfg;
  cfg.stations = 0x0005;  // stations 1 and 3
  cfg.corrupt_every = 6;
  LibertyDevice dev(cfg);
  dev.emulator().set_pose(1, {0.5, -0.25, 0.125}, {0.6, 0.0, 0.8, 0.0});
  dev.emulator().set_pose(3, {-1.0, 0.0, 0.75}, {1.0, 0.0, 0.0, 0.0});
  const ToolRun r = run_tool(std::string(dev.path()) + " --device liberty --station 1,3 --count 30 --json --rate 120");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 30U) << r.err;
  EXPECT_EQ(dev.emulator().rate_hz(), 120);
  int per[4] = {0, 0, 0, 0};
  for (const std::string& line : r.lines) {
    const nlohmann::json j = nlohmann::json::parse(line);
    const int s = j["sensor"];
    ASSERT_TRUE(s == 1 || s == 3) << line;
    ++per[s];
    EXPECT_TRUE(j["packet_counter"].is_number());
    EXPECT_TRUE(j["sample_time_fine"].is_null());
    EXPECT_TRUE(j["timestamp_ms"].is_number());
    EXPECT_TRUE(j["t_s"].is_number());
    EXPECT_EQ(j["status"], 0);
    // Corrupted records are never printed: every line is the pose that was set.
    const std::vector<double> q = j["quaternion"];
    const std::vector<double> p = j["position_m"];
    ASSERT_EQ(q.size(), 4U);
    ASSERT_EQ(p.size(), 3U);
    if (s == 1) {
      EXPECT_EQ(q, (std::vector<double>{static_cast<float>(0.6), 0.0, static_cast<float>(0.8), 0.0}));
      EXPECT_NEAR(p[0], 0.5, 1e-7);
      EXPECT_NEAR(p[1], -0.25, 1e-7);
      EXPECT_NEAR(p[2], 0.125, 1e-7);
    } else {
      EXPECT_EQ(q, (std::vector<double>{1.0, 0.0, 0.0, 0.0}));
      EXPECT_NEAR(p[0], -1.0, 1e-7);
      EXPECT_NEAR(p[2], 0.75, 1e-7);
    }
  }
  EXPECT_GT(per[1], 10);
  EXPECT_GT(per[3], 10);
  EXPECT_NE(r.err.find("30 samples"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(" 0 implausible"), std::string::npos) << "the corrupted records are counted: " << r.err;
}

TEST(ImuTool, LibertyPolledTextAndExits) {
  {
    LibertyDevice dev(liberty::EmulatorConfig{});
    const ToolRun r = run_tool(std::string(dev.path()) + " --device liberty --polled --count 5");
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(r.lines.size(), 5U);
    EXPECT_NE(r.lines[0].find("station  1"), std::string::npos) << r.lines[0];
    EXPECT_NE(r.lines[0].find("q (+1.000000"), std::string::npos) << r.lines[0];
    EXPECT_FALSE(dev.emulator().continuous());
  }
  {
    liberty::EmulatorConfig cfg;
    cfg.reject_output_list = true;
    LibertyDevice dev(cfg);
    const ToolRun r = run_tool(std::string(dev.path()) + " --device liberty --count 1 --timeout 1");
    EXPECT_EQ(r.status, 3) << r.err;
    EXPECT_NE(r.err.find("refused the command 'O' with error 0x01"), std::string::npos) << r.err;
  }
  {
    LibertyDevice silent(liberty::EmulatorConfig{}, false);
    const ToolRun r = run_tool(std::string(silent.path()) + " --device liberty --count 1 --timeout 0.5");
    EXPECT_EQ(r.status, 4) << r.err;
    EXPECT_NE(r.err.find("no sample"), std::string::npos) << r.err;
  }
  {
    // Station 2 asked for, only 1 present: nothing printed, a clear timeout.
    LibertyDevice dev(liberty::EmulatorConfig{});
    const ToolRun r = run_tool(std::string(dev.path()) + " --device liberty --station 2 --count 1 --timeout 0.5");
    EXPECT_EQ(r.status, 4) << r.err;
    EXPECT_EQ(r.err.find(" 0 other stations"), std::string::npos) << r.err;
  }
}
