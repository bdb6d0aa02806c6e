#include "robot_links.hpp"

#include <chrono>
#include <cmath>

#include "kuka_fri/emulator/emulator.hpp"
#include "kuka_kst/emulator/emulator.hpp"
#include "sidestep/boards/robot_limits.hpp"
#include "sidestep/drivers/kuka_fri/client.hpp"
#include "sidestep/drivers/kuka_kst/session.hpp"
#include "sidestep/hal/link_start.hpp"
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

class Direct final : public RobotWorld {
 public:
  Direct(const RobotModel<double, 7>& m, const VecN<double, 7>& q0, double dt)
      : robot_(m, q0, std::llround(dt * 1e9)) {}
  std::string start() override {
    hal::ManualClock clock;  // it commands at once: its first wait is a commanding cycle
    const hal::LinkStart s = hal::start_link(robot_, clock, {}, [](const hal::LinkStart&) { return true; });
    return s.result == hal::LinkStartResult::commanding ? "" : std::string("direct: ") + hal::to_string(s.result);
  }
  std::string restart() override {
    robot_.stop();
    return start();
  }
  bool drop_commanding() override {
    robot_.stop();
    return true;
  }
  hal::RobotLink<7>& link() override { return robot_; }
  void advance(std::int64_t t_ns, double dt) override { robot_.advance(t_ns, dt); }
  VecN<double, 7> q_true() const override { return vec(robot_.q_rad()); }
  VecN<double, 7> qd_true() const override { return robot_.joint_speeds(); }
  LinkReport report() const override {
    LinkReport r;
    r.commands_sent = robot_.stats().commands_sent;
    r.commands_rejected = robot_.stats().commands_rejected;
    return r;
  }

 private:
  SimulatedIiwa robot_;
};

/// KST: the DirectServo session (jpJP_) against the server emulator, TCP.
class Kst final : public RobotWorld {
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
    return bring_up();
  }
  std::string restart() override {
    session_->stop();
    for (int i = 0; i < 4000 && session_->session_state() == drivers::kuka_kst::State::stopping; ++i) {
      lockstep();
      (void)session_->wait_cycle(0);
    }
    session_->stop();  // stopped: `end` and close; the robot application ends
    (void)spin([&] { server_->poll(clock_.now_ns(), 0); }, [&] { return !server_->connected(); });
    server_->restart_application();  // the operator starts it again
    return bring_up();
  }
  bool drop_commanding() override { return false; }
  hal::RobotLink<7>& link() override { return *session_; }
  /// The target the simulation sent (if any) reaches the server and its
  /// reply the session; then the servo loop runs up to t_ns.
  void advance(std::int64_t t_ns, double) override {
    if (session_->session_stats().targets_sent != targets_seen_) {
      targets_seen_ = session_->session_stats().targets_sent;
      drivers::kuka_kst::Event e = drivers::kuka_kst::Event::none;
      (void)spin(
          [&] {
            server_->poll(clock_.now_ns(), 0);
            e = session_->poll(0);
          },
          [&] { return e != drivers::kuka_kst::Event::none; });
    }
    q_prev_ = vec(server_->q_rad());
    t_last_ = t_ns;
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

 private:
  /// The lockstep of a start-up or a stop: the server takes what came and
  /// answers; the session takes the answer in its wait_cycle(). While
  /// bytes flow the robot's time stands; after 20 ms of real time with no
  /// line either way (the server's start wait, a reply that is not
  /// coming), 10 ms of robot time pass.
  void lockstep() {
    server_->poll(clock_.now_ns(), 0);
    const auto& s = session_->session_stats();
    const std::uint64_t progress = s.lines_sent + s.replies;
    const auto now = std::chrono::steady_clock::now();
    if (progress != progress_) {
      progress_ = progress;
      quiet_since_ = now;
    } else if (now - quiet_since_ > std::chrono::milliseconds(20)) {
      clock_.advance_ns(10 * kMs);
      quiet_since_ = now;
    }
  }
  /// The seam's start-up (hal::start_link) in lockstep until servoing;
  /// the simulation's time continues from the robot's.
  std::string bring_up() {
    quiet_since_ = std::chrono::steady_clock::now();
    const hal::LinkStart s = hal::start_link(*session_, clock_, {}, [this](const hal::LinkStart&) {
      lockstep();
      return true;
    });
    if (s.result != hal::LinkStartResult::commanding) {
      return std::string("kst: start-up failed: ") + hal::to_string(s.result) + ": " + session_->last_error();
    }
    t0_ = clock_.now_ns() - t_last_;
    return "";
  }

  std::uint64_t targets_seen_ = 0, progress_ = 0;
  std::chrono::steady_clock::time_point quiet_since_;
  std::int64_t t_last_ = 0;
  double dt_;
  hal::ManualClock clock_;
  hal::TcpClient tcp_{clock_};
  std::unique_ptr<drivers::kuka_kst::Server> server_;
  std::unique_ptr<drivers::kuka_kst::Session> session_;
  std::int64_t t0_ = 0;
  VecN<double, 7> q_prev_;
};

