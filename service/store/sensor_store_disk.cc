// The sensor store on a disk that refuses, and its directory's lock (see sensor_store.h and
// docs/service.md "Full or read-only disk").
#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

#include "store/sensor_store.h"
#include "store/sensor_store_internal.h"

namespace goniobias::service {

namespace fs = std::filesystem;

namespace store_internal {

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

}  // namespace store_internal

using store_internal::BindText;
using store_internal::ConditionOf;
using store_internal::ErrorOf;
using store_internal::OpenCheckLoad;
using store_internal::SqliteError;
using store_internal::TakeLock;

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

bool SensorStore::Refused(const std::string& condition, const std::string& error) {
  condition_ = condition;
  last_error_ = error;
  return false;
}

bool SensorStore::ReadyToWrite() {
  struct stat st {};
  if (::stat(path_.c_str(), &st) != 0) {
    const int stat_errno = errno;
    if (stat_errno != ENOENT) {
      return Refused(std::strerror(stat_errno), path_ + ": " + std::strerror(stat_errno));
    }
    if (db_ != nullptr) return Recreate();
    // A copy that could not be put in place (Recreate): never an empty store over it.
    std::error_code ec;
    if (fs::exists(path_ + ".recovering", ec)) {
      fs::rename(path_ + ".recovering", path_, ec);
      if (ec) {
        return Refused(ec.message(), path_ + ": cannot put the copy in place: " + ec.message());
      }
    }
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

}  // namespace goniobias::service
