// CANopen against a real conformance-test run (tests/data/canopen: the CiA
// CCT tool against a CANopenNode device, node 4): the six excerpt logs
// replayed through hal's CanLogReader and decoded field for field to
// their independently decoded expected.json; the whole run's 17,720 frames
// equal to the report's lines and counted by kind and direction as its
// summary says; the encoders byte for byte against recorded frames; and
// invalid frames refused with their error.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "sidestep/drivers/canopen/canopen.hpp"
#include "sidestep/hal/can_log.hpp"

using namespace sidestep;
using namespace sidestep::drivers::canopen;
using nlohmann::json;

namespace {

const std::string kDir = std::string(SIDESTEP_TEST_DATA_DIR) + "/canopen/";

std::uint32_t hex(const std::string& s) { return static_cast<std::uint32_t>(std::stoul(s, nullptr, 16)); }

std::string hex_bytes(const std::uint8_t* d, std::size_t n) {
  std::string s;
  char b[3];
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02X", d[i]);
    s += b;
  }
  return s;
}

/// The expected file's name of a message's kind.
std::string type_name(const Message& m) {
  switch (m.kind) {
    case Kind::tpdo:
      return "TPDO" + std::to_string(m.pdo);
    case Kind::rpdo:
      return "RPDO" + std::to_string(m.pdo);
    case Kind::unassigned:
      return "CCT tool marker (not CANopen)";  // 0x7FF: outside the predefined set
    default:
      return to_string(m.kind);
  }
}

const std::map<std::string, NmtCommand> kNmt{{"start", NmtCommand::start},
                                             {"reset node", NmtCommand::reset_node},
                                             {"enter pre-operational", NmtCommand::enter_preoperational}};
const std::map<std::string, NmtState> kState{{"boot-up", NmtState::boot_up},
                                             {"pre-operational", NmtState::preoperational}};
const std::map<std::string, SdoService> kCcs{{"initiate download", SdoService::initiate_download},
                                             {"initiate upload", SdoService::initiate_upload}};
const std::map<std::string, SdoService> kScs{{"initiate download response", SdoService::initiate_download},
                                             {"initiate upload response", SdoService::initiate_upload},
                                             {"abort", SdoService::abort}};

void check_frame(const hal::CanFrame& f, const json& e, const std::string& where) {
  SCOPED_TRACE(where);
  EXPECT_EQ(f.id, hex(e["id"]));
  EXPECT_EQ(f.size, e["dlc"].get<int>());
  EXPECT_EQ(hex_bytes(f.data.data(), f.size), e["data"].get<std::string>());
  Message m;
  ASSERT_EQ(decode(f, m), DecodeError::ok);
  EXPECT_EQ(type_name(m), e["type"].get<std::string>());
  if (e.contains("node")) {
    EXPECT_EQ(m.kind == Kind::nmt ? m.nmt_target : m.node, e["node"].get<int>());
  }
  if (e.contains("command")) {
    EXPECT_EQ(m.nmt_command, kNmt.at(e["command"]));
  }
  if (e.contains("state")) {
    EXPECT_EQ(m.state, kState.at(e["state"]));
  }
  if (e.contains("counter")) {
    EXPECT_TRUE(m.has_counter);
    EXPECT_EQ(m.sync_counter, e["counter"].get<int>());
  }
  if (e.contains("ccs")) {
    EXPECT_EQ(m.sdo.service, kCcs.at(e["ccs"]));
  }
  if (e.contains("scs")) {
    EXPECT_EQ(m.sdo.service, kScs.at(e["scs"]));
  }
  if (e.contains("index")) {
    EXPECT_EQ(m.sdo.index, hex(e["index"]));
  }
  if (e.contains("subindex")) {
    EXPECT_EQ(m.sdo.subindex, e["subindex"].get<int>());
  }
  if (e.contains("expedited")) {
    EXPECT_EQ(m.sdo.expedited, e["expedited"].get<bool>());
  }
  if (e.contains("size")) {
    EXPECT_EQ(m.sdo.size, e["size"].get<unsigned>());
  }
  if (e.contains("value")) {
    EXPECT_EQ(m.sdo.value, hex(e["value"]));
  }
  if (e.contains("abort_code")) {
    EXPECT_EQ(m.sdo.abort_code, hex(e["abort_code"]));
  }
  if (e.contains("error_code")) {
    EXPECT_EQ(m.error_code, hex(e["error_code"]));
  }
  if (e.contains("error_register")) {
    EXPECT_EQ(m.error_register, hex(e["error_register"]));
  }
  if (e.contains("manufacturer")) {
    EXPECT_EQ(hex_bytes(m.manufacturer.data(), 5), e["manufacturer"].get<std::string>());
  }
  if (e.contains("decoded")) {
    // The PDO's application view: TPDO1 digital inputs (two bytes), TPDO2
    // four int16 analog inputs.
    for (const auto& [key, value] : e["decoded"].items()) {
      if (value.is_array()) {
        for (std::size_t i = 0; i < value.size(); ++i) {
          const auto v = static_cast<std::int16_t>(m.data[2 * i] | (m.data[2 * i + 1] << 8));
          EXPECT_EQ(v, value[i].get<int>()) << key;
        }
      } else {
        const std::size_t byte = key.find(":02") != std::string::npos ? 1 : 0;
        EXPECT_EQ(m.data[byte], hex(value)) << key;
      }
    }
  }
}

}  // namespace

