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
// The disk under it (docs/service.md "Full or read-only disk"): a write the disk refuses (full,
// read-only, I/O error) is rolled back whole and returned as false with condition() saying which;
// the next write tries again, reopening the database first when the connection had fallen back to
// read-only, so the store recovers by itself when space returns or the mount is writable again.
// A database file removed (or its directory) under the running store is noticed at the next write
// (SQLite itself would go on writing into the unlinked file, lost at the next start): the open
// connection still reads every row, so they are copied into a new file at the same path (VACUUM
// INTO) and writing goes on there; nothing is lost. One process at a time: Open takes an flock on
// <dir>/goniobias.lock and refuses a directory another process holds.
//
// Threads: every method may be called from any thread; one mutex serialises them (a write is one
// short transaction per finished pass: rare next to samples). No logging here: problems are
// returned (OpenReport, Record's bool, condition() and last_error()) for the caller to log.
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

// A sensor's stored passes, in pass_id order, as its combiner takes them on a restart
// (SensorPipeline::Restore): the same config then gives the same state as before the restart (the
// combiner is deterministic). A pass without status ok only counts as seen.
std::vector<core::PassObservation> ObservationsOf(const std::vector<StoredPass>& passes);

class SensorStore {
 public:
  static constexpr const char* kFileName = "goniobias.sqlite3";
  // Held (flock, exclusive) by the process whose store this is; holds its pid as text.
  static constexpr const char* kLockFileName = "goniobias.lock";

  struct OpenReport {
    std::string path;      // the database file
    bool created = false;  // there was none: a new one was made
    bool rebuilt = false;  // the old one was unreadable: moved aside, a new one made
    std::string problem;   // what SQLite said about the old one (when rebuilt)
    std::string moved_to;  // where the old one went (when rebuilt)
    // Non-empty: the disk refused a writable open (full, read-only; the condition and SQLite's
    // words): loaded read-only, every write refused until the disk lets it (never moved aside).
    std::string read_only;
    std::map<std::string, LoadedSensor, std::less<>> sensors;  // everything stored, loaded
  };

  // Opens (creating the directory and the file if missing) the store under `dir` and loads every
  // sensor. A file SQLite cannot read, or whose check or load fails (truncated, overwritten, not
  // a database, a newer schema), is moved aside to <file>.corrupt-<unix seconds> (with its -wal
  // and -shm files) and a new empty store is made: *report says so. Throws std::runtime_error
  // when no store can be made at all (the directory cannot be created or written, or there is no
  // file and the disk refuses a new one), and when another process holds the directory's lock (its
  // pid in the message). A disk that refuses an existing file (full, read-only, I/O error) never
  // makes it "unreadable": it is loaded read-only (report->read_only says why) and left as it is.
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
  // "" while the last write succeeded (or none was tried on a store opened writable); else what
  // keeps the store from
  // writing, one of kDiskFull, kReadOnly, kFileReplaced, kDirectoryTaken or SQLite's words for any
  // other error. The same condition stays the same string, however many writes it refuses.
  std::string condition() const;
  static constexpr const char* kDiskFull = "disk full";
  static constexpr const char* kReadOnly = "read-only";
  static constexpr const char* kFileReplaced = "file replaced";
  static constexpr const char* kDirectoryTaken = "directory taken by another process";
  // How many times the file was found removed and written again from the open database.
  std::uint64_t recreations() const;
  const std::string& path() const { return path_; }

 private:
  SensorStore(sqlite3* db, std::string dir, std::string path, int lock_fd);
  void Prepare();
  // Under mu_: makes db_ a writable connection on the file at path_ (recreating a removed file,
  // reopening a read-only connection); false (condition_ and last_error_ set) when it cannot.
  bool ReadyToWrite();
  bool Recreate();
  bool Reopen();
  void CloseDb();
  bool Refused(const std::string& condition, const std::string& error);
  void RememberIdentity();
  sqlite3* db_;
  std::string dir_, path_;
  int lock_fd_;                      // -1: read-only store (history), no lock
  std::uint64_t dev_ = 0, ino_ = 0;  // the file db_ opened
  mutable std::mutex mu_;
  sqlite3_stmt* insert_pass_ = nullptr;
  sqlite3_stmt* insert_state_ = nullptr;
  std::string last_error_, condition_;
  std::uint64_t recreations_ = 0;
};

}  // namespace goniobias::service
