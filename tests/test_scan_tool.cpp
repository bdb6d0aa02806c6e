// sidestep-scan, the commissioning tool, run as a process against the
// scanner emulator on loopback: its JSON keys and values, warnings, and
// clear non-zero exits.
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/tool_run.hpp"
#include "sick_tim/emulator/emulator.hpp"
#include "scan_scene.hpp"

using namespace sidestep::drivers::sick_tim;
using namespace sidestep::sim;

namespace {
// The real clock, named: every hal object takes its clock explicitly.
const sidestep::hal::Clock& kRealClock = sidestep::hal::monotonic_clock();

using sidestep::test::ToolRun;
ToolRun run_tool(const std::string& args) { return sidestep::test::run_tool(SIDESTEP_SCAN_TOOL, args); }

const std::vector<Scan>& recorded() {
  static const std::vector<Scan> s =
      load_recorded_scans(SIDESTEP_TEST_DATA_DIR "/sick/tim781s-2021-01-25/scanner-to-host.bin");
  return s;
}

}  // namespace

TEST(ScanTool, JsonLinesCarryTheScan) {
  EmulatorConfig cfg;
  cfg.scans = recorded();
  cfg.renumber = false;
  Emulator emu(cfg, kRealClock);
  const auto port = emu.start();
  const ToolRun r = run_tool("127.0.0.1:" + std::to_string(port) + " --json --count 5");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 5u);
  for (std::size_t i = 0; i < r.lines.size(); ++i) {
    const auto j = nlohmann::json::parse(r.lines[i]);
    for (const char* key : {"telegram_counter", "scan_counter", "scan_frequency_hz", "start_angle_deg", "step_deg",
                            "ranges_m", "rssi", "people"}) {
      EXPECT_TRUE(j.contains(key)) << key;
    }
    const Scan& want = recorded()[i];
    EXPECT_EQ(j["scan_counter"].get<int>(), want.scan_counter);
    EXPECT_EQ(j["telegram_counter"].get<int>(), want.telegram_counter);
    EXPECT_DOUBLE_EQ(j["scan_frequency_hz"].get<double>(), 15.0);
    EXPECT_DOUBLE_EQ(j["start_angle_deg"].get<double>(), -45.0);  // as on the wire, not rotated
    EXPECT_DOUBLE_EQ(j["step_deg"].get<double>(), 0.3333);
    const auto& ranges = j["ranges_m"];
    ASSERT_EQ(ranges.size(), 811u);
    for (std::size_t k = 0; k < ranges.size(); ++k) {
      const std::uint16_t raw = want.distance()->values[k];
      if (raw == 0)
        EXPECT_TRUE(ranges[k].is_null());
      else
        EXPECT_DOUBLE_EQ(ranges[k].get<double>(), raw * 0.001);
    }
    ASSERT_TRUE(j["rssi"].is_array());
    EXPECT_EQ(j["rssi"][0].get<int>(), want.rssi()->values[0]);
    EXPECT_TRUE(j["people"].is_array());
    EXPECT_TRUE(j["people"].empty());  // the recorded scene has nobody
  }
  EXPECT_NE(r.err.find("5 scans"), std::string::npos) << r.err;
}

TEST(ScanTool, PersonInTheScannerFrame) {
  Scene scene;
  add_person_legs(scene, 1.8, -0.6, std::atan2(0.6, -1.8));  // facing the scanner
  EmulatorConfig cfg;
  cfg.scans.resize(1);
  render_scan(scene, sidestep::ScannerMount<double>{}, ScanGeometry{}, cfg.scans[0]);
  cfg.rate_hz = 60;
  Emulator emu(cfg, kRealClock);
  const ToolRun r = run_tool("127.0.0.1:" + std::to_string(emu.start()) + " --json --count 8 --cola a");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 8u);
  const auto j = nlohmann::json::parse(r.lines.back());
  ASSERT_EQ(j["people"].size(), 1u);
  EXPECT_NEAR(j["people"][0]["x"].get<double>(), 1.8, 0.03);
  EXPECT_NEAR(j["people"][0]["y"].get<double>(), -0.6, 0.03);
  EXPECT_NEAR(j["people"][0]["vx"].get<double>(), 0.0, 0.05);
  EXPECT_TRUE(j["rssi"].is_array());
}

