// sidestep against its references, in one binary so each ratio comes from
// one run: the capsule pair (FCL narrow phase and fcl::distance), the
// kinematics (Orocos KDL), the full control cycle (the same cycle assembled
// from FCL + KDL + Eigen dynamic matrices), and the cycle's scaling with the
// number of obstacle capsules.
#include <benchmark/benchmark.h>
#include <fcl/narrowphase/distance.h>
#include <fcl/narrowphase/detail/primitive_shape_algorithm/capsule_capsule.h>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <memory>
#include <span>
#include <vector>

#include "fixture.hpp"

namespace {

using namespace sidestep::bench;

constexpr int kPairs = 4096;

// --- FCL and KDL views of the fixture ---------------------------------------------

void to_fcl(const sidestep::Capsule<double>& c, fcl::Capsuled& shape, fcl::Transform3d& pose) {
  const V d = c.b - c.a;
  shape = fcl::Capsuled(c.radius, d.norm());
  pose.setIdentity();
  pose.translation() = 0.5 * (c.a + c.b);
  if (d.norm() > 0) pose.linear() = Eigen::Quaterniond::FromTwoVectors(V::UnitZ(), d).toRotationMatrix();
}

KDL::Chain to_kdl(const Model& m) {
  KDL::Chain chain;
  for (int i = 0; i < 7; ++i) {
    const double al = m.chain.alpha_prev_rad(i);
    chain.addSegment(
        KDL::Segment(KDL::Joint(KDL::Vector::Zero(), KDL::Vector(0, -std::sin(al), std::cos(al)), KDL::Joint::RotAxis),
                     KDL::Frame(KDL::Rotation::RotX(al), KDL::Rotation::RotX(al) * KDL::Vector(0, 0, m.chain.d_m(i)))));
  }
  const auto& t = m.chain.tool.p;
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), KDL::Frame(KDL::Vector(t.x(), t.y(), t.z()))));
  return chain;
}

struct PairSet {
  std::vector<sidestep::testing::CasePair> pairs = capsule_pairs(kPairs);
  std::vector<fcl::Capsuled> s1, s2;
  std::vector<fcl::Transform3d> x1, x2;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> o1, o2;
  double max_diff_narrow = 0, max_diff_distance = 0;
  PairSet() {
    s1.resize(kPairs, fcl::Capsuled(1, 1));
    s2.resize(kPairs, fcl::Capsuled(1, 1));
    x1.resize(kPairs);
    x2.resize(kPairs);
    for (int i = 0; i < kPairs; ++i) {
      to_fcl(pairs[i].c1, s1[i], x1[i]);
      to_fcl(pairs[i].c2, s2[i], x2[i]);
      o1.push_back(std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Capsuled>(s1[i]), x1[i]));
      o2.push_back(std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Capsuled>(s2[i]), x2[i]));
      sidestep::CapsuleDistance<double> r;
      (void)sidestep::capsule_distance(pairs[i].c1, pairs[i].c2, r);
      double d = 0;
      V w1, w2;
      fcl::detail::capsuleCapsuleDistance(s1[i], x1[i], s2[i], x2[i], &d, &w1, &w2);
      max_diff_narrow = std::max(max_diff_narrow, std::abs(d - r.distance));
      if (r.distance > 0) {  // fcl::distance reports separation only
        fcl::DistanceRequestd req(true);
        fcl::DistanceResultd res;
        fcl::distance(o1[i].get(), o2[i].get(), req, res);
        max_diff_distance = std::max(max_diff_distance, std::abs(res.min_distance - r.distance));
      }
    }
  }
};

const PairSet& pair_set() {
  static const PairSet set;
  return set;
}

