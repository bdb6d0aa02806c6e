// A board's devices and layout (boards/common/devices.hpp): what the cell
// program opens, the defaults it reports, the errors that name the field,
// and --at NAME=ADDRESS. The shipped boards all carry their devices.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>
#include <vector>

#include "sidestep/boards/board.hpp"
#include "sidestep/drivers/kuka_fri/codec.hpp"
#include "sidestep/drivers/kuka_kst/wire.hpp"

namespace sb = sidestep::boards;

namespace {

const char* const kDevices = R"(
devices:
  robot: {type: fri, address: 192.168.1.10, port: 30201, framing: crc32}
  laser: {type: sick_tim, address: 192.168.1.20, stale_after_s: 0.3}
  imu: {type: technaid, address: "can:can1"}
layout: {rt_cpu: 1, rt_priority: 90}
)";

sb::CellDevices parse(const std::string& text, std::string& error) {
  sb::CellDevices d;
  try {
    const YAML::Node n = YAML::Load(text);
    sb::parse_devices(n["devices"], n["layout"], "", d);
  } catch (const sb::FieldError& e) {
    error = e.what;
  }
  return d;
}

std::string error_of(const std::string& from, const std::string& to) {
  std::string text = kDevices;
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  std::string error;
  (void)parse(text, error);
  return error;
}

TEST(Devices, EveryKeyIsReadAndEveryDefaultIsReported) {
  std::string error;
  const sb::CellDevices d = parse(kDevices, error);
  ASSERT_EQ(error, "");
  ASSERT_EQ(d.list.size(), 3u);
  const sb::Device* r = d.find("robot");
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->type, sb::DeviceType::fri);
  EXPECT_EQ(r->address, "192.168.1.10");
  EXPECT_EQ(r->port, 30201);
  EXPECT_TRUE(r->crc32);
  const sb::Device* l = d.find("laser");
  ASSERT_NE(l, nullptr);
  EXPECT_EQ(l->port, 2112);  // the TiM's CoLa port
  EXPECT_DOUBLE_EQ(l->stale_after_s, 0.3);
  const sb::Device* i = d.find("imu");
  ASSERT_NE(i, nullptr);
  EXPECT_EQ(i->address, "can1");
  EXPECT_EQ(d.layout.rt_cpu, 1);
  EXPECT_EQ(d.layout.rt_priority, 90);
  EXPECT_EQ(d.layout.io_cpu, -1);
  // Each key that was absent, once, with the value it took.
  const std::vector<std::string> expected = {"devices.laser.port = 2112", "devices.imu.stale_after_s = 0.05",
                                             "layout.io_cpu = -1"};
  EXPECT_EQ(d.defaults, expected);
}

TEST(Devices, TheRobotPortsDefaultToTheDrivers) {
  std::string error;
  sb::CellDevices d = parse("devices: {robot: {type: fri, address: 10.0.0.2}}", error);
  ASSERT_EQ(error, "");
  EXPECT_EQ(d.find("robot")->port, sidestep::drivers::kuka_fri::kDefaultPort);
  EXPECT_FALSE(d.find("robot")->crc32);
  d = parse("devices: {robot: {type: kst, address: 10.0.0.2}}", error);
  ASSERT_EQ(error, "");
  EXPECT_EQ(d.find("robot")->port, sidestep::drivers::kuka_kst::kDefaultPort);
}

