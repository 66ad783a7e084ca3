#include "dds/shm_peers.h"

#include <fastrtps/utils/IPFinder.h>
#include <fastrtps/utils/md5.h>

#include <algorithm>

namespace goniobias::service {

namespace rtps = eprosima::fastrtps::rtps;

std::uint16_t FastDdsShmHostId() {
  rtps::LocatorList_t ips;
  rtps::IPFinder::getIP4Address(&ips);
  if (ips.empty()) return static_cast<std::uint16_t>(127 | (1 << 8));  // bytes 127, 1
  MD5 md5;
  for (const rtps::Locator_t& l : ips) md5.update(l.address, sizeof(l.address));
  md5.finalize();
  std::uint16_t id = 0;
  for (std::size_t i = 0; i + 1 < sizeof(md5.digest); i += 2) {
    id ^= static_cast<std::uint16_t>((md5.digest[i] << 8) | md5.digest[i + 1]);
  }
  return id;
}

rtps::Locator_t ShmLocator(std::uint32_t port, bool multicast) {
  rtps::Locator_t l(LOCATOR_KIND_SHM, port);
  const std::uint16_t host = FastDdsShmHostId();
  l.address[0] = multicast ? 'M' : 'U';
  l.address[1] = static_cast<rtps::octet>(host & 0xFF);
  l.address[2] = static_cast<rtps::octet>(host >> 8);
  return l;
}

std::vector<int> LiveMetatrafficPorts(int domain_id, const std::vector<int>& live_ports) {
  constexpr int kMaxParticipants = 120;
  const int base = 7410 + 250 * domain_id;
  std::vector<int> out;
  for (const int port : live_ports) {
    const int offset = port - base;
    if (offset >= 0 && offset % 2 == 0 && offset / 2 < kMaxParticipants) out.push_back(port);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace goniobias::service