void per_pair(benchmark::State& state, double max_diff) {
  // Seconds per pair (the report converts to ns).
  state.counters["s_per_pair"] = benchmark::Counter(double(state.iterations()) * kPairs,
                                                    benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["max_abs_diff_m"] = max_diff;
}

// --- 1. Capsule pair ----------------------------------------------------------------

void BM_Pair_sidestep(benchmark::State& state) {
  const auto& set = pair_set();
  sidestep::CapsuleDistance<double> r;
  for (auto _ : state) {
    for (const auto& p : set.pairs) {
      benchmark::DoNotOptimize(sidestep::capsule_distance(p.c1, p.c2, r));
      benchmark::DoNotOptimize(r.distance);
    }
  }
  per_pair(state, 0.0);
}
BENCHMARK(BM_Pair_sidestep);

void BM_Pair_fcl_narrowphase(benchmark::State& state) {
  const auto& set = pair_set();
  double d = 0;
  V w1, w2;
  for (auto _ : state) {
    for (int i = 0; i < kPairs; ++i) {
      fcl::detail::capsuleCapsuleDistance(set.s1[i], set.x1[i], set.s2[i], set.x2[i], &d, &w1, &w2);
      benchmark::DoNotOptimize(d);
    }
  }
  per_pair(state, set.max_diff_narrow);
}
BENCHMARK(BM_Pair_fcl_narrowphase);

void BM_Pair_fcl_distance(benchmark::State& state) {
  const auto& set = pair_set();
  fcl::DistanceRequestd req(true);
  for (auto _ : state) {
    for (int i = 0; i < kPairs; ++i) {
      fcl::DistanceResultd res;
      benchmark::DoNotOptimize(fcl::distance(set.o1[i].get(), set.o2[i].get(), req, res));
    }
  }
  per_pair(state, set.max_diff_distance);
}
BENCHMARK(BM_Pair_fcl_distance);

// --- 2. Kinematics: FK + three point Jacobians + the EEF Jacobian ------------------

constexpr int kConfigs = 256;

void BM_Kinematics_sidestep(benchmark::State& state) {
  const Model m = model();
  const auto qs = configurations(m, kConfigs);
  sidestep::KinematicsData<double, 7> kin;
  sidestep::Mat3N<double, 7> J;
  sidestep::Mat6N<double, 7> Je;
  for (auto _ : state) {
    for (const Q& q : qs) {
      sidestep::forward_kinematics(m.chain, q, kin);
      for (int k = 0; k < 3; ++k) {
        const int link = m.capsules[k].link;
        sidestep::point_jacobian(kin, link, kin.frame[link].apply(m.capsules[k].a_local), J);
        benchmark::DoNotOptimize(J.data());
      }
      sidestep::eef_jacobian(kin, Je);
      benchmark::DoNotOptimize(Je.data());
    }
  }
  state.SetItemsProcessed(state.iterations() * kConfigs);
}
BENCHMARK(BM_Kinematics_sidestep);

void BM_Kinematics_kdl(benchmark::State& state) {
  const Model m = model();
  const auto qs = configurations(m, kConfigs);
  const KDL::Chain chain = to_kdl(m);
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainJntToJacSolver jac(chain);
  KDL::JntArray q(7);
  KDL::Frame f;
  KDL::Jacobian J(7);
  for (auto _ : state) {
    for (const Q& qe : qs) {
      q.data = qe;
      for (int k = 0; k < 3; ++k) {
        const int link = m.capsules[k].link;
        fk.JntToCart(q, f, link);
        const V& a = m.capsules[k].a_local;
        const KDL::Vector p = f * KDL::Vector(a.x(), a.y(), a.z());
        jac.JntToJac(q, J, link);
        J.changeRefPoint(p - f.p);
        benchmark::DoNotOptimize(J.data.data());
      }
      fk.JntToCart(q, f);
      jac.JntToJac(q, J);
      benchmark::DoNotOptimize(J.data.data());
    }
  }
  state.SetItemsProcessed(state.iterations() * kConfigs);
}
BENCHMARK(BM_Kinematics_kdl);

// --- 3. The full control cycle -----------------------------------------------------

/// The cycle with the all-pairs repulsion (the default; range(1) = 0) or the
/// paper's closest pair (range(1) = 1).
template <int Cap>
void time_cycle(benchmark::State& state, const sidestep::CapsuleSet<double, Cap>& obstacles) {
  const auto cm =
      controller_model(state.range(1) ? sidestep::RepulsionMode::closest_pair : sidestep::RepulsionMode::all_pairs);
  const auto in = cycle_input();
  sidestep::StepOutput<double, 7> out;
  sidestep::ControllerData<double, 7> data;
  for (auto _ : state) {
    sidestep::ControllerState<double> st;
    st.initialized = true;
    st.avoidance_enabled = true;
    benchmark::DoNotOptimize(sidestep::control_step(cm, st, data, in, obstacles, out));
    benchmark::DoNotOptimize(out.qd_cmd.data());
  }
  state.counters["d_min_m"] = out.d_min_m;
  state.counters["pairs"] = out.n_pairs;
}

void BM_Cycle_sidestep(benchmark::State& state) {
  LargeSet obstacles;
  scene(Scene::near_human, static_cast<int>(state.range(0)), obstacles);
  time_cycle(state, obstacles);
}
BENCHMARK(BM_Cycle_sidestep)->ArgsProduct({{5, 50, 500, 1000}, {0, 1}})->ArgNames({"", "closest_pair"});

/// The cycle with 1, 3 or 6 people (5 capsules each) around the robot;
/// range(1) as above. BM_Cycle_sidestep/5 is the one-person cycle.
void BM_Cycle_people(benchmark::State& state) {
  sidestep::ObstacleSet<double> obstacles;
  people_scene(static_cast<int>(state.range(0)), obstacles);
  time_cycle(state, obstacles);
}
BENCHMARK(BM_Cycle_people)->ArgsProduct({{1, 3, 6}, {0, 1}})->ArgNames({"people", "closest_pair"});

/// The cell's whole cycle (the per-body person policy, the law, the
/// supervisor on every pair, the shaper) with 1, 3 or 6 people, on a
/// steady scene: every person seen each cycle but the last, who is
/// remembered (hidden) when there are several.
void BM_Cell_people(benchmark::State& state) {
  const int people = static_cast<int>(state.range(0));
  const sidestep::RobotModel<double, 7> m = model();
  auto cell = std::make_unique<sidestep::CellController<double, 7, 16>>();
  sidestep::Path<double, 16> path;
  const auto in0 = cycle_input();
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(m.chain, in0.q_rad, kin);
  sidestep::PathSegment<double> seg;
  seg.start_m = kin.tcp.p;
  seg.end_m = kin.tcp.p + V(0, 0.3, 0);
  seg.speed_mps = 0.1;
  if (path.push(seg) != sidestep::PathStatus::ok) std::abort();
  if (!cell->make(m, sidestep::AvoidanceParams<double>{}, sidestep::CellConfig<double>{}, path).ok()) std::abort();
  sidestep::ObstacleSet<double> all, seen;
  people_scene(people, all);
  for (int i = 0; i < all.size(); ++i) {
    if (people == 1 || all.body(i) != people - 1) (void)seen.push(all[i], all.vel_a(i), all.vel_b(i), all.body(i));
  }
  sidestep::CellInput<double, 7> in;
  in.q_rad = in0.q_rad;
  in.qd_radps = in0.qd_radps;
  in.dt_ns = 1'000'000;
  in.report = sidestep::SensorReport::people;
  auto out = std::make_unique<sidestep::CellOutput<double, 7>>();
  (void)cell->step(in, all, *out);  // everybody seen once
  for (auto _ : state) {
    in.t_ns += in.dt_ns;
    if (in.t_ns > 500'000'000) {  // stay inside the person timeout
      state.PauseTiming();
      in.t_ns = 0;
      (void)cell->make(m, sidestep::AvoidanceParams<double>{}, sidestep::CellConfig<double>{}, path);
      (void)cell->step(in, all, *out);
      state.ResumeTiming();
      continue;
    }
    benchmark::DoNotOptimize(cell->step(in, seen, *out));
    benchmark::DoNotOptimize(out->qd_cmd.data());
  }
  state.counters["bodies_remembered"] = out->people.bodies_remembered;
  state.counters["pairs"] = out->law.n_pairs;
}
BENCHMARK(BM_Cell_people)->Arg(1)->Arg(3)->Arg(6)->ArgName("people");

// --- 4. Many obstacles: the set minimum, scalar against the batch ---------------

/// The iiwa's three capsules in the work pose and `n` obstacles of a scene,
/// as the scalar set and as the batch's structure of arrays (same capsules,
/// same order).
struct ManyObstacles {
  sidestep::RobotCapsuleSet<double> robot;
  std::unique_ptr<LargeSet> scalar = std::make_unique<LargeSet>();
  std::unique_ptr<LargeBatch> batch = std::make_unique<LargeBatch>();
  ManyObstacles(Scene kind, int n) {
    robot_in_work_pose(robot);
    scene(kind, n, *scalar);
    to_batch(*scalar, *batch);
  }
};

Scene scene_arg(std::int64_t k) { return k == 0 ? Scene::near_human : Scene::many_within_d0; }

void distance_counters(benchmark::State& state, const sidestep::SetDistance<double, sidestep::kMaxRobotCapsules>& r,
                       int n) {
  state.counters["d_min_m"] = r.closest.distance;
  state.counters["pairs"] = 3.0 * n;
}

/// min_distance over a CapsuleSet (the scalar kernel with its box test).
/// range(0) obstacles; range(1) 0 = near_human, 1 = many_within_d0 (every
/// obstacle within 0.15 m of the arm: the box test excludes little).
void BM_MinDistance_scalar(benchmark::State& state) {
  const ManyObstacles m(scene_arg(state.range(1)), static_cast<int>(state.range(0)));
  sidestep::SetDistance<double, sidestep::kMaxRobotCapsules> r;
  for (auto _ : state) {
    benchmark::DoNotOptimize(sidestep::min_distance(m.robot, *m.scalar, r));
    benchmark::DoNotOptimize(r.robot_min.data());
  }
  distance_counters(state, r, m.scalar->size());
}
BENCHMARK(BM_MinDistance_scalar)->ArgsProduct({{50, 500, 1000}, {0, 1}})->ArgNames({"", "dense"});

/// The same minimum over ObstacleArrays (the packet kernel per block).
void BM_MinDistance_batch(benchmark::State& state) {
  const ManyObstacles m(scene_arg(state.range(1)), static_cast<int>(state.range(0)));
  sidestep::SetDistance<double, sidestep::kMaxRobotCapsules> r;
  for (auto _ : state) {
    benchmark::DoNotOptimize(sidestep::min_distance(m.robot, *m.batch, r));
    benchmark::DoNotOptimize(r.robot_min.data());
  }
  distance_counters(state, r, m.batch->size());
}
BENCHMARK(BM_MinDistance_batch)->ArgsProduct({{50, 500, 1000}, {0, 1}})->ArgNames({"", "dense"});

/// Every one of the 3 x 1000 distances, no broad phase: capsule_distance
/// pair by pair, against batch_distances.
void BM_AllDistances_scalar(benchmark::State& state) {
  const ManyObstacles m(Scene::near_human, 1000);
  auto d = std::make_unique<LargeBatch::Distances>();
  sidestep::CapsuleDistance<double> r;
  for (auto _ : state) {
    for (int i = 0; i < m.robot.size(); ++i) {
      for (int j = 0; j < m.scalar->size(); ++j) {
        (void)sidestep::capsule_distance(m.robot[i], (*m.scalar)[j], r);
        (*d)[j] = r.distance;
      }
      benchmark::DoNotOptimize(d->data());
    }
  }
  state.counters["pairs"] = 3000;
}
BENCHMARK(BM_AllDistances_scalar);

void BM_AllDistances_batch(benchmark::State& state) {
  const ManyObstacles m(Scene::near_human, 1000);
  auto d = std::make_unique<LargeBatch::Distances>();
  for (auto _ : state) {
    for (int i = 0; i < m.robot.size(); ++i) {
      benchmark::DoNotOptimize(sidestep::batch_distances(m.robot[i], *m.batch, *d));
      benchmark::DoNotOptimize(d->data());
    }
  }
  state.counters["pairs"] = 3000;
}
BENCHMARK(BM_AllDistances_batch);

/// The same cycle assembled from the references: KDL for FK and Jacobians,
/// FCL for every capsule pair, Eigen dynamic matrices for DLS; the paper's
/// scalar equations are shared (they are a few flops either way).
void BM_Cycle_fcl_kdl(benchmark::State& state) {
  const Model m = model();
  const sidestep::AvoidanceParams<double> p;
  LargeSet obstacles;
  scene(Scene::near_human, static_cast<int>(state.range(0)), obstacles);
  std::vector<fcl::Capsuled> os(obstacles.size(), fcl::Capsuled(1, 1));
  std::vector<fcl::Transform3d> ox(obstacles.size());
  for (int j = 0; j < obstacles.size(); ++j) to_fcl(obstacles[j], os[j], ox[j]);
  const auto in = cycle_input();
  const KDL::Chain chain = to_kdl(m);
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainJntToJacSolver jac(chain);
  KDL::JntArray q(7);
  q.data = in.q_rad;
  KDL::Frame f;
  KDL::Jacobian J(7);
  Eigen::VectorXd qd_out(7);
  double d_report = 0;
  for (auto _ : state) {
    // FK and robot capsules in FCL form.
    fcl::Capsuled rs[3] = {fcl::Capsuled(1, 1), fcl::Capsuled(1, 1), fcl::Capsuled(1, 1)};
    fcl::Transform3d rx[3];
    for (int k = 0; k < 3; ++k) {
      fk.JntToCart(q, f, m.capsules[k].link);
      const V& a = m.capsules[k].a_local;
      const V& b = m.capsules[k].b_local;
      const KDL::Vector pa = f * KDL::Vector(a.x(), a.y(), a.z()), pb = f * KDL::Vector(b.x(), b.y(), b.z());
      to_fcl({V(pa.x(), pa.y(), pa.z()), V(pb.x(), pb.y(), pb.z()), m.capsules[k].radius_m}, rs[k], rx[k]);
    }
    // All pairs.
    double best = std::numeric_limits<double>::infinity();
    int bk = -1, bj = -1;
    V w1b = V::Zero(), w2b = V::Zero();
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < obstacles.size(); ++j) {
        double d;
        V w1, w2;
        fcl::detail::capsuleCapsuleDistance(rs[k], rx[k], os[j], ox[j], &d, &w1, &w2);
        if (d < best) {
          best = d;
          bk = k;
          bj = j;
          w1b = w1;
          w2b = w2;
        }
      }
    }
    const V s = (w1b - w2b).normalized();
    // J_cp at the witness point, J_e at the TCP.
    const int link = m.capsules[bk].link;
    jac.JntToJac(q, J, link);
    fk.JntToCart(q, f, link);
    J.changeRefPoint(KDL::Vector(w1b.x(), w1b.y(), w1b.z()) - f.p);
    const Eigen::MatrixXd Jcp = J.data.topRows(3);
    const V v_h = obstacles.point_velocity(bj, 0.5);
    const double v_rel = (Jcp * in.qd_radps - v_h).dot(s);
    const double d0 = sidestep::law::d0(p.d1_m, p.c_v_s, v_rel);
    const double v_rep = std::min(sidestep::law::v_rep1(p.k1_mps, d0, best, p.d_cr_m, p.v_rep_max_mps) +
                                      sidestep::law::v_rep2(sidestep::law::c(best, p.l1_m, p.l2_m), p.k2, v_rel),
                                  p.v_rep_max_mps);
    const Eigen::VectorXd v_cp = sidestep::law::gamma(0.5, p.tau_s()) * v_rep * s;
    jac.JntToJac(q, J);
    fk.JntToCart(q, f);
    const Eigen::MatrixXd Je = J.data.topRows(3);
    const V e = V(f.p.x(), f.p.y(), f.p.z()) - in.goal_m;
    const Eigen::VectorXd v_att = sidestep::law::beta(best, p.d_cr_m, d0) * (-p.k_p_per_s * e);
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(3, 3) * p.lambda_m * p.lambda_m;
    qd_out = Jcp.transpose() * (Jcp * Jcp.transpose() + I).llt().solve(v_cp) +
             Je.transpose() * (Je * Je.transpose() + I).llt().solve(v_att);
    double ratio = 0;
    for (int i = 0; i < 7; ++i) ratio = std::max(ratio, std::abs(qd_out[i]) / m.qd_max_radps[i]);
    if (ratio > 1) qd_out /= ratio;
    benchmark::DoNotOptimize(qd_out.data());
    d_report = best;
  }
  state.counters["d_min_m"] = d_report;
}
BENCHMARK(BM_Cycle_fcl_kdl)->Arg(5)->Arg(50)->Arg(500)->Arg(1000);