TEST(CanopenRecordings, SixExcerptsDecodeToTheirExpectedFields) {
  std::ifstream in(kDir + "expected.json");
  ASSERT_TRUE(in) << kDir;
  const json expected = json::parse(in);
  ASSERT_EQ(expected.size(), 6U);
  std::size_t total = 0;
  for (const auto& [file, spec] : expected.items()) {
    hal::CanLogReader log;
    ASSERT_TRUE(log.open((kDir + file).c_str()).ok()) << file;
    const json& frames = spec["frames"];
    hal::CanFrame f;
    std::size_t n = 0;
    while (log.read(f, 0).ok()) {
      ASSERT_LT(n, frames.size()) << file;
      check_frame(f, frames[n], file + " frame " + std::to_string(n));
      ++n;
    }
    EXPECT_EQ(n, frames.size()) << file;
    EXPECT_EQ(log.bad_lines(), 0U) << file;
    total += n;
  }
  EXPECT_EQ(total, 304U);
}

TEST(CanopenRecordings, WholeConformanceRunMatchesTheReportAndItsSummary) {
  // The report's lines give each frame's direction, which a candump log has not.
  std::ifstream report(kDir + "cct-report-can-lines.txt");
  ASSERT_TRUE(report);
  struct Line {
    std::uint32_t id;
    bool tx;
    std::string data;
  };
  std::vector<Line> lines;
  for (std::string l; std::getline(report, l);) {
    // One report line has another heading run into it: find the marker anywhere.
    const auto test_can = l.find("Test CAN");
    const auto at = test_can == std::string::npos ? test_can : l.find("CAN1", test_can);
    if (at == std::string::npos) continue;
    std::istringstream s(l.substr(at + 4));
    std::string id, dir, sd, byte;
    int dlc = 0;
    s >> id >> dir >> sd >> dlc;
    Line x{hex(id), dir == "Tx", ""};
    for (int i = 0; i < dlc && s >> byte; ++i) x.data += byte;
    lines.push_back(x);
  }
  ASSERT_EQ(lines.size(), 17720U);

  std::ifstream sin(kDir + "cct-all.summary.json");
  const json summary = json::parse(sin);
  hal::CanLogReader log;
  ASSERT_TRUE(log.open((kDir + "cct-all.log").c_str()).ok());
  std::map<std::string, int> by_type;
  std::map<std::string, int> errors;
  hal::CanFrame f;
  std::size_t n = 0;
  while (log.read(f, 0).ok()) {
    ASSERT_LT(n, lines.size());
    ASSERT_EQ(f.id, lines[n].id) << "frame " << n;
    ASSERT_EQ(hex_bytes(f.data.data(), f.size), lines[n].data) << "frame " << n;
    Message m;
    const DecodeError e = decode(f, m);
    if (e != DecodeError::ok) {
      // The tool's test 2.7 sends a request with command specifier 7, which
      // does not exist (the device answers with abort 0x05040001): the one
      // frame of the run the decoder must refuse. The summary counts it by
      // its identifier.
      ++errors[to_string(e)];
      EXPECT_EQ(e, DecodeError::bad_command) << "frame " << n;
      EXPECT_EQ(f.id, 0x604U);
      EXPECT_EQ(f.data[0] >> 5, 7);
      ++by_type["SDO request (Tx)"];
      hal::CanFrame answer;
      ASSERT_TRUE(log.read(answer, 0).ok());
      ++n;
      Message a;
      ASSERT_EQ(decode(answer, a), DecodeError::ok);
      EXPECT_EQ(a.sdo.service, SdoService::abort);
      EXPECT_EQ(a.sdo.abort_code, 0x05040001U);
      ++by_type[type_name(a) + (lines[n].tx ? " (Tx)" : " (Rx)")];
    } else {
      // The summary names SYNC and EMCY as the report does; TPDO1/2 with their number.
      ++by_type[type_name(m) + (lines[n].tx ? " (Tx)" : " (Rx)")];
    }
    ++n;
  }
  EXPECT_EQ(n, summary["frames"].get<std::size_t>());
  EXPECT_EQ(log.bad_lines(), 0U);
  ASSERT_EQ(errors.size(), 1U);
  EXPECT_EQ(errors.begin()->second, 1);
  std::map<std::string, int> want;
  for (const auto& [k, v] : summary["by_type"].items()) want[k] = v.get<int>();
  EXPECT_EQ(by_type, want);
}

