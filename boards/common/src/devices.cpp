#include "sidestep/boards/devices.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "sidestep/boards/board.hpp"
#include "sidestep/boards/cli.hpp"

namespace sidestep::boards {

namespace {

struct TypeInfo {
  DeviceType type;
  const char* name;
  Reach reach;
  std::uint16_t port;    ///< the protocol's default port (network devices; tests/test_devices.cpp checks them)
  double stale_after_s;  ///< the default age limit (person sensors): the driver's own stale rule
};

// FRI's and KST's ports are their drivers' kDefaultPort, SICK's the TiM's
// CoLa port. The age limits are each driver session's stale_after_ns.
constexpr TypeInfo kTypes[] = {
    {DeviceType::fri, "fri", Reach::network, 30200, 0},
    {DeviceType::kst, "kst", Reach::network, 30001, 0},
    {DeviceType::sick_tim, "sick_tim", Reach::network, 2112, 0.25},
    {DeviceType::technaid, "technaid", Reach::can, 0, 0.05},
    {DeviceType::xbus, "xbus", Reach::tty, 0, 0.05},
    {DeviceType::liberty, "liberty", Reach::tty, 0, 0.05},
    {DeviceType::flexisoft_gcan, "flexisoft_gcan", Reach::can, 0, 0.05},  // five SYNC periods of 10 ms
};

const TypeInfo& info(DeviceType t) {
  for (const TypeInfo& i : kTypes) {
    if (i.type == t) return i;
  }
  return kTypes[0];
}

bool is_robot(DeviceType t) { return t == DeviceType::fri || t == DeviceType::kst; }

/// A network address, a tty path or can:IFACE, as the device takes it.
bool set_address(Device& d, const std::string& text, bool with_port, std::string& error) {
  switch (reach_of(d.type)) {
    case Reach::network: {
      if (!with_port) {
        if (text.empty() || text.find(':') != std::string::npos) {
          error = "'" + text + "': a host (the port is its own key)";
          return false;
        }
        d.address = text;
        return true;
      }
      const auto hp = cli::parse_host_port(text, d.port, error);
      if (!hp) return false;
      d.address = hp->host;
      d.port = hp->port;
      return true;
    }
    case Reach::tty: {
      if (d.type == DeviceType::xbus) {
        // Five MTis, one tty each, in ImuSite order (core/body_estimate.hpp).
        const std::vector<std::string> paths = xbus_ttys(text);
        const bool all_paths = std::all_of(paths.begin(), paths.end(),
                                           [](const std::string& t) { return !t.empty() && t.front() == '/'; });
        if (paths.size() != 5 || !all_paths) {
          error = "'" + text +
                  "': five tty paths, comma-separated, in the order left upper arm, left forearm, right upper arm, "
                  "right forearm, chest (/dev/rfcomm0,/dev/rfcomm1,...)";
          return false;
        }
        d.address = text;
        return true;
      }
      if (text.empty() || text.front() != '/') {
        error = "'" + text + "': a tty path (/dev/ttyUSB0, /dev/rfcomm0)";
        return false;
      }
      d.address = text;
      return true;
    }
    case Reach::can:
      if (text.rfind("can:", 0) != 0 || text.size() == 4 || text.size() > 4 + 15) {
        error = "'" + text + "': can:IFACE (can:can0)";
        return false;
      }
      d.address = text.substr(4);
      return true;
  }
  return false;
}

Device parse_device(const std::string& name, const YAML::Node& n, const std::string& w, CellDevices& out) {
  const std::string f = w + "devices." + name + ".";
  if (!n.IsMap()) throw FieldError{w + "devices." + name + ": expected a map of keys"};
  if (const std::string k = unknown_key(n, {"type", "address", "port", "framing", "stale_after_s"}); !k.empty()) {
    throw FieldError{f + k + ": unknown key"};
  }
  Device d;
  d.name = name;
  const std::string type = read_text(n["type"], f + "type", "");
  bool known = false;
  for (const TypeInfo& i : kTypes) {
    if (type == i.name) {
      d.type = i.type;
      known = true;
    }
  }
  if (!known)
    throw FieldError{f + "type: '" + type + "' (fri, kst, sick_tim, technaid, xbus, liberty or flexisoft_gcan)"};
  if (name == "robot" && !is_robot(d.type)) throw FieldError{f + "type: the robot is fri or kst"};
  if (name != "robot" && is_robot(d.type))
    throw FieldError{f + "type: the device that drives the robot is named robot"};
  const TypeInfo& ti = info(d.type);
  std::string why;
  if (!set_address(d, read_text(n["address"], f + "address", ""), false, why)) throw FieldError{f + "address: " + why};
  if (ti.reach == Reach::network) {
    if (n["port"]) {
      const double p = read_number(n["port"], f + "port");
      if (!(p >= 1 && p <= 65535 && p == std::floor(p))) throw FieldError{f + "port: 1 to 65535"};
      d.port = static_cast<std::uint16_t>(p);
    } else {
      d.port = ti.port;
      out.defaults.push_back(f + "port = " + std::to_string(ti.port));
    }
  } else if (n["port"]) {
    throw FieldError{f + "port: only for network devices"};
  }
  if (n["framing"]) {
    if (d.type != DeviceType::fri) throw FieldError{f + "framing: only for fri"};
    const std::string fr = read_text(n["framing"], f + "framing", "bare");
    if (fr != "bare" && fr != "crc32") throw FieldError{f + "framing: '" + fr + "' (bare or crc32)"};
    d.crc32 = fr == "crc32";
  } else if (d.type == DeviceType::fri) {
    out.defaults.push_back(f + "framing = bare");
  }
  if (is_robot(d.type)) {
    if (n["stale_after_s"]) throw FieldError{f + "stale_after_s: only for person sensors"};
  } else if (n["stale_after_s"]) {
    d.stale_after_s = read_number(n["stale_after_s"], f + "stale_after_s");
    if (!(d.stale_after_s > 0 && d.stale_after_s <= 5)) throw FieldError{f + "stale_after_s: in (0, 5] s"};
  } else {
    d.stale_after_s = ti.stale_after_s;
    out.defaults.push_back(f + "stale_after_s = " + std::to_string(ti.stale_after_s).substr(0, 4));
  }
  return d;
}

int read_int(const YAML::Node& n, const std::string& field, int fallback, int lo, int hi,
             std::vector<std::string>& defaults) {
  if (!n) {
    defaults.push_back(field + " = " + std::to_string(fallback));
    return fallback;
  }
  const double v = read_number(n, field);
  if (!(v >= lo && v <= hi && v == std::floor(v))) {
    throw FieldError{field + ": an integer from " + std::to_string(lo) + " to " + std::to_string(hi)};
  }
  return static_cast<int>(v);
}

}  // namespace

const char* to_string(DeviceType t) noexcept { return info(t).name; }

std::vector<std::string> xbus_ttys(const std::string& address) {
  std::vector<std::string> out;
  std::stringstream in(address);
  for (std::string part; std::getline(in, part, ',');) out.push_back(part);
  if (!address.empty() && address.back() == ',') out.emplace_back();
  return out;
}

Reach reach_of(DeviceType t) noexcept { return info(t).reach; }

const Device* CellDevices::find(const std::string& name) const noexcept {
  for (const Device& d : list) {
    if (d.name == name) return &d;
  }
  return nullptr;
}

Device* CellDevices::find(const std::string& name) noexcept {
  for (Device& d : list) {
    if (d.name == name) return &d;
  }
  return nullptr;
}

void parse_devices(const YAML::Node& devices, const YAML::Node& layout, const std::string& w, CellDevices& out) {
  out = CellDevices{};
  if (devices) {
    if (!devices.IsMap()) throw FieldError{w + "devices: expected a map of named devices"};
    for (const auto& kv : devices) {
      const std::string name = kv.first.as<std::string>();
      if (name.empty() || name.find_first_of("=:/ ") != std::string::npos) {
        throw FieldError{w + "devices: '" + name + "' is not a device name (letters, digits, _ and -)"};
      }
      if (out.find(name) != nullptr) throw FieldError{w + "devices." + name + ": named twice"};
      out.list.push_back(parse_device(name, kv.second, w, out));
    }
  }
  const std::string f = w + "layout.";
  if (layout) {
    if (!layout.IsMap()) throw FieldError{w + "layout: expected a map of keys"};
    if (const std::string k = unknown_key(layout, {"rt_cpu", "rt_priority", "io_cpu"}); !k.empty()) {
      throw FieldError{f + k + ": unknown key"};
    }
  }
  const auto key = [&](const char* k) { return layout ? layout[k] : YAML::Node(YAML::NodeType::Undefined); };
  out.layout.rt_cpu = read_int(key("rt_cpu"), f + "rt_cpu", -1, -1, 1023, out.defaults);
  out.layout.rt_priority = read_int(key("rt_priority"), f + "rt_priority", 80, 1, 98, out.defaults);
  out.layout.io_cpu = read_int(key("io_cpu"), f + "io_cpu", -1, -1, 1023, out.defaults);
}

bool override_address(CellDevices& d, const std::string& name_eq_address, std::string& error) {
  const auto eq = name_eq_address.find('=');
  if (eq == std::string::npos || eq == 0) {
    error = "--at '" + name_eq_address + "': NAME=ADDRESS";
    return false;
  }
  const std::string name = name_eq_address.substr(0, eq);
  Device* dev = d.find(name);
  if (dev == nullptr) {
    std::string names;
    for (const Device& x : d.list) names += (names.empty() ? "" : ", ") + x.name;
    error = "--at " + name + ": no device named " + name + " in the board (" + (names.empty() ? "none" : names) + ")";
    return false;
  }
  std::string why;
  if (!set_address(*dev, name_eq_address.substr(eq + 1), true, why)) {
    error = "--at " + name + ": " + why;
    return false;
  }
  return true;
}

}  // namespace sidestep::boards
