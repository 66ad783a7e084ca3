// The sensor store: every finished pass and the sensor estimate it led to, in one embedded SQLite
// database (WAL mode) under a directory, so that a restarted service republishes every sensor's
// latest estimate and goes on combining from there, and `goniobias history` reads a sensor's
// passes and its estimate over time (docs/sensors.md "Store").
//
// Layout (schema_version 1 in table meta):
//   passes(sensor_id, pass_id, channel_id, pass_index, t_first_ns, t_last_ns, n_raw_samples,
//          pass_end, status, s_beta_rad, sigma_s_beta_rad, crlb_sigma_s_beta_rad, written_t_ns)
//     pass_id is the sensor's pass label (0, 1, ... in the order its combiner saw them, the ids
//     named in disagreeing_pass_ids); pass_index is the channel's (PassBiasEstimates).
//   sensor_states(sensor_id, estimate_seq, status, reason, s_beta_rad, sigma_s_beta_rad,
//          filter_sigma_s_beta_rad, passes_seen, passes_used, consistency_chi2,
//          consistency_dof, consistency_threshold, disagreeing_pass_ids, steps_detected,
//          step_t_ns, t_first_ns, t_last_ns, t_estimate_ns, written_t_ns)
//     one row per published SensorBiasEstimates sample: estimate_seq = pass_id + 1 of the pass
//     that produced it.
// NaN is stored as NULL (SQLite has no NaN) and read back as NaN; every other double is stored as
// its exact IEEE value, so a reloaded estimate is bit-identical to the one published.
//
// Threads: every method may be called from any thread; one mutex serialises them (a write is one
// short transaction per finished pass: rare next to samples). No logging here: problems are
// returned (OpenReport, Record's bool and last_error()) for the caller to log.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "goniobias/core/pass.h"
#include "goniobias/core/sensor_estimate.h"

struct sqlite3;
struct sqlite3_stmt;

namespace goniobias::service {

// One stored pass, as read back.
struct StoredPass {
  std::string sensor_id;
  int pass_id = 0;
  std::string channel_id;
  int pass_index = 0;
  std::int64_t t_first_ns = 0, t_last_ns = 0;
  std::int64_t n_raw_samples = 0;
  std::string pass_end, status;  // core::ToString(PassEnd), core::ToString(EstimateStatus)
  double s_beta_rad = 0.0, sigma_s_beta_rad = 0.0, crlb_sigma_s_beta_rad = 0.0;  // NaN: none
  std::int64_t written_t_ns = 0;
  [[nodiscard]] bool ok() const { return status == "ok"; }
};

// One stored sensor estimate. `estimate.reason` points into `reason`: copy both together (the
// copy constructor re-points it).
struct StoredSensorState {
  std::string sensor_id;
  std::uint64_t estimate_seq = 0;
  std::string reason;
  core::SensorEstimate estimate;
  std::int64_t written_t_ns = 0;

  StoredSensorState() = default;
  StoredSensorState(const StoredSensorState& o) { *this = o; }
  StoredSensorState& operator=(const StoredSensorState& o) {
    sensor_id = o.sensor_id;
    estimate_seq = o.estimate_seq;
    reason = o.reason;
    estimate = o.estimate;
    estimate.reason = reason;
    written_t_ns = o.written_t_ns;
    return *this;
  }
};

// What the store holds of one sensor after a restart.
struct LoadedSensor {
  std::vector<StoredPass> passes;  // by pass_id
  StoredSensorState latest;        // the highest estimate_seq
  bool has_latest = false;
};

// A sensor's combiner rebuilt from its stored passes, in pass_id order, with `config`: the same
// config gives the same state as before the restart (the combiner is deterministic).
core::SensorCombiner ReplayCombiner(const std::vector<StoredPass>& passes,
                                    const core::SensorCombinerConfig& config);

class SensorStore {
 public:
  static constexpr const char* kFileName = "goniobias.sqlite3";

  struct OpenReport {
    std::string path;      // the database file
    bool created = false;  // there was none: a new one was made
    bool rebuilt = false;  // the old one was unreadable: moved aside, a new one made
    std::string problem;   // what SQLite said about the old one (when rebuilt)
    std::string moved_to;  // where the old one went (when rebuilt)
    std::map<std::string, LoadedSensor, std::less<>> sensors;  // everything stored, loaded
  };

  // Opens (creating the directory and the file if missing) the store under `dir` and loads every
  // sensor. A file SQLite cannot read, or whose check or load fails (truncated, overwritten, not
  // a database, a newer schema), is moved aside to <file>.corrupt-<unix seconds> (with its -wal
  // and -shm files) and a new empty store is made: *report says so. Throws std::runtime_error
  // only when no store can be made at all (the directory cannot be created or written).
  static std::unique_ptr<SensorStore> Open(const std::string& dir, OpenReport* report);

  // Opens an existing store read-only (`goniobias history`). Throws std::runtime_error with the
  // path and what SQLite said when it is missing or unreadable.
  static std::unique_ptr<SensorStore> OpenReadOnly(const std::string& dir);

  ~SensorStore();
  SensorStore(const SensorStore&) = delete;
  SensorStore& operator=(const SensorStore&) = delete;

  // One finished pass and the sensor estimate it led to, in one transaction (both or neither
  // survive a kill). pass_id = estimate_seq - 1. Returns false (and keeps the error for
  // last_error()) when SQLite refused; never throws.
  bool Record(std::string_view sensor_id, std::uint64_t estimate_seq, std::string_view channel_id,
              const core::PassEstimate& pass, const core::SensorEstimate& estimate,
              std::int64_t written_t_ns) noexcept;

  // A sensor's rows (empty when the sensor is unknown). Throws std::runtime_error on a read error.
  std::vector<StoredPass> Passes(std::string_view sensor_id);
  std::vector<StoredSensorState> States(std::string_view sensor_id);
  std::vector<std::string> SensorIds();

  std::string last_error() const;
  const std::string& path() const { return path_; }

 private:
  SensorStore(sqlite3* db, std::string path);
  void Prepare();
  sqlite3* db_;
  std::string path_;
  mutable std::mutex mu_;
  sqlite3_stmt* insert_pass_ = nullptr;
  sqlite3_stmt* insert_state_ = nullptr;
  std::string last_error_;
};

}  // namespace goniobias::service