TEST(CanopenEncode, ByteForByteAsRecorded) {
  auto text = [](const hal::CanFrame& f) {
    char id[8];
    std::snprintf(id, sizeof id, "%03X#", f.id);
    return id + hex_bytes(f.data.data(), f.size);
  };
  EXPECT_EQ(text(encode_nmt(NmtCommand::reset_node, 4)), "000#8104");
  EXPECT_EQ(text(encode_nmt(NmtCommand::start, 4)), "000#0104");
  EXPECT_EQ(text(encode_nmt(NmtCommand::enter_preoperational, 4)), "000#8004");
  EXPECT_EQ(text(encode_heartbeat(4, NmtState::boot_up)), "704#00");
  EXPECT_EQ(text(encode_heartbeat(4, NmtState::preoperational)), "704#7F");
  EXPECT_EQ(text(encode_sync(3)), "080#03");
  EXPECT_EQ(text(encode_sync()), "080#");
  EXPECT_EQ(text(encode_sdo_upload_request(4, 0x1000, 0)), "604#4000100000000000");
  EXPECT_EQ(text(encode_sdo_upload_response(4, 0x1000, 0, 0x000F0191, 4)), "584#4300100091010F00");
  EXPECT_EQ(text(encode_sdo_upload_response(4, 0x1017, 0, 0, 2)), "584#4B17100000000000");
  EXPECT_EQ(text(encode_sdo_download_expedited(4, 0x1011, 1, 0x64616F6C, 4)), "604#231110016C6F6164");
  EXPECT_EQ(text(encode_sdo_download_expedited(4, 0x1017, 0, 100, 2)), "604#2B17100064000000");
  EXPECT_EQ(text(encode_sdo_download_expedited(4, 0x1800, 2, 0xFE, 1)), "604#2F001802FE000000");
  EXPECT_EQ(text(encode_sdo_download_response(4, 0x1011, 1)), "584#6011100100000000");
  EXPECT_EQ(text(encode_sdo_abort(4, true, 0x1000, 0, 0x06010002)), "584#8000100002000106");
  EXPECT_EQ(text(encode_emcy(4, 0x8210, 0x00, {0x04, 0x02, 0x00, 0x00, 0x00})), "084#1082000402000000");
  const std::uint8_t inputs[] = {0xFF, 0x00};
  EXPECT_EQ(text(encode_pdo(4, 1, true, inputs, 2)), "184#FF00");
  EXPECT_EQ(text(encode_pdo(4, 1, false, nullptr, 0)), "204#");
  const std::uint8_t analog[] = {0xFF, 0x03, 0xFF, 0x03, 0xFF, 0x03, 0xFF, 0x03};
  EXPECT_EQ(text(encode_pdo(4, 2, true, analog, 8)), "284#FF03FF03FF03FF03");
}

