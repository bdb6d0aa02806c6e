// A command-line face of the FRI codec for the python3-protobuf cross-check
// (tests/fri_protobuf_crosscheck.py), which must see our bytes and values
// through a process boundary:
//   fri_wire encode-commands bare|crc32 N SEED DIR   writes DIR/cmd-K.bin, prints one JSON line each
//   fri_wire decode-monitoring bare|crc32 FILE...    prints one JSON line per file
//   fri_wire emulator-seeds bare|crc32 DIR            the emulator's monitoring messages through a
//                                                    session (fuzz seeds), prefixed with the framing byte
// Doubles are printed as %.17e (exact round trip, and -0.0 stays a float).
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "kuka_fri/emulator/emulator.hpp"
#include "sidestep/drivers/kuka_fri/codec.hpp"
#include "sidestep/hal/clock.hpp"

using namespace sidestep::drivers::kuka_fri;

namespace {

void print_joints(const char* name, const Joints& j) {
  if (!j.present) return;
  std::printf(",\"%s\":[", name);
  for (std::size_t i = 0; i < j.v.size(); ++i) std::printf("%s%.17e", i ? "," : "", j.v[i]);
  std::printf("]");
}

int decode_files(Framing f, int argc, char** argv) {
  for (int i = 0; i < argc; ++i) {
    std::ifstream in(argv[i], std::ios::binary);
    const std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    Monitoring m;
    const CodecError e = decode_monitoring(b, f, m);
    if (e != CodecError::ok) {
      std::printf("{\"file\":\"%s\",\"error\":\"%s\"}\n", argv[i], to_string(e));
      continue;
    }
    std::printf("{\"file\":\"%s\",\"sequence\":%u,\"reflected\":%u", argv[i], m.sequence, m.reflected_sequence);
    if (m.has_connection) {
      std::printf(",\"session_state\":%d,\"quality\":%d,\"send_period\":%u,\"receive_multiplier\":%u",
                  static_cast<int>(m.session_state), static_cast<int>(m.quality), m.send_period_ms,
                  m.receive_multiplier);
    }
    if (m.has_robot_info) {
      std::printf(",\"joints\":%d,\"safety\":%d,\"operation_mode\":%d,\"control_mode\":%d,\"drives\":[",
                  m.number_of_joints, m.safety_state, m.operation_mode, m.control_mode);
      for (int k = 0; k < m.drive_count; ++k)
        std::printf("%s%d", k ? "," : "", m.drive_state[static_cast<std::size_t>(k)]);
      std::printf("]");
    }
    print_joints("measured_q", m.measured_q_rad);
    print_joints("measured_torque", m.measured_torque_nm);
    print_joints("commanded_q", m.commanded_q_rad);
    print_joints("commanded_torque", m.commanded_torque_nm);
    print_joints("external_torque", m.external_torque_nm);
    print_joints("ipo_q", m.ipo_q_rad);
    if (m.has_timestamp) std::printf(",\"sec\":%u,\"nanosec\":%u", m.timestamp_sec, m.timestamp_nanosec);
    if (m.has_tracking_performance) std::printf(",\"tracking\":%.17e", m.tracking_performance);
    std::printf("}\n");
  }
  return 0;
}

int encode_commands(Framing f, int n, unsigned seed, const std::string& dir) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> q(-3.0, 3.0);
  for (int k = 0; k < n; ++k) {
    Command c;
    c.sequence = static_cast<std::uint32_t>(rng());
    c.reflected_sequence = static_cast<std::uint32_t>(rng() >> 7);
    c.q_rad.present = k % 10 != 0;  // some header-only answers
    for (double& v : c.q_rad.v) v = k % 7 == 3 ? 0.0 : q(rng);
    if (k % 13 == 5) c.q_rad.v[2] = -0.0;
    std::array<std::uint8_t, kMaxDatagram> out{};
    std::size_t size = 0;
    if (encode_command(c, f, out, size) != CodecError::ok) return 1;
    const std::string path = dir + "/cmd-" + std::to_string(k) + ".bin";
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(size));
    std::printf("{\"file\":\"%s\",\"sequence\":%u,\"reflected\":%u", path.c_str(), c.sequence, c.reflected_sequence);
    print_joints("q", c.q_rad);
    std::printf("}\n");
  }
  return 0;
}

