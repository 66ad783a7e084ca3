// The config's "security" object and the pure helpers of config/security.h (no DDS needed).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "config/security.h"
#include "config/service_config.h"

namespace goniobias::service {
namespace {

std::string TempFile(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() /
                 ("goniobias_sec_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(p) << "x";
  return p.string();
}

TEST(SecurityConfig, AbsentMeansPlainDds) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig("{}", &c, &errors)) << errors;
  EXPECT_FALSE(c.security.enabled());
}

TEST(SecurityConfig, AllSixExistingFilesSelectTheSecureProfile) {
  const std::string f = TempFile("any.pem");
  const std::string doc = R"({"security": {"identity_ca": ")" + f + R"(", "certificate": ")" + f +
                          R"(", "private_key": ")" + f + R"(", "permissions_ca": ")" + f +
                          R"(", "governance": ")" + f + R"(", "permissions": ")" + f + R"("}})";
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig(doc, &c, &errors)) << errors;
  EXPECT_TRUE(c.security.enabled());
  EXPECT_EQ(c.security.governance, f);
  std::filesystem::remove(f);
}

TEST(SecurityConfig, SomeFilesOnlyOrAMissingFileIsReportedByKey) {
  const std::string f = TempFile("cert.pem");
  const std::string doc = R"({"security": {"certificate": ")" + f +
                          R"(", "governance": "/nonexistent/governance.p7s", "colour": 1}})";
  ServiceConfig c;
  std::string errors;
  ASSERT_FALSE(ParseServiceConfig(doc, &c, &errors));
  EXPECT_NE(errors.find("security.colour: unknown key"), std::string::npos) << errors;
  // Unknown keys are reported first; fix that and the cross-field checks report the rest.
  const std::string doc2 = R"({"security": {"certificate": ")" + f +
                           R"(", "governance": "/nonexistent/governance.p7s"}})";
  ASSERT_FALSE(ParseServiceConfig(doc2, &c, &errors));
  for (const char* needle :
       {"security.identity_ca: required", "security.private_key: required",
        "security.permissions_ca: required", "security.permissions: required",
        "security.governance: not a readable file: /nonexistent/governance.p7s"}) {
    EXPECT_NE(errors.find(needle), std::string::npos) << needle << "\nin:\n" << errors;
  }
  EXPECT_EQ(errors.find("security.certificate"), std::string::npos) << errors;
  std::filesystem::remove(f);
}

TEST(SecurityConfig, FlagsOverrideOnlyTheFieldsTheyName) {
  SecurityOptions base{"ca", "cert", "key", "pca", "gov", "perm"};
  SecurityOptions flags;
  flags.certificate = "other-cert";
  MergeSecurity(flags, &base);
  EXPECT_EQ(base.certificate, "other-cert");
  EXPECT_EQ(base.identity_ca, "ca");
  EXPECT_EQ(base.permissions, "perm");
}

TEST(SecurityConfig, FileUrisAreAbsolute) {
  EXPECT_EQ(FileUri("/etc/pki/ca.pem"), "file:///etc/pki/ca.pem");
  const std::string rel = FileUri("pki/ca.pem");
  ASSERT_EQ(rel.rfind("file:///", 0), 0u) << rel;
  EXPECT_NE(rel.find("/pki/ca.pem"), std::string::npos) << rel;
}

TEST(SecurityConfig, PropertiesNameTheBuiltinPluginsAndEveryFile) {
  const auto props = SecurityProperties({"/a", "/b", "/c", "/d", "/e", "/f"});
  auto value = [&](const std::string& name) {
    for (const auto& [n, v] : props) {
      if (n == name) return v;
    }
    return std::string("<missing>");
  };
  EXPECT_EQ(value("dds.sec.auth.plugin"), "builtin.PKI-DH");
  EXPECT_EQ(value("dds.sec.access.plugin"), "builtin.Access-Permissions");
  EXPECT_EQ(value("dds.sec.crypto.plugin"), "builtin.AES-GCM-GMAC");
  EXPECT_EQ(value("dds.sec.auth.builtin.PKI-DH.identity_ca"), "file:///a");
  EXPECT_EQ(value("dds.sec.auth.builtin.PKI-DH.identity_certificate"), "file:///b");
  EXPECT_EQ(value("dds.sec.auth.builtin.PKI-DH.private_key"), "file:///c");
  EXPECT_EQ(value("dds.sec.access.builtin.Access-Permissions.permissions_ca"), "file:///d");
  EXPECT_EQ(value("dds.sec.access.builtin.Access-Permissions.governance"), "file:///e");
  EXPECT_EQ(value("dds.sec.access.builtin.Access-Permissions.permissions"), "file:///f");
}

TEST(SecurityConfig, SensorOfAChannelIsThePartBeforeTheFirstSlash) {
  EXPECT_EQ(SensorOfChannel("A/az-12"), "A");
  EXPECT_EQ(SensorOfChannel("B/x/y"), "B");
  EXPECT_EQ(SensorOfChannel("ch00001"), "ch00001");
  EXPECT_EQ(SensorOfChannel("/x"), "");
  EXPECT_EQ(SensorPartition("A"), "sensor.A");
}

}  // namespace
}  // namespace goniobias::service