// --- 4b. Fixtures: segment-box distance against FCL, the limits of one cycle ------

/// The door card of config3's board (a box the tool works on) and the table.
sidestep::FixtureSet<double> door_card_cell() {
  sidestep::FixtureSet<double> set;
  sidestep::Fixture<double> card;
  card.center_m = V(0.68, 0.04, 0.45);
  card.half_extent_m = V(0.15, 0.15, 0.05);
  card.clearance_m = 0.01;
  card.workpiece = true;
  sidestep::Fixture<double> table;
  table.center_m = V(0.4, 0.0, -0.05);
  table.half_extent_m = V(0.8, 0.8, 0.05);
  table.clearance_m = 0.02;
  if (!set.push(card) || !set.push(table)) std::abort();
  return set;
}

/// Seeded segments within 0.4 m of the door card's centre (a, b).
std::vector<std::pair<V, V>> segments_near(const V& centre) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  std::vector<std::pair<V, V>> out(kPairs);
  for (auto& [a, b] : out) {
    a = centre + V(u(rng), u(rng), u(rng));
    b = centre + V(u(rng), u(rng), u(rng));
  }
  return out;
}

/// Those segments (and, with range(0) = 1, their first ends as points)
/// against the door card: sidestep's golden-section search on the box's
/// signed distance (a point: the box distance at once).
void BM_FixtureDistance_sidestep(benchmark::State& state) {
  const sidestep::Fixture<double> card = door_card_cell().items[0];
  const auto segs = segments_near(card.center_m);
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& [a, b0] = segs[k++ % segs.size()];
    const V b = state.range(0) ? a : b0;
    benchmark::DoNotOptimize(sidestep::segment_fixture_distance(a, b, card).distance);
  }
}
BENCHMARK(BM_FixtureDistance_sidestep)->Arg(0)->Arg(1)->ArgName("point");

