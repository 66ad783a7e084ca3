#include "pool/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>

#include "pool/channel_hash.h"

namespace goniobias::service {

namespace {

static_assert(std::endian::native == std::endian::little,
              "the checkpoint format is little-endian and written with memcpy");

constexpr char kMagic[] = "GBWINDOWS1\n";
constexpr std::size_t kMagicSize = sizeof kMagic - 1;
// A checkpoint's sample count is bounded by the window (at most 2^20 samples are configurable);
// a larger count is a corrupt file, not an allocation to attempt.
constexpr std::uint32_t kMaxSamplesPerChannel = 1u << 24;

template <typename T>
void Put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

class Reader {
 public:
  explicit Reader(const std::string& bytes, std::size_t end) : bytes_(bytes), end_(end) {}
  template <typename T>
  bool Get(T* v) {
    if (end_ - pos_ < sizeof(T)) return false;
    std::memcpy(v, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool GetBytes(std::size_t n, std::string* s) {
    if (end_ - pos_ < n) return false;
    s->assign(bytes_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  std::size_t pos() const { return pos_; }
  std::size_t remaining() const { return end_ - pos_; }

 private:
  const std::string& bytes_;
  std::size_t end_;
  std::size_t pos_ = 0;
};

std::string At(std::size_t offset, const std::string& what) {
  return what + " at byte " + std::to_string(offset);
}

}  // namespace

std::string EncodeCheckpoint(const std::vector<ChannelCheckpoint>& channels) {
  std::string out(kMagic, kMagicSize);
  Put<std::uint32_t>(out, static_cast<std::uint32_t>(channels.size()));
  for (const ChannelCheckpoint& c : channels) {
    Put<std::uint16_t>(out, static_cast<std::uint16_t>(c.channel_id.size()));
    out += c.channel_id;
    Put<std::uint64_t>(out, c.last_seq);
    Put<std::uint8_t>(out, c.has_seq ? 1 : 0);
    Put<std::uint32_t>(out, static_cast<std::uint32_t>(c.window.size()));
    for (std::size_t i = 0; i < c.window.size(); ++i) {
      const core::Sample& s = c.window[i];
      Put(out, s.t_ns);
      Put(out, s.beta_rad);
      Put(out, s.alpha_rad);
      Put(out, s.sigma_beta_rad);
      Put(out, s.sigma_alpha_rad);
      Put<std::uint8_t>(out, i < c.sigma_defaulted.size() ? c.sigma_defaulted[i] : 0);
    }
  }
  Put<std::uint64_t>(out, Fnv1a64(out));
  return out;
}

CheckpointReadResult DecodeCheckpoint(const std::string& bytes) {
  CheckpointReadResult r;
  const auto fail = [&r](std::string e) {
    r.channels.clear();
    r.error = std::move(e);
    return r;
  };
  if (bytes.size() < kMagicSize + 4 + 8 || bytes.compare(0, kMagicSize, kMagic) != 0) {
    return fail("not a goniobias window checkpoint (no GBWINDOWS1 header), " +
                std::to_string(bytes.size()) + " bytes");
  }
  const std::size_t body = bytes.size() - 8;
  std::uint64_t stored_hash = 0;
  std::memcpy(&stored_hash, bytes.data() + body, 8);
  if (stored_hash != Fnv1a64(std::string_view(bytes.data(), body))) {
    return fail("checksum mismatch (truncated or altered file), " + std::to_string(bytes.size()) +
                " bytes");
  }
  Reader in(bytes, body);
  std::string magic;
  in.GetBytes(kMagicSize, &magic);
  std::uint32_t count = 0;
  in.Get(&count);
  // Each channel needs at least 15 bytes: a count beyond that is corrupt.
  if (count > in.remaining() / 15)
    return fail(At(in.pos(), "channel count " + std::to_string(count) + " exceeds the file"));
  r.channels.reserve(count);
  for (std::uint32_t k = 0; k < count; ++k) {
    ChannelCheckpoint c;
    std::uint16_t id_len = 0;
    std::uint8_t flags = 0;
    std::uint32_t n = 0;
    if (!in.Get(&id_len) || !in.GetBytes(id_len, &c.channel_id) || !in.Get(&c.last_seq) ||
        !in.Get(&flags) || !in.Get(&n)) {
      return fail(At(in.pos(), "channel " + std::to_string(k) + " header cut short"));
    }
    if (c.channel_id.empty())
      return fail(At(in.pos(), "channel " + std::to_string(k) + " has an empty id"));
    constexpr std::size_t kSampleBytes = 8 * 5 + 1;
    if (n > kMaxSamplesPerChannel || n > in.remaining() / kSampleBytes) {
      return fail(At(in.pos(), "channel '" + c.channel_id + "' sample count " + std::to_string(n) +
                                   " exceeds the file"));
    }
    c.has_seq = (flags & 1u) != 0;
    c.window.resize(n);
    c.sigma_defaulted.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      core::Sample& s = c.window[i];
      in.Get(&s.t_ns);
      in.Get(&s.beta_rad);
      in.Get(&s.alpha_rad);
      in.Get(&s.sigma_beta_rad);
      in.Get(&s.sigma_alpha_rad);
      in.Get(&c.sigma_defaulted[i]);
    }
    r.channels.push_back(std::move(c));
  }
  if (in.remaining() != 0) {
    return fail(At(in.pos(), std::to_string(in.remaining()) + " bytes after the last channel"));
  }
  return r;
}

std::string WriteCheckpointFile(const std::string& path,
                                const std::vector<ChannelCheckpoint>& channels) {
  const std::string bytes = EncodeCheckpoint(channels);
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return tmp + ": " + std::strerror(errno);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      std::string e = tmp + ": " + std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      return e;
    }
    done += static_cast<std::size_t>(w);
  }
  // The data must be on disk before the rename makes it the checkpoint (a power cut otherwise
  // leaves an empty file under the final name on some file systems).
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    std::string e = tmp + ": " + std::strerror(errno);
    ::unlink(tmp.c_str());
    return e;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    std::string e = path + ": " + std::strerror(errno);
    ::unlink(tmp.c_str());
    return e;
  }
  return {};
}

CheckpointReadResult ReadCheckpointFile(const std::string& path, bool* missing) {
  *missing = false;
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    if (errno == ENOENT) {
      *missing = true;
      return {};
    }
    return {{}, path + ": " + std::strerror(errno)};
  }
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) return {{}, path + ": read error"};
  CheckpointReadResult r = DecodeCheckpoint(bytes);
  if (!r.error.empty()) r.error = path + ": " + r.error;
  return r;
}

}  // namespace goniobias::service
