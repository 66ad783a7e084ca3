#include "dds/shm_cleanup.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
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

// "fastrtps_port<N>" -> N (the lock's name matched kPortLock: 1 to 5 digits).
int PortNumber(const std::string& object) {
  constexpr std::size_t kPrefix = sizeof("fastrtps_port") - 1;
  return std::atoi(object.c_str() + kPrefix);
}

}  // namespace

int ParticipantIdAvoiding(int domain_id, const std::vector<int>& avoid,
                          const std::vector<int>& live) {
  constexpr int kPortBase = 7400, kDomainGain = 250, kParticipantGain = 2;
  constexpr int kMetaUnicast = 10, kUserUnicast = 11, kMaxIds = 120;
  const int base = kPortBase + kDomainGain * domain_id;
  const auto unicast = [&](int port) {
    const int off = port - base - kMetaUnicast;
    return off >= 0 && off < kParticipantGain * kMaxIds + 1;
  };
  if (std::none_of(avoid.begin(), avoid.end(), unicast)) return -1;
  const auto taken = [&](int port) {
    return std::find(avoid.begin(), avoid.end(), port) != avoid.end() ||
           std::find(live.begin(), live.end(), port) != live.end();
  };
  for (int p = 0; p < kMaxIds; ++p) {
    if (!taken(base + kMetaUnicast + kParticipantGain * p) &&
        !taken(base + kUserUnicast + kParticipantGain * p)) {
      return p;
    }
  }
  return -1;
}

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
  // A multicast port (the domain's discovery port: lock `_sl`) is shared by every participant of
  // the domain on the host, but only its first opener holds the lock: when that process died, the
  // lock is free while live participants still listen on the port. Removing it cut them off from
  // the restarted service's announcements (1.9 s to resume instead of 0.2 s), so multicast ports
  // are left to Fast DDS, which checks an existing port's health when it opens it.
  std::map<std::string, std::vector<std::string>> objects;  // object -> its lock files
  for (const std::string& lock : locks) objects[lock.substr(0, lock.size() - 3)].push_back(lock);
  for (const auto& [object, object_locks] : objects) {
    const bool port = object.rfind("fastrtps_port", 0) == 0;
    if (std::any_of(object_locks.begin(), object_locks.end(),
                    [](const std::string& l) { return l.ends_with("_sl"); })) {
      ++out.multicast_kept;
      continue;
    }
    bool held = false, failed = false, recent = false;
    for (const std::string& lock : object_locks) {
      const std::string path = in_dir(lock);
      std::string error;
      switch (ProbeLock(path, &error)) {
        case LockState::kHeld:
          held = true;
          break;
        case LockState::kError:
          note(path, error);
          failed = true;
          break;
        case LockState::kFree:
          recent = recent || AgeMs(path) < min_age_ms;
          break;
      }
    }
    if (held) {
      ++out.in_use;
      if (port) out.live_ports.push_back(PortNumber(object));
      continue;
    }
    if (failed) continue;
    if (recent) {
      ++out.too_recent;
      continue;
    }
    remove(object);
    for (const std::string& lock : object_locks) remove(lock);
    if (port) {
      remove("sem." + object + "_mutex");
      ++out.ports_removed;
      out.removed_ports.push_back(PortNumber(object));
    } else {
      ++out.segments_removed;
    }
  }
  std::sort(out.removed_ports.begin(), out.removed_ports.end());
  std::sort(out.live_ports.begin(), out.live_ports.end());
  return out;
}

}  // namespace goniobias::service
