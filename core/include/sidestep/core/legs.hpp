// sidestep core: a person's floor position from a horizontal laser scan.
//
// Pipeline (all fixed capacity, no heap, time as an argument):
//   1. scan_to_points: polar ranges -> points in the robot base frame,
//      through the scanner's mounting pose;
//   2. detect_legs: segments the points into clusters at range jumps, and
//      keeps clusters whose width and shape fit a leg (chord across the
//      beam, not along it; a circle fit: radius, residual, and the arc
//      bulging towards the scanner);
//   3. pair_legs: pairs leg candidates closer than a stride into persons;
//      a lone leg (the other one hidden behind it) is an observation of
//      lower confidence that may update a track but never starts one;
//   4. track_people: an alpha-beta filter per track with nearest-neighbour
//      gating, giving position, velocity, a confidence and tentative /
//      confirmed / stale states; a track is dropped when it is lost.
// perceive() runs all four: it reads a LegModel (mount, parameters: the
// constant part) and writes a caller-owned LegData (points, candidates,
// observations, tracks), as the control law reads its model and writes its
// data. Times are integer nanoseconds of the caller's clock; capacities are
// int template parameters.
//
// Frames. The scanner frame: x forward (the wire angle 90 deg of a SICK
// TiM), y left, z up; a wire angle a (deg) points along a - 90 deg in it.
// The mounting pose puts that frame into the robot base frame (x_m, y_m,
// z_m, yaw_rad about +z; upside_down mirrors y). Everything the tracker
// gives is in the robot base frame, on the plane of the scan.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "sidestep/core/types.hpp"

