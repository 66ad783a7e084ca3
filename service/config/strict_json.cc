#include "config/strict_json.h"

#include <set>
#include <string>
#include <vector>

namespace goniobias::service {

namespace {

using json = nlohmann::json;

// One open container while parsing: the keys an object has seen so far, and the key under which
// the container itself sits (for the error's path).
struct Open {
  bool is_object = false;
  std::string name;
  std::set<std::string> keys;
};

std::string PathOf(const std::vector<Open>& stack) {
  std::string path;
  // stack[0] is the top level, which has no name of its own.
  for (std::size_t i = 1; i < stack.size(); ++i) {
    if (!path.empty()) path += '.';
    path += stack[i].name;
  }
  return path;
}

}  // namespace

bool ParseStrictJson(std::string_view text, json* out, std::string* error) {
  std::vector<Open> stack;
  std::string last_key;  // the key whose value is being parsed (names the next container)
  std::string duplicate;
  const json::parser_callback_t check = [&](int /*depth*/, json::parse_event_t event,
                                            json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start: {
        Open open;
        open.is_object = event == json::parse_event_t::object_start;
        open.name = stack.empty() ? "" : (stack.back().is_object ? last_key : "[]");
        stack.push_back(std::move(open));
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!stack.empty()) stack.pop_back();
        break;
      case json::parse_event_t::key:
        last_key = parsed.get<std::string>();
        if (!stack.empty() && !stack.back().keys.insert(last_key).second && duplicate.empty()) {
          duplicate = "duplicate key \"" + last_key + "\" in object \"" + PathOf(stack) + "\"";
        }
        break;
      case json::parse_event_t::value:
        break;
    }
    return true;  // keep everything: the first duplicate is reported after the parse
  };
  try {
    json doc = json::parse(text, check, /*allow_exceptions=*/true, /*ignore_comments=*/true);
    if (!duplicate.empty()) {
      *error = duplicate;
      return false;
    }
    *out = std::move(doc);
    return true;
  } catch (const json::exception& e) {
    *error = std::string("not valid JSON: ") + e.what();
    return false;
  }
}

}  // namespace goniobias::service
