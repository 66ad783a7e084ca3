// SIGINT/SIGTERM without a handler: the constructor blocks both signals in the calling thread
// (and so in every thread created afterwards, e.g. Fast DDS's), and Wait() collects them with
// sigtimedwait on the main thread. Nothing runs in signal context (there is no handler at
// all, so nothing async-signal-unsafe can run in one). Construct it before any thread is started.
#pragma once

#include <csignal>
#include <cstdint>

namespace goniobias::service {

class StopSignals {
 public:
  StopSignals();
  ~StopSignals();  // restores the previous mask (pending signals are then delivered)
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  // Waits up to timeout_ms for SIGINT or SIGTERM. Returns the signal number, or 0 on timeout.
  int Wait(std::int64_t timeout_ms);
  // Non-blocking check.
  int Poll() { return Wait(0); }

 private:
  sigset_t set_;
  sigset_t old_;
};

}  // namespace goniobias::service
