// What the endpoint roles share, private to service/dds/ (it includes Fast DDS): the
// participant's entities, QoS from named profiles sized for the channel count, ownership,
// create-or-throw, the match listener, and the loaned take loop. Fast DDS's snake_case stays
// in service/dds/.
#pragma once

#include <fastdds/rtps/builtin/data/WriterProxyData.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "dds/participant.h"

namespace goniobias::service {

namespace fdds = eprosima::fastdds::dds;

// The sensors each discovered remote writer is permitted to publish for: the sensor.<ID>
// partitions of its publisher. Under the secure profile only an authenticated participant can
// announce a writer (discovery is encrypted), and its own access control lets it create one only
// in the partitions its signed permissions grant; so they say which sensor's channels the writer
// may carry (limits: docs/security.md). Written on Fast DDS's
// discovery thread; read by the ingest taker, which caches by `generation()` (docs/security.md).
class WriterSensors {
 public:
  void Set(const eprosima::fastrtps::rtps::GUID_t& writer, std::vector<std::string> sensors);
  void Erase(const eprosima::fastrtps::rtps::GUID_t& writer);
  // False when the writer was never discovered.
  bool Get(const eprosima::fastrtps::rtps::GUID_t& writer, std::vector<std::string>* sensors) const;
  std::uint64_t generation() const { return generation_.load(std::memory_order_acquire); }

