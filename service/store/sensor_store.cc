// The sensor store (see sensor_store.h): opening, writing, reading. The SQL and the rows'
// encoding are in sensor_store_sql.cc, a disk that refuses in sensor_store_disk.cc.
#include "store/sensor_store.h"

#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "store/sensor_store_internal.h"

namespace goniobias::service {

namespace {

namespace fs = std::filesystem;
using store_internal::BindReal;
using store_internal::BindText;
using store_internal::ConditionOf;
using store_internal::ErrorOf;
using store_internal::IsEnvironmental;
using store_internal::JoinIds;
using store_internal::kNaN;
using store_internal::kPassColumns;
using store_internal::kSchemaVersion;
using store_internal::kStateColumns;
using store_internal::OpenCheckLoad;
using store_internal::OpenDb;
using store_internal::ReadPass;
using store_internal::ReadState;
using store_internal::SqliteError;
using store_internal::Stmt;
using store_internal::TakeLock;
using store_internal::TextCol;

}  // namespace

std::vector<core::PassObservation> ObservationsOf(const std::vector<StoredPass>& passes) {
  std::vector<core::PassObservation> out;
  out.reserve(passes.size());
  for (const StoredPass& p : passes) {
    core::PassObservation& obs = out.emplace_back();
    obs.id = p.pass_id;
    obs.t_first_ns = p.t_first_ns;
    obs.t_last_ns = p.t_last_ns;
    // A pass without status ok only counts as seen, as SensorCombiner::Add(PassEstimate) does.
    obs.s_beta_rad = p.ok() ? p.s_beta_rad : kNaN;
    obs.sigma_s_beta_rad = p.ok() ? p.sigma_s_beta_rad : kNaN;
  }
  return out;
}

SensorStore::SensorStore(sqlite3* db, std::string dir, std::string path, int lock_fd)
    : db_(db), dir_(std::move(dir)), path_(std::move(path)), lock_fd_(lock_fd) {
  RememberIdentity();
}

SensorStore::~SensorStore() {
  CloseDb();  // the last connection: checkpoints the log into the database
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

std::unique_ptr<SensorStore> SensorStore::Open(const std::string& dir, OpenReport* report) {
  *report = OpenReport{};
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("store.dir " + dir + ": cannot create: " + ec.message());
  const std::string path = (fs::path(dir) / kFileName).string();
  // Before the file is touched: a second service must not even check (and move aside) a store
  // the first one is writing.
  const int lock_fd = TakeLock(dir);
  report->path = path;
  report->created = !fs::exists(path, ec);
  sqlite3* db = nullptr;
  std::string refused_condition, refused_error;  // the disk refused a writable open
  try {
    bool damaged = false;
    try {
      db = OpenCheckLoad(path, &report->sensors);
    } catch (const std::exception& e) {
      report->sensors.clear();
      const auto* sq = dynamic_cast<const SqliteError*>(&e);
      if (sq == nullptr || !IsEnvironmental(sq->rc)) {
        report->problem = e.what();
        damaged = true;
      } else if (report->created) {
        throw std::runtime_error("store " + path + ": cannot be created (" + e.what() + ")");
      } else {
        // The disk refused, not the file: never moved aside. Loaded as it is, so the service
        // starts with every sensor; the writes meet the disk's state (Record, condition()) and
        // the store writes again once the disk lets it.
        try {
          db = OpenCheckLoad(path, &report->sensors, true);
        } catch (const std::exception& e2) {
          throw std::runtime_error("store " + path + ": cannot be opened (" + e.what() +
                                   ") nor read (" + e2.what() + "); the file is left as it is");
        }
        refused_condition = ConditionOf(sq->rc, sq->sys_errno, dir);
        refused_error = path + ": cannot open for writing: " + e.what();
        report->read_only = refused_condition + ": " + e.what();
      }
    }
    if (damaged) {
      const auto now_s = std::chrono::duration_cast<std::chrono::seconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
      report->moved_to = path + ".corrupt-" + std::to_string(now_s);
      for (const char* suffix : {"", "-wal", "-shm"}) {
        const std::string from = path + suffix;
        if (!fs::exists(from, ec)) continue;
        fs::rename(from, report->moved_to + suffix, ec);
        if (ec) {
          throw std::runtime_error("store " + path + " is unreadable (" + report->problem +
                                   ") and cannot be moved aside: " + ec.message());
        }
      }
      report->rebuilt = true;
      try {
        db = OpenCheckLoad(path, &report->sensors);
      } catch (const std::exception& e2) {
        throw std::runtime_error("store " + path + ": cannot create a new store: " + e2.what());
      }
    }
  } catch (...) {
    ::close(lock_fd);
    throw;
  }
  std::unique_ptr<SensorStore> store(new SensorStore(db, dir, path, lock_fd));
  store->Prepare();
  // Degraded from the start (condition() says so before the first write is tried).
  store->condition_ = refused_condition;
  store->last_error_ = refused_error;
  return store;
}

std::unique_ptr<SensorStore> SensorStore::OpenReadOnly(const std::string& dir) {
  const std::string path = (fs::path(dir) / kFileName).string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw std::runtime_error("store " + path + ": no such file");
  try {
    // Read-write open without CREATE: a WAL database's reader needs the -shm file, which only a
    // writable connection may create after an unclean stop; nothing is written by history.
    sqlite3* db = OpenDb(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX);
    std::unique_ptr<SensorStore> store(new SensorStore(db, dir, path, -1));
    Stmt v(db, "SELECT value FROM meta WHERE key = 'schema_version'");
    if (!v.Step() || TextCol(v.get(), 0) != std::to_string(kSchemaVersion)) {
      throw std::runtime_error("not a goniobias store of schema_version " +
                               std::to_string(kSchemaVersion));
    }
    return store;
  } catch (const std::exception& e) {
    throw std::runtime_error("store " + path + ": " + e.what());
  }
}

void SensorStore::Prepare() {
  const auto prepare = [&](const std::string& sql, sqlite3_stmt** s) {
    const int rc = sqlite3_prepare_v3(db_, sql.c_str(), -1, SQLITE_PREPARE_PERSISTENT, s, nullptr);
    if (rc != SQLITE_OK) throw std::runtime_error("store " + path_ + ": " + ErrorOf(db_, rc));
  };
  prepare(std::string("INSERT OR REPLACE INTO passes(") + kPassColumns +
              ") VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?)",
          &insert_pass_);
  prepare(std::string("INSERT OR REPLACE INTO sensor_states(") + kStateColumns +
              ") VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
          &insert_state_);
}

bool SensorStore::Record(std::string_view sensor_id, std::uint64_t estimate_seq,
                         std::string_view channel_id, const core::PassEstimate& pass,
                         const core::SensorEstimate& e, std::int64_t written_t_ns) noexcept {
  const std::lock_guard lock(mu_);
  if (!ReadyToWrite()) return false;
  const auto text = [](sqlite3_stmt* s, int i, std::string_view v) { BindText(s, i, v); };
  const auto fail = [&](int rc) {
    last_error_ = ErrorOf(db_, rc);
    condition_ = ConditionOf(db_, rc);
    sqlite3_reset(insert_pass_);
    sqlite3_reset(insert_state_);
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    return false;
  };
  int rc = sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) return fail(rc);
  sqlite3_stmt* p = insert_pass_;
  text(p, 1, sensor_id);
  sqlite3_bind_int64(p, 2, static_cast<std::int64_t>(estimate_seq) - 1);
  text(p, 3, channel_id);
  sqlite3_bind_int(p, 4, pass.index);
  sqlite3_bind_int64(p, 5, pass.t_first_ns);
  sqlite3_bind_int64(p, 6, pass.t_last_ns);
  sqlite3_bind_int64(p, 7, pass.n_raw_samples);
  text(p, 8, core::ToString(pass.end));
  text(p, 9, core::ToString(pass.estimate.status));
  BindReal(p, 10, pass.estimate.s_beta_rad);
  BindReal(p, 11, pass.estimate.sigma_s_beta_rad);
  BindReal(p, 12, pass.estimate.crlb_sigma_s_beta_rad);
  sqlite3_bind_int64(p, 13, written_t_ns);
  rc = sqlite3_step(p);
  sqlite3_reset(p);
  if (rc != SQLITE_DONE) return fail(rc);
  sqlite3_stmt* s = insert_state_;
  text(s, 1, sensor_id);
  sqlite3_bind_int64(s, 2, static_cast<std::int64_t>(estimate_seq));
  text(s, 3, core::ToString(e.status));
  text(s, 4, e.reason);
  BindReal(s, 5, e.s_beta_rad);
  BindReal(s, 6, e.sigma_s_beta_rad);
  BindReal(s, 7, e.filter_sigma_s_beta_rad);
  sqlite3_bind_int(s, 8, e.passes_seen);
  sqlite3_bind_int(s, 9, e.passes_used);
  BindReal(s, 10, e.consistency_chi2);
  sqlite3_bind_int(s, 11, e.consistency_dof);
  BindReal(s, 12, e.consistency_threshold);
  const std::string ids = JoinIds(e.disagreeing_pass_ids);
  text(s, 13, ids);
  sqlite3_bind_int(s, 14, e.steps_detected);
  sqlite3_bind_int64(s, 15, e.step_t_ns);
  sqlite3_bind_int64(s, 16, e.t_first_ns);
  sqlite3_bind_int64(s, 17, e.t_last_ns);
  sqlite3_bind_int64(s, 18, e.t_estimate_ns);
  sqlite3_bind_int64(s, 19, written_t_ns);
  rc = sqlite3_step(s);
  sqlite3_reset(s);
  if (rc != SQLITE_DONE) return fail(rc);
  rc = sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) return fail(rc);
  condition_.clear();
  return true;
}

