// See discovery_wait.h.
#include "app/discovery_wait.h"

#include <netdb.h>
#include <sys/socket.h>

namespace goniobias::service {

std::vector<std::string> DiscoveryServerHosts(std::string_view value) {
  std::vector<std::string> hosts;
  while (!value.empty()) {
    const std::size_t semi = value.find(';');
    std::string_view entry = value.substr(0, semi);
    value = semi == std::string_view::npos ? std::string_view() : value.substr(semi + 1);
    while (!entry.empty() && entry.front() == ' ') entry.remove_prefix(1);
    while (!entry.empty() && entry.back() == ' ') entry.remove_suffix(1);
    if (entry.empty()) continue;
    if (entry.front() == '[') {  // [IPv6]:port
      const std::size_t close = entry.find(']');
      entry = entry.substr(1, close == std::string_view::npos ? std::string_view::npos : close - 1);
    } else if (const std::size_t colon = entry.rfind(':');
               colon != std::string_view::npos && entry.find(':') == colon) {
      entry = entry.substr(0, colon);  // host:port (a bare IPv6 address has several colons)
    }
    if (!entry.empty()) hosts.emplace_back(entry);
  }
  return hosts;
}

std::vector<std::string> UnresolvedDiscoveryHosts(std::string_view value) {
  std::vector<std::string> unresolved;
  for (const std::string& host : DiscoveryServerHosts(value)) {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* result = nullptr;
    if (::getaddrinfo(host.c_str(), nullptr, &hints, &result) != 0) {
      unresolved.push_back(host);
    } else {
      ::freeaddrinfo(result);
    }
  }
  return unresolved;
}

}  // namespace goniobias::service
