// The sensor store's private parts, shared by its three sources: sensor_store.cc (opening,
// writing, reading), sensor_store_sql.cc (the schema, the rows' encoding, opening and checking a
// database file) and sensor_store_disk.cc (the directory's lock, a disk that refuses). Not part of
// the store's interface (sensor_store.h).
#pragma once

#include <sqlite3.h>

#include <functional>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "store/sensor_store.h"

namespace goniobias::service::store_internal {

inline constexpr int kSchemaVersion = 1;
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS passes(
  sensor_id TEXT NOT NULL, pass_id INTEGER NOT NULL,
  channel_id TEXT NOT NULL, pass_index INTEGER NOT NULL,
  t_first_ns INTEGER NOT NULL, t_last_ns INTEGER NOT NULL, n_raw_samples INTEGER NOT NULL,
  pass_end TEXT NOT NULL, status TEXT NOT NULL,
  s_beta_rad REAL, sigma_s_beta_rad REAL, crlb_sigma_s_beta_rad REAL,
  written_t_ns INTEGER NOT NULL,
  PRIMARY KEY(sensor_id, pass_id));
CREATE TABLE IF NOT EXISTS sensor_states(
  sensor_id TEXT NOT NULL, estimate_seq INTEGER NOT NULL,
  status TEXT NOT NULL, reason TEXT NOT NULL,
  s_beta_rad REAL, sigma_s_beta_rad REAL, filter_sigma_s_beta_rad REAL,
  passes_seen INTEGER NOT NULL, passes_used INTEGER NOT NULL,
  consistency_chi2 REAL, consistency_dof INTEGER NOT NULL, consistency_threshold REAL,
  disagreeing_pass_ids TEXT NOT NULL, steps_detected INTEGER NOT NULL, step_t_ns INTEGER NOT NULL,
  t_first_ns INTEGER NOT NULL, t_last_ns INTEGER NOT NULL, t_estimate_ns INTEGER NOT NULL,
  written_t_ns INTEGER NOT NULL,
  PRIMARY KEY(sensor_id, estimate_seq));
)sql";

inline constexpr const char* kPassColumns =
    "sensor_id, pass_id, channel_id, pass_index, t_first_ns, t_last_ns, n_raw_samples, pass_end, "
    "status, s_beta_rad, sigma_s_beta_rad, crlb_sigma_s_beta_rad, written_t_ns";
inline constexpr const char* kStateColumns =
    "sensor_id, estimate_seq, status, reason, s_beta_rad, sigma_s_beta_rad, "
    "filter_sigma_s_beta_rad, passes_seen, passes_used, consistency_chi2, consistency_dof, "
    "consistency_threshold, disagreeing_pass_ids, steps_detected, step_t_ns, t_first_ns, "
    "t_last_ns, t_estimate_ns, written_t_ns";

// What SQLite said, with its result code: Open tells a damaged file (moved aside) from a disk that
// refuses (full, read-only, I/O error: nothing is moved, the start is refused or the write fails).
struct SqliteError : std::runtime_error {
  SqliteError(const std::string& what, int rc_in, int sys_errno_in)
      : std::runtime_error(what), rc(rc_in), sys_errno(sys_errno_in) {}
  SqliteError(const std::string& what, int rc_in, sqlite3* db)
      : SqliteError(what, rc_in, db != nullptr ? sqlite3_system_errno(db) : 0) {}
  int rc;
  int sys_errno;  // what the system said at the failing call (ENOSPC, EROFS, ...), 0 if nothing
};

// The disk, not the file: a good store on a full or read-only disk must never be moved aside.
bool IsEnvironmental(int rc);

std::string ErrorOf(sqlite3* db, int rc);

// An empty string_view may have no data pointer, which SQLite would store as NULL: bind "".
void BindText(sqlite3_stmt* s, int i, std::string_view v);
// NaN binds as NULL and reads back as NaN.
void BindReal(sqlite3_stmt* s, int i, double v);
std::string TextCol(sqlite3_stmt* s, int i);

// A prepared statement, finalised on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const std::string& sql) : db_(db) {
    const int rc = sqlite3_prepare_v2(db, sql.c_str(), -1, &s_, nullptr);
    if (rc != SQLITE_OK) throw SqliteError(ErrorOf(db, rc), rc, db);
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  sqlite3_stmt* get() const { return s_; }
  void Text(int i, std::string_view v) { BindText(s_, i, v); }
  // false when done; throws on an error (a corrupt page found while reading).
  bool Step() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw SqliteError(ErrorOf(db_, rc), rc, db_);
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

void Exec(sqlite3* db, const char* sql);

// disagreeing_pass_ids as stored ("1,4,7").
std::string JoinIds(const std::vector<int>& ids);
StoredPass ReadPass(sqlite3_stmt* s);
StoredSensorState ReadState(sqlite3_stmt* s);

// `path` as an SQLite URI (the characters a URI gives a meaning escaped).
std::string FileUri(const std::string& path, const char* query);
sqlite3* OpenDb(const std::string& path, int flags);
// Opens, checks and loads `path` (`sensors` null: only opens and checks); throws SqliteError or
// std::runtime_error with what SQLite said.
// read_only: for a disk that refuses a writable open (full: the -shm file cannot grow; read-only:
// it cannot be made): the file as it is, read without writing anything next to it; immutable
// when there is no log (a clean stop), so SQLite needs no -shm file at all.
sqlite3* OpenCheckLoad(const std::string& path,
                       std::map<std::string, LoadedSensor, std::less<>>* sensors,
                       bool read_only = false);

// sensor_store_disk.cc
// The condition of a write SQLite refused: the disk's state where the system said which (the same
// state gives the same string, whatever the SQLite code path that met it).
std::string ConditionOf(int rc, int err);
std::string ConditionOf(sqlite3* db, int rc);
// When SQLite's words do not say (an open that failed: "unable to open database file"), the
// file system under `dir` does.
std::string ConditionOf(int rc, int err, const std::string& dir);
// Takes the directory's lock (flock, exclusive, not waiting) and writes our pid in it; returns the
// fd, held for the store's life (the kernel frees the lock when the process dies, even by -9).
// Throws std::runtime_error naming the holder's pid when another process holds it.
int TakeLock(const std::string& dir);

}  // namespace goniobias::service::store_internal
