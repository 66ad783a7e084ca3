// Security flags (see security_flags.h).
#include "app/security_flags.h"

#include <stdexcept>

namespace goniobias::service {

void AddSecurityFlags(CLI::App* cmd, SecurityOptions* out) {
  const char* group = "DDS Security (all six, or none: docs/security.md)";
  cmd->add_option("--security-identity-ca", out->identity_ca,
                  "identity CA certificate (PEM) that signed every participant's certificate "
                  "(security.identity_ca)")
      ->group(group);
  cmd->add_option("--security-cert", out->certificate,
                  "this participant's identity certificate (PEM) (security.certificate)")
      ->group(group);
  cmd->add_option("--security-key", out->private_key,
                  "its private key (PEM) (security.private_key)")
      ->group(group);
  cmd->add_option("--security-permissions-ca", out->permissions_ca,
                  "permissions CA certificate (PEM) that signed governance and permissions "
                  "(security.permissions_ca)")
      ->group(group);
  cmd->add_option("--security-governance", out->governance,
                  "signed governance document, S/MIME (security.governance)")
      ->group(group);
  cmd->add_option("--security-permissions", out->permissions,
                  "signed permissions document, S/MIME (security.permissions)")
      ->group(group);
}

void CheckSecurityOptions(const SecurityOptions& s, const std::string& what) {
  const std::vector<std::string> problems = ValidateSecurity(s, "security.");
  if (problems.empty()) return;
  std::string msg = what + ": invalid security options:";
  for (const std::string& p : problems) msg += "\n" + p;
  throw std::runtime_error(msg);
}

}  // namespace goniobias::service
