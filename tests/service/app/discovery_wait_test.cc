#include "app/discovery_wait.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace goniobias::service {
namespace {

using Hosts = std::vector<std::string>;

TEST(DiscoveryServerHosts, SplitsServersAndStripsPorts) {
  EXPECT_EQ(DiscoveryServerHosts("ds.example:11811"), Hosts({"ds.example"}));
  EXPECT_EQ(DiscoveryServerHosts("10.0.0.1:11811;ds2;;[::1]:11812"),
            Hosts({"10.0.0.1", "ds2", "::1"}));
  EXPECT_EQ(DiscoveryServerHosts(" a:1 ; b "), Hosts({"a", "b"}));
  EXPECT_EQ(DiscoveryServerHosts("fe80::1"), Hosts({"fe80::1"}));  // bare IPv6, no port
  EXPECT_TRUE(DiscoveryServerHosts(";;").empty());
  EXPECT_TRUE(DiscoveryServerHosts("").empty());
}

TEST(UnresolvedDiscoveryHosts, NumericAddressesResolveAndAnInvalidNameDoesNot) {
  EXPECT_TRUE(UnresolvedDiscoveryHosts("127.0.0.1:11811;[::1]:11811").empty());
  // RFC 2606 reserves .invalid: it never resolves.
  EXPECT_EQ(UnresolvedDiscoveryHosts("127.0.0.1;goniobias-ds.invalid:11811"),
            Hosts({"goniobias-ds.invalid"}));
}

}  // namespace
}  // namespace goniobias::service
