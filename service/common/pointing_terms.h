// The pointing-model term lists that `estimate`, `serve` and their config files accept:
// comma-separated stable names (core/pointing_model.h: s_beta, refraction, flexure, collimation,
// axis_skew), in any order; "" is the empty set. One parser for every surface, so a name means
// the same on each.
#pragma once

#include <string>
#include <string_view>

#include "goniobias/core/pointing_model.h"

namespace goniobias {

// Parses `list` into *out. On an unknown or repeated name returns false and says which in *error
// (with the names accepted); *out is then unchanged.
inline bool ParsePointingTerms(std::string_view list, core::PointingTermSet* out,
                               std::string* error) {
  core::PointingTermSet set;
  std::size_t start = 0;
  while (start < list.size()) {
    std::size_t end = list.find(',', start);
    if (end == std::string_view::npos) end = list.size();
    const std::string_view name = list.substr(start, end - start);
    const std::optional<core::PointingTerm> term = core::PointingTermFromName(name);
    if (!term || set.Has(*term)) {
      *error = "pointing term '" + std::string(name) + "': " + (term ? "named twice" : "unknown") +
               " (known: s_beta, refraction, flexure, collimation, axis_skew)";
      return false;
    }
    set.Add(*term);
    start = end + 1;
  }
  *out = set;
  return true;
}

// The names of `set`, comma-separated in term order (the inverse of ParsePointingTerms).
inline std::string PointingTermNames(core::PointingTermSet set) {
  std::string out;
  for (int i = 0; i < core::kPointingTermCount; ++i) {
    const auto t = static_cast<core::PointingTerm>(i);
    if (!set.Has(t)) continue;
    if (!out.empty()) out += ',';
    out += core::ToString(t);
  }
  return out;
}

}  // namespace goniobias
