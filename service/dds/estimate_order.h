// Consumer-side order of BiasEstimates per channel, across service restarts and replicas
// (docs/service.md, "Ordering estimates"). Pure: no DDS, so the rule is tested on its own.
//
// Per channel it remembers the last delivered estimate and delivers a new one when:
//  1. same service instance (service_instance_id and service_start_t_ns): its estimate_seq is
//     higher. estimate_seq is the instance's publication order, so a window restarted on a new
//     timeline (its t_ns going back) is still delivered, and a DDS duplicate is not;
//  2. another instance that started after the last delivered estimate was published (a
//     restart: the old instance was gone, its seq count starts over): always; conversely an
//     estimate published before the last one's instance started (a predecessor's, arriving
//     late) never;
//  3. another instance whose life overlaps the last one's (a replica of a standby pair taking
//     over), or an instance of unknown identity (id 0, a service older than these fields): its
//     t_ns is newer. Both replicas estimate the same samples, so sample time orders them, and the
//     new owner's first estimate can be older than the old owner's last.
// Threads: one at a time. Allocates one entry per channel.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>

#include "dds/records.h"

namespace goniobias::service {

class EstimateOrder {
 public:
  // True when `r` is to be delivered (it becomes the channel's last); false: out of order.
  bool Accept(const EstimateRecord& r) {
    auto [it, inserted] = last_.try_emplace(r.channel_id);
    Last& last = it->second;
    if (!inserted && !InOrder(last, r)) return false;
    last =
        Last{r.service_instance_id, r.service_start_t_ns, r.estimate_seq, r.t_ns, r.published_t_ns};
    return true;
  }

 private:
  struct Last {
    std::uint64_t instance_id = 0;
    std::int64_t start_t_ns = 0;
    std::uint64_t seq = 0;
    std::int64_t t_ns = 0;
    std::int64_t published_t_ns = 0;
  };

  static bool InOrder(const Last& last, const EstimateRecord& r) {
    const bool known = r.service_instance_id != 0 && last.instance_id != 0;
    if (known && r.service_instance_id == last.instance_id &&
        r.service_start_t_ns == last.start_t_ns) {
      return r.estimate_seq > last.seq;
    }
    if (known && r.service_start_t_ns > last.published_t_ns) return true;
    // The converse: published before the last one's instance started, so by a predecessor.
    if (known && r.published_t_ns < last.start_t_ns) return false;
    return r.t_ns > last.t_ns;
  }

  std::unordered_map<std::string, Last> last_;
};

}  // namespace goniobias::service
