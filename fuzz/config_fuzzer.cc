// Fuzzes the service's JSON config loader: ParseServiceConfig promises never to throw and to list
// every problem; a document it accepts must also validate or be refused with a message, and the
// effective config it prints (ToJson) must parse back to the same effective config.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "config/service_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using goniobias::service::ServiceConfig;
  const std::string text(reinterpret_cast<const char*>(data), size);
  ServiceConfig config;
  std::string errors;
  if (!goniobias::service::ParseServiceConfig(text, &config, &errors)) {
    if (errors.empty()) std::abort();  // a refusal must say why
    return 0;
  }
  std::string invalid;
  if (!goniobias::service::ValidateServiceConfig(config, &invalid)) {
    if (invalid.empty()) std::abort();
    return 0;
  }
  const std::string printed = goniobias::service::ToJson(config);
  ServiceConfig again;
  std::string again_errors;
  if (!goniobias::service::ParseServiceConfig(printed, &again, &again_errors)) std::abort();
  if (goniobias::service::ToJson(again) != printed) std::abort();
  return 0;
}