/// The same pairs through fcl::distance (box against a capsule of radius 0,
/// libccd's GJK, as the unit test's oracle).
void BM_FixtureDistance_fcl(benchmark::State& state) {
  const sidestep::Fixture<double> card = door_card_cell().items[0];
  const auto segs = segments_near(card.center_m);
  auto box = std::make_shared<fcl::Boxd>(2 * card.half_extent_m);
  fcl::Transform3d xb = fcl::Transform3d::Identity();
  xb.translation() = card.center_m;
  fcl::DistanceRequestd req;
  req.gjk_solver_type = fcl::GST_LIBCCD;
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& [a, b] = segs[k++ % segs.size()];
    auto cap = std::make_shared<fcl::Capsuled>(0.0, (b - a).norm());
    fcl::Transform3d xc = fcl::Transform3d::Identity();
    xc.translation() = 0.5 * (a + b);
    xc.linear() = Eigen::Quaterniond::FromTwoVectors(V::UnitZ(), b - a).toRotationMatrix();
    fcl::CollisionObjectd o1(box, xb), o2(cap, xc);
    fcl::DistanceResultd res;
    fcl::distance(&o1, &o2, req, res);
    benchmark::DoNotOptimize(res.min_distance);
  }
}
BENCHMARK(BM_FixtureDistance_fcl);

