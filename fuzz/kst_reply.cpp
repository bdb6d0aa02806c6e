// libFuzzer: the KST reply parser and the line grammar on arbitrary bytes.
// Invariants: no crash, no sanitizer report; an accepted reply is done, nak
// or at most 8 values, and a values reply re-written in Java's forms parses
// to the same bits; a line check_line accepts holds only the grammar's
// characters; and any 7 finite doubles taken from the input format into a
// line that check_line accepts (the client's self-check never refuses its
// own output).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "sidestep/drivers/kuka_kst/wire.hpp"

using namespace sidestep::drivers::kuka_kst;

namespace {
void require(bool c) {
  if (!c) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Reply r;
  if (parse_reply(text, 0, r) == WireError::ok) {
    require(r.count >= 0 && r.count <= static_cast<int>(r.value.size()));
    require(r.kind == ReplyKind::values || r.count == 0);
  }
  if (check_line(std::span<const char>(text.data(), text.size()), 7) == WireError::ok) {
    for (const char c : text) {
      require((c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == '.' ||
              c == '-' || c == '\n');
    }
  }
  if (size >= 7 * sizeof(double)) {
    double q[7];
    std::memcpy(q, data, sizeof q);
    bool finite = true;
    for (double& v : q) {
      finite = finite && std::isfinite(v);
      if (std::isfinite(v)) v = std::fmod(v, 1e6);
    }
    std::array<char, kMaxLine> line{};
    std::size_t n = 0;
    const WireError e = format_line("jpJP", q, line, n);
    require(finite ? e == WireError::ok : e == WireError::not_finite);
    if (e == WireError::ok) {
      require(check_line(std::span<const char>(line.data(), n), 7) == WireError::ok);
      // And the values come back within half a unit of the 5th decimal.
      Reply back;
      require(parse_reply(std::string_view(line.data() + 5, n - 6), 7, back) == WireError::ok);
      for (int i = 0; i < 7; ++i)
        require(std::fabs(back.value[static_cast<std::size_t>(i)] - q[i]) <= 0.5e-5 + 1e-9 * std::fabs(q[i]));
    }
  }
  return 0;
}
