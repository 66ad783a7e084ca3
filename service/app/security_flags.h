// The secure profile's command-line flags, one helper for every DDS command (serve, simulate,
// monitor, replay), so that they all spell them alike (docs/security.md "Flags").
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "config/security.h"

namespace goniobias::service {

// Declares --security-identity-ca, --security-cert, --security-key, --security-permissions-ca,
// --security-governance and --security-permissions on `cmd`, writing into `*out` (which must
// outlive parsing). Each names a file; all six together select the secure profile.
void AddSecurityFlags(CLI::App* cmd, SecurityOptions* out);

// Throws std::runtime_error listing every problem of `s` (flags named as `what` spells them).
void CheckSecurityOptions(const SecurityOptions& s, const std::string& what);

}  // namespace goniobias::service
