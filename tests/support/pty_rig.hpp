// Test support: a serial device's emulator on the master side of a real
// pty and the driver's session on its slave, opened by path (as it would
// open /dev/ttyUSB0 or /dev/rfcomm0), on a manual clock. run() steps the
// clock in 1 ms and counts the session's events.
#pragma once

#include <gtest/gtest.h>
#include <pty.h>
#include <unistd.h>

#include <cstdint>
#include <map>
#include <memory>

#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::test {

template <class Emulator, class EmulatorConfig, class Session, class SessionConfig, class Event>
struct PtyRig {
  hal::ManualClock clock;
  int master = -1;
  char name[128]{};
  std::unique_ptr<hal::FdStream> device_side;
  hal::SerialStream host_side{clock};
  std::unique_ptr<Emulator> emulator;
  std::unique_ptr<Session> session;
  std::map<Event, int> events;

  PtyRig(const EmulatorConfig& ec, const SessionConfig& sc, int baud) {
    clock.set_ns(1'000'000'000);
    int slave = -1;
    EXPECT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
    device_side = std::make_unique<hal::FdStream>(master, clock);
    EXPECT_TRUE(host_side.open(name, baud).ok());
    ::close(slave);
    emulator = std::make_unique<Emulator>(ec, *device_side, clock);
    session = std::make_unique<Session>(sc, host_side, clock);
  }

  /// `ms` steps of 1 ms: the device (unless `device` is false), then up to
  /// `polls` polls of the host; `on_event(e)` sees each event. The pty hands
  /// bytes over asynchronously, so a quiet first poll waits 20 us.
  template <class OnEvent>
  void run(int ms, bool device, int polls, OnEvent&& on_event) {
    for (int i = 0; i < ms; ++i) {
      clock.advance_ns(1'000'000);
      if (device) emulator->poll(0);
      for (int k = 0; k < polls; ++k) {
        const Event e = session->poll(0);
        if (e == Event::none) {
          if (k == 0) ::usleep(20);
          continue;
        }
        ++events[e];
        on_event(e);
      }
    }
  }
};

}  // namespace sidestep::test