TEST(Devices, EveryFaultIsNamed) {
  EXPECT_EQ(error_of("type: fri", "type: frii"),
            "devices.robot.type: 'frii' (fri, kst, sick_tim, technaid, xbus, liberty or flexisoft_gcan)");
  EXPECT_EQ(error_of("type: fri", "type: sick_tim"), "devices.robot.type: the robot is fri or kst");
  EXPECT_EQ(error_of("type: sick_tim", "type: kst"),
            "devices.laser.type: the device that drives the robot is named robot");
  EXPECT_EQ(error_of("port: 30201", "port: 70000"), "devices.robot.port: 1 to 65535");
  EXPECT_EQ(error_of("port: 30201", "port: 302.5"), "devices.robot.port: 1 to 65535");
  EXPECT_EQ(error_of("framing: crc32", "framing: crc16"), "devices.robot.framing: 'crc16' (bare or crc32)");
  EXPECT_EQ(error_of("address: 192.168.1.10", "address: 192.168.1.10:30200"),
            "devices.robot.address: '192.168.1.10:30200': a host (the port is its own key)");
  EXPECT_EQ(error_of("address: \"can:can1\"", "address: can1"), "devices.imu.address: 'can1': can:IFACE (can:can0)");
  EXPECT_EQ(error_of("stale_after_s: 0.3", "stale_after_s: 0"), "devices.laser.stale_after_s: in (0, 5] s");
  EXPECT_EQ(error_of("stale_after_s: 0.3", "stale_after: 0.3"), "devices.laser.stale_after: unknown key");
  EXPECT_EQ(
      error_of("imu: {type: technaid, address: \"can:can1\"}", "imu: {type: technaid, address: \"can:can1\", port: 3}"),
      "devices.imu.port: only for network devices");
  EXPECT_EQ(error_of("rt_priority: 90", "rt_priority: 99"), "layout.rt_priority: an integer from 1 to 98");
  EXPECT_EQ(error_of("rt_cpu: 1", "rt_cores: 1"), "layout.rt_cores: unknown key");
}

TEST(Devices, AtOverridesOneAddressAndRefusesWhatDoesNotFit) {
  std::string error;
  sb::CellDevices d = parse(kDevices, error);
  ASSERT_EQ(error, "");
  ASSERT_TRUE(sb::override_address(d, "robot=127.0.0.1:30299", error)) << error;
  EXPECT_EQ(d.find("robot")->address, "127.0.0.1");
  EXPECT_EQ(d.find("robot")->port, 30299);
  ASSERT_TRUE(sb::override_address(d, "laser=127.0.0.2", error)) << error;
  EXPECT_EQ(d.find("laser")->address, "127.0.0.2");
  EXPECT_EQ(d.find("laser")->port, 2112);  // no port given: the board's stays
  ASSERT_TRUE(sb::override_address(d, "imu=can:vcan0", error)) << error;
  EXPECT_EQ(d.find("imu")->address, "vcan0");
  EXPECT_FALSE(sb::override_address(d, "imu=/dev/ttyUSB0", error));
  EXPECT_EQ(error, "--at imu: '/dev/ttyUSB0': can:IFACE (can:can0)");
  EXPECT_FALSE(sb::override_address(d, "robot=127.0.0.1:30200x", error));
  EXPECT_EQ(error.rfind("--at robot: bad port", 0), 0u) << error;
  EXPECT_FALSE(sb::override_address(d, "camera=1.2.3.4", error));
  EXPECT_EQ(error, "--at camera: no device named camera in the board (robot, laser, imu)");
  EXPECT_FALSE(sb::override_address(d, "robot", error));
  EXPECT_EQ(error, "--at 'robot': NAME=ADDRESS");
  // A refused override changed nothing.
  EXPECT_EQ(d.find("robot")->port, 30299);
  EXPECT_EQ(d.find("imu")->address, "vcan0");
}

TEST(Devices, EveryShippedBoardNamesItsRobotAndAPersonSensor) {
  int boards = 0;
  for (const auto& f : std::filesystem::directory_iterator(sb::cells_dir())) {
    if (f.path().extension() != ".yaml") continue;
    std::string error;
    const auto b = sb::load_board(f.path().string(), error);
    ASSERT_TRUE(b) << error;
    const sb::Device* r = b->devices.find("robot");
    ASSERT_NE(r, nullptr) << f.path();
    EXPECT_TRUE(r->type == sb::DeviceType::kst || r->type == sb::DeviceType::fri) << f.path();
    EXPECT_GE(b->devices.list.size(), 2u) << f.path() << ": a robot and at least one person sensor";
    ++boards;
  }
  EXPECT_GE(boards, 5);
}

}  // namespace

