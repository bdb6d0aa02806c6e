#include "sidestep/drivers/flexisoft_gcan/gateway.hpp"

#include <algorithm>

namespace sidestep::drivers::flexisoft_gcan {

const char* to_string(Meaning m) noexcept {
  switch (m) {
    case Meaning::none:
      return "none";
    case Meaning::emergency_stop:
      return "emergency_stop";
    case Meaning::protective_stop:
      return "protective_stop";
    case Meaning::acknowledge:
      return "acknowledge";
    case Meaning::reduced_speed:
      return "reduced_speed";
  }
  return "?";
}

const char* to_string(MapError e) noexcept {
  switch (e) {
    case MapError::ok:
      return "ok";
    case MapError::out_of_range:
      return "must be TxPDO 1-4, byte 0-7, bit 0-7";
    case MapError::shared_bit:
      return "shares its bit with another meaning";
  }
  return "?";
}

const char* to_string(PdoError e) noexcept {
  switch (e) {
    case PdoError::ok:
      return "ok";
    case PdoError::not_ours:
      return "not the gateway's TxPDO";
    case PdoError::remote:
      return "a remote request";
    case PdoError::bad_length:
      return "not 8 bytes";
  }
  return "?";
}

MapError check(const BitMap& map, Meaning& which) noexcept {
  struct Entry {
    Meaning meaning;
    BitRef ref;
  };
  const Entry entries[] = {{Meaning::emergency_stop, map.emergency_stop},
                           {Meaning::protective_stop, map.protective_stop},
                           {Meaning::acknowledge, map.acknowledge},
                           {Meaning::reduced_speed, map.reduced_speed}};
  const std::size_t count = map.has_reduced_speed ? 4 : 3;
  for (std::size_t i = 0; i < count; ++i) {
    which = entries[i].meaning;
    if (!entries[i].ref.valid()) return MapError::out_of_range;
    for (std::size_t j = 0; j < i; ++j) {
      if (entries[j].ref == entries[i].ref) return MapError::shared_bit;
    }
  }
  which = Meaning::none;
  return MapError::ok;
}

PdoError take_tpdo(const canopen::Message& m, std::uint8_t node, std::int64_t t_ns, ProcessImage& image) noexcept {
  if (m.kind != canopen::Kind::tpdo || m.node != node || m.pdo < 1 || m.pdo > kPdos) return PdoError::not_ours;
  if (m.remote) return PdoError::remote;
  if (m.size != kPdoBytes) return PdoError::bad_length;
  const std::size_t k = m.pdo - 1U;
  std::copy(m.data.begin(), m.data.begin() + kPdoBytes, image.data[k].begin());
  image.t_ns[k] = t_ns;
  return PdoError::ok;
}

Word read_word(const ProcessImage& image, const BitMap& map) noexcept {
  Word w;
  w.emergency_stop_ok = image.bit(map.emergency_stop);
  w.protective_stop_ok = image.bit(map.protective_stop);
  w.acknowledge = image.bit(map.acknowledge);
  w.reduced_speed = map.has_reduced_speed && image.bit(map.reduced_speed);
  const BitRef used[] = {map.emergency_stop, map.protective_stop, map.acknowledge, map.reduced_speed};
  bool first = true;
  for (std::size_t i = 0; i < (map.has_reduced_speed ? 4U : 3U); ++i) {
    const std::int64_t t = image.received(used[i].pdo);
    if (t == kNever) {
      w.oldest_ns = kNever;
      return w;
    }
    w.oldest_ns = first ? t : std::min(w.oldest_ns, t);
    first = false;
  }
  return w;
}

}  // namespace sidestep::drivers::flexisoft_gcan
