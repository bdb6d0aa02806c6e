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
#include "xsens_xbus/emulator/emulator.hpp"

using namespace sidestep;
using namespace sidestep::drivers::xsens_xbus;

namespace {

using sidestep::test::ToolRun;
ToolRun run_tool(const std::string& args) { return sidestep::test::run_tool(SIDESTEP_IMU_TOOL, args); }

/// An emulated MTi on a pty, polled in its own thread on the real clock.
class Device {
 public:
  explicit Device(const EmulatorConfig& cfg, bool answer = true) {
    int slave = -1;
    EXPECT_EQ(openpty(&master_, &slave, name_, nullptr, nullptr), 0);
    // Keep the slave open so the master never reads a hang-up between tool runs.
    slave_ = slave;
    stream_ = std::make_unique<hal::FdStream>(master_);
    emulator_ = std::make_unique<Emulator>(cfg, *stream_, hal::monotonic_clock());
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
  ~Device() {
    stop_ = true;
    thread_.join();
    ::close(slave_);
  }
  [[nodiscard]] const char* path() const { return name_; }
  [[nodiscard]] const EmulatorStats& stats() const { return emulator_->stats(); }

 private:
  int master_ = -1, slave_ = -1;
  char name_[128]{};
  std::unique_ptr<hal::FdStream> stream_;
  std::unique_ptr<Emulator> emulator_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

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
    const ToolRun r = run_tool("/dev/null --device liberty");
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("not implemented yet"), std::string::npos) << r.err;
  }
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