namespace {

// The board keys the cell adds beside its devices: the floor and the laser person's arms.
TEST(Devices, TheFloorAndTheLaserPersonsArmsAreBoardKeys) {
  const std::string base = "path:\n  - {type: line, from: [0.5, 0, 0.5], to: [0.6, 0, 0.5], speed_mps: 0.1}\n";
  sb::Board b;
  std::string error;
  ASSERT_TRUE(sb::parse_board(YAML::Load(base), "", b, error)) << error;
  EXPECT_FALSE(b.floor_z_m.has_value());
  EXPECT_DOUBLE_EQ(b.laser.person_arms.elevation, 3.14159265358979323846 / 2);  // reaching horizontally
  ASSERT_TRUE(
      sb::parse_board(YAML::Load(base + "floor_z_m: -0.8\nlaser: {person_arms_deg: [45, 10, 20]}\n"), "", b, error))
      << error;
  EXPECT_DOUBLE_EQ(*b.floor_z_m, -0.8);
  EXPECT_NEAR(b.laser.person_arms.elevation, 45 * 3.14159265358979323846 / 180, 1e-12);
  EXPECT_NEAR(b.laser.person_arms.elbow, 20 * 3.14159265358979323846 / 180, 1e-12);
  EXPECT_FALSE(sb::parse_board(YAML::Load(base + "floor_z_m: 0.2\n"), "", b, error));
  EXPECT_EQ(error, "floor_z_m: in (-3, 0] m (below the robot base)");
  EXPECT_FALSE(sb::parse_board(YAML::Load(base + "laser: {person_arms_deg: [45, 10]}\n"), "", b, error));
  EXPECT_EQ(error, "laser.person_arms_deg: [elevation, azimuth, elbow]");
}

}  // namespace

