// The sensor store (see sensor_store.h).
#include "store/sensor_store.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace goniobias::service {

namespace {

namespace fs = std::filesystem;
constexpr int kSchemaVersion = 1;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr const char* kSchema = R"sql(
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

constexpr const char* kPassColumns =
    "sensor_id, pass_id, channel_id, pass_index, t_first_ns, t_last_ns, n_raw_samples, pass_end, "
    "status, s_beta_rad, sigma_s_beta_rad, crlb_sigma_s_beta_rad, written_t_ns";
constexpr const char* kStateColumns =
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

// The condition of a write SQLite refused: the disk's state where the system said which (the same
// state gives the same string, whatever the SQLite code path that met it).
std::string ConditionOf(int rc, int err) {
  if ((rc & 0xff) == SQLITE_FULL || err == ENOSPC || err == EDQUOT) return SensorStore::kDiskFull;
  if ((rc & 0xff) == SQLITE_READONLY || err == EROFS) return SensorStore::kReadOnly;
  return sqlite3_errstr(rc);
}
std::string ConditionOf(sqlite3* db, int rc) {
  return ConditionOf(rc, db != nullptr ? sqlite3_system_errno(db) : 0);
}
// When SQLite's words do not say (an open that failed: "unable to open database file"), the
// file system does.
std::string ConditionOf(int rc, int err, const std::string& dir) {
  std::string c = ConditionOf(rc, err);
  struct statvfs fs_state {};
  if (c != SensorStore::kDiskFull && c != SensorStore::kReadOnly &&
      ::statvfs(dir.c_str(), &fs_state) == 0) {
    if ((fs_state.f_flag & ST_RDONLY) != 0) return SensorStore::kReadOnly;
    if (fs_state.f_bavail == 0) return SensorStore::kDiskFull;
  }
  return c;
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

// Takes the directory's lock (flock, exclusive, not waiting) and writes our pid in it; returns the
// fd, held for the store's life (the kernel frees the lock when the process dies, even by -9).
// Throws std::runtime_error naming the holder's pid when another process holds it.
int TakeLock(const std::string& dir) {
  const std::string lock_path = (fs::path(dir) / SensorStore::kLockFileName).string();
  int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  // An existing lock file on a read-only disk: an flock needs no write access.
  if (fd < 0 && errno == EROFS) fd = ::open(lock_path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw std::runtime_error("store.dir " + dir + ": cannot open its lock file " + lock_path +
                             ": " + std::strerror(errno));
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    char pid[32] = {};
    const ssize_t n = ::pread(fd, pid, sizeof pid - 1, 0);
    std::string holder = n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : "";
    while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
    ::close(fd);
    if (e == EWOULDBLOCK) {
      throw std::runtime_error(
          "store.dir " + dir + " is in use by another process (pid " +
          (holder.empty() ? "unknown" : holder) + " holds " + lock_path +
          "): two services must not write one store; give each instance its own store.dir");
    }
    throw std::runtime_error("store.dir " + dir + ": cannot lock " + lock_path + ": " +
                             std::strerror(e));
  }
  // Only for the message above; a full disk may refuse it, the lock holds anyway.
  const std::string me = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) == 0) (void)!::pwrite(fd, me.data(), me.size(), 0);
  return fd;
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
                       std::map<std::string, LoadedSensor, std::less<>>* sensors,
                       bool read_only = false) {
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

}  // namespace

core::SensorCombiner ReplayCombiner(const std::vector<StoredPass>& passes,
                                    const core::SensorCombinerConfig& config) {
  core::SensorCombiner c(config);
  for (const StoredPass& p : passes) {
    core::PassObservation obs;
    obs.id = p.pass_id;
    obs.t_first_ns = p.t_first_ns;
    obs.t_last_ns = p.t_last_ns;
    // A pass without status ok only counts as seen, as SensorCombiner::Add(PassEstimate) does.
    obs.s_beta_rad = p.ok() ? p.s_beta_rad : kNaN;
    obs.sigma_s_beta_rad = p.ok() ? p.sigma_s_beta_rad : kNaN;
    c.Add(obs);
  }
  return c;
}

SensorStore::SensorStore(sqlite3* db, std::string dir, std::string path, int lock_fd)
    : db_(db), dir_(std::move(dir)), path_(std::move(path)), lock_fd_(lock_fd) {
  RememberIdentity();
}

