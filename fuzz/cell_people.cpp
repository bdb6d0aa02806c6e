// libFuzzer target: the cell's per-body person policy (core/cell.hpp) with
// several people. Each input is a run of up to 64 cycles: per cycle the
// report (people, empty, no data), which of up to ten tagged bodies the
// sensor sees (the tags fuzzed: kNoBody, small, large, negative), each
// body's capsules and velocities (possibly NaN, inf, huge), the period;
// the configuration (timeout, trusted empty scans, strategy, repulsion,
// shaping) from the first bytes.
// Invariants, every cycle:
//   - the command is finite and within the joint speed limits; a refused
//     step's law command is exactly zero;
//   - unknown is not empty: against a reference model of the policy
//     written from its specification, every body seen within the timeout
//     is in the law's obstacles, with its own capsules as last seen: as
//     observed when fresh, every radius grown by person_speed x age when
//     remembered; nothing else is there;
//   - a body that times out without a trusted empty scan stops the cell
//     (person_lost), and capsules that do not fit stop it
//     (too_many_obstacles). After an overflow the reference is not
//     compared any more (the cell has dropped what it could not hold).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "fuzz_input.hpp"
#include "sidestep/core/sidestep.hpp"

namespace {

using S = double;
using V = sidestep::Vec3<S>;

void check(bool ok, const char* what, double v = 0) {
  if (!ok) {
    std::fprintf(stderr, "invariant violated: %s (%.17g)\n", what, v);
    std::abort();
  }
}

struct RefBody {
  int id;
  std::int64_t t_seen_ns;
  std::vector<sidestep::Capsule<S>> caps;
};

bool same(S a, S b) { return a == b || (std::isnan(a) && std::isnan(b)); }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  sidestep::fuzz::Input in(data, size);
  const int mode = in.byte();
  const int flags = in.byte();
  static const auto model =
      sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric);
  sidestep::AvoidanceParams<S> p;
  p.repulsion = (flags & 4) ? sidestep::RepulsionMode::closest_pair : sidestep::RepulsionMode::all_pairs;
  sidestep::CellConfig<S> cfg;
  cfg.person.trust_empty_scan = flags & 1;
  cfg.strategy = (flags & 2) ? sidestep::CellStrategy::stop : sidestep::CellStrategy::avoid;
  cfg.shape_command = !(flags & 8);
  cfg.person.timeout_ns = (1 + in.byte()) * 5'000'000LL;
  sidestep::VecN<S, 7> q;
  q << 0.0, 0.6, 0.0, -1.2, 0.0, 1.0, 0.0;
  sidestep::KinematicsData<S, 7> kin;
  sidestep::forward_kinematics(model.chain, q, kin);
  sidestep::Path<S, 16> path;
  sidestep::PathSegment<S> seg;
  seg.start_m = kin.tcp.p;
  seg.end_m = kin.tcp.p + V(0, 0.3, 0);
  seg.speed_mps = 0.1;
  if (path.push(seg) != sidestep::PathStatus::ok) return 0;
  static auto cell = std::make_unique<sidestep::CellController<S, 7, 16>>();
  static auto out = std::make_unique<sidestep::CellOutput<S, 7>>();
  if (!cell->make(model, p, cfg, path).ok()) return 0;
  const S speed = cell->config().person.speed_mps;

  // Ten candidate bodies: their tags, and where each stands.
  std::array<int, 10> tags{};
  std::array<V, 10> at{};
  for (int b = 0; b < 10; ++b) {
    const int kind = in.byte();
    tags[b] = kind < 64    ? sidestep::kNoBody
              : kind < 192 ? (kind & 15)
                           : static_cast<std::int16_t>(in.byte() | (in.byte() << 8));
    at[b] = kin.tcp.p + V(0.1 * (in.byte() % 16), 0.1 * (in.byte() % 16) - 0.8, 0.1 * (in.byte() % 16) - 0.8);
  }
  std::vector<RefBody> ref;
  bool overflowed = false;
  sidestep::CellInput<S, 7> ci;
  ci.q_rad = q;
  ci.t_ns = 0;
  sidestep::ObstacleSet<S> observed;
  const int cycles = 1 + in.byte() % 64;
  for (int k = 0; k < cycles; ++k) {
    ci.dt_ns = (1 + in.byte()) * 500'000LL;
    ci.t_ns += ci.dt_ns;
    const int r = in.byte();
    ci.report = r % 3 == 0   ? sidestep::SensorReport::people
                : r % 3 == 1 ? sidestep::SensorReport::empty
                             : sidestep::SensorReport::no_data;
    const int visible = in.byte() | (in.byte() << 8);
    observed.clear();
    if (ci.report == sidestep::SensorReport::people) {
      for (int b = 0; b < 10; ++b) {
        if (!(visible & (1 << b))) continue;
        const int n = 1 + in.byte() % 5;
        for (int c = 0; c < n; ++c) {
          const int geom = in.byte();
          const V a = at[b] + V(0.05 * c, 0, 0);
          const V e = (geom & 1) ? V(in.number(mode), in.number(mode), in.number(mode)) : V(a + V(0, 0, 0.3));
          const S radius = (geom & 2) ? in.number(mode) : S(0.05 + 0.01 * c);
          const V va = (geom & 4) ? V(in.number(mode), 0, 0) : V(V::Zero());
          (void)observed.push({a, e, radius}, va, va, tags[b]);
        }
      }
    }
    (void)cell->step(ci, observed, *out);
    const auto& o = *out;
    for (int j = 0; j < 7; ++j) {
      check(std::isfinite(o.qd_cmd[j]), "command not finite", o.qd_cmd[j]);
      check(std::abs(o.qd_cmd[j]) <= model.qd_max_radps[j] * (1 + 1e-9), "command above the speed limit", o.qd_cmd[j]);
    }
    if (o.status != sidestep::StepStatus::ok) check(o.law.qd_cmd.isZero(0), "a refused step commands motion");
    if (o.people.capsules_dropped > 0) {
      check(o.people.stop == sidestep::StopReason::too_many_obstacles, "capsules dropped without a stop");
    }
    if (o.people.stop != sidestep::StopReason::none) check(o.stop_reason != sidestep::StopReason::none, "no stop");
    if (o.people.stop == sidestep::StopReason::too_many_obstacles) overflowed = true;
    if (overflowed) continue;

    // The reference policy, from the specification.
    const bool fresh = ci.report == sidestep::SensorReport::people && !observed.empty();
    const bool empty =
        ci.report == sidestep::SensorReport::empty || (ci.report == sidestep::SensorReport::people && observed.empty());
    std::vector<RefBody> next;
    bool lost_now = false;
    for (const RefBody& b : ref) {
      bool seen = false;
      for (int i = 0; fresh && i < observed.size(); ++i) seen = seen || observed.body(i) == b.id;
      if (seen) continue;
      if (ci.t_ns - b.t_seen_ns > cfg.person.timeout_ns) {
        lost_now = lost_now || !(empty && cfg.person.trust_empty_scan);
        continue;
      }
      next.push_back(b);
    }
    for (int i = 0; fresh && i < observed.size(); ++i) {
      auto it = std::find_if(next.begin(), next.end(), [&](const RefBody& b) { return b.id == observed.body(i); });
      if (it == next.end() || it->t_seen_ns != ci.t_ns) {
        if (it != next.end()) next.erase(it);
        next.push_back({observed.body(i), ci.t_ns, {}});
        it = next.end() - 1;
      }
      it->caps.push_back(observed[i]);
    }
    ref = next;
    if (lost_now) {
      check(o.people.stop == sidestep::StopReason::person_lost, "a person timed out and the cell did not stop");
    }
    const auto& got = cell->obstacles();
    std::size_t total = 0;
    for (const RefBody& b : ref) {
      total += b.caps.size();
      const S grow = speed * sidestep::seconds<S>(ci.t_ns - b.t_seen_ns);
      std::size_t m = 0;
      for (int i = 0; i < got.size(); ++i) {
        if (got.body(i) != b.id) continue;
        check(m < b.caps.size(), "more capsules of a body than it has");
        const auto& want = b.caps[m++];
        check(same(got[i].a.x(), want.a.x()) && same(got[i].b.z(), want.b.z()), "a body's capsule moved");
        if (std::isfinite(want.radius)) {
          check(same(got[i].radius, want.radius + grow), "a body's radius is not as seen plus its growth",
                got[i].radius - want.radius);
        }
      }
      check(m == b.caps.size(), "a body seen within the timeout is missing (unknown is not empty)", b.id);
    }
    check(static_cast<std::size_t>(got.size()) == total, "the obstacles hold more than the known bodies");
    ci.q_rad += o.qd_cmd * sidestep::seconds<S>(ci.dt_ns);
    if (!ci.q_rad.allFinite()) ci.q_rad = q;
  }
  return 0;
}
