// Waiting for the discovery server's name. Fast DDS resolves the host names of
// ROS_DISCOVERY_SERVER once, when the participant is created, and drops a name that does not
// resolve then for good: the service would run with no discovery server at all (a container
// started before the server's DNS record exists). So `serve` resolves them itself first and waits
// until every one resolves, answering /healthz (alive) and /readyz (not ready, with the name)
// meanwhile.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace goniobias::service {

// The host names of a ROS_DISCOVERY_SERVER value ("host:port;host2;;[::1]:port": ';' separates
// servers, an empty entry keeps a server index, the port is optional) that do not resolve now
// (getaddrinfo). Numeric addresses always resolve. Blocks for as long as the resolver does.
std::vector<std::string> UnresolvedDiscoveryHosts(std::string_view ros_discovery_server);

// The host part of each non-empty entry, in order (exposed for tests).
std::vector<std::string> DiscoveryServerHosts(std::string_view ros_discovery_server);

}  // namespace goniobias::service