namespace sidestep {

/// Where the scanner sits in the robot base frame.
template <typename S>
struct ScannerMount {
  S x_m = S(0), y_m = S(0), z_m = S(0);  ///< the scan plane is at height z_m
  S yaw_rad = S(0);                      ///< the scanner's forward axis, about +z
  bool upside_down = false;              ///< mounted head-down: angles run the other way
};

/// Scan points in the base frame, in beam order (needed for segmentation).
template <typename S, int MaxPoints>
struct ScanPoints {
  static_assert(MaxPoints > 0);
  std::array<Vec2<S>, MaxPoints> p{};
  std::array<S, MaxPoints> range_m{};
  std::array<bool, MaxPoints> valid{};  ///< an echo inside [min, max] range
  int n = 0;
};

/// Converts ranges (m; NaN or <= 0 means no echo) taken at wire angles
/// start_deg + i * step_deg into base-frame points. Ranges outside
/// [min_range_m, max_range_m] are marked invalid. Returns the points kept
/// (the rest of `ranges` beyond MaxPoints is ignored and counted out).
template <typename S, int MaxPoints>
int scan_to_points(std::span<const S> ranges, S start_deg, S step_deg, const ScannerMount<S>& mount, S min_range_m,
                   S max_range_m, ScanPoints<S, MaxPoints>& out) noexcept {
  const int count = ranges.size() < std::size_t(MaxPoints) ? int(ranges.size()) : MaxPoints;
  const int n = count;
  const S deg = S(3.14159265358979323846) / S(180);
  const S cy = std::cos(mount.yaw_rad), sy = std::sin(mount.yaw_rad);
  const S flip = mount.upside_down ? S(-1) : S(1);
  for (int i = 0; i < n; ++i) {
    const S r = ranges[std::size_t(i)];
    const S a = (start_deg + S(i) * step_deg - S(90)) * deg;
    const bool ok = std::isfinite(r) && r > S(0) && r >= min_range_m && r <= max_range_m && std::isfinite(a);
    out.valid[i] = ok;
    out.range_m[i] = ok ? r : S(0);
    const S xs = ok ? r * std::cos(a) : S(0);
    const S ys = ok ? flip * r * std::sin(a) : S(0);
    out.p[i] = Vec2<S>(mount.x_m + cy * xs - sy * ys, mount.y_m + sy * xs + cy * ys);
  }
  out.n = n;
  return n;
}

template <typename S>
struct LegParams {
  S jump_m = S(0.08);       ///< a range step larger than this between neighbours splits a cluster
  int min_points = 3;       ///< fewer points: not a leg
  S width_min_m = S(0.06);  ///< chord between the cluster's ends
  S width_max_m = S(0.25);
  S fit_radius_min_m = S(0.03), fit_radius_max_m = S(0.10);  ///< circle fit of the points (a leg: 4-9 cm)
  S fit_rms_max_m = S(0.015);
  S chord_beam_cos_max = S(0.6);  ///< |cos| of the angle between the cluster's chord and the beam: a leg
                                  ///< faces the scanner; a surface seen at a grazing angle does not
  S pair_max_m = S(0.60);         ///< two leg centres at most this far apart make a person
};

template <typename S>
struct LegCandidate {
  Vec2<S> c = Vec2<S>::Zero();  ///< centre of the leg, base frame
  S width_m = S(0);
  S radius_m = S(0);  ///< of the circle fit
};

/// Capacities of one scan's leg candidates and person observations.
inline constexpr int kMaxLegCandidates = 32;
inline constexpr int kMaxPersonObservations = 32;
template <typename S>
using LegCandidates = std::array<LegCandidate<S>, kMaxLegCandidates>;

template <typename S>
struct CircleFit {
  bool ok = false;  ///< false: singular (collinear points) or not finite
  Vec2<S> centre = Vec2<S>::Zero();
  S radius_m = S(0);
  S rms_m = S(0);  ///< RMS of the points' distances to the circle
};

/// Circle through points first..last in the least-squares sense (algebraic fit).
template <typename S, int MaxPoints>
[[nodiscard]] CircleFit<S> fit_circle(const ScanPoints<S, MaxPoints>& pts, int first, int last) noexcept {
  CircleFit<S> f;
  // Work relative to the first point, for conditioning.
  const Vec2<S> o = pts.p[first];
  Eigen::Matrix<S, 3, 3> A = Eigen::Matrix<S, 3, 3>::Zero();
  Eigen::Matrix<S, 3, 1> b = Eigen::Matrix<S, 3, 1>::Zero();
  for (int i = first; i <= last; ++i) {
    const Vec2<S> q = pts.p[i] - o;
    const Eigen::Matrix<S, 3, 1> row(q.x(), q.y(), S(1));
    const S rhs = q.squaredNorm();
    A.noalias() += row * row.transpose();
    b.noalias() += row * rhs;
  }
  const S det = A.determinant();
  const S scale = A(0, 0) * A(1, 1) * A(2, 2);
  if (!(std::fabs(det) > S(1e-9) * (scale > S(0) ? scale : S(1)))) return f;
  const Eigen::Matrix<S, 3, 1> sol = A.inverse() * b;  // 3x3: fixed-size closed form
  const Vec2<S> c(sol(0) / S(2), sol(1) / S(2));
  const S r2 = sol(2) + c.squaredNorm();
  if (!(r2 > S(0))) return f;
  f.radius_m = std::sqrt(r2);
  f.centre = c + o;
  S e2 = S(0);
  for (int i = first; i <= last; ++i) {
    const S e = (pts.p[i] - f.centre).norm() - f.radius_m;
    e2 += e * e;
  }
  f.rms_m = std::sqrt(e2 / S(last - first + 1));
  f.ok = std::isfinite(f.radius_m) && std::isfinite(f.rms_m);
  return f;
}

/// Segments the points and writes the leg-like clusters into `out`.
/// `origin` is the scanner's position in the base frame (for the
/// bulging-towards-the-scanner test). Returns how many were written.
template <typename S, int MaxPoints>
int detect_legs(const ScanPoints<S, MaxPoints>& pts, const Vec2<S>& origin, const LegParams<S>& prm,
                LegCandidates<S>& out) noexcept {
  int nl = 0;
  int i = 0;
  while (i < pts.n) {
    if (!pts.valid[i]) {
      ++i;
      continue;
    }
    int j = i;
    while (j + 1 < pts.n && pts.valid[j + 1] && std::fabs(pts.range_m[j + 1] - pts.range_m[j]) <= prm.jump_m) {
      ++j;
    }
    const int first = i, last = j;
    i = j + 1;
    if (last - first + 1 < prm.min_points) continue;
    const S width = (pts.p[last] - pts.p[first]).norm();
    if (width < prm.width_min_m || width > prm.width_max_m) continue;
    {
      const Vec2<S> chord = (pts.p[last] - pts.p[first]) / width;
      const Vec2<S> beam = ((pts.p[first] + pts.p[last]) / S(2) - origin).normalized();
      if (std::fabs(chord.dot(beam)) > prm.chord_beam_cos_max) continue;
    }
    const CircleFit<S> fit = fit_circle(pts, first, last);
    if (!fit.ok) continue;  // a straight piece: not a leg
    const Vec2<S> c = fit.centre;
    const S r = fit.radius_m;
    if (r < prm.fit_radius_min_m || r > prm.fit_radius_max_m || fit.rms_m > prm.fit_rms_max_m) continue;
    // The centre lies behind the points as seen from the scanner.
    const Vec2<S> mid = (pts.p[first] + pts.p[last]) / S(2);
    if (!((c - origin).norm() > (mid - origin).norm())) continue;
    if (nl < kMaxLegCandidates) out[nl++] = LegCandidate<S>{c, width, r};
  }
  return nl;
}

/// One observation of a person for the tracker.
template <typename S>
struct PersonObservation {
  Vec2<S> p = Vec2<S>::Zero();
  bool both_legs = true;  ///< false: a lone leg (the other hidden or out of view)
};

template <typename S>
using PersonObservations = std::array<PersonObservation<S>, kMaxPersonObservations>;

/// Pairs leg candidates: repeatedly the closest remaining pair within
/// pair_max_m; what stays unpaired becomes a one-leg observation.
template <typename S>
int pair_legs(const LegCandidates<S>& legs, int n, const LegParams<S>& prm, PersonObservations<S>& out) noexcept {
  constexpr int MaxObs = kMaxPersonObservations;
  std::array<bool, kMaxLegCandidates> used{};
  int no = 0;
  for (;;) {
    int bi = -1, bj = -1;
    S best = prm.pair_max_m;
    for (int i = 0; i < n; ++i) {
      if (used[i]) continue;
      for (int j = i + 1; j < n; ++j) {
        if (used[j]) continue;
        const S d = (legs[i].c - legs[j].c).norm();
        if (d <= best) {
          best = d;
          bi = i;
          bj = j;
        }
      }
    }
    if (bi < 0) break;
    used[bi] = used[bj] = true;
    if (no < MaxObs) out[no++] = PersonObservation<S>{(legs[bi].c + legs[bj].c) / S(2), true};
  }
  for (int i = 0; i < n; ++i) {
    if (!used[i] && no < MaxObs) out[no++] = PersonObservation<S>{legs[i].c, false};
  }
  return no;
}

enum class TrackState : std::uint8_t {
  free,       ///< slot unused
  tentative,  ///< seen, not yet often enough
  confirmed,  ///< seen in enough consecutive scans: a person
  stale,      ///< confirmed, but not seen for stale_s: the position is a prediction
};

template <typename S>
struct TrackerParams {
  S alpha = S(0.5);                      ///< position gain of the alpha-beta filter
  S beta = S(0.2);                       ///< velocity gain (x 1/dt)
  S gate_m = S(0.6);                     ///< an observation farther than this from a prediction is not that track's
  int confirm_hits = 3;                  ///< two-leg observations before a track is confirmed
  std::int64_t stale_ns = 300'000'000;   ///< no update for this long: stale
  std::int64_t lost_ns = 1'000'000'000;  ///< no update for this long: dropped
  S v_max_mps = S(3.0);                  ///< velocity estimates are clamped to this (walking and running)
  S one_leg_weight = S(0.6);             ///< confidence weight of a one-leg observation
  S one_leg_alpha_scale = S(0.3);        ///< a lone leg is up to a stride from the person's centre: a weak
                                         ///< position update, and none of the velocity
};

template <typename S>
struct Track {
  int id = 0;
  TrackState state = TrackState::free;
  Vec2<S> p = Vec2<S>::Zero(), v = Vec2<S>::Zero();
  S confidence = S(0);  ///< [0, 1]
  int hits = 0;         ///< observations that updated it
  int pair_hits = 0;    ///< of which with both legs
  std::int64_t last_seen_ns = 0, last_t_ns = 0;
};

/// The tracker's state: a fixed number of track slots.
template <typename S, int MaxTracks = 8>
struct TrackerData {
  static_assert(MaxTracks > 0);
  std::array<Track<S>, MaxTracks> tracks{};
  int next_id = 1;
  void reset() noexcept { tracks = {}; }
};

namespace detail {
template <typename S>
void correct_track(const TrackerParams<S>& prm, Track<S>& k, const PersonObservation<S>& o,
                   std::int64_t t_ns) noexcept {
  const S dt = S(t_ns - k.last_seen_ns) / S(1e9);
  const Vec2<S> r = o.p - k.p;  // innovation against the prediction
  if (o.both_legs) {
    k.p += prm.alpha * r;
    if (dt > S(1e-6)) k.v += (prm.beta / dt) * r;
  } else {
    k.p += (prm.alpha * prm.one_leg_alpha_scale) * r;
  }
  const S vn = k.v.norm();
  if (vn > prm.v_max_mps) k.v *= prm.v_max_mps / vn;
  k.last_seen_ns = t_ns;
  ++k.hits;
  if (o.both_legs) ++k.pair_hits;
  const S w = o.both_legs ? S(1) : prm.one_leg_weight;
  k.confidence = clamp01(S(0.7) * k.confidence + S(0.3) * w);
  // Confirmation needs both legs, again and again; a confirmed track
  // lives on one leg (the other hidden) as long as it is seen.
  if (k.pair_hits >= prm.confirm_hits) k.state = TrackState::confirmed;
}
}  // namespace detail

/// One tracker update per scan, with the scan's time t_ns (any monotonic
/// origin): predict, associate (repeatedly the closest track-observation
/// pair inside the gate), correct, age the rest, start tracks from
/// unclaimed two-leg observations.
template <typename S, int MaxTracks>
void track_people(const TrackerParams<S>& prm, TrackerData<S, MaxTracks>& data, const PersonObservations<S>& obs, int n,
                  std::int64_t t_ns) noexcept {
  constexpr int MaxObs = kMaxPersonObservations;
  auto& tracks = data.tracks;
  for (Track<S>& k : tracks) {
    if (k.state == TrackState::free) continue;
    const S dt = S(t_ns - k.last_t_ns) / S(1e9);
    if (dt > S(0)) k.p += k.v * dt;
    k.last_t_ns = t_ns;
  }
  std::array<bool, MaxObs> taken{};
  std::array<bool, MaxTracks> updated{};
  for (;;) {
    int bt = -1, bo = -1;
    S best = prm.gate_m;
    for (int t = 0; t < MaxTracks; ++t) {
      if (tracks[t].state == TrackState::free || updated[t]) continue;
      for (int o = 0; o < n && o < MaxObs; ++o) {
        if (taken[o]) continue;
        const S d = (obs[o].p - tracks[t].p).norm();
        if (d <= best) {
          best = d;
          bt = t;
          bo = o;
        }
      }
    }
    if (bt < 0) break;
    taken[bo] = updated[bt] = true;
    detail::correct_track(prm, tracks[bt], obs[bo], t_ns);
  }
  for (int t = 0; t < MaxTracks; ++t) {
    Track<S>& k = tracks[t];
    if (k.state == TrackState::free || updated[t]) continue;
    const std::int64_t unseen = t_ns - k.last_seen_ns;
    if (unseen > prm.lost_ns || (k.state == TrackState::tentative && unseen > prm.stale_ns)) {
      k = Track<S>{};
      continue;
    }
    if (k.state == TrackState::confirmed && unseen > prm.stale_ns) k.state = TrackState::stale;
    k.confidence *= S(0.8);
    if (k.state == TrackState::stale) k.v *= S(0.5);  // do not extrapolate far on no evidence
  }
  for (int o = 0; o < n && o < MaxObs; ++o) {
    if (taken[o] || !obs[o].both_legs) continue;
    for (Track<S>& k : tracks) {
      if (k.state != TrackState::free) continue;
      k = Track<S>{};
      k.id = data.next_id++;
      k.state = TrackState::tentative;
      k.p = obs[o].p;
      k.hits = k.pair_hits = 1;
      k.confidence = S(0.2);
      k.last_seen_ns = k.last_t_ns = t_ns;
      break;
    }
  }
}

/// The confirmed or stale track nearest to `to` (e.g. the robot base), or
/// nullptr when there is none.
template <typename S, int MaxTracks>
[[nodiscard]] const Track<S>* nearest_person(const TrackerData<S, MaxTracks>& data, const Vec2<S>& to) noexcept {
  const Track<S>* best = nullptr;
  S bd = std::numeric_limits<S>::infinity();
  for (const Track<S>& k : data.tracks) {
    if (k.state != TrackState::confirmed && k.state != TrackState::stale) continue;
    const S d = (k.p - to).norm();
    if (d < bd) {
      bd = d;
      best = &k;
    }
  }
  return best;
}

/// The constant description of one scanner's perception.
template <typename S>
struct LegModel {
  ScannerMount<S> mount{};
  LegParams<S> legs{};
  TrackerParams<S> tracker{};
  S min_range_m = S(0.05), max_range_m = S(10);
};

/// Everything perceive() writes: the last scan's points, leg candidates and
/// observations, and the tracks. Large (the point arrays): build it once,
/// outside the control loop's stack.
template <typename S, int MaxPoints = 2048, int MaxTracks = 8>
struct LegData {
  ScanPoints<S, MaxPoints> points{};
  LegCandidates<S> legs{};
  int n_legs = 0;
  PersonObservations<S> observations{};
  int n_observations = 0;
  TrackerData<S, MaxTracks> tracker{};
};

/// One scan through the whole pipeline: ranges (m, NaN = no echo) at wire
/// angles start_deg + i * step_deg, taken at t_ns.
template <typename S, int MaxPoints, int MaxTracks>
void perceive(const LegModel<S>& m, LegData<S, MaxPoints, MaxTracks>& d, std::span<const S> ranges, S start_deg,
              S step_deg, std::int64_t t_ns) noexcept {
  (void)scan_to_points(ranges, start_deg, step_deg, m.mount, m.min_range_m, m.max_range_m, d.points);
  d.n_legs = detect_legs(d.points, Vec2<S>(m.mount.x_m, m.mount.y_m), m.legs, d.legs);
  d.n_observations = pair_legs(d.legs, d.n_legs, m.legs, d.observations);
  track_people(m.tracker, d.tracker, d.observations, d.n_observations, t_ns);
}

}  // namespace sidestep
