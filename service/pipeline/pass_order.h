// The order in which a sensor's pipeline takes its passes, written down so that `goniobias
// estimate` feeds a sensor the passes of a file in the order the live service takes the same
// file replayed (`goniobias replay`: every row in time order, ties in the file's order), and so
// gives bit-identical sensor numbers (the combiner depends on the order: its gate and its
// process noise).
//
// Live, a pass goes to its sensor when it closes: at the sample that closes it (a gap, or a
// manoeuvre split: then several passes at once, in time order), or, for the passes still open
// when the service stops, at the drain, channel by channel in the order their first samples
// arrived. Offline a pass's place is therefore the time and row of the sample that closed it; a
// pass open at the end of the data comes after all of those, by its channel's first row.
// (An idle timeout closes a live pass in the service's own time, which a file does not record:
// a replay faster than real time, as the parity test runs it, never reaches it.)
#pragma once

#include <cstddef>
#include <cstdint>
#include <tuple>

namespace goniobias::service {

struct PassCloseKey {
  bool at_end = false;    // open at the end of the data: closed at the drain
  std::int64_t t_ns = 0;  // the closing sample's time; at_end: the channel's first row's
  std::size_t row = 0;    // the closing sample's row in the file; at_end: the channel's first row
  friend bool operator<(const PassCloseKey& a, const PassCloseKey& b) {
    return std::tie(a.at_end, a.t_ns, a.row) < std::tie(b.at_end, b.t_ns, b.row);
  }
};

}  // namespace goniobias::service