/// One cycle's fixture limits in the door-card cell: the iiwa's three
/// capsules (nearest point and axis ends) against the card and the table,
/// the TCP on the card, with the shaper's motion, the second-order
/// prediction and the shaped transition's limit (1 kHz).
void BM_FixtureLimits(benchmark::State& state) {
  const Model m = model();
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(m.chain, work_pose(), kin);
  // The card under the TCP, its top face through it (the tool on the card).
  sidestep::FixtureSet<double> set = door_card_cell();
  set.items[0].center_m = kin.tcp.p - V(0, 0, 0.05);
  sidestep::RobotCapsuleSet<double> robot;
  sidestep::place_robot_capsules(m, kin, robot);
  sidestep::Mat3N<double, 7> J_tcp;
  sidestep::eef_position_jacobian(kin, J_tcp);
  std::array<sidestep::HalfSpace<double, 7>, sidestep::kMaxFixtureLimits> half{};
  sidestep::FixtureReport<double> report;
  Q qd_now = Q::Constant(0.1), qd = Q::Constant(0.2);
  const sidestep::FixturePrediction<double, 7> predict{work_pose(), qd, 0.001};
  int n = 0;
  for (auto _ : state) {
    n = sidestep::fixture_limits(set, m, kin, robot, J_tcp, 1.0, 0.1, half.data(), report, qd_now, 0.02, &predict);
    benchmark::DoNotOptimize(half.data());
  }
  state.counters["limits"] = n;
}
BENCHMARK(BM_FixtureLimits);

