// The sensor store's sink in `serve` (see store_sink.h).
#include "app/store_sink.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "common/clock.h"

namespace goniobias::service {

StoringSink::StoringSink(EstimateSink* next, SensorStore* store, std::uint32_t workers)
    : ForwardingSink(next), store_(store), pending_(workers) {
  if (store_ == nullptr) return;
  if (std::string condition = store_->condition(); !condition.empty()) {
    failure_ = condition + ": " + store_->last_error();
    condition_logged_ = std::move(condition);
    degraded_.store(true, std::memory_order_relaxed);
  }
}

void StoringSink::OnPass(std::string_view channel_id, std::string_view sensor_id,
                         std::uint32_t worker, const core::PassEstimate& pass) noexcept {
  if (worker < pending_.size()) {
    try {
      Pending& p = pending_[worker];
      p.channel_id.assign(channel_id);
      p.pass = pass;
      p.pass.estimate.reason = {};  // not stored; it may point into the worker's scratch
      p.has = true;
    } catch (...) {
      pending_[worker].has = false;  // out of memory: this pass is not stored (counted below)
    }
  }
  ForwardingSink::OnPass(channel_id, sensor_id, worker, pass);
}

void StoringSink::OnSensor(std::string_view sensor_id, std::uint32_t worker,
                           const core::SensorEstimate& e, std::uint64_t sensor_seq) noexcept {
  bool stored = false, attempted = false;
  if (worker < pending_.size() && pending_[worker].has) {
    attempted = true;
    Pending& p = pending_[worker];
    stored = store_->Record(sensor_id, sensor_seq, p.channel_id, p.pass, e, WallNs());
    p.has = false;
  }
  if (stored) {
    writes_.fetch_add(1, std::memory_order_relaxed);
  } else {
    failures_.fetch_add(1, std::memory_order_relaxed);
  }
  try {
    // The workers write concurrently: one of them logs a change of condition, under the mutex.
    if (stored && degraded_.load(std::memory_order_relaxed)) {
      const std::lock_guard lock(condition_mutex_);
      if (!condition_logged_.empty()) {
        spdlog::info("serve: store {} written again after '{}' ({} writes not stored meanwhile)",
                     store_->path(), condition_logged_,
                     write_failures() - failures_before_degraded_);
      }
      condition_logged_.clear();
      failure_.clear();
      degraded_.store(false, std::memory_order_relaxed);
    } else if (!stored && store_ != nullptr) {
      // Not attempted: OnPass could not keep the pass (out of memory).
      const std::string condition = attempted ? store_->condition() : "pass not kept";
      const std::string error = attempted ? store_->last_error() : "out of memory";
      const std::lock_guard lock(condition_mutex_);
      if (!degraded_.load(std::memory_order_relaxed)) {
        failures_before_degraded_ = write_failures() - 1;  // this failure is counted already
      }
      if (condition != condition_logged_) {
        spdlog::error(
            "serve: store {}: sensor '{}' estimate {} not stored ({}: {}); passes and sensor "
            "estimates are still published, the store retries at every pass, /readyz says "
            "'store degraded' until one is stored (further failures of this kind are only "
            "counted: goniobias_store_write_failures_total)",
            store_->path(), sensor_id, sensor_seq, condition, error);
        condition_logged_ = condition;
      }
      failure_ = condition + ": " + error;
      degraded_.store(true, std::memory_order_relaxed);
    }
    if (store_ != nullptr) {
      const std::uint64_t n = store_->recreations();
      const std::lock_guard lock(condition_mutex_);
      if (n != recreations_seen_) {
        spdlog::warn(
            "serve: store {} was removed under the running service: every row copied from the "
            "open database to a new file there, nothing lost",
            store_->path());
        recreations_seen_ = n;
      }
    }
  } catch (...) {  // the log's allocation: nothing to do, the count is in /metrics
  }
  ForwardingSink::OnSensor(sensor_id, worker, e, sensor_seq);
}

std::string StoringSink::failure() const {
  const std::lock_guard lock(condition_mutex_);
  return failure_;
}

void RestoreFromStore(const SensorStore::OpenReport& report, PassOptions* options) {
  if (report.rebuilt) {
    spdlog::error(
        "serve: store {} was unreadable ({}): moved aside to {} and a new empty store created; "
        "sensors start with no passes",
        report.path, report.problem, report.moved_to);
  } else if (report.created) {
    spdlog::info("serve: store {} created (no earlier store)", report.path);
  } else if (!report.read_only.empty()) {
    spdlog::error(
        "serve: store {}: the disk refuses writing ({}): loaded read-only, the file left as it "
        "is; passes are published but not stored until the disk lets them (retried at every "
        "pass)",
        report.path, report.read_only);
  }
  std::size_t passes = 0;
  for (const auto& [sensor_id, loaded] : report.sensors) {
    if (!loaded.has_latest) continue;  // passes without a sensor row: not from this service
    // The sensor's pass labels are 0, 1, ... one per estimate: the next is its estimate_seq.
    SensorPipeline r(options->sensor);
    r.Restore(ObservationsOf(loaded.passes), static_cast<int>(loaded.latest.estimate_seq),
              loaded.latest.estimate_seq);
    // Replayed with this run's sensors.* config; a changed config gives another state, which is
    // said here (the stored estimate is still what is republished).
    const core::SensorEstimate replayed = r.Estimate();
    const core::SensorEstimate& stored = loaded.latest.estimate;
    const auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
    if (!same(replayed.s_beta_rad, stored.s_beta_rad) ||
        !same(replayed.sigma_s_beta_rad, stored.sigma_s_beta_rad)) {
      spdlog::warn(
          "serve: store {}: sensor '{}' replayed from its {} passes gives S_beta {} rad sigma {} "
          "rad, stored {} rad sigma {} rad (sensors.* config changed?): the stored estimate is "
          "republished, new passes combine from the replayed state",
          report.path, sensor_id, loaded.passes.size(), replayed.s_beta_rad,
          replayed.sigma_s_beta_rad, stored.s_beta_rad, stored.sigma_s_beta_rad);
    }
    options->restored_sensors.insert_or_assign(sensor_id, std::move(r));
    for (const StoredPass& p : loaded.passes) {
      int& next = options->restored_next_pass_index[p.channel_id];
      next = std::max(next, p.pass_index + 1);
    }
    passes += loaded.passes.size();
  }
  spdlog::info("serve: store {}: {} sensors with {} passes loaded", report.path,
               options->restored_sensors.size(), passes);
}

std::size_t RepublishStoredSensors(const SensorStore::OpenReport& report,
                                   EstimatePublisher& publisher) {
  std::size_t n = 0;
  for (const auto& [sensor_id, loaded] : report.sensors) {
    if (!loaded.has_latest) continue;
    if (publisher.WriteSensorEstimate(sensor_id, loaded.latest.estimate, loaded.latest.estimate_seq,
                                      WallNs())) {
      ++n;
    }
  }
  return n;
}

}  // namespace goniobias::service
