// JSON text from outside (the service config, station and sensor-map files) parsed the strict way:
// a key given twice in one object is an error. RFC 8259 leaves duplicates undefined and
// nlohmann-json keeps the last one silently, so `"window_samples": 256, ..., "window_samples":
// 1048576` would run with the second value while a reader of the file sees the first.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace goniobias::service {

// Parses `text` (comments allowed, as in the config files). On success returns true and sets
// *out. On failure returns false and sets *error to one line naming the problem: the parser's
// message with its byte position, or `duplicate key "k" in object "a.b"` (the object's path from
// the top level, "" for the top level itself).
bool ParseStrictJson(std::string_view text, nlohmann::json* out, std::string* error);

}  // namespace goniobias::service