 private:
  mutable std::mutex mutex_;
  std::map<eprosima::fastrtps::rtps::GUID_t, std::vector<std::string>> sensors_;
  std::atomic<std::uint64_t> generation_{0};
};

// Counts the remote participants this one has discovered (a discovery server is one of them), for
// readiness; records the sensor partitions of remote writers; counts and logs the participants
// that security refused. Runs on Fast DDS's discovery thread; atomics and one short lock.
class PeerCounter : public fdds::DomainParticipantListener {
 public:
  void on_participant_discovery(
      fdds::DomainParticipant*,
      eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
    if (info.status == Status::DISCOVERED_PARTICIPANT) {
      peers.fetch_add(1, std::memory_order_relaxed);
    } else if (info.status == Status::REMOVED_PARTICIPANT ||
               info.status == Status::DROPPED_PARTICIPANT) {
      peers.fetch_sub(1, std::memory_order_relaxed);
    }
  }
  void on_publisher_discovery(fdds::DomainParticipant*,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;
#if HAVE_SECURITY
  void onParticipantAuthentication(
      fdds::DomainParticipant*,
      eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override;
#endif
  std::atomic<std::int32_t> peers{0};
  std::atomic<std::uint64_t> unauthorized{0};
  WriterSensors writer_sensors;
};

struct Participant::Entities {
  PeerCounter peer_counter;  // outlives the participant it listens to (declared first)
  fdds::DomainParticipant* participant = nullptr;
  fdds::Publisher* publisher = nullptr;
  fdds::Subscriber* subscriber = nullptr;
  fdds::TypeSupport sample_type, batch_type, estimate_type, channel_status_type,
      service_status_type, sensor_estimate_type, pass_estimate_type,
      corrected_type;  // registered by the Participant constructor

  // The topic `name` of `type`, created on first use (two roles of one participant may share a
  // topic). Throws when it cannot be created or exists with another type.
  fdds::Topic* Topic(const std::string& name, const fdds::TypeSupport& type);

 private:
  std::mutex topics_mutex_;
  std::map<std::string, fdds::Topic*> topics_;
};

namespace endpoints {

// Throws after Fast DDS's asynchronous log has been written out, so that its explanation
// appears before our one-line error, not after it.
[[noreturn]] void Fail(const std::string& what);

eprosima::fastrtps::Duration_t DurationMs(std::int64_t ms);

// Instances a keyed endpoint must hold. Readers of samples get headroom beyond max_channels so
// that new channels over the limit reach the pool, which counts them (instead of DDS refusing
// them silently); the rest is counted as samples_rejected by the ingest listener.
std::int32_t Instances(std::uint32_t max_channels, bool headroom);

// QoS from the named profile when it is loaded, else the defaults (with a warning); then KEEP_LAST
// `depth` and resource limits for `instances` (Fast DDS 2.9 allows 10 instances by default and
// refuses the 11th silently: docs/fastdds.md).
fdds::DataReaderQos ReaderQos(const Participant::Entities& e, const char* profile,
                              std::int32_t depth, std::int32_t instances);
fdds::DataWriterQos WriterQos(const Participant::Entities& e, const char* profile,
                              std::int32_t depth, std::int32_t instances);

// For a topic of batches (up to 1024 samples, ~49 KiB a message): Fast DDS's default memory
// policy preallocates every history slot at the largest payload, ~0.8 MB per channel for a depth
// of 4-8 (for the corrected-samples writer at 1,000 channels: 289 MB resident before the first
// sample, against 43 MB without it). Slots start small instead, grow to the largest message
// seen and are reused (PREALLOCATED_WITH_REALLOC), and at most `preallocated` exist up front.
template <typename Qos>
void GrowBatchSlotsOnDemand(std::int32_t preallocated, Qos* qos) {
  qos->endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  qos->resource_limits().allocated_samples =
      std::min(qos->resource_limits().allocated_samples, preallocated);
}
// Batch slots preallocated per batch endpoint.
inline constexpr std::int32_t kBatchSlotsPreallocated = 64;

// Ownership and liveliness from the options, applied after the XML profile so that the flags
// and config keys decide, on both sides.
void ApplyOwnership(const OwnershipOptions& o, fdds::DataWriterQos* qos);
void ApplyOwnership(const OwnershipOptions& o, fdds::DataReaderQos* qos);

// Create or throw naming `what`. With a listener, every status is delivered to it.
fdds::DataReader* MakeReader(const Participant::Entities& e, fdds::Topic* topic,
                             const fdds::DataReaderQos& qos, fdds::DataReaderListener* listener,
                             const std::string& what);
fdds::DataWriter* MakeWriter(const Participant::Entities& e, fdds::Topic* topic,
                             const fdds::DataWriterQos& qos, fdds::DataWriterListener* listener,
                             const std::string& what);
// Detach the listener, then delete (null is ignored). For the roles' destructors: never throw.
void DeleteReader(const Participant::Entities& e, fdds::DataReader* reader) noexcept;
void DeleteWriter(const Participant::Entities& e, fdds::DataWriter* writer) noexcept;

// The QoS policy's name as the DDS specification spells it ("OWNERSHIP", "RELIABILITY", ...).
const char* QosPolicyName(fdds::QosPolicyId_t id);

// Logs at warn level, with the topic and the policy's name, every remote endpoint that does not
// match ours because a QoS policy is incompatible (an EXCLUSIVE reader against a SHARED writer,
// a RELIABLE reader against a BEST_EFFORT writer, ...). Without it such a pair silently never
// matches: Fast DDS reports it only in its own log category, other vendors' consumers often not
// at all. Every listener of our endpoints derives from it; callbacks come from a discovery thread.
class QosMismatchLogger : public fdds::DataReaderListener, public fdds::DataWriterListener {
 public:
  void on_offered_incompatible_qos(fdds::DataWriter* writer,
                                   const fdds::OfferedIncompatibleQosStatus& s) override;
  void on_requested_incompatible_qos(fdds::DataReader* reader,
                                     const fdds::RequestedIncompatibleQosStatus& s) override;
};

// The current match count of the reader or writer it is attached to, and a wait on it
// (condition, not sleep: matching takes 10 ms to seconds). One class for both kinds of endpoint.
// Callbacks come from a discovery thread and are rare: the mutex is not on a data path.
class MatchListener final : public QosMismatchLogger {
 public:
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& s) override {
    Set(s.current_count);
  }
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    Set(s.current_count);
  }
  std::uint32_t matched() const { return matched_.load(std::memory_order_relaxed); }
  // True once matched() >= n; false at the steady-clock deadline (milliseconds, clock.h).
  bool WaitAtLeast(std::uint32_t n, std::int64_t deadline_steady_ms);

 private:
  void Set(std::int32_t current_count);
  std::atomic<std::uint32_t> matched_{0};
  std::mutex mutex_;
  std::condition_variable cv_;
};

// The GUID of the writer of a sample (a Fast DDS publication handle is the writer's GUID).
eprosima::fastrtps::rtps::GUID_t WriterOf(const fdds::SampleInfo& info);

// GUID prefix (12 bytes, hex) of the participant that wrote a sample: the publication handle of
// a Fast DDS sample is the writer's GUID, whose prefix is shared by every writer of that
// participant (so an instance's estimates and its ServiceStatus carry the same prefix).
std::string PublisherOf(const fdds::SampleInfo& info);

// Takes every valid sample of `reader` in loans of up to `max` and hands each (with its info) to
// `deliver`, which returns whether it delivered it. Returns the number delivered.
template <typename T, typename Deliver>
std::size_t TakeLoaned(fdds::DataReader* reader, std::int32_t max, Deliver&& deliver) {
  using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
  std::size_t n = 0;
  for (;;) {
    fdds::LoanableSequence<T> data;
    fdds::SampleInfoSeq infos;
    if (reader->take(data, infos, max) != ReturnCode_t::RETCODE_OK) break;
    for (fdds::LoanableCollection::size_type i = 0; i < data.length(); ++i) {
      if (infos[i].valid_data && deliver(data[i], infos[i])) ++n;
    }
    reader->return_loan(data, infos);
  }
  return n;
}

}  // namespace endpoints
}  // namespace goniobias::service