SensorStore::~SensorStore() {
  CloseDb();  // the last connection: checkpoints the log into the database
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

void SensorStore::CloseDb() {
  sqlite3_finalize(insert_pass_);
  sqlite3_finalize(insert_state_);
  insert_pass_ = insert_state_ = nullptr;
  sqlite3_close(db_);
  db_ = nullptr;
}

void SensorStore::RememberIdentity() {
  struct stat st {};
  if (::stat(path_.c_str(), &st) == 0) {
    dev_ = static_cast<std::uint64_t>(st.st_dev);
    ino_ = static_cast<std::uint64_t>(st.st_ino);
  }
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
        report->read_only = ConditionOf(sq->rc, sq->sys_errno, dir) + ": " + e.what();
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

bool SensorStore::Refused(const std::string& condition, const std::string& error) {
  condition_ = condition;
  last_error_ = error;
  return false;
}

bool SensorStore::ReadyToWrite() {
  struct stat st {};
  if (::stat(path_.c_str(), &st) != 0) {
    if (errno == ENOENT && db_ != nullptr) return Recreate();
    // A copy that could not be put in place (Recreate): never an empty store over it.
    std::error_code ec;
    if (errno == ENOENT && fs::exists(path_ + ".recovering", ec)) {
      fs::rename(path_ + ".recovering", path_, ec);
      if (ec)
        return Refused(ec.message(), path_ + ": cannot put the copy in place: " + ec.message());
    }
    if (errno != ENOENT) return Refused(std::strerror(errno), path_ + ": " + std::strerror(errno));
  } else if (db_ != nullptr && (static_cast<std::uint64_t>(st.st_dev) != dev_ ||
                                static_cast<std::uint64_t>(st.st_ino) != ino_)) {
    // Someone put another file there (a backup restored?): not ours to write into or to judge.
    return Refused(kFileReplaced, path_ +
                                      " is another file now than the one this service opened: "
                                      "not written (restart the service to use the new file)");
  }
  if (db_ == nullptr || sqlite3_db_readonly(db_, "main") == 1) return Reopen();
  return true;
}

bool SensorStore::Recreate() {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec)
    return Refused(ec.message(), "store.dir " + dir_ + ": cannot create again: " + ec.message());
  // A removed directory took the lock file with it: another process may have taken it since.
  const std::string lock_path = (fs::path(dir_) / kLockFileName).string();
  if (lock_fd_ >= 0 && !fs::exists(lock_path, ec)) {
    try {
      const int fd = TakeLock(dir_);
      ::close(lock_fd_);
      lock_fd_ = fd;
    } catch (const std::exception& e) {
      return Refused(kDirectoryTaken, e.what());
    }
  }
  // The open connection still reads every row (the unlinked file and its log stay open): copied
  // whole into a new file, then the old connection is closed before its log's name is reused.
  const std::string fresh = path_ + ".recovering";
  fs::remove(fresh, ec);
  {
    sqlite3_stmt* s = nullptr;
    int rc = sqlite3_prepare_v2(db_, "VACUUM INTO ?1", -1, &s, nullptr);
    if (rc == SQLITE_OK) {
      BindText(s, 1, fresh);
      rc = sqlite3_step(s);
      if (rc == SQLITE_DONE) rc = SQLITE_OK;
    }
    const std::string error = ErrorOf(db_, rc);
    const std::string condition = ConditionOf(db_, rc);
    sqlite3_finalize(s);
    if (rc != SQLITE_OK) {
      fs::remove(fresh, ec);
      return Refused(condition,
                     path_ + " was removed; copying the open store to a new file failed: " + error);
    }
  }
  CloseDb();
  for (const char* suffix : {"-wal", "-shm"}) fs::remove(path_ + suffix, ec);
  fs::rename(fresh, path_, ec);
  if (ec)
    return Refused(ec.message(),
                   path_ + " was removed; cannot put the copy in place: " + ec.message());
  ++recreations_;
  return Reopen();
}

bool SensorStore::Reopen() {
  sqlite3* fresh = nullptr;
  try {
    fresh = OpenCheckLoad(path_, nullptr);
  } catch (const SqliteError& e) {
    return Refused(ConditionOf(e.rc, e.sys_errno, dir_),
                   path_ + ": cannot open for writing: " + e.what());
  } catch (const std::exception& e) {
    return Refused(e.what(), path_ + ": cannot open for writing: " + e.what());
  }
  if (sqlite3_db_readonly(fresh, "main") == 1) {
    sqlite3_close(fresh);
    return Refused(kReadOnly, path_ + ": the file system is read-only");
  }
  // The old connection (read-only, or none) only now: it still serves reads until here.
  CloseDb();
  db_ = fresh;
  try {
    Prepare();
  } catch (const std::exception& e) {
    CloseDb();
    return Refused(e.what(), e.what());
  }
  RememberIdentity();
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
