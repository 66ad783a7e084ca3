// Discovery over shared memory after a restart: announce to the live participants directly.
//
// Every participant of a domain on one host listens on the domain's SHM discovery port
// (7400 + 250 d). When the process that created that port was killed with -9, the next
// participant to open it finds a listener that never answers, resets the port as a zombie and
// creates it anew, while the live participants still listen on the old one: neither hears the
// other until the live ones' own port health checks reopen it (1.9 s measured with the
// goniobias_shm profile). A participant's own metatraffic port (7410 + 250 d + 2 p) is not
// affected. So a service that finds live participants' ports in /dev/shm at start adds them to
// its initial peers, with the discovery port kept there as well: its first announcements reach
// them at once, and they answer on its unicast port.
//
// Fast DDS's SHM locators carry, besides the port, 'U' (unicast) or 'M' (multicast) and a 16-bit
// id of the host in address bytes 0..2; a locator with another host id is ignored. The id is not
// in Fast DDS's public API: FastDdsShmHostId computes it as Fast DDS 2.9 does (the XOR of the
// 16-bit words of the MD5 of the 16-byte addresses of the host's IPv4 interfaces, loopback left
// out; 127, 1 when there is none).
#pragma once

#include <fastdds/rtps/common/Locator.h>

#include <cstdint>
#include <vector>

namespace goniobias::service {

std::uint16_t FastDdsShmHostId();

// The SHM locator of `port` on this host (unicast or multicast).
eprosima::fastrtps::rtps::Locator_t ShmLocator(std::uint32_t port, bool multicast);

// The metatraffic unicast ports (7410 + 250 d + 2 p, p < 120) among `live_ports` that belong to
// `domain_id`, ascending.
std::vector<int> LiveMetatrafficPorts(int domain_id, const std::vector<int>& live_ports);

}  // namespace goniobias::service
