#include "robot_links.hpp"

#include <chrono>
#include <cmath>

#include "kuka_fri/emulator/emulator.hpp"
#include "kuka_kst/emulator/emulator.hpp"
#include "sidestep/boards/robot_limits.hpp"
#include "sidestep/drivers/kuka_fri/client.hpp"
#include "sidestep/drivers/kuka_kst/session.hpp"
#include "sidestep/hal/udp.hpp"
#include "sim_robot.hpp"

namespace sidestep::sim {

namespace {

constexpr std::int64_t kMs = 1'000'000;

/// Runs `step` until `done` or `patience` of real time (loopback bytes
/// arrive in microseconds; the bound only keeps a broken link from hanging
/// the run, or ends a wait for bytes that are not coming).
template <typename Step, typename Done>
bool spin(Step&& step, Done&& done, std::chrono::milliseconds patience = std::chrono::milliseconds(1000)) {
  const auto end = std::chrono::steady_clock::now() + patience;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    step();
  }
  return true;
}

VecN<double, 7> vec(const std::array<double, 7>& a) { return Eigen::Map<const VecN<double, 7>>(a.data()); }
std::array<double, 7> arr(const VecN<double, 7>& v) {
  std::array<double, 7> a{};
  for (int i = 0; i < 7; ++i) a[static_cast<std::size_t>(i)] = v[i];
  return a;
}

class Direct final : public SimRobot {
 public:
  Direct(const RobotModel<double, 7>& m, const VecN<double, 7>& q0) : robot_(m, q0) {}
  std::string start() override { return ""; }
  hal::RobotLinkStatus read_state(std::int64_t, hal::RobotState<7>& out) override { return robot_.read_state(out); }
  hal::RobotLinkStatus send(const hal::JointCommand<7>& c) override { return robot_.send(c); }
  void advance(std::int64_t t_ns, double dt) override { robot_.advance(t_ns, dt); }
  VecN<double, 7> q_true() const override {
    hal::RobotState<7> s;
    (void)const_cast<SimulatedIiwa&>(robot_).read_state(s);
    return vec(s.q_rad);
  }
  VecN<double, 7> qd_true() const override { return robot_.joint_speeds(); }
  LinkReport report() const override {
    LinkReport r;
    r.commands_sent = robot_.stats().commands_sent;
    r.commands_rejected = robot_.stats().commands_rejected;
    return r;
  }
  bool integrate_from_target() const override { return false; }

 private:
  SimulatedIiwa robot_;
};

/// KST: the DirectServo session (jpJP_) against the server emulator, TCP.
class Kst final : public SimRobot {
 public:
  Kst(const RobotModel<double, 7>& m, const VecN<double, 7>& q0, double dt) : dt_(dt) {
    drivers::kuka_kst::ServerConfig sc;
    sc.limits = boards::joint_limits_of(m);
    sc.q0_rad = arr(q0);
    server_ = std::make_unique<drivers::kuka_kst::Server>(sc, clock_);
    drivers::kuka_kst::SessionConfig kc;
    kc.limits = sc.limits;
    kc.period_ns = std::llround(dt * 1e9);
    session_ = std::make_unique<drivers::kuka_kst::Session>(kc, tcp_, clock_);
    q_prev_ = q0;
  }
  std::string start() override {
    if (!server_->listen()) return "kst: the emulator cannot listen on 127.0.0.1";
    tcp_.set_target("127.0.0.1", server_->port());
    if (!session_->start()) return std::string("kst: ") + to_string(session_->stop_reason());
    for (int i = 0; i < 400 && session_->session_state() == drivers::kuka_kst::State::configuring; ++i) {
      drivers::kuka_kst::Event e = drivers::kuka_kst::Event::none;
      // During the start wait nothing comes: a short wait, then time passes.
      (void)spin(
          [&] {
            server_->poll(clock_.now_ns(), 0);
            e = session_->poll(0);
          },
          [&] { return e != drivers::kuka_kst::Event::none; }, std::chrono::milliseconds(20));
      if (e == drivers::kuka_kst::Event::none) clock_.advance_ns(10 * kMs);
    }
    if (session_->session_state() != drivers::kuka_kst::State::servoing) {
      return std::string("kst: start-up failed: ") + to_string(session_->stop_reason());
    }
    t0_ = clock_.now_ns();
    return "";
  }
  hal::RobotLinkStatus read_state(std::int64_t, hal::RobotState<7>& out) override { return session_->read_state(out); }
  hal::RobotLinkStatus send(const hal::JointCommand<7>& c) override {
    const hal::RobotLinkStatus st = session_->send(c);
    if (st != hal::RobotLinkStatus::ok) return st;
    drivers::kuka_kst::Event e = drivers::kuka_kst::Event::none;
    (void)spin(
        [&] {
          server_->poll(clock_.now_ns(), 0);
          e = session_->poll(0);
        },
        [&] { return e != drivers::kuka_kst::Event::none; });
    return st;
  }
  void advance(std::int64_t t_ns, double) override {
    q_prev_ = vec(server_->q_rad());
    clock_.set_ns(t0_ + t_ns);
    server_->poll(clock_.now_ns(), 0);  // the servo loop runs up to now
  }
  VecN<double, 7> q_true() const override { return vec(server_->q_rad()); }
  VecN<double, 7> qd_true() const override { return (vec(server_->q_rad()) - q_prev_) / dt_; }
  LinkReport report() const override {
    LinkReport r;
    const auto& s = session_->session_stats();
    r.commands_sent = s.targets_sent;
    r.commands_rejected = session_->stats().commands_rejected;
    r.replies_late = s.late_replies + s.missing_at_send;
    r.round_trip_max_ms = static_cast<double>(s.max_round_trip_ns) * 1e-6;
    r.stop_reason = to_string(session_->stop_reason());
    return r;
  }
  bool integrate_from_target() const override { return true; }