TEST(ScanTool, TextLines) {
  EmulatorConfig cfg;
  cfg.scans = recorded();
  Emulator emu(cfg, kRealClock);
  const ToolRun r = run_tool("127.0.0.1:" + std::to_string(emu.start()) + " --count 3 --cola a");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(r.lines.size(), 3u);
  EXPECT_NE(r.lines[0].find("811 points"), std::string::npos) << r.lines[0];
  EXPECT_NE(r.lines[0].find("15.00 Hz"), std::string::npos) << r.lines[0];
}

TEST(ScanTool, UnansweredRequestWarnsAndStreamingStillWorks) {
  EmulatorConfig cfg;
  cfg.scans = recorded();
  cfg.faults.ignore = {"Run"};
  cfg.faults.stream_on_connect = true;
  Emulator emu(cfg, kRealClock);
  const ToolRun r = run_tool("127.0.0.1:" + std::to_string(emu.start()) + " --count 15 --timeout 0.4");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.lines.size(), 15u);  // 1 s at 15 Hz: the 0.4 s reply timeout passes meanwhile
  EXPECT_NE(r.err.find("warning: no reply to sMN Run"), std::string::npos) << r.err;
}

TEST(ScanTool, UnreachableExitsNonZero) {
  std::uint16_t port;
  {
    sidestep::hal::TcpListener l{kRealClock};
    ASSERT_TRUE(l.listen("127.0.0.1", 0).ok());
    port = l.port();
  }
  const ToolRun r = run_tool("127.0.0.1:" + std::to_string(port) + " --count 1 --timeout 0.5");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("cannot connect to 127.0.0.1:" + std::to_string(port) + ": connection refused"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(r.lines.empty());
}

TEST(ScanTool, RejectedLoginExitsNonZero) {
  EmulatorConfig cfg;
  cfg.scans = recorded();
  cfg.faults.reject_login = true;
  Emulator emu(cfg, kRealClock);
  const ToolRun r = run_tool("127.0.0.1:" + std::to_string(emu.start()) + " --count 1");
  EXPECT_EQ(r.status, 3);
  EXPECT_NE(r.err.find("sMN SetAccessMode: the scanner answered 0, expected 1"), std::string::npos) << r.err;
}

TEST(ScanTool, SomethingElseOnThePortExitsNonZero) {
  // A server that answers every request with text that is not SOPAS.
  sidestep::hal::TcpListener l{kRealClock};
  ASSERT_TRUE(l.listen("127.0.0.1", 0).ok());
  std::thread server([&] {
    sidestep::hal::FdStream c{kRealClock};
    if (!l.accept(c, 5'000'000'000).ok()) return;
    const char junk[] = "HTTP/1.1 400 Bad Request\r\n\r\n";
    std::uint8_t buf[256];
    for (int i = 0; i < 40; ++i) {
      (void)c.write_all(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(junk), sizeof junk - 1),
                        100'000'000);
      if (c.read_some(buf, 100'000'000).status == sidestep::hal::IoStatus::closed) return;
    }
  });
  const ToolRun r = run_tool("127.0.0.1:" + std::to_string(l.port()) + " --count 1 --timeout 0.2");
  server.join();
  EXPECT_EQ(r.status, 4);
  EXPECT_NE(r.err.find("no scan from"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("is this a SICK scanner"), std::string::npos) << r.err;
}

TEST(ScanTool, BadArgumentsAreUsageErrors) {
  EXPECT_EQ(run_tool("").status, 1);  // the kit's usage code, not CLI11's own (106)
  EXPECT_EQ(run_tool("127.0.0.1 --cola c").status, 1);
  EXPECT_EQ(run_tool("127.0.0.1:99999").status, 1);
  EXPECT_EQ(run_tool("127.0.0.1:2112x").status, 1);
  EXPECT_EQ(run_tool(":2112").status, 1);
  // A bad password is a usage error with a message, never an uncaught exception.
  for (const char* pw : {"XYZ", "-1", "12xyz", "123456789", "''"}) {
    const ToolRun r = run_tool(std::string("127.0.0.1 --count 1 --timeout 0.2 --password ") + pw);
    EXPECT_EQ(r.status, 1) << pw;
    EXPECT_NE(r.err.find("--password"), std::string::npos) << pw << ": " << r.err;
  }
}
