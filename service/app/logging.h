// spdlog for every subcommand: one "goniobias" logger on stderr, ISO timestamps. Fast DDS's own
// log is routed into it separately, by dds/fastdds_log.h.
#pragma once

#include <string>

namespace goniobias::service {

// Installs the logger once per process; every call sets the level by name (trace debug info
// warn error critical off). Not thread-safe: call from main's thread before starting threads.
void SetupLogging(const std::string& level);

}  // namespace goniobias::service
