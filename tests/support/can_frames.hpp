// Test support: building CAN frames and comparing them field by field.
#pragma once

#include <algorithm>
#include <cstdint>
#include <initializer_list>

#include "sidestep/hal/can_bus.hpp"

namespace sidestep::test {

inline hal::CanFrame can_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes, bool extended = false) {
  hal::CanFrame f;
  f.id = id;
  f.extended = extended;
  f.size = static_cast<std::uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data.begin());
  return f;
}

/// Equal as a bus carries them: every flag, the size and the data bytes
/// (a remote frame has none); not the receive time.
inline bool same_can_frame(const hal::CanFrame& a, const hal::CanFrame& b) {
  return a.id == b.id && a.extended == b.extended && a.remote == b.remote && a.fd == b.fd && a.brs == b.brs &&
         a.esi == b.esi && a.error == b.error && a.size == b.size &&
         (a.remote || std::equal(a.data.begin(), a.data.begin() + a.size, b.data.begin()));
}

}  // namespace sidestep::test
