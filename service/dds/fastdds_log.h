// Fast DDS's own log routed into spdlog (docs/fastdds.md: Log::ClearConsumers + a LogConsumer),
// for the lifetime of one object. Construct it before the first Participant and let it outlive
// the last one: its destructor flushes Fast DDS's log and stops Fast DDS's logging thread.
#pragma once

#include <string>

namespace goniobias::service {

class FastDdsLogToSpdlog {
 public:
  // `level`: "error", "warning" or "info" (anything else: "error"). Routing is installed once per
  // process; a second object only changes the level.
  explicit FastDdsLogToSpdlog(const std::string& level);
  ~FastDdsLogToSpdlog();
  FastDdsLogToSpdlog(const FastDdsLogToSpdlog&) = delete;
  FastDdsLogToSpdlog& operator=(const FastDdsLogToSpdlog&) = delete;
};

}  // namespace goniobias::service
