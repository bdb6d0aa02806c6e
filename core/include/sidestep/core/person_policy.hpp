// sidestep core: the person policy. Unknown is not empty.
//
// Each cycle the board reports what its sensor says:
//   people   a fresh observation, the obstacle set holds the person(s);
//   empty    a fresh observation that saw nobody;
//   no_data  nothing fresh (late scan, link down).
// The policy is per body: the obstacle set tags each capsule with the body
// it belongs to (CapsuleSet::body, a tracker's person id; the capsules
// tagged kNoBody count as one body of their own). A body that was seen and
// is no longer reported (missing from `people`, or `empty`, or `no_data`)
// is kept, as last seen, with every capsule's radius inflated by
// speed_mps x the time since it was last seen: wherever they walked since,
// they are inside. The others stay fresh. After timeout_ns the cell stops
// (ramped), unless trust_empty_scan is set and the sensor reports `empty`
// (for example a safety-rated protective field that proves the area
// empty); then that body is forgotten and work resumes. A stop for a lost
// person lasts until a fresh observation holds at least as many bodies as
// were known when the person was lost (everybody is accounted for again;
// for one person: they are seen again), or the operator calls
// acknowledge_clear(). With nobody remembered, `empty` is accepted (the
// cell starts with its area clear, and a person entering crosses the
// sensor's field); `no_data` for longer than sensor_timeout_ns stops the
// cell until data returns. The policy keeps at most kMaxCellBodies bodies
// and kMaxObstacles capsules, fresh and remembered together; more stops
// the cell (too_many_obstacles) with what fits given to the law, because a
// person it cannot hold is not a person it may forget.
// Pure, noexcept, allocation-free; time comes in as integer nanoseconds.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>

#include "sidestep/core/geometry.hpp"
#include "sidestep/core/cell_common.hpp"
#include "sidestep/core/types.hpp"

namespace sidestep {

/// The bodies the person policy keeps apart (fresh and remembered).
inline constexpr int kMaxCellBodies = 8;

/// What a person source says this cycle (see the header comment).
enum class SensorReport : unsigned char { people, empty, no_data };

[[nodiscard]] constexpr const char* to_string(SensorReport r) noexcept {
  return r == SensorReport::people ? "people" : r == SensorReport::empty ? "empty" : "no_data";
}

/// What a person source saw this cycle, for classify(): the one rule by
/// which every source (the laser person, the IMU suit, the tracker; the
/// simulation and the cell alike) turns its state into a SensorReport.
struct SourceObservation {
  bool fresh = false;     ///< the sensor delivered within its age limit (a scan, the suit's or tracker's samples)
  int bodies = 0;         ///< bodies it placed in the obstacle set
  bool unplaced = false;  ///< it knows someone is there and cannot place them (a suit whose base track is lost)
};

/// Unknown is not empty: nothing fresh, or someone the source cannot
/// place, is no_data, never empty. A fresh observation with bodies is
/// people; a fresh observation of nobody is empty (the person policy then
/// keeps a remembered person unless the board says the sensor proves
/// emptiness: PersonPolicyConfig::trust_empty_scan).
[[nodiscard]] constexpr SensorReport classify(const SourceObservation& o) noexcept {
  if (!o.fresh || o.unplaced) return SensorReport::no_data;
  return o.bodies > 0 ? SensorReport::people : SensorReport::empty;
}

/// Units in the names; times in ns.
template <typename S>
struct PersonPolicyConfig {
  S speed_mps = S(1.6);                          ///< how fast an unseen person may move (ISO 13855 walking speed)
  std::int64_t timeout_ns = 1'000'000'000;       ///< keep a lost person this long, then stop
  std::int64_t sensor_timeout_ns = 500'000'000;  ///< nothing fresh this long (nobody remembered): stop
  bool trust_empty_scan = false;                 ///< `empty` proves the area empty (a protective field)
};

/// The longest a person is remembered or silence is tolerated: never a shift.
inline constexpr std::int64_t kMaxPersonTimeout_ns = 60'000'000'000;

template <typename S>
[[nodiscard]] CellCheck<S> validate(const PersonPolicyConfig<S>& c) noexcept {
  using namespace config_detail;
  // An unseen person walks at most 10 m/s.
  if (!finite_pos(c.speed_mps) || c.speed_mps > S(10))
    return {CellField::person_speed, c.speed_mps, "must be in (0, 10] m/s"};
  if (!positive_ns_at_most(c.timeout_ns, kMaxPersonTimeout_ns)) {
    return {CellField::person_timeout, S(c.timeout_ns), "must be in (0, 60] s"};
  }
  if (!positive_ns_at_most(c.sensor_timeout_ns, kMaxPersonTimeout_ns)) {
    return {CellField::sensor_timeout, S(c.sensor_timeout_ns), "must be in (0, 60] s"};
  }
  return {};
}

/// What the policy did this cycle.
template <typename S>
struct PersonPolicyOutput {
  /// The stop the policy calls for: none, person_lost, no_sensor_data or
  /// too_many_obstacles.
  StopReason stop = StopReason::none;
  /// Whether any body is remembered, and the oldest one's age and inflation.
  bool person_remembered = false;
  std::int64_t person_age_ns = 0;
  S inflation_m = S(0);
  int bodies_fresh = 0;       ///< bodies in this cycle's observation
  int bodies_remembered = 0;  ///< bodies kept from earlier observations
  int capsules_dropped = 0;   ///< capsules that did not fit (too_many_obstacles)
};

/// The policy's state: the bodies it knows, as last seen. Make it with a
/// validated configuration; start() at the first cycle, then resolve()
/// every cycle.
template <typename S>
class PersonPolicy {
 public:
  PersonPolicy() = default;
  explicit PersonPolicy(const PersonPolicyConfig<S>& cfg) noexcept : cfg_(cfg) {}