/// FRI: the client against the controller emulator, UDP; the send period is the cycle.
class Fri final : public RobotWorld {
 public:
  Fri(const RobotModel<double, 7>& m, const VecN<double, 7>& q0, double dt, bool crc32) : dt_(dt) {
    cc_.framing = kc_.framing = crc32 ? drivers::kuka_fri::Framing::crc32 : drivers::kuka_fri::Framing::bare;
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
    return bring_up();
  }
  std::string restart() override {
    ctl_->restart_commanding();
    return bring_up();
  }
  bool drop_commanding() override {
    ctl_->drop_session();
    return true;
  }
  /// The monitoring message of this cycle is already with the client
  /// (start() or the last advance()); its answer waits for send().
  hal::RobotLink<7>& link() override { return *client_; }
  /// One send period passes: the controller takes the answer (the client
  /// answered when the simulation sent; a message left unanswered is
  /// answered late, with the next), moves the robot and sends the next
  /// monitoring message, which the client takes.
  void advance(std::int64_t t_ns, double) override {
    if (client_->client_stats().answered != answered_seen_) (void)ctl_->await_answer(100 * kMs);
    answered_seen_ = client_->client_stats().answered;
    q_prev_ = vec(ctl_->q_rad());
    t_last_ = t_ns;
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

 private:
  /// The seam's start-up (hal::start_link) in lockstep: each wait that
  /// found the controller's message (the client answered it by itself, in
  /// the monitoring states) lets one send period pass, and the controller
  /// takes the answer, steps and sends the next; a wait that found nothing
  /// yet waits on for it in real time (loopback: microseconds; 1 s ends
  /// it). The first commanding message waits for the simulation's target.
  std::string bring_up() {
    auto sent_at = std::chrono::steady_clock::now();
    const hal::LinkStart s = hal::start_link(*client_, clock_, {}, [&](const hal::LinkStart& so_far) {
      if (so_far.waits > 0 && so_far.last != hal::CycleStatus::cycle) {
        return std::chrono::steady_clock::now() - sent_at < std::chrono::seconds(1);
      }
      if (so_far.waits > 0) (void)ctl_->await_answer(100 * kMs);
      clock_.advance_ns(static_cast<std::int64_t>(cc_.send_period_ms) * kMs);
      ctl_->step(clock_.now_ns());
      sent_at = std::chrono::steady_clock::now();
      return true;
    });
    if (s.result != hal::LinkStartResult::commanding) {
      return std::string("fri: the session did not reach COMMANDING_ACTIVE: ") + hal::to_string(s.result) + ": " +
             client_->last_error();
    }
    answered_seen_ = client_->client_stats().answered;
    t0_ = clock_.now_ns() - t_last_;
    return "";
  }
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
  hal::UdpLink robot_udp_{hal::monotonic_clock()};  // the controller emulator waits for answers in real time
  std::unique_ptr<drivers::kuka_fri::Controller> ctl_;
  std::unique_ptr<drivers::kuka_fri::Client> client_;
  std::uint64_t answered_seen_ = 0;
  std::int64_t t0_ = 0, t_last_ = 0;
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

std::unique_ptr<RobotWorld> make_robot_world(RobotLinkKind kind, const RobotModel<double, 7>& model,
                                             const VecN<double, 7>& q0, double dt_s, bool fri_crc32) {
  switch (kind) {
    case RobotLinkKind::kst:
      return std::make_unique<Kst>(model, q0, dt_s);
    case RobotLinkKind::fri:
      return std::make_unique<Fri>(model, q0, dt_s, fri_crc32);
    case RobotLinkKind::direct:
      break;
  }
  return std::make_unique<Direct>(model, q0, dt_s);
}

}  // namespace sidestep::sim
