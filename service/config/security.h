// The DDS Security profile of a participant (docs/security.md): the six documents of the OMG
// builtin plugins (PKI-DH authentication, Access-Permissions, AES-GCM-GMAC), named by file path,
// and the per-sensor partition rule the permissions are written in. Plain data and pure
// functions: no Fast DDS here, so the config (service/config, no DDS) validates the same struct
// that dds/participant.cc applies as the standard dds.sec.* properties.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "goniobias/core/sensor_id.h"

namespace goniobias::service {

struct SecurityOptions {
  std::string identity_ca;     // CA certificate that signed every participant's identity
  std::string certificate;     // this participant's identity certificate (PEM)
  std::string private_key;     // its private key (PEM)
  std::string permissions_ca;  // CA certificate that signed governance and permissions
  std::string governance;      // signed governance document (S/MIME, .p7s)
  std::string permissions;     // signed permissions document (S/MIME, .p7s)

  // Any file named: the secure profile is requested (then all six are required).
  bool enabled() const {
    return !identity_ca.empty() || !certificate.empty() || !private_key.empty() ||
           !permissions_ca.empty() || !governance.empty() || !permissions.empty();
  }
};

// The fields of `override_with` that are set replace those of `*base` (flags over config keys).
inline void MergeSecurity(const SecurityOptions& override_with, SecurityOptions* base) {
  auto take = [](const std::string& from, std::string* to) {
    if (!from.empty()) *to = from;
  };
  take(override_with.identity_ca, &base->identity_ca);
  take(override_with.certificate, &base->certificate);
  take(override_with.private_key, &base->private_key);
  take(override_with.permissions_ca, &base->permissions_ca);
  take(override_with.governance, &base->governance);
  take(override_with.permissions, &base->permissions);
}

// One problem per entry, "<prefix><key>: what (path)": with the profile requested, every file must
// be named and readable. Fast DDS itself reports a bad file only as "cannot create participant",
// so the checks that can be made here are made here.
inline std::vector<std::string> ValidateSecurity(const SecurityOptions& s,
                                                 const std::string& prefix) {
  std::vector<std::string> problems;
  if (!s.enabled()) return problems;
  const std::pair<const char*, const std::string*> files[] = {
      {"identity_ca", &s.identity_ca}, {"certificate", &s.certificate},
      {"private_key", &s.private_key}, {"permissions_ca", &s.permissions_ca},
      {"governance", &s.governance},   {"permissions", &s.permissions}};
  for (const auto& [key, path] : files) {
    std::error_code ec;
    if (path->empty()) {
      problems.push_back(prefix + key + ": required when any security file is set");
    } else if (!std::filesystem::is_regular_file(*path, ec)) {
      problems.push_back(prefix + key + ": not a readable file: " + *path);
    }
  }
  return problems;
}

// Fast DDS wants file URIs with absolute paths (a relative one fails participant creation with
// one generic error): relative paths are taken from the working directory.
inline std::string FileUri(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path abs = std::filesystem::absolute(path, ec);
  return "file://" + (ec ? path : abs.lexically_normal().string());
}

// The standard DDS Security properties (OMG DDS Security names, which Fast DDS 2.9 implements)
// that select the builtin plugins with these files, as (name, value) for a participant's
// PropertyPolicy.
inline std::vector<std::pair<std::string, std::string>> SecurityProperties(
    const SecurityOptions& s) {
  return {{"dds.sec.auth.plugin", "builtin.PKI-DH"},
          {"dds.sec.auth.builtin.PKI-DH.identity_ca", FileUri(s.identity_ca)},
          {"dds.sec.auth.builtin.PKI-DH.identity_certificate", FileUri(s.certificate)},
          {"dds.sec.auth.builtin.PKI-DH.private_key", FileUri(s.private_key)},
          {"dds.sec.access.plugin", "builtin.Access-Permissions"},
          {"dds.sec.access.builtin.Access-Permissions.permissions_ca", FileUri(s.permissions_ca)},
          {"dds.sec.access.builtin.Access-Permissions.governance", FileUri(s.governance)},
          {"dds.sec.access.builtin.Access-Permissions.permissions", FileUri(s.permissions)},
          {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"}};
}

// The files of identity `name` in a PKI laid out as scripts/make-test-pki.sh writes it (test
// material and benchmarks; a real deployment names each file).
inline SecurityOptions TestPkiIdentity(const std::string& dir, const std::string& name) {
  return {dir + "/ca_cert.pem", dir + "/" + name + "_cert.pem", dir + "/" + name + "_key.pem",
          dir + "/ca_cert.pem", dir + "/governance.p7s",        dir + "/permissions.p7s"};
}

// The sensor a channel belongs to: core's default rule (goniobias/core/sensor_id.h), the part of
// channel_id before the first '/' (the whole id when it has none), the same offline and live.
constexpr std::string_view SensorOfChannel(std::string_view channel_id) {
  return core::DefaultSensorId(channel_id);
}

// The partition the permissions grant sensor <ID> for its samples, and the pattern the service
// subscribes with (every sensor).
inline constexpr std::string_view kSensorPartitionPrefix = "sensor.";
inline std::string SensorPartition(std::string_view sensor_id) {
  return std::string(kSensorPartitionPrefix) + std::string(sensor_id);
}
inline const std::string kAllSensorsPartition = "sensor.*";

}  // namespace goniobias::service