/// A datagram link that keeps what is sent and answers every monitoring
/// message at once (a perfect client), so the session steps through all states.
class Capture final : public sidestep::hal::Datagram {
 public:
  std::vector<std::vector<std::uint8_t>> sent;
  Framing framing = Framing::bare;
  std::vector<std::uint8_t> reply;
  std::uint32_t own = 0;
  sidestep::hal::IoResult receive(std::span<std::uint8_t> buf, std::int64_t, std::int64_t& t) noexcept override {
    if (reply.empty()) return {sidestep::hal::IoStatus::timeout, 0, 0};
    std::copy(reply.begin(), reply.end(), buf.begin());
    const std::size_t n = reply.size();
    reply.clear();
    t = 0;
    return {sidestep::hal::IoStatus::ok, n, 0};
  }
  sidestep::hal::IoResult send(std::span<const std::uint8_t> d) noexcept override {
    sent.emplace_back(d.begin(), d.end());
    Monitoring m;
    if (decode_monitoring(d, framing, m) == CodecError::ok) {
      Command c;
      c.sequence = own++;
      c.reflected_sequence = m.sequence;
      c.q_rad = m.ipo_q_rad;
      std::array<std::uint8_t, kMaxDatagram> out{};
      std::size_t n = 0;
      if (encode_command(c, framing, out, n) == CodecError::ok)
        reply.assign(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n));
    }
    return {sidestep::hal::IoStatus::ok, d.size(), 0};
  }
  const sidestep::hal::DatagramStats& stats() const noexcept override { return stats_; }
  sidestep::hal::DatagramStats stats_{};
};

int emulator_seeds(Framing f, const std::string& dir) {
  Capture link;
  link.framing = f;
  ControllerConfig cfg;
  cfg.framing = f;
  for (std::size_t i = 0; i < 7; ++i) {
    cfg.limits.q_min_rad[i] = -2.9;
    cfg.limits.q_max_rad[i] = 2.9;
    cfg.limits.qd_max_radps[i] = 1.7;
  }
  cfg.q0_rad = {0.1, 0.35, -0.05, -1.22, 0.02, 1.57, -0.3};
  sidestep::hal::ManualClock clock;
  Controller ctl(cfg, link, clock);
  for (int k = 0; k < 16; ++k) ctl.step(1'700'000'000'000'000'000 + k * 5'000'000);
  int i = 0;
  for (const auto& d : link.sent) {
    std::ofstream out(dir + "/emulator-" + (f == Framing::crc32 ? "27-" : "115-") + std::to_string(i++),
                      std::ios::binary);
    const char tag = f == Framing::crc32 ? 1 : 0;
    out.write(&tag, 1);
    out.write(reinterpret_cast<const char*>(d.data()), static_cast<std::streamsize>(d.size()));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: fri_wire encode-commands|decode-monitoring bare|crc32 ...\n");
    return 1;
  }
  const Framing f = std::strcmp(argv[2], "crc32") == 0 ? Framing::crc32 : Framing::bare;
  if (std::strcmp(argv[1], "decode-monitoring") == 0) return decode_files(f, argc - 3, argv + 3);
  if (std::strcmp(argv[1], "emulator-seeds") == 0 && argc == 4) return emulator_seeds(f, argv[3]);
  if (std::strcmp(argv[1], "encode-commands") == 0 && argc == 6) {
    return encode_commands(f, std::atoi(argv[3]), static_cast<unsigned>(std::atoi(argv[4])), argv[5]);
  }
  std::fprintf(stderr, "fri_wire: bad arguments\n");
  return 1;
}