// --- 5. The person estimators: one update each, as a cell runs them -------------

/// One estimator's cycle, timed: `feed(t_ns, a)` hands it the samples of
/// time t (a: a slow phase for the motion), then the estimate and its five
/// capsules appended to an obstacle set, as the cell's person source does.
template <typename Estimator, typename Feed>
void time_estimator(benchmark::State& state, Estimator& est, std::int64_t period_ns, Feed&& feed) {
  sidestep::BodyEstimate<double> e;
  sidestep::ObstacleSet<double> out;
  std::int64_t t = 0;
  double a = 0;
  for (auto _ : state) {
    t += period_ns;
    a += 1e-3;
    feed(t, a);
    est.estimate(t, e);
    out.clear();
    benchmark::DoNotOptimize(sidestep::append_body_estimate(e, 0, out));
  }
  state.counters["capsules"] = out.size();
}

/// The IMU suit's body estimate (core/body_estimate.hpp): five orientation
/// samples and the laser's base at 100 Hz.
void BM_Estimator_imu_suit(benchmark::State& state) {
  sidestep::BodyEstimator<double> est;
  const Eigen::Quaterniond q0 = Eigen::Quaterniond::Identity();
  for (int i = 0; i < sidestep::kBodyImus; ++i) (void)est.imu(sidestep::ImuSite(i), q0, 0);
  (void)est.base(Eigen::Vector2d(1.2, -0.3), Eigen::Vector2d::Zero(), 0.05, 0);
  if (est.calibrate(0.0, 0) != sidestep::CalibrationStatus::ok) std::abort();
  time_estimator(state, est, 10'000'000, [&](std::int64_t t, double a) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3 * std::sin(a), V::UnitY()));
    for (int i = 0; i < sidestep::kBodyImus; ++i) benchmark::DoNotOptimize(est.imu(sidestep::ImuSite(i), q, t));
    benchmark::DoNotOptimize(
        est.base(Eigen::Vector2d(1.2, -0.3 + 0.1 * std::sin(a)), Eigen::Vector2d(0, 0.1), 0.05, t));
  });
}
BENCHMARK(BM_Estimator_imu_suit);