  /// The first cycle: silence counts from now.
  void start(std::int64_t t_ns) noexcept { t_last_data_ns_ = t_ns; }

  /// One cycle: fills `obstacles` (the law's: fresh bodies as observed,
  /// remembered ones grown) from `observed` (read only for `people`).
  /// `late_ns`: how much older the observation is than the estimate's
  /// latency bound covers (a scan that came late, a sample reused while
  /// its source is not yet stale): its bodies count as seen that long ago,
  /// grown by the walking speed over it, and the timeout counts from then.
  void resolve(std::int64_t t_ns, SensorReport report, const ObstacleSet<S>& observed, ObstacleSet<S>& obstacles,
               PersonPolicyOutput<S>& out, std::int64_t late_ns = 0) noexcept {
    late_ns_ = std::max<std::int64_t>(0, late_ns);
    out = PersonPolicyOutput<S>{};
    if (report != SensorReport::no_data) t_last_data_ns_ = t_ns;
    const bool fresh = report == SensorReport::people && !observed.empty();
    const bool empty = report == SensorReport::empty || (report == SensorReport::people && observed.empty());
    Seen seen;
    if (fresh) collect_seen(observed, seen);
    if (fresh && person_lost_ && seen.n >= lost_needs_bodies_) {
      person_lost_ = false;  // everybody is accounted for again
      lost_needs_bodies_ = 0;
    }
    std::array<KnownBody, kMaxCellBodies> kept{};
    const int n_kept = keep_unseen(t_ns, empty, seen, kept);
    rebuild(t_ns, observed, seen, kept, n_kept, obstacles, out);
    if (seen.overflow) add_overflow(observed, seen, obstacles, out);
    if (seen.overflow || out.capsules_dropped > 0) {
      out.stop = StopReason::too_many_obstacles;
    } else if (person_lost_) {
      out.stop = StopReason::person_lost;
    } else if (n_known_ == 0 && t_ns - t_last_data_ns_ > cfg_.sensor_timeout_ns) {
      out.stop = StopReason::no_sensor_data;
    }
  }

  /// The operator confirms that nobody is in the cell: forget a lost person.
  void acknowledge_clear() noexcept {
    n_known_ = 0;
    person_lost_ = false;
    lost_needs_bodies_ = 0;
  }

  /// obstacles[i] of the last resolve() is a remembered person's capsule.
  [[nodiscard]] bool remembered(int i) const noexcept {
    return i >= 0 && i < kMaxObstacles && remembered_capsule_[static_cast<std::size_t>(i)];
  }

 private:
  /// A body the policy keeps: its tag, when it was last seen, and its
  /// capsules in memory_ (first, count).
  struct KnownBody {
    int id = kNoBody;
    std::int64_t t_seen_ns = 0;
    int first = 0, count = 0;
  };
  /// The bodies of this observation, in ascending tag order (stable
  /// obstacle indices, for the law's per-pair filters).
  struct Seen {
    std::array<int, kMaxCellBodies> ids{};
    int n = 0;
    bool overflow = false;  ///< more bodies than kMaxCellBodies
    [[nodiscard]] bool has(int id) const noexcept {
      bool found = false;
      for (int k = 0; k < n; ++k) found = found || ids[static_cast<std::size_t>(k)] == id;
      return found;
    }
  };

  static void collect_seen(const ObstacleSet<S>& observed, Seen& seen) noexcept {
    for (int i = 0; i < observed.size(); ++i) {
      const int id = observed.body(i);
      if (seen.has(id)) continue;
      if (seen.n == kMaxCellBodies) {
        seen.overflow = true;
        continue;
      }
      int at = seen.n++;
      for (; at > 0 && seen.ids[at - 1] > id; --at) seen.ids[at] = seen.ids[at - 1];
      seen.ids[at] = id;
    }
  }

