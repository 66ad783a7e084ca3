#include "app/stop_signals.h"

#include <pthread.h>

#include <cerrno>
#include <ctime>

namespace goniobias::service {

StopSignals::StopSignals() {
  sigemptyset(&set_);
  sigaddset(&set_, SIGINT);
  sigaddset(&set_, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set_, &old_);
}

StopSignals::~StopSignals() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }

int StopSignals::Wait(std::int64_t timeout_ms) {
  if (timeout_ms < 0) timeout_ms = 0;
  timespec ts{static_cast<time_t>(timeout_ms / 1000),
              static_cast<long>((timeout_ms % 1000) * 1000000)};
  for (;;) {
    const int sig = sigtimedwait(&set_, nullptr, &ts);
    if (sig > 0) return sig;
    if (errno == EINTR) continue;  // another signal interrupted the wait: retry
    return 0;                      // EAGAIN: timeout
  }
}

}  // namespace goniobias::service