 private:
  double dt_;
  hal::ManualClock clock_;
  hal::TcpClient tcp_{clock_};
  std::unique_ptr<drivers::kuka_kst::Server> server_;
  std::unique_ptr<drivers::kuka_kst::Session> session_;
  std::int64_t t0_ = 0;
  VecN<double, 7> q_prev_;
};

/// FRI: the client against the controller emulator, UDP; the send period is the cycle.
class Fri final : public SimRobot {
 public:
  Fri(const RobotModel<double, 7>& m, const VecN<double, 7>& q0, double dt) : dt_(dt) {
    cc_.send_period_ms = static_cast<std::uint32_t>(std::lround(dt * 1e3));
    cc_.limits = boards::joint_limits_of(m);
    cc_.q0_rad = arr(q0);
    cc_.quality_window = 32;
    kc_.limits = cc_.limits;
    q_prev_ = q0;
  }
  std::string start() override {
    if (std::fabs(cc_.send_period_ms * 1e-3 - dt_) > 1e-9 || cc_.send_period_ms < 1 || cc_.send_period_ms > 10) {
      return "fri: the control period must be a send period of 1 to 10 ms";
    }
    hal::UdpConfig u;
    u.local_address = u.peer_address = "127.0.0.1";
    if (!client_udp_.open(u).ok()) return "fri: cannot open the client's UDP socket";
    u.peer_port = client_udp_.local_port();
    if (!robot_udp_.open(u).ok()) return "fri: cannot open the emulator's UDP socket";
    ctl_ = std::make_unique<drivers::kuka_fri::Controller>(cc_, robot_udp_, hal::monotonic_clock());
    client_ = std::make_unique<drivers::kuka_fri::Client>(kc_, client_udp_, clock_);
    for (int i = 0; i < 200; ++i) {
      clock_.advance_ns(static_cast<std::int64_t>(cc_.send_period_ms) * kMs);
      exchange();
      if (client_->state() == hal::RobotLinkState::commanding) break;  // this message waits for the first target
      client_->answer_now();
      (void)ctl_->await_answer(100 * kMs);
    }
    if (client_->state() != hal::RobotLinkState::commanding) return "fri: the session did not reach COMMANDING_ACTIVE";
    t0_ = clock_.now_ns();
    return "";
  }
  /// The monitoring message of this cycle is already with the client
  /// (start() or the last advance()); its answer waits for send().
  hal::RobotLinkStatus read_state(std::int64_t, hal::RobotState<7>& out) override { return client_->read_state(out); }
  hal::RobotLinkStatus send(const hal::JointCommand<7>& c) override {
    const hal::RobotLinkStatus st = client_->send(c);  // answers the pending message
    if (st == hal::RobotLinkStatus::ok) (void)ctl_->await_answer(100 * kMs);
    return st;
  }
  /// One send period passes: the controller takes the answer, moves the
  /// robot and sends the next monitoring message, which the client takes.
  void advance(std::int64_t t_ns, double) override {
    q_prev_ = vec(ctl_->q_rad());
    clock_.set_ns(t0_ + t_ns);
    exchange();
  }
  VecN<double, 7> q_true() const override { return vec(ctl_->q_rad()); }
  VecN<double, 7> qd_true() const override { return (vec(ctl_->q_rad()) - q_prev_) / dt_; }
  LinkReport report() const override {
    LinkReport r;
    const auto& s = client_->client_stats();
    r.commands_sent = s.commanded;
    r.commands_rejected = client_->stats().commands_rejected;
    r.replies_late = ctl_->stats().late_answers + ctl_->stats().missed;
    r.round_trip_max_ms = static_cast<double>(s.max_turnaround_ns) * 1e-6;
    r.stop_reason = to_string(client_->stop_reason());
    r.robot_refused = ctl_->stats().refused;
    return r;
  }
  bool integrate_from_target() const override { return true; }

 private:
  /// The controller steps and sends; the client takes the message.
  void exchange() {
    ctl_->step(clock_.now_ns());
    drivers::kuka_fri::Event e = drivers::kuka_fri::Event::none;
    (void)spin([&] { e = client_->poll(0); }, [&] { return e != drivers::kuka_fri::Event::none; });
  }

  double dt_;
  drivers::kuka_fri::ControllerConfig cc_;
  drivers::kuka_fri::ClientConfig kc_;
  hal::ManualClock clock_;
  hal::UdpLink client_udp_{clock_};
  hal::UdpLink robot_udp_;
  std::unique_ptr<drivers::kuka_fri::Controller> ctl_;
  std::unique_ptr<drivers::kuka_fri::Client> client_;
  std::int64_t t0_ = 0;
  VecN<double, 7> q_prev_;
};

}  // namespace

const char* to_string(RobotLinkKind k) noexcept {
  switch (k) {
    case RobotLinkKind::direct:
      return "direct";
    case RobotLinkKind::kst:
      return "kst";
    case RobotLinkKind::fri:
      return "fri";
  }
  return "?";
}

std::unique_ptr<SimRobot> make_sim_robot(RobotLinkKind kind, const RobotModel<double, 7>& model,
                                         const VecN<double, 7>& q0, double dt_s) {
  switch (kind) {
    case RobotLinkKind::kst:
      return std::make_unique<Kst>(model, q0, dt_s);
    case RobotLinkKind::fri:
      return std::make_unique<Fri>(model, q0, dt_s);
    case RobotLinkKind::direct:
      break;
  }
  return std::make_unique<Direct>(model, q0);
}

}  // namespace sidestep::sim