namespace {

// An Xbus suit is five MTis on five ttys, in ImuSite order; the suit's
// navigation heading is a board key (the commissioning's).
TEST(Devices, AnXbusSuitHasFiveTtysInSiteOrder) {
  const std::string five = "/dev/rfcomm0,/dev/rfcomm1,/dev/rfcomm2,/dev/rfcomm3,/dev/rfcomm4";
  std::string error;
  sb::CellDevices d = parse(
      "devices:\n  robot: {type: kst, address: 10.0.0.1}\n  imu: {type: xbus, address: \"" + five + "\"}\n", error);
  ASSERT_EQ(error, "");
  ASSERT_NE(d.find("imu"), nullptr);
  const std::vector<std::string> ttys = sb::xbus_ttys(d.find("imu")->address);
  ASSERT_EQ(ttys.size(), 5u);
  EXPECT_EQ(ttys[0], "/dev/rfcomm0");
  EXPECT_EQ(ttys[4], "/dev/rfcomm4");
  for (const char* bad : {"/dev/rfcomm0", "/dev/a,/dev/b,/dev/c,/dev/d,", "/dev/a,/dev/b,/dev/c,/dev/d,e",
                          "/dev/a,/dev/b,/dev/c,/dev/d,/dev/e,/dev/f"}) {
    EXPECT_FALSE(sb::override_address(d, std::string("imu=") + bad, error)) << bad;
    EXPECT_NE(error.find("five tty paths"), std::string::npos) << error;
  }
  EXPECT_EQ(d.find("imu")->address, five);  // refused overrides changed nothing
  ASSERT_TRUE(sb::override_address(d, "imu=/dev/a,/dev/b,/dev/c,/dev/d,/dev/e", error)) << error;
  EXPECT_EQ(sb::xbus_ttys(d.find("imu")->address)[2], "/dev/c");

  const std::string base = "path:\n  - {type: line, from: [0.5, 0, 0.5], to: [0.6, 0, 0.5], speed_mps: 0.1}\n";
  sb::Board b;
  ASSERT_TRUE(sb::parse_board(YAML::Load(base), "", b, error)) << error;
  EXPECT_EQ(b.imu_suit.nav_heading_rad, 0.0);
  ASSERT_TRUE(sb::parse_board(YAML::Load(base + "imu_suit: {nav_heading_deg: -30}\n"), "", b, error)) << error;
  EXPECT_NEAR(b.imu_suit.nav_heading_rad, -30 * 3.14159265358979323846 / 180, 1e-12);
  EXPECT_FALSE(sb::parse_board(YAML::Load(base + "imu_suit: {nav_heading_deg: 400}\n"), "", b, error));
  EXPECT_EQ(error, "imu_suit.nav_heading_deg: in [-360, 360]");
}

// The safety controller's gateway: a flexisoft_gcan device named safety and
// the board's safety_io keys, the bits named by the board and checked by the
// driver's own rule, and the gateway's process-data age from stale_after_s.
TEST(Devices, TheSafetyGatewayNeedsItsBitsAndTheirMeaningsAreDistinct) {
  const std::string base =
      "path:\n  - {type: line, from: [0.5, 0, 0.5], to: [0.6, 0, 0.5], speed_mps: 0.1}\n"
      "devices:\n  robot: {type: kst, address: 10.0.0.1}\n"
      "  safety: {type: flexisoft_gcan, address: \"can:can0\", stale_after_s: 0.04}\n";
  const std::string bits =
      "  bits:\n    emergency_stop: {pdo: 1, byte: 0, bit: 0}\n    protective_stop: {pdo: 1, byte: 0, bit: 1}\n"
      "    acknowledge: {pdo: 1, byte: 4, bit: 2}\n";
  sb::Board b;
  std::string error;
  ASSERT_TRUE(sb::parse_board(YAML::Load(base + "safety_io:\n  gateway_node: 9\n  reduced_speed_ratio: 0.3\n" + bits),
                              "", b, error))
      << error;
  ASSERT_TRUE(b.safety_io.has_value());
  EXPECT_EQ(b.safety_io->gateway_node, 9);
  EXPECT_EQ(b.safety_io->acknowledge.byte, 4);
  EXPECT_FALSE(b.safety_io->has_reduced_speed);
  EXPECT_EQ(b.cell.safety.max_age_ns, 40'000'000);
  EXPECT_DOUBLE_EQ(b.cell.safety.reduced_speed_ratio, 0.3);
  EXPECT_EQ(b.devices.find("safety")->address, "can0");
  const auto fails = [&](const std::string& text) {
    sb::Board x;
    EXPECT_FALSE(sb::parse_board(YAML::Load(text), "", x, error)) << text;
    return error;
  };
  EXPECT_EQ(fails(base), "safety_io: required with the flexisoft_gcan device safety");
  EXPECT_EQ(fails(base + "safety_io:\n  gateway_node: 3\n"),
            "safety_io.bits: required (emergency_stop, protective_stop, acknowledge)");
  EXPECT_EQ(fails(base + "safety_io:\n  master_node: 3\n" + bits),
            "safety_io.master_node: must differ from gateway_node");
  EXPECT_EQ(
      fails(base + "safety_io:\n  bits:\n    emergency_stop: {pdo: 1, byte: 0, bit: 0}\n"
                   "    protective_stop: {pdo: 1, byte: 0, bit: 0}\n    acknowledge: {pdo: 1, byte: 0, bit: 2}\n"),
      "safety_io.bits.protective_stop: shares its bit with another meaning");
  EXPECT_EQ(fails(base + "safety_io:\n  bits:\n    emergency_stop: {pdo: 5, byte: 0, bit: 0}\n"),
            "safety_io.bits.emergency_stop.pdo: an integer from 1 to 4");
  EXPECT_EQ(fails(base + "safety_io:\n  bits:\n    emergency_stop: {pdo: 1, byte: 0, bit: 0}\n"
                         "    protective_stop: {pdo: 1, byte: 0, bit: 1}\n"),
            "safety_io.bits.acknowledge: required ({pdo: 1-4, byte: 0-7, bit: 0-7}: the safety logic's bit)");
  EXPECT_EQ(fails(base + "safety_io:\n  reduced_speed_ratio: 0\n" + bits),
            "safety_io.reduced_speed_ratio: must be in (0, 1]");
  EXPECT_EQ(fails(base + "safety_io:\n  gateway_consumer_ms: 20\n" + bits),
            "safety_io.gateway_consumer_ms: must exceed heartbeat_ms");
  const std::string no_gateway =
      "path:\n  - {type: line, from: [0.5, 0, 0.5], to: [0.6, 0, 0.5], speed_mps: 0.1}\nsafety_io:\n" + bits;
  EXPECT_EQ(fails(no_gateway), "safety_io: needs a device of type flexisoft_gcan");
}

}  // namespace
