// A small tmpfs of its own for a disk-fault test (full, read-only): mounted by the constructor,
// unmounted by the destructor. Needs root (CI runs the tests as root); where mounting is not
// permitted, mounted() is false and why_not() says why, for GTEST_SKIP.
#pragma once

#include <fcntl.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace goniobias::test_util {

class TmpfsMount {
 public:
  // `size`: tmpfs's size= option ("1m": a store and a checkpoint fill it within a test).
  explicit TmpfsMount(const std::string& name, const std::string& size = "1m")
      : dir_(std::filesystem::temp_directory_path() /
             ("goniobias_tmpfs_" + std::to_string(::getpid()) + "_" + name)),
        options_("size=" + size) {
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    if (ec) {
      why_not_ = dir_.string() + ": " + ec.message();
      return;
    }
    if (::mount("tmpfs", dir_.c_str(), "tmpfs", 0, options_.c_str()) != 0) {
      why_not_ = "mount -t tmpfs on " + dir_.string() + " not permitted here (" +
                 std::strerror(errno) + "); this test needs root, as in CI";
      return;
    }
    mounted_ = true;
  }
  ~TmpfsMount() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);  // detached even while a file is open
    std::error_code ec;
    std::filesystem::remove(dir_, ec);
  }
  TmpfsMount(const TmpfsMount&) = delete;
  TmpfsMount& operator=(const TmpfsMount&) = delete;

  bool mounted() const { return mounted_; }
  const std::string& why_not() const { return why_not_; }
  const std::filesystem::path& dir() const { return dir_; }

  // mount -o remount,ro (or rw). "" or the system's error (the kernel refuses ro, EBUSY, while a
  // file on it is open for writing).
  std::string Remount(bool read_only) {
    const unsigned long flags = MS_REMOUNT | (read_only ? MS_RDONLY : 0);
    if (::mount("tmpfs", dir_.c_str(), "tmpfs", flags, options_.c_str()) != 0) {
      return std::strerror(errno);
    }
    return {};
  }

  // Fills the file system with a filler file until the system says no space; returns its bytes.
  std::size_t Fill() {
    const std::string filler = (dir_ / "filler").string();
    const int fd = ::open(filler.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) return 0;
    const std::vector<char> block(4096, 'f');
    std::size_t n = 0;
    for (;;) {
      const ssize_t w = ::write(fd, block.data(), block.size());
      if (w <= 0) break;
      n += static_cast<std::size_t>(w);
    }
    ::close(fd);
    return n;
  }
  // Space returns.
  void Free() {
    std::error_code ec;
    std::filesystem::remove(dir_ / "filler", ec);
  }

 private:
  std::filesystem::path dir_;
  std::string options_;
  bool mounted_ = false;
  std::string why_not_;
};

}  // namespace goniobias::test_util
