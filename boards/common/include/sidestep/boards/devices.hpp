// boards/common: the devices of a board, and where the cell program runs
// them. A board's `devices:` map names every device; the one that drives
// the robot is named `robot`. Its `layout:` places the real-time thread
// and the I/O threads on the industrial PC's cores. sidestep-sim reads the
// same keys and ignores the addresses (it runs every device's emulator);
// sidestep-cell opens them (docs/cell.md).
//
//   devices:
//     robot: {type: fri, address: 192.168.1.10, port: 30200, framing: crc32}
//     laser: {type: sick_tim, address: 192.168.1.20, port: 2112, stale_after_s: 0.2}
//     imu:   {type: liberty, address: /dev/ttyUSB0, stale_after_s: 0.1}
//     safety: {type: flexisoft_gcan, address: "can:can0", stale_after_s: 0.05}
//   layout: {rt_cpu: 1, rt_priority: 80, io_cpu: 0}
//
// Addresses: a host (numeric IPv4 in a cell: no name lookup in the loop)
// with its port for network devices; a tty path for serial ones (a
// Bluetooth /dev/rfcommN too; an xbus suit's five MTis: five paths,
// comma-separated, xbus_ttys); can:IFACE for a CAN bus (a technaid suit:
// the Tech-IMUs with NID 1 to 5, in ImuSite order). For FRI the address
// is the controller's and the port the local one it sends to.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace YAML {
class Node;
}

namespace sidestep::boards {

enum class DeviceType : unsigned char {
  fri,             ///< KUKA FRI 1.x-2.7 (UDP): the robot
  kst,             ///< KUKA Sunrise Toolbox DirectServo (TCP): the robot
  sick_tim,        ///< SICK TiM laser scanner (TCP, CoLa): the laser person
  technaid,        ///< Tech-IMUs on a CAN bus: the IMU suit
  xbus,            ///< Xsens MTis over Xbus (tty): the IMU suit
  liberty,         ///< Polhemus Liberty (tty): the tracker
  flexisoft_gcan,  ///< SICK Flexi Soft FX0-GCAN (CAN): the safety controller's inputs (the board's safety_io)
};

[[nodiscard]] const char* to_string(DeviceType t) noexcept;

/// How a device is reached.
enum class Reach : unsigned char { network, tty, can };
[[nodiscard]] Reach reach_of(DeviceType t) noexcept;

struct Device {
  std::string name;
  DeviceType type = DeviceType::fri;
  std::string address;     ///< host, tty path, or the CAN interface (without "can:")
  std::uint16_t port = 0;  ///< network devices
  bool crc32 = false;      ///< fri: FRI 2.7's framing (`framing: crc32`) instead of bare
  /// Person sensors: no fresh sample for this long is stale (the source
  /// reports no_data; the cell's person policy keeps the person, inflated,
  /// and stops after its timeout). The safety controller: process data
  /// older than this are a stop (core/safety_io.hpp's max_age).
  double stale_after_s = 0.2;
};

/// Where the cell program's threads run (Linux CPU numbers; -1: anywhere).
struct CpuLayout {
  int rt_cpu = -1;       ///< the real-time control thread (SCHED_FIFO)
  int rt_priority = 80;  ///< its SCHED_FIFO priority, 1 to 98
  int io_cpu = -1;       ///< every device's I/O thread
};

struct CellDevices {
  std::vector<Device> list;
  CpuLayout layout;
  /// The keys that took their default, as "devices.robot.port = 30200".
  std::vector<std::string> defaults;
  [[nodiscard]] const Device* find(const std::string& name) const noexcept;
  [[nodiscard]] Device* find(const std::string& name) noexcept;
};

/// An xbus device's address: its five ttys (comma-separated, in ImuSite
/// order: left upper arm, left forearm, right upper arm, right forearm,
/// chest). Empty parts are kept (the loader refuses them).
[[nodiscard]] std::vector<std::string> xbus_ttys(const std::string& address);

/// Reads `devices:` and `layout:` (either may be absent). `w` prefixes the
/// field names. Throws FieldError naming the field.
void parse_devices(const YAML::Node& devices, const YAML::Node& layout, const std::string& w, CellDevices& out);

/// --at NAME=ADDRESS: one device's address (HOST[:PORT] for a network
/// device, a tty path, or can:IFACE). False and a message naming the device
/// or the address if it does not fit the device.
[[nodiscard]] bool override_address(CellDevices& d, const std::string& name_eq_address, std::string& error);

}  // namespace sidestep::boards
