// The sensor store's SQL: the rows' encoding, opening and checking a database file (see
// sensor_store_internal.h).
#include <sqlite3.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "store/sensor_store_internal.h"

namespace goniobias::service::store_internal {

namespace fs = std::filesystem;

// The disk, not the file: a good store on a full or read-only disk must never be moved aside.
bool IsEnvironmental(int rc) {
  switch (rc & 0xff) {
    case SQLITE_FULL:
    case SQLITE_IOERR:
    case SQLITE_READONLY:
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_NOMEM:
      return true;
    default:
      return false;
  }
}

std::string ErrorOf(sqlite3* db, int rc) {
  std::string e = sqlite3_errstr(rc);
  if (db != nullptr) {
    const char* m = sqlite3_errmsg(db);
    if (m != nullptr && e != m) e += std::string(": ") + m;
  }
  return e;
}

// An empty string_view may have no data pointer, which SQLite would store as NULL: bind "".
void BindText(sqlite3_stmt* s, int i, std::string_view v) {
  sqlite3_bind_text(s, i, v.empty() ? "" : v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
}

void Exec(sqlite3* db, const char* sql) {
  char* msg = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &msg);
  if (rc != SQLITE_OK) {
    std::string e = msg != nullptr ? msg : sqlite3_errstr(rc);
    sqlite3_free(msg);
    throw SqliteError(e + " (" + sqlite3_errstr(rc) + ")", rc, db);
  }
}

std::string TextCol(sqlite3_stmt* s, int i) {
  const unsigned char* t = sqlite3_column_text(s, i);
  return t != nullptr ? std::string(reinterpret_cast<const char*>(t)) : std::string();
}
double RealCol(sqlite3_stmt* s, int i) {
  return sqlite3_column_type(s, i) == SQLITE_NULL ? kNaN : sqlite3_column_double(s, i);
}
// NaN binds as NULL (SQLite would store NULL for it anyway; explicit, so the intent is clear).
void BindReal(sqlite3_stmt* s, int i, double v) {
  if (std::isnan(v)) {
    sqlite3_bind_null(s, i);
  } else {
    sqlite3_bind_double(s, i, v);
  }
}

// The static name of a stored sensor status (the estimate's own type).
core::SensorStatus SensorStatusOf(std::string_view s) {
  for (const core::SensorStatus v :
       {core::SensorStatus::kOk, core::SensorStatus::kInconsistent,
        core::SensorStatus::kStepDetected, core::SensorStatus::kNoPasses}) {
    if (core::ToString(v) == s) return v;
  }
  throw std::runtime_error("sensor_states.status: unknown value '" + std::string(s) + "'");
}

std::string JoinIds(const std::vector<int>& ids) {
  std::string out;
  for (const int id : ids) {
    if (!out.empty()) out += ',';
    out += std::to_string(id);
  }
  return out;
}

std::vector<int> SplitIds(std::string_view text) {
  std::vector<int> out;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    const std::string_view part = text.substr(0, comma);
    int v = 0;
    const auto [p, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
    if (ec != std::errc() || p != part.data() + part.size()) {
      throw std::runtime_error("sensor_states.disagreeing_pass_ids: not a list of integers");
    }
    out.push_back(v);
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  return out;
}

StoredPass ReadPass(sqlite3_stmt* s) {
  StoredPass p;
  p.sensor_id = TextCol(s, 0);
  p.pass_id = sqlite3_column_int(s, 1);
  p.channel_id = TextCol(s, 2);
  p.pass_index = sqlite3_column_int(s, 3);
  p.t_first_ns = sqlite3_column_int64(s, 4);
  p.t_last_ns = sqlite3_column_int64(s, 5);
  p.n_raw_samples = sqlite3_column_int64(s, 6);
  p.pass_end = TextCol(s, 7);
  p.status = TextCol(s, 8);
  p.s_beta_rad = RealCol(s, 9);
  p.sigma_s_beta_rad = RealCol(s, 10);
  p.crlb_sigma_s_beta_rad = RealCol(s, 11);
  p.written_t_ns = sqlite3_column_int64(s, 12);
  return p;
}

StoredSensorState ReadState(sqlite3_stmt* s) {
  StoredSensorState r;
  r.sensor_id = TextCol(s, 0);
  r.estimate_seq = static_cast<std::uint64_t>(sqlite3_column_int64(s, 1));
  core::SensorEstimate& e = r.estimate;
  e.status = SensorStatusOf(TextCol(s, 2));
  r.reason = TextCol(s, 3);
  e.s_beta_rad = RealCol(s, 4);
  e.sigma_s_beta_rad = RealCol(s, 5);
  e.filter_sigma_s_beta_rad = RealCol(s, 6);
  e.passes_seen = sqlite3_column_int(s, 7);
  e.passes_used = sqlite3_column_int(s, 8);
  e.consistency_chi2 = RealCol(s, 9);
  e.consistency_dof = sqlite3_column_int(s, 10);
  e.consistency_threshold = RealCol(s, 11);
  e.disagreeing_pass_ids = SplitIds(TextCol(s, 12));
  e.steps_detected = sqlite3_column_int(s, 13);
  e.step_t_ns = sqlite3_column_int64(s, 14);
  e.t_first_ns = sqlite3_column_int64(s, 15);
  e.t_last_ns = sqlite3_column_int64(s, 16);
  e.t_estimate_ns = sqlite3_column_int64(s, 17);
  r.written_t_ns = sqlite3_column_int64(s, 18);
  e.reason = r.reason;
  return r;
}

// `path` as an SQLite URI (the characters a URI gives a meaning escaped).
std::string FileUri(const std::string& path, const char* query) {
  std::string uri = "file:";
  for (const char c : path) {
    if (c == '%' || c == '?' || c == '#') {
      constexpr const char* kHex = "0123456789ABCDEF";
      uri += '%';
      uri += kHex[(static_cast<unsigned char>(c) >> 4) & 0xf];
      uri += kHex[static_cast<unsigned char>(c) & 0xf];
    } else {
      uri += c;
    }
  }
  return uri + query;
}

sqlite3* OpenDb(const std::string& path, int flags) {
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &db, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string what = ErrorOf(db, rc);
    const int sys_errno = db != nullptr ? sqlite3_system_errno(db) : 0;
    sqlite3_close(db);
    throw SqliteError(what, rc, sys_errno);
  }
  sqlite3_extended_result_codes(db, 1);
  // Another process (history) may hold a read lock for a moment: wait rather than fail.
  sqlite3_busy_timeout(db, 2000);
  return db;
}

// Opens, checks and loads `path` (`sensors` null: only opens and checks); throws SqliteError or
// std::runtime_error with what SQLite said.
// read_only: for a disk that refuses a writable open (full: the -shm file cannot grow; read-only:
// it cannot be made): the file as it is, read without writing anything next to it; immutable
// when there is no log (a clean stop), so SQLite needs no -shm file at all.
sqlite3* OpenCheckLoad(const std::string& path,
                       std::map<std::string, LoadedSensor, std::less<>>* sensors, bool read_only) {
  std::error_code ec;
  // An empty log (the refused writable open may have just made it) holds no commit.
  const bool log_has_commits =
      fs::exists(path + "-wal", ec) && fs::file_size(path + "-wal", ec) > 0;
  sqlite3* db =
      read_only ? OpenDb(FileUri(path, log_has_commits ? "?mode=ro" : "?immutable=1"),
                         SQLITE_OPEN_READONLY | SQLITE_OPEN_URI | SQLITE_OPEN_NOMUTEX)
                : OpenDb(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX);
  try {
    // WAL: a commit appends to the log (no rewrite of the database pages), readers (history) do
    // not block the writer; synchronous=NORMAL: a commit is not fsync'ed, so it survives a kill
    // of the process (the log is in the OS's page cache) and only a power loss can take the
    // last commits back.
    if (!read_only) {
      Stmt wal(db, "PRAGMA journal_mode=WAL");
      if (!wal.Step() || TextCol(wal.get(), 0) != "wal") {
        throw std::runtime_error("cannot switch to WAL mode");
      }
      Exec(db, "PRAGMA synchronous=NORMAL");
    }
    {
      // quick_check reads every page (a truncated or overwritten file fails here, not later
      // in the middle of a write); O(size), milliseconds for a station's years of passes.
      Stmt check(db, "PRAGMA quick_check");
      std::string result;
      while (check.Step()) {
        if (!result.empty()) result += "; ";
        result += TextCol(check.get(), 0);
      }
      if (result != "ok") throw std::runtime_error("integrity check: " + result);
    }
    if (!read_only) Exec(db, kSchema);
    {
      Stmt v(db, "SELECT value FROM meta WHERE key = 'schema_version'");
      if (v.Step()) {
        const std::string version = TextCol(v.get(), 0);
        if (version != std::to_string(kSchemaVersion)) {
          throw std::runtime_error("schema_version " + version + ", this build reads " +
                                   std::to_string(kSchemaVersion));
        }
      } else if (!read_only) {
        Exec(db, "INSERT INTO meta(key, value) VALUES('schema_version', '1')");
      }
    }
    if (sensors == nullptr) return db;
    {
      Stmt q(db,
             std::string("SELECT ") + kPassColumns + " FROM passes ORDER BY sensor_id, pass_id");
      while (q.Step()) {
        StoredPass p = ReadPass(q.get());
        (*sensors)[p.sensor_id].passes.push_back(std::move(p));
      }
    }
    {
      Stmt q(db, std::string("SELECT ") + kStateColumns +
                     " FROM sensor_states s WHERE estimate_seq = (SELECT MAX(estimate_seq) FROM "
                     "sensor_states WHERE sensor_id = s.sensor_id)");
      while (q.Step()) {
        const StoredSensorState st = ReadState(q.get());
        LoadedSensor& l = (*sensors)[st.sensor_id];
        l.latest = st;  // the copy re-points estimate.reason at l.latest.reason
        l.has_latest = true;
      }
    }
    return db;
  } catch (...) {
    sqlite3_close(db);
    throw;
  }
}

}  // namespace goniobias::service::store_internal