std::vector<StoredPass> SensorStore::Passes(std::string_view sensor_id) {
  const std::lock_guard lock(mu_);
  std::vector<StoredPass> out;
  Stmt q(db_, std::string("SELECT ") + kPassColumns +
                  " FROM passes WHERE sensor_id = ?1 ORDER BY pass_id");
  q.Text(1, sensor_id);
  while (q.Step()) out.push_back(ReadPass(q.get()));
  return out;
}

std::vector<StoredSensorState> SensorStore::States(std::string_view sensor_id) {
  const std::lock_guard lock(mu_);
  std::vector<StoredSensorState> out;
  Stmt q(db_, std::string("SELECT ") + kStateColumns +
                  " FROM sensor_states WHERE sensor_id = ?1 ORDER BY estimate_seq");
  q.Text(1, sensor_id);
  while (q.Step()) out.push_back(ReadState(q.get()));
  return out;
}

std::vector<std::string> SensorStore::SensorIds() {
  const std::lock_guard lock(mu_);
  std::vector<std::string> out;
  Stmt q(db_, "SELECT DISTINCT sensor_id FROM sensor_states ORDER BY sensor_id");
  while (q.Step()) out.push_back(TextCol(q.get(), 0));
  return out;
}

std::string SensorStore::last_error() const {
  const std::lock_guard lock(mu_);
  return last_error_;
}

std::string SensorStore::condition() const {
  const std::lock_guard lock(mu_);
  return condition_;
}

std::uint64_t SensorStore::recreations() const {
  const std::lock_guard lock(mu_);
  return recreations_;
}

}  // namespace goniobias::service