/// The six-degree-of-freedom tracker's body (core/tracker_body.hpp, the
/// Liberty): five positions and orientations at its 240 Hz.
void BM_Estimator_tracker(benchmark::State& state) {
  sidestep::TrackerBodyEstimator<double> est;
  const Eigen::Quaterniond q0 = Eigen::Quaterniond::Identity();
  const V p0[sidestep::kBodyImus] = {V(1.2, 0.2, 1.3), V(1.2, 0.2, 1.0), V(1.2, -0.2, 1.3), V(1.2, -0.2, 1.0),
                                     V(1.2, 0.0, 1.2)};
  for (int i = 0; i < sidestep::kBodyImus; ++i) (void)est.pose(sidestep::ImuSite(i), p0[i], q0, 0);
  if (est.calibrate(0.0, 0) != sidestep::CalibrationStatus::ok) std::abort();
  time_estimator(state, est, 4'166'667, [&](std::int64_t t, double a) {
    const V shift(0, 0.05 * std::sin(a), 0);
    for (int i = 0; i < sidestep::kBodyImus; ++i) {
      benchmark::DoNotOptimize(est.pose(sidestep::ImuSite(i), p0[i] + shift, q0, t));
    }
  });
}
BENCHMARK(BM_Estimator_tracker);

/// The laser's leg perception (core/legs.hpp): one TiM781-sized scan (811
/// beams over 270 degrees) of a wall 3 m away and two legs of a person at
/// 1.3 m, walking sideways; points, legs, pairing and the tracks.
void BM_Estimator_legs(benchmark::State& state) {
  sidestep::LegModel<double> model;
  auto data = std::make_unique<sidestep::LegData<double>>();
  constexpr int kBeams = 811;
  constexpr double kStart = -135.0, kStep = 270.0 / (kBeams - 1);
  std::vector<double> ranges(kBeams);
  auto render = [&](double y) {
    for (int i = 0; i < kBeams; ++i) {
      const double th = (kStart + kStep * i) * 3.14159265358979323846 / 180.0;
      const Eigen::Vector2d u(std::cos(th), std::sin(th));
      double r = 3.0;
      for (const double dy : {-0.1, 0.1}) {
        const Eigen::Vector2d c(1.3, y + dy);  // a leg: a circle of 6 cm
        const double b = u.dot(c), disc = b * b - (c.squaredNorm() - 0.06 * 0.06);
        if (disc >= 0 && b - std::sqrt(disc) > 0) r = std::min(r, b - std::sqrt(disc));
      }
      ranges[i] = r;
    }
  };
  std::int64_t t = 0;
  double y = -0.5;
  for (auto _ : state) {
    state.PauseTiming();
    y = y > 0.5 ? -0.5 : y + 0.01;  // 0.15 m/s at the scanner's 15 Hz
    render(y);
    state.ResumeTiming();
    t += 66'666'667;
    sidestep::perceive(model, *data, std::span<const double>(ranges.data(), ranges.size()), kStart, kStep, t);
    benchmark::DoNotOptimize(data.get());
  }
  int confirmed = 0;
  for (const auto& k : data->tracker.tracks) confirmed += k.state == sidestep::TrackState::confirmed;
  state.counters["confirmed_tracks"] = confirmed;
}
BENCHMARK(BM_Estimator_legs);

}  // namespace

BENCHMARK_MAIN();
