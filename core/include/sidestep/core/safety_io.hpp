// sidestep core: the safety controller's word. A cell with a safety PLC
// (a SICK Flexi Soft behind its CANopen gateway, drivers/flexisoft_gcan)
// reads its process data every cycle; this part decides, in one place,
// what the cell does with it:
//   - the emergency-stop and protective-stop bits are active low: a 0 is a
//     stop (emergency_stop, safety_stop) in the cycle that sees it;
//   - the link is part of the word: no process data yet, data older than
//     max_age_ns, a lost gateway heartbeat or a gateway that is not
//     Operational is a stop (safety_link), and so are the stop bits' last
//     values while it lasts (they are not known);
//   - the acknowledge bit's rising edge (0 then 1, both on a fresh link) is
//     the operator's word to restart (RestartLatch::acknowledge: accepted
//     only when every stop cause has cleared);
//   - the reduced-speed bit, while 1, caps the speed override at
//     reduced_speed_ratio (the stop ramp's rate takes it there).
// A cell without a safety controller (`configured` false) gets none of it.
// Pure, noexcept, allocation-free; ages in integer nanoseconds.
#pragma once

#include <cstdint>

#include "sidestep/core/cell_common.hpp"

namespace sidestep {

/// The safety controller's process data as the cell's I/O thread last
/// read it, and the state of its link, at the cycle's start.
struct SafetyIoInput {
  bool configured = false;  ///< the board has a safety controller
  bool received = false;    ///< process data came since start
  std::int64_t age_ns = 0;  ///< the newest process data's age (ns), when received
  bool heartbeat_alive = false;
  bool operational = false;  ///< the gateway's last NMT state was Operational
  // The bits as the board maps them, read from the newest process data.
  bool emergency_stop_ok = false;   ///< the e-stop input: 1 released, 0 pressed (active low)
  bool protective_stop_ok = false;  ///< the protective-stop input: 1 clear, 0 stop (active low)
  bool acknowledge = false;         ///< the acknowledge button's level
  bool reduced_speed = false;       ///< 1: the safety logic asks for reduced speed
};

template <typename S>
struct SafetyIoConfig {
  std::int64_t max_age_ns = 100'000'000;  ///< process data older than this: the link is lost (ns)
  S reduced_speed_ratio = S(0.25);        ///< the override's cap while reduced_speed is 1, in (0, 1]
};

template <typename S>
[[nodiscard]] CellCheck<S> validate(const SafetyIoConfig<S>& c) noexcept {
  if (!config_detail::positive_ns_at_most(c.max_age_ns, 1'000'000'000)) {
    return {CellField::safety_io_age, S(c.max_age_ns), "must be in (0, 1] s"};
  }
  if (!config_detail::finite_pos(c.reduced_speed_ratio) || c.reduced_speed_ratio > S(1)) {
    return {CellField::safety_io_reduced_speed, c.reduced_speed_ratio, "must be in (0, 1]"};
  }
  return {};
}

/// Why the link part of the word failed (none: the data are fresh).
enum class SafetyLinkFault : unsigned char { none, no_data, stale, heartbeat_lost, not_operational };

[[nodiscard]] constexpr const char* to_string(SafetyLinkFault f) noexcept {
  switch (f) {
    case SafetyLinkFault::none:
      return "none";
    case SafetyLinkFault::no_data:
      return "no_data";
    case SafetyLinkFault::stale:
      return "stale";
    case SafetyLinkFault::heartbeat_lost:
      return "heartbeat_lost";
    case SafetyLinkFault::not_operational:
      return "not_operational";
  }
  return "?";
}

template <typename S>
struct SafetyIoVerdict {
  StopReason stop = StopReason::none;  ///< emergency_stop, safety_link or safety_stop (in that order)
  SafetyLinkFault link = SafetyLinkFault::none;
  bool fresh = true;          ///< the word is known this cycle (true when not configured)
  bool acknowledged = false;  ///< the acknowledge bit rose this cycle
  S speed_limit = S(1);       ///< the override's cap
};

template <typename S>
class SafetyIoMonitor {
 public:
  SafetyIoMonitor() = default;
  explicit SafetyIoMonitor(const SafetyIoConfig<S>& cfg) noexcept : cfg_(cfg) {}

  [[nodiscard]] SafetyIoVerdict<S> update(const SafetyIoInput& in) noexcept {
    SafetyIoVerdict<S> v;
    if (!in.configured) return v;
    v.link = link_fault(in);
    v.fresh = v.link == SafetyLinkFault::none;
    if (!v.fresh) {
      // Unknown is not released: the bits' last values count for nothing,
      // and an acknowledgement needs a level seen on a fresh link before it.
      v.stop = StopReason::safety_link;
      ack_known_ = false;
      v.speed_limit = cfg_.reduced_speed_ratio;
      return v;
    }
    if (!in.emergency_stop_ok) {
      v.stop = StopReason::emergency_stop;
    } else if (!in.protective_stop_ok) {
      v.stop = StopReason::safety_stop;
    }
    v.acknowledged = ack_known_ && !ack_level_ && in.acknowledge;
    ack_level_ = in.acknowledge;
    ack_known_ = true;
    v.speed_limit = in.reduced_speed ? cfg_.reduced_speed_ratio : S(1);
    return v;
  }

 private:
  [[nodiscard]] SafetyLinkFault link_fault(const SafetyIoInput& in) const noexcept {
    if (!in.received) return SafetyLinkFault::no_data;
    if (!in.heartbeat_alive) return SafetyLinkFault::heartbeat_lost;
    if (!in.operational) return SafetyLinkFault::not_operational;
    if (in.age_ns < 0 || in.age_ns > cfg_.max_age_ns) return SafetyLinkFault::stale;
    return SafetyLinkFault::none;
  }

  SafetyIoConfig<S> cfg_{};
  bool ack_known_ = false;
  bool ack_level_ = false;
};

}  // namespace sidestep
