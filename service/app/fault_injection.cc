#include "app/fault_injection.h"

#include <charconv>
#include <stdexcept>
#include <string>

namespace goniobias::service {

namespace {

template <typename T>
bool ParseNumber(std::string_view text, T* out) {
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, *out);
  return ec == std::errc() && ptr == end;
}

}  // namespace

std::function<void(std::uint32_t, std::uint64_t)> ParseFailpoint(std::string_view spec,
                                                                 std::uint32_t workers) {
  if (spec.empty()) return {};
  const auto fail = [&](const std::string& why) {
    throw std::invalid_argument(std::string(kFailpointVariable) + "='" + std::string(spec) +
                                "': " + why + " (the one failpoint is worker_stop:W:N)");
  };
  constexpr std::string_view kWorkerStop = "worker_stop:";
  if (spec.substr(0, kWorkerStop.size()) != kWorkerStop) fail("unknown failpoint");
  const std::string_view rest = spec.substr(kWorkerStop.size());
  const std::size_t colon = rest.find(':');
  std::uint32_t worker = 0;
  std::uint64_t after = 0;
  if (colon == std::string_view::npos || !ParseNumber(rest.substr(0, colon), &worker) ||
      !ParseNumber(rest.substr(colon + 1), &after)) {
    fail("W and N must be non-negative integers");
  }
  if (worker >= workers) {
    fail("worker " + std::to_string(worker) + " does not exist (" + std::to_string(workers) +
         " workers)");
  }
  if (after == 0) fail("N must be at least 1");
  return [worker, after](std::uint32_t w, std::uint64_t processed) {
    if (w == worker && processed >= after) {
      throw std::runtime_error("failpoint worker_stop: worker " + std::to_string(w) +
                               " stopped after " + std::to_string(processed) + " messages");
    }
  };
}

}  // namespace goniobias::service
