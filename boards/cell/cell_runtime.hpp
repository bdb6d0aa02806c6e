// boards/cell: sidestep-cell's runtime, the program that moves a real
// robot. It wires what exists; it decides no safety policy (the core's
// CellController with latch_stops does, hal's start_link brings the link
// up, boards/common's person sources report the person):
//
//   person I/O thread: sick_tim::Session -> perceive -> LaserPeople -> Mailbox,
//                      or polhemus_liberty::Session -> TrackerSource -> Mailbox
//   RT thread:         RobotLink::wait_cycle -> read_state -> newest person
//                      -> CellController::step -> JointTargetIntegrator
//                      -> RobotLink::send; records into SPSC rings
//   main thread:       the rings into trace.csv and events.jsonl; `ack`
//                      and `calibrate` lines on stdin or the operator's
//                      pipe; summary.json at the end
//
// The RT thread never blocks on anything but the link's cycle, never
// allocates after start-up (counted per cycle: summary.json's
// rt_allocations), and never writes to a file or a terminal.
// Times: ns on the monotonic clock; the trace's t_s counts from the start.
#pragma once

#include <string>

#include "sidestep/boards/board.hpp"

namespace sidestep::cell {

struct RunOptions {
  boards::Board board;
  std::string log_dir;     ///< trace.csv, events.jsonl, summary.json
  double duration_s = -1;  ///< > 0: end after this long with the stop ramp; else at SIGINT / SIGTERM
  bool read_stdin = true;  ///< take the operator's lines (`ack`, `calibrate`) from stdin
  /// A named pipe to take them from as well (made if missing): a cell
  /// under systemd has no stdin. Not a socket: only local users with the
  /// pipe's permission can write to it.
  std::string operator_fifo;
  /// A cyclic task: the path is closed, and each time the TCP has reached
  /// its end (within repeat_tolerance_m) the goal starts it again.
  bool repeat = false;
  double repeat_tolerance_m = 0.005;
  /// Every Nth cycle's row in trace.csv (1: every one; a soak of hours
  /// writes fewer). Events are never thinned.
  int trace_every = 1;
};

/// Whether `b` can run as a cell with this build: its robot and rate, its
/// person sensors. "" or the field and the rule.
[[nodiscard]] std::string check_board(const boards::Board& b);

/// Runs the cell to its end; the exit code (cli::Exit): 0 ended as asked,
/// 2 the robot could not be reached, 3 it refused the start-up, 4 the link
/// was lost and not restarted, 5 a log (or the operator's pipe) could not
/// be opened.
[[nodiscard]] int run(const RunOptions& o);

}  // namespace sidestep::cell
