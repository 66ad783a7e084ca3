// Fault injection for the tests of the failure paths that no input reaches (a worker thread that
// stops: every per-channel exception is caught, so only a bug could stop one). Read from the
// environment variable GONIOBIAS_FAILPOINT by `serve`; unset in production, where it costs
// nothing (the pool's hook stays empty). docs/service.md, "Faults".
#pragma once

#include <cstdint>
#include <functional>
#include <string_view>

namespace goniobias::service {

// "worker_stop:W:N": worker W throws at the end of the first round after which it has taken at
// least N messages (N >= 1), outside every per-channel guard, as a bug in the worker loop would.
// Empty text: an empty hook. Throws std::invalid_argument naming the variable and what is wrong.
std::function<void(std::uint32_t worker, std::uint64_t processed)> ParseFailpoint(
    std::string_view spec, std::uint32_t workers);

inline constexpr const char* kFailpointVariable = "GONIOBIAS_FAILPOINT";

}  // namespace goniobias::service
