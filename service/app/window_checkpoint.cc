// The window checkpoint of `serve` (see window_checkpoint.h).
#include "app/window_checkpoint.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "common/clock.h"
#include "pool/checkpoint.h"

namespace goniobias::service {

namespace {

// "" once `dir` exists as a directory we may write in, else why not.
std::string EnsureDirectory(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return "cannot create it: " + ec.message();
  if (!std::filesystem::is_directory(dir, ec)) return "not a directory";
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    return std::string("cannot write in it: ") + std::strerror(errno);
  }
  return {};
}

}  // namespace

WindowCheckpoint::WindowCheckpoint(const CheckpointConfig& c)
    : dir_(c.dir),
      path_(c.dir.empty() ? "" : c.dir + "/windows.ckpt"),
      interval_ms_(c.interval_s * 1000),
      next_ms_(SteadyMs() + interval_ms_) {
  // Created at start, as the store creates its directory: a missing one made every write fail
  // while the service looked healthy, and a restart lost every window.
  if (!enabled()) return;
  if (const std::string e = EnsureDirectory(dir_); !e.empty()) {
    throw std::runtime_error("checkpoint.dir " + dir_ + ": " + e);
  }
}

void WindowCheckpoint::Restore(WorkerPool& pool) {
  if (!enabled()) return;
  bool missing = false;
  const CheckpointReadResult r = ReadCheckpointFile(path_, &missing);
  if (missing) {
    spdlog::info("serve: no window checkpoint at {} yet: windows start empty", path_);
    return;
  }
  if (!r.error.empty()) {
    const std::string aside = path_ + ".corrupt";
    const bool moved = std::rename(path_.c_str(), aside.c_str()) == 0;
    spdlog::error("serve: window checkpoint refused ({}); {}; windows start empty", r.error,
                  moved ? "moved aside to " + aside : "could not move it aside");
    return;
  }
  const RestoreReport rep = pool.Restore(r.channels);
  spdlog::info("serve: restored {} channel windows ({} samples) from {}{}", rep.channels,
               rep.samples, path_,
               rep.channels_refused + rep.samples_refused > 0
                   ? fmt::format("; refused {} channels, {} samples (first: {})",
                                 rep.channels_refused, rep.samples_refused, rep.first_refusal)
                   : std::string());
}

void WindowCheckpoint::MaybeWrite(WorkerPool& pool, std::int64_t now_ms, bool final_write) {
  if (!enabled()) return;
  // A write that finished is judged at once (/readyz), not at the next interval.
  if (writing_.valid() && writing_.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
    Finished(writing_.get(), false);
  }
  if (!final_write && (interval_ms_ <= 0 || now_ms < next_ms_)) return;
  next_ms_ = now_ms + interval_ms_;
  if (writing_.valid()) {
    if (!final_write && writing_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
      spdlog::debug("serve: window checkpoint still being written: this interval skipped");
      return;
    }
    Finished(writing_.get(), false);
  }
  const std::int64_t t0 = SteadyMs();
  auto windows = std::make_shared<std::vector<ChannelCheckpoint>>();
  if (!pool.Snapshot(windows.get(), 5000)) {
    Failed("the workers did not hand over their windows within 5 s (or ran out of memory)");
    return;
  }
  const std::int64_t snapshot_ms = SteadyMs() - t0;
  writing_ = std::async(std::launch::async, [dir = dir_, path = path_, windows, t0, snapshot_ms] {
    // A directory removed under the running service comes back with the next write.
    std::string e = EnsureDirectory(dir);
    e = e.empty() ? WriteCheckpointFile(path, *windows) : "checkpoint.dir " + dir + ": " + e;
    return Outcome{e, windows->size(), snapshot_ms, SteadyMs() - t0};
  });
  if (final_write) Finished(writing_.get(), true);
}

std::string WindowCheckpoint::failure() const {
  const std::lock_guard<std::mutex> lock(failure_mutex_);
  return failure_;
}

void WindowCheckpoint::SetFailure(const std::string& what) {
  const std::lock_guard<std::mutex> lock(failure_mutex_);
  failure_ = what;
}

void WindowCheckpoint::Finished(const Outcome& o, bool final_write) {
  if (!o.error.empty()) {
    Failed(o.error);
    return;
  }
  if (!last_error_.empty()) spdlog::info("serve: window checkpoint written again to {}", path_);
  last_error_.clear();
  SetFailure("");
  spdlog::log(final_write ? spdlog::level::info : spdlog::level::debug,
              "serve: window checkpoint of {} channels written to {} in {} ms (windows copied "
              "in {} ms)",
              o.channels, path_, o.total_ms, o.snapshot_ms);
}

void WindowCheckpoint::Failed(const std::string& what) {
  if (what != last_error_) {
    spdlog::error("serve: window checkpoint not written ({}); the previous one stays", what);
  }
  last_error_ = what;
  SetFailure(what);
}

}  // namespace goniobias::service
