#include "dds/shm_cleanup.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <regex>
#include <utility>

namespace goniobias::service {
namespace {

enum class LockState : std::uint8_t { kHeld, kFree, kError };

// Whether a live process holds the lock file, by trying to lock it exclusively without waiting
// (and releasing at once). Fast DDS opens its lock files for writing: so do we.
LockState ProbeLock(const std::string& path, std::string* error) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) {
    *error = std::strerror(errno);
    return LockState::kError;
  }
  LockState state = LockState::kFree;
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EWOULDBLOCK) {
      state = LockState::kHeld;
    } else {
      *error = std::strerror(errno);
      state = LockState::kError;
    }
  } else {
    (void)::flock(fd, LOCK_UN);
  }
  ::close(fd);
  return state;
}

std::int64_t AgeMs(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return -1;
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  const std::int64_t now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(now).count();
  const std::int64_t mtime_ms =
      static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000 + st.st_mtim.tv_nsec / 1'000'000;
  return now_ms - mtime_ms;
}

}  // namespace

ShmCleanup CleanStaleShm(const std::string& dir, std::int64_t min_age_ms) {
  ShmCleanup out;
  // The names Fast DDS 2.x gives its lock files (as `fastdds shm clean` matches them).
  static const std::regex kSegmentLock("^fastrtps_[0-9a-z]{16}_el$");
  static const std::regex kPortLock("^fastrtps_port[0-9]{1,5}_(el|sl)$");
  std::error_code ec;
  std::vector<std::string> locks;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, kSegmentLock) || std::regex_match(name, kPortLock)) {
      locks.push_back(name);
    }
  }
  if (ec) {
    out.errors.push_back(
        dir + ": " + ec.message());  // NOLINT(performance-inefficient-string-concatenation): once
    return out;
  }
  const auto in_dir = [&](const std::string& name) {
    std::string path = dir;
    path += '/';
    path += name;
    return path;
  };
  const auto note = [&](const std::string& path, const std::string& what) {
    std::string e = path;
    e += ": ";
    e += what;
    out.errors.push_back(std::move(e));
  };
  const auto remove = [&](const std::string& name) {
    std::error_code rec;
    const std::string path = in_dir(name);
    std::filesystem::remove(path, rec);  // absent already: not an error
    if (rec) note(path, rec.message());
  };
  for (const std::string& lock : locks) {
    const std::string path = in_dir(lock);
    std::string error;
    switch (ProbeLock(path, &error)) {
      case LockState::kHeld:
        ++out.in_use;
        continue;
      case LockState::kError:
        note(path, error);
        continue;
      case LockState::kFree:
        break;
    }
    if (AgeMs(path) < min_age_ms) {
      ++out.too_recent;
      continue;
    }
    const std::string object = lock.substr(0, lock.size() - 3);  // without _el / _sl
    const bool port = lock.rfind("fastrtps_port", 0) == 0;
    remove(object);
    remove(lock);
    if (port) {
      remove("sem." + object + "_mutex");
      ++out.ports_removed;
    } else {
      ++out.segments_removed;
    }
  }
  return out;
}

}  // namespace goniobias::service