  /// The bodies known from before and not in this observation: kept until
  /// the timeout, then forgotten (proven empty) or lost. Returns how many
  /// are kept.
  int keep_unseen(std::int64_t t_ns, bool empty, Seen& seen, std::array<KnownBody, kMaxCellBodies>& kept) noexcept {
    int n_kept = 0;
    for (int b = 0; b < n_known_; ++b) {
      const KnownBody& k = known_[b];
      if (seen.has(k.id)) continue;
      if (t_ns - k.t_seen_ns > cfg_.timeout_ns) {
        if (!(empty && cfg_.trust_empty_scan)) {
          person_lost_ = true;
          lost_needs_bodies_ = std::max(lost_needs_bodies_, n_known_);
        }
        continue;
      }
      if (n_kept + seen.n < kMaxCellBodies) {
        kept[n_kept++] = k;
      } else {
        seen.overflow = true;
      }
    }
    return n_kept;
  }

  /// The new memory and the law's obstacles, body by body in tag order.
  void rebuild(std::int64_t t_ns, const ObstacleSet<S>& observed, const Seen& seen,
               const std::array<KnownBody, kMaxCellBodies>& kept, int n_kept, ObstacleSet<S>& obstacles,
               PersonPolicyOutput<S>& out) noexcept {
    ObstacleSet<S> memory;
    obstacles.clear();
    remembered_capsule_.fill(false);
    std::array<KnownBody, kMaxCellBodies> next{};
    int n_next = 0;
    int js = 0, jk = 0;
    while (js < seen.n || jk < n_kept) {
      const bool take_seen = jk >= n_kept || (js < seen.n && seen.ids[js] < kept[jk].id);
      KnownBody nb;
      nb.id = take_seen ? seen.ids[js] : kept[jk].id;
      nb.t_seen_ns = take_seen ? t_ns - late_ns_ : kept[jk].t_seen_ns;
      nb.first = memory.size();
      const std::int64_t age = std::max<std::int64_t>(0, t_ns - nb.t_seen_ns);  // a clock step back: the law refuses it
      const S grow = cfg_.speed_mps * seconds<S>(age);
      auto keep = [&](const Capsule<S>& c, const Vec3<S>& va, const Vec3<S>& vb) noexcept {
        if (!memory.push(c, va, vb, nb.id)) {
          ++out.capsules_dropped;
          return;
        }
        ++nb.count;
        if (take_seen && late_ns_ == 0) {
          (void)obstacles.push(c, va, vb, nb.id);
        } else if (take_seen) {
          Capsule<S> grown = c;  // seen late_ns ago: wherever they walked since
          grown.radius += grow;
          (void)obstacles.push(grown, va, vb, nb.id);
        } else {
          Capsule<S> grown = c;
          grown.radius += grow;
          remembered_capsule_[static_cast<std::size_t>(obstacles.size())] = true;
          (void)obstacles.push(grown, Vec3<S>::Zero(), Vec3<S>::Zero(), nb.id);  // velocities unknown: zero
        }
      };
      if (take_seen) {
        for (int i = 0; i < observed.size(); ++i) {
          if (observed.body(i) == nb.id) keep(observed[i], observed.vel_a(i), observed.vel_b(i));
        }
        ++js;
        ++out.bodies_fresh;
      } else {
        const KnownBody& k = kept[jk];
        for (int i = k.first; i < k.first + k.count; ++i) keep(memory_[i], memory_.vel_a(i), memory_.vel_b(i));
        ++jk;
        ++out.bodies_remembered;
        out.person_remembered = true;
        if (age >= out.person_age_ns) {
          out.person_age_ns = age;
          out.inflation_m = grow;
        }
      }
      next[n_next++] = nb;
    }
    memory_ = memory;
    known_ = next;
    n_known_ = n_next;
  }

  /// Bodies beyond kMaxCellBodies: not kept, but this cycle's law sees them
  /// while the cell stops.
  static void add_overflow(const ObstacleSet<S>& observed, const Seen& seen, ObstacleSet<S>& obstacles,
                           PersonPolicyOutput<S>& out) noexcept {
    for (int i = 0; i < observed.size(); ++i) {
      if (seen.has(observed.body(i))) continue;
      if (!obstacles.push(observed[i], observed.vel_a(i), observed.vel_b(i), observed.body(i))) ++out.capsules_dropped;
    }
  }

  PersonPolicyConfig<S> cfg_{};
  std::array<bool, kMaxObstacles> remembered_capsule_{};  ///< obstacles[i] is a remembered person's
  ObstacleSet<S> memory_{};                               ///< every known body as last seen, by known_
  std::array<KnownBody, kMaxCellBodies> known_{};
  int n_known_ = 0;
  std::int64_t t_last_data_ns_ = 0;
  bool person_lost_ = false;
  int lost_needs_bodies_ = 0;  ///< a lost-person stop lifts when a fresh observation holds this many bodies
  std::int64_t late_ns_ = 0;   ///< this cycle's observation's age beyond the latency bound
};

}  // namespace sidestep
