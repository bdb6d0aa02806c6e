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
//   4. PersonTracker: an alpha-beta filter per track with nearest-neighbour
//      gating, giving position, velocity, a confidence and tentative /
//      confirmed / stale states; a track is dropped when it is lost.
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
int scan_to_points(const S* ranges, int count, S start_deg, S step_deg, const ScannerMount<S>& mount,
                   S min_range_m, S max_range_m, ScanPoints<S, MaxPoints>& out) noexcept {
  const int n = count < MaxPoints ? (count > 0 ? count : 0) : MaxPoints;
  const S deg = S(3.14159265358979323846) / S(180);
  const S cy = std::cos(mount.yaw_rad), sy = std::sin(mount.yaw_rad);
  const S flip = mount.upside_down ? S(-1) : S(1);
  for (int i = 0; i < n; ++i) {
    const S r = ranges[i];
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

struct LegParams {
  double jump_m = 0.08;          ///< a range step larger than this between neighbours splits a cluster
  int min_points = 3;            ///< fewer points: not a leg
  double width_min_m = 0.06;     ///< chord between the cluster's ends
  double width_max_m = 0.25;
  double fit_radius_min_m = 0.03, fit_radius_max_m = 0.10;  ///< circle fit of the points (a leg: 4-9 cm)
  double fit_rms_max_m = 0.015;
  double chord_beam_cos_max = 0.6;  ///< |cos| of the angle between the cluster's chord and the beam: a leg
                                     ///< faces the scanner; a surface seen at a grazing angle does not
  double pair_max_m = 0.60;      ///< two leg centres at most this far apart make a person
};

template <typename S>
struct LegCandidate {
  Vec2<S> c = Vec2<S>::Zero();  ///< centre of the leg, base frame
  S width_m = S(0);
  S radius_m = S(0);            ///< of the circle fit
};

/// Circle through the points in the least-squares sense (algebraic fit).
/// False if the system is singular (collinear points).
template <typename S, int MaxPoints>
bool fit_circle(const ScanPoints<S, MaxPoints>& pts, int first, int last, Vec2<S>& centre, S& radius,
                S& rms) noexcept {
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
  if (!(std::fabs(det) > S(1e-9) * (scale > S(0) ? scale : S(1)))) return false;
  const Eigen::Matrix<S, 3, 1> sol = A.inverse() * b;  // 3x3: fixed-size closed form
  const Vec2<S> c(sol(0) / S(2), sol(1) / S(2));
  const S r2 = sol(2) + c.squaredNorm();
  if (!(r2 > S(0))) return false;
  radius = std::sqrt(r2);
  centre = c + o;
  S e2 = S(0);
  for (int i = first; i <= last; ++i) {
    const S e = (pts.p[i] - centre).norm() - radius;
    e2 += e * e;
  }
  rms = std::sqrt(e2 / S(last - first + 1));
  return std::isfinite(radius) && std::isfinite(rms);
}

/// Segments the points and writes the leg-like clusters into `out`.
/// `origin` is the scanner's position in the base frame (for the
/// bulging-towards-the-scanner test). Returns how many were written.
template <typename S, int MaxPoints, std::size_t MaxLegs>
int detect_legs(const ScanPoints<S, MaxPoints>& pts, const Vec2<S>& origin, const LegParams& prm,
                std::array<LegCandidate<S>, MaxLegs>& out) noexcept {
  int nl = 0;
  int i = 0;
  while (i < pts.n) {
    if (!pts.valid[i]) {
      ++i;
      continue;
    }
    int j = i;
    while (j + 1 < pts.n && pts.valid[j + 1] && std::fabs(pts.range_m[j + 1] - pts.range_m[j]) <= S(prm.jump_m)) {
      ++j;
    }
    const int first = i, last = j;
    i = j + 1;
    if (last - first + 1 < prm.min_points) continue;
    const S width = (pts.p[last] - pts.p[first]).norm();
    if (width < S(prm.width_min_m) || width > S(prm.width_max_m)) continue;
    {
      const Vec2<S> chord = (pts.p[last] - pts.p[first]) / width;
      const Vec2<S> beam = ((pts.p[first] + pts.p[last]) / S(2) - origin).normalized();
      if (std::fabs(chord.dot(beam)) > S(prm.chord_beam_cos_max)) continue;
    }
    Vec2<S> c;
    S r, rms;
    if (!fit_circle(pts, first, last, c, r, rms)) continue;  // a straight piece: not a leg
    if (r < S(prm.fit_radius_min_m) || r > S(prm.fit_radius_max_m) || rms > S(prm.fit_rms_max_m)) continue;
    // The centre lies behind the points as seen from the scanner.
    const Vec2<S> mid = (pts.p[first] + pts.p[last]) / S(2);
    if (!((c - origin).norm() > (mid - origin).norm())) continue;
    if (nl < int(MaxLegs)) out[nl++] = LegCandidate<S>{c, width, r};
  }
  return nl;
}

/// One observation of a person for the tracker.
template <typename S>
struct PersonObservation {
  Vec2<S> p = Vec2<S>::Zero();
  bool both_legs = true;  ///< false: a lone leg (the other hidden or out of view)
};

/// Pairs leg candidates: repeatedly the closest remaining pair within
/// pair_max_m; what stays unpaired becomes a one-leg observation.
template <typename S, std::size_t MaxLegs, std::size_t MaxObs>
int pair_legs(const std::array<LegCandidate<S>, MaxLegs>& legs, int n, const LegParams& prm,
              std::array<PersonObservation<S>, MaxObs>& out) noexcept {
  std::array<bool, MaxLegs> used{};
  int no = 0;
  for (;;) {
    int bi = -1, bj = -1;
    S best = S(prm.pair_max_m);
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
    if (no < int(MaxObs)) out[no++] = PersonObservation<S>{(legs[bi].c + legs[bj].c) / S(2), true};
  }
  for (int i = 0; i < n; ++i) {
    if (!used[i] && no < int(MaxObs)) out[no++] = PersonObservation<S>{legs[i].c, false};
  }
  return no;
}

enum class TrackState : std::uint8_t {
  free,       ///< slot unused
  tentative,  ///< seen, not yet often enough
  confirmed,  ///< seen in enough consecutive scans: a person
  stale,      ///< confirmed, but not seen for stale_s: the position is a prediction
};

struct TrackerParams {
  double alpha = 0.5;         ///< position gain of the alpha-beta filter
  double beta = 0.2;          ///< velocity gain (x 1/dt)
  double gate_m = 0.6;        ///< an observation farther than this from a prediction is not that track's
  int confirm_hits = 3;       ///< two-leg observations before a track is confirmed
  double stale_s = 0.3;       ///< no update for this long: stale
  double lost_s = 1.0;        ///< no update for this long: dropped
  double v_max_mps = 3.0;     ///< velocity estimates are clamped to this (walking and running)
  double one_leg_weight = 0.6;///< confidence weight of a one-leg observation
  double one_leg_alpha_scale = 0.3;  ///< a lone leg is up to a stride from the person's centre: a weak
                                     ///< position update, and none of the velocity
};

template <typename S>
struct Track {
  int id = 0;
  TrackState state = TrackState::free;
  Vec2<S> p = Vec2<S>::Zero(), v = Vec2<S>::Zero();
  S confidence = S(0);  ///< [0, 1]
  int hits = 0;       ///< observations that updated it
  int pair_hits = 0;  ///< of which with both legs
  S last_seen_s = S(0), last_t_s = S(0);
};

/// Alpha-beta tracker of persons, fixed capacity. update() once per scan
/// with the scan's time (seconds, any monotonic origin).
template <typename S, int MaxTracks = 8>
class PersonTracker {
 public:
  static_assert(MaxTracks > 0);
  explicit PersonTracker(const TrackerParams& p = {}) noexcept : prm_(p) {}

  template <std::size_t MaxObs>
  void update(const std::array<PersonObservation<S>, MaxObs>& obs, int n, S t_s) noexcept {
    // Predict every live track to t.
    for (Track<S>& k : tracks_) {
      if (k.state == TrackState::free) continue;
      const S dt = t_s - k.last_t_s;
      if (dt > S(0)) k.p += k.v * dt;
      k.last_t_s = t_s;
    }
    // Associate: repeatedly the closest (track, observation) pair inside the gate.
    std::array<bool, MaxObs> taken{};
    std::array<bool, MaxTracks> updated{};
    for (;;) {
      int bt = -1, bo = -1;
      S best = S(prm_.gate_m);
      for (int t = 0; t < MaxTracks; ++t) {
        if (tracks_[t].state == TrackState::free || updated[t]) continue;
        for (int o = 0; o < n && o < int(MaxObs); ++o) {
          if (taken[o]) continue;
          const S d = (obs[o].p - tracks_[t].p).norm();
          if (d <= best) {
            best = d;
            bt = t;
            bo = o;
          }
        }
      }
      if (bt < 0) break;
      taken[bo] = updated[bt] = true;
      correct(tracks_[bt], obs[bo], t_s);
    }
    // Age the rest.
    for (int t = 0; t < MaxTracks; ++t) {
      Track<S>& k = tracks_[t];
      if (k.state == TrackState::free || updated[t]) continue;
      const S unseen = t_s - k.last_seen_s;
      if (unseen > S(prm_.lost_s) || (k.state == TrackState::tentative && unseen > S(prm_.stale_s))) {
        k = Track<S>{};
        continue;
      }
      if (k.state == TrackState::confirmed && unseen > S(prm_.stale_s)) k.state = TrackState::stale;
      k.confidence *= S(0.8);
      if (k.state == TrackState::stale) k.v *= S(0.5);  // do not extrapolate far on no evidence
    }
    // New tracks from unclaimed two-leg observations.
    for (int o = 0; o < n && o < int(MaxObs); ++o) {
      if (taken[o] || !obs[o].both_legs) continue;
      for (Track<S>& k : tracks_) {
        if (k.state != TrackState::free) continue;
        k = Track<S>{};
        k.id = next_id_++;
        k.state = TrackState::tentative;
        k.p = obs[o].p;
        k.hits = k.pair_hits = 1;
        k.confidence = S(0.2);
        k.last_seen_s = k.last_t_s = t_s;
        break;
      }
    }
  }

  [[nodiscard]] const std::array<Track<S>, MaxTracks>& tracks() const noexcept { return tracks_; }

  /// The confirmed or stale track nearest to `to` (e.g. the robot base),
  /// or nullptr when there is none.
  [[nodiscard]] const Track<S>* nearest(const Vec2<S>& to) const noexcept {
    const Track<S>* best = nullptr;
    S bd = std::numeric_limits<S>::infinity();
    for (const Track<S>& k : tracks_) {
      if (k.state != TrackState::confirmed && k.state != TrackState::stale) continue;
      const S d = (k.p - to).norm();
      if (d < bd) {
        bd = d;
        best = &k;
      }
    }
    return best;
  }

  void reset() noexcept { tracks_ = {}; }

 private:
  void correct(Track<S>& k, const PersonObservation<S>& o, S t_s) noexcept {
    const S dt = t_s - k.last_seen_s;
    const Vec2<S> r = o.p - k.p;  // innovation against the prediction
    if (o.both_legs) {
      k.p += S(prm_.alpha) * r;
      if (dt > S(1e-6)) k.v += (S(prm_.beta) / dt) * r;
    } else {
      k.p += S(prm_.alpha * prm_.one_leg_alpha_scale) * r;
    }
    const S vn = k.v.norm();
    if (vn > S(prm_.v_max_mps)) k.v *= S(prm_.v_max_mps) / vn;
    k.last_seen_s = t_s;
    ++k.hits;
    if (o.both_legs) ++k.pair_hits;
    const S w = o.both_legs ? S(1) : S(prm_.one_leg_weight);
    k.confidence = clamp01(S(0.7) * k.confidence + S(0.3) * w);
    // Confirmation needs both legs, again and again; a confirmed track
    // lives on one leg (the other hidden) as long as it is seen.
    if (k.pair_hits >= prm_.confirm_hits) k.state = TrackState::confirmed;
  }

  TrackerParams prm_;
  std::array<Track<S>, MaxTracks> tracks_{};
  int next_id_ = 1;
};

/// The whole pipeline for one scanner: points, legs, pairs, tracks. Large
/// (the point arrays): build it once, outside the control loop's stack.
template <typename S, int MaxPoints = 2048, int MaxTracks = 8>
class LegPerception {
 public:
  static constexpr std::size_t kMaxLegs = 32;
  static constexpr std::size_t kMaxObs = 32;

  LegPerception(const ScannerMount<S>& mount, const LegParams& legs = {}, const TrackerParams& trk = {},
                S min_range_m = S(0.05), S max_range_m = S(10)) noexcept
      : mount_(mount), legs_prm_(legs), tracker_(trk), min_range_m_(min_range_m), max_range_m_(max_range_m) {}

  /// One scan: ranges (m, NaN = no echo) at wire angles start_deg + i * step_deg, taken at t_s.
  void process(const S* ranges, int count, S start_deg, S step_deg, S t_s) noexcept {
    (void)scan_to_points(ranges, count, start_deg, step_deg, mount_, min_range_m_, max_range_m_, points_);
    n_legs_ = detect_legs(points_, Vec2<S>(mount_.x_m, mount_.y_m), legs_prm_, legs_);
    n_obs_ = pair_legs(legs_, n_legs_, legs_prm_, obs_);
    tracker_.update(obs_, n_obs_, t_s);
  }

  [[nodiscard]] const PersonTracker<S, MaxTracks>& tracker() const noexcept { return tracker_; }
  [[nodiscard]] const ScanPoints<S, MaxPoints>& points() const noexcept { return points_; }
  [[nodiscard]] int legs(const std::array<LegCandidate<S>, kMaxLegs>*& out) const noexcept {
    out = &legs_;
    return n_legs_;
  }
  [[nodiscard]] int observations(const std::array<PersonObservation<S>, kMaxObs>*& out) const noexcept {
    out = &obs_;
    return n_obs_;
  }
  [[nodiscard]] const ScannerMount<S>& mount() const noexcept { return mount_; }

 private:
  ScannerMount<S> mount_;
  LegParams legs_prm_;
  PersonTracker<S, MaxTracks> tracker_;
  S min_range_m_, max_range_m_;
  ScanPoints<S, MaxPoints> points_{};
  std::array<LegCandidate<S>, kMaxLegs> legs_{};
  std::array<PersonObservation<S>, kMaxObs> obs_{};
  int n_legs_ = 0, n_obs_ = 0;
};

}  // namespace sidestep