TEST(CanopenDecode, SegmentsNodeGuardingAndTime) {
  hal::CanFrame f;
  f.id = 0x584;
  f.size = 8;
  const std::uint8_t seg[] = {0x1B, 'a', 'b', 'c', 'd', 0, 0, 0};  // upload segment, toggle 1, 2 unused... (n=5)
  std::copy(std::begin(seg), std::end(seg), f.data.begin());
  Message m;
  ASSERT_EQ(decode(f, m), DecodeError::ok);
  EXPECT_EQ(m.sdo.service, SdoService::upload_segment);
  EXPECT_TRUE(m.sdo.toggle);
  EXPECT_TRUE(m.sdo.last);
  EXPECT_EQ(m.sdo.segment_size, 2);  // 7 - n, n = 5
  EXPECT_EQ(m.sdo.segment[1], 'b');
  // Segmented initiate: size announced, not expedited.
  const std::uint8_t init[] = {0x41, 0x08, 0x10, 0x00, 0x1A, 0x00, 0x00, 0x00};
  std::copy(std::begin(init), std::end(init), f.data.begin());
  ASSERT_EQ(decode(f, m), DecodeError::ok);
  EXPECT_EQ(m.sdo.service, SdoService::initiate_upload);
  EXPECT_FALSE(m.sdo.expedited);
  EXPECT_EQ(m.sdo.size, 26U);
  EXPECT_EQ(m.sdo.index, 0x1008);

  hal::CanFrame guard;
  guard.id = 0x705;
  guard.remote = true;
  guard.size = 1;
  ASSERT_EQ(decode(guard, m), DecodeError::ok);
  EXPECT_EQ(m.kind, Kind::node_guard_request);
  EXPECT_EQ(m.node, 5);
  hal::CanFrame reply;
  reply.id = 0x705;
  reply.size = 1;
  reply.data[0] = 0x85;  // toggle, operational
  ASSERT_EQ(decode(reply, m), DecodeError::ok);
  EXPECT_TRUE(m.toggle);
  EXPECT_EQ(m.state, NmtState::operational);

  hal::CanFrame time;
  time.id = 0x100;
  time.size = 6;
  const std::uint8_t t[] = {0x10, 0x27, 0x00, 0x00, 0x01, 0x02};
  std::copy(std::begin(t), std::end(t), time.data.begin());
  ASSERT_EQ(decode(time, m), DecodeError::ok);
  EXPECT_EQ(m.time_ms, 10000U);
  EXPECT_EQ(m.time_days, 0x0201);
}

TEST(CanopenDecode, RefusesWhatIsNotCanopen) {
  auto frame = [](std::uint32_t id, std::initializer_list<std::uint8_t> d) {
    hal::CanFrame f;
    f.id = id;
    f.size = static_cast<std::uint8_t>(d.size());
    std::copy(d.begin(), d.end(), f.data.begin());
    return f;
  };
  Message m;
  EXPECT_EQ(decode(frame(0x000, {0x01}), m), DecodeError::bad_length);
  EXPECT_EQ(decode(frame(0x000, {0x03, 0x04}), m), DecodeError::bad_command);
  EXPECT_EQ(decode(frame(0x000, {0x01, 0x80}), m), DecodeError::bad_node);
  EXPECT_EQ(decode(frame(0x080, {0x00}), m), DecodeError::bad_counter);
  EXPECT_EQ(decode(frame(0x080, {241}), m), DecodeError::bad_counter);
  EXPECT_EQ(decode(frame(0x080, {1, 2}), m), DecodeError::bad_length);
  EXPECT_EQ(decode(frame(0x084, {0x10, 0x82}), m), DecodeError::bad_length);
  EXPECT_EQ(decode(frame(0x604, {0x40, 0x00, 0x10}), m), DecodeError::bad_length);
  EXPECT_EQ(decode(frame(0x604, {0xE0, 0, 0, 0, 0, 0, 0, 0}), m), DecodeError::bad_command);
  EXPECT_EQ(decode(frame(0x600, {0x40, 0, 0, 0, 0, 0, 0, 0}), m), DecodeError::bad_node);
  EXPECT_EQ(decode(frame(0x180, {}), m), DecodeError::bad_node);
  EXPECT_EQ(decode(frame(0x704, {0x03}), m), DecodeError::bad_state);
  EXPECT_EQ(decode(frame(0x704, {}), m), DecodeError::bad_length);
  hal::CanFrame rtr = frame(0x204, {});
  rtr.remote = true;
  EXPECT_EQ(decode(rtr, m), DecodeError::remote_frame);
  rtr.id = 0x184;
  EXPECT_EQ(decode(rtr, m), DecodeError::ok);  // a TPDO may be requested
  EXPECT_TRUE(m.remote);
  hal::CanFrame ext = frame(0x704, {0});
  ext.extended = true;
  EXPECT_EQ(decode(ext, m), DecodeError::extended_id);
  hal::CanFrame fd = frame(0x704, {0});
  fd.fd = true;
  EXPECT_EQ(decode(fd, m), DecodeError::fd_frame);
  hal::CanFrame err = frame(0x040, {0, 0, 0, 0, 0, 0, 0, 0});
  err.error = true;
  EXPECT_EQ(decode(err, m), DecodeError::not_data_frame);
  EXPECT_EQ(decode(frame(0x7E5, {0x04}), m), DecodeError::ok);
  EXPECT_EQ(m.kind, Kind::lss);
  EXPECT_EQ(decode(frame(0x7FF, {1}), m), DecodeError::ok);
  EXPECT_EQ(m.kind, Kind::unassigned);
}
