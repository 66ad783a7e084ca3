// Shared endpoint helpers of the DDS adapter (see endpoints.h).
#include "dds/endpoints.h"

#include <fastdds/rtps/common/Guid.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <fastdds/dds/log/Log.hpp>
#include <sstream>
#include <stdexcept>

#include "common/clock.h"

namespace goniobias::service {

using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;

fdds::Topic* Participant::Entities::Topic(const std::string& name, const fdds::TypeSupport& type) {
  std::lock_guard<std::mutex> lock(topics_mutex_);
  if (auto it = topics_.find(name); it != topics_.end()) {
    if (it->second->get_type_name() != type.get_type_name()) {
      endpoints::Fail("dds: topic " + name + " exists with type " + it->second->get_type_name());
    }
    return it->second;
  }
  fdds::Topic* topic =
      participant->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) endpoints::Fail("dds: cannot create topic " + name);
  topics_.emplace(name, topic);
  return topic;
}

void WriterSensors::Set(const eprosima::fastrtps::rtps::GUID_t& writer,
                        std::vector<std::string> sensors) {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    sensors_[writer] = std::move(sensors);
  }
  generation_.fetch_add(1, std::memory_order_release);
}

void WriterSensors::Erase(const eprosima::fastrtps::rtps::GUID_t& writer) {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    sensors_.erase(writer);
  }
  generation_.fetch_add(1, std::memory_order_release);
}

bool WriterSensors::Get(const eprosima::fastrtps::rtps::GUID_t& writer,
                        std::vector<std::string>* sensors) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sensors_.find(writer);
  if (it == sensors_.end()) return false;
  *sensors = it->second;
  return true;
}

void PeerCounter::on_publisher_discovery(fdds::DomainParticipant*,
                                         eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) {
  using Status = eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERY_STATUS;
  const eprosima::fastrtps::rtps::WriterProxyData& w = info.info;
  if (info.status == Status::REMOVED_WRITER) {
    writer_sensors.Erase(w.guid());
    return;
  }
  std::vector<std::string> sensors;
  for (const std::string& p : w.m_qos.m_partition.names()) {
    if (std::string_view(p).starts_with(kSensorPartitionPrefix)) {
      sensors.push_back(p.substr(kSensorPartitionPrefix.size()));
    }
  }
  writer_sensors.Set(w.guid(), std::move(sensors));
}

#if HAVE_SECURITY
void PeerCounter::onParticipantAuthentication(
    fdds::DomainParticipant*, eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) {
  using Status = eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::AUTHENTICATION_STATUS;
  std::ostringstream guid;
  guid << info.guid;
  if (info.status == Status::UNAUTHORIZED_PARTICIPANT) {
    unauthorized.fetch_add(1, std::memory_order_relaxed);
    spdlog::warn(
        "dds: security refused participant {} (reason: not_authenticated; Fast DDS's "
        "security log above says why)",
        guid.str());
  } else {
    spdlog::info("dds: participant {} authenticated", guid.str());
  }
}
#endif

namespace endpoints {

void Fail(const std::string& what) {
  fdds::Log::Flush();
  throw std::runtime_error(what);
}

eprosima::fastrtps::Duration_t DurationMs(std::int64_t ms) {
  ms = std::max<std::int64_t>(0, ms);
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(ms / 1000),
                                        static_cast<std::uint32_t>((ms % 1000) * 1'000'000));
}

std::int32_t Instances(std::uint32_t max_channels, bool headroom) {
  const std::int64_t n =
      static_cast<std::int64_t>(max_channels) * (headroom ? 2 : 1) + (headroom ? 256 : 0);
  return static_cast<std::int32_t>(std::min<std::int64_t>(n, 1 << 24));
}

namespace {

template <typename Qos>
void SizeHistory(std::int32_t depth, std::int32_t instances, Qos* qos) {
  qos->history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos->history().depth = depth;
  qos->resource_limits().max_instances = instances;
  qos->resource_limits().max_samples_per_instance = depth;
  qos->resource_limits().max_samples = instances * depth;
  qos->resource_limits().allocated_samples = std::min<std::int32_t>(instances * depth, 4096);
}

}  // namespace

fdds::DataReaderQos ReaderQos(const Participant::Entities& e, const char* profile,
                              std::int32_t depth, std::int32_t instances) {
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  if (e.subscriber->get_datareader_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
    spdlog::warn("dds: no data_reader profile '{}' loaded, using built-in QoS", profile);
    qos = fdds::DATAREADER_QOS_DEFAULT;
  }
  SizeHistory(depth, instances, &qos);
  return qos;
}

fdds::DataWriterQos WriterQos(const Participant::Entities& e, const char* profile,
                              std::int32_t depth, std::int32_t instances) {
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  if (e.publisher->get_datawriter_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
    spdlog::warn("dds: no data_writer profile '{}' loaded, using built-in QoS", profile);
    qos = fdds::DATAWRITER_QOS_DEFAULT;
  }
  SizeHistory(depth, instances, &qos);
  return qos;
}

void ApplyOwnership(const OwnershipOptions& o, fdds::DataWriterQos* qos) {
  qos->ownership().kind = o.exclusive ? fdds::EXCLUSIVE_OWNERSHIP_QOS : fdds::SHARED_OWNERSHIP_QOS;
  qos->ownership_strength().value = o.exclusive ? o.strength : 0;
  qos->liveliness().kind = fdds::AUTOMATIC_LIVELINESS_QOS;
  qos->liveliness().lease_duration = DurationMs(o.liveliness_lease_ms);
  // Assert three times per lease: one lost announcement does not cost the ownership.
  qos->liveliness().announcement_period =
      DurationMs(std::max<std::int64_t>(1, o.liveliness_lease_ms / 3));
}

void ApplyOwnership(const OwnershipOptions& o, fdds::DataReaderQos* qos) {
  qos->ownership().kind = o.exclusive ? fdds::EXCLUSIVE_OWNERSHIP_QOS : fdds::SHARED_OWNERSHIP_QOS;
  // Requested liveliness stays the profile's (infinite: matches any offered lease). Measured
  // with Fast DDS 2.9.1: a reader does NOT move an instance to the next strongest writer when
  // the owner's writer liveliness lease runs out (finite requested lease or not); it does when
  // the owner is unmatched, i.e. when the owner's PARTICIPANT lease expires. Hence
  // ParticipantOptions::participant_lease_ms on the writing side.
}

fdds::DataReader* MakeReader(const Participant::Entities& e, fdds::Topic* topic,
                             const fdds::DataReaderQos& qos, fdds::DataReaderListener* listener,
                             const std::string& what) {
  fdds::DataReader* r = e.subscriber->create_datareader(
      topic, qos, listener,
      listener != nullptr ? fdds::StatusMask::all() : fdds::StatusMask::none());
  if (r == nullptr) Fail("dds: cannot create reader " + what);
  return r;
}

fdds::DataWriter* MakeWriter(const Participant::Entities& e, fdds::Topic* topic,
                             const fdds::DataWriterQos& qos, fdds::DataWriterListener* listener,
                             const std::string& what) {
  fdds::DataWriter* w = e.publisher->create_datawriter(
      topic, qos, listener,
      listener != nullptr ? fdds::StatusMask::all() : fdds::StatusMask::none());
  if (w == nullptr) Fail("dds: cannot create writer " + what);
  return w;
}

void DeleteReader(const Participant::Entities& e, fdds::DataReader* reader) noexcept {
  if (reader == nullptr) return;
  reader->set_listener(nullptr);  // no callback into a listener that is about to go away
  if (e.subscriber->delete_datareader(reader) != ReturnCode_t::RETCODE_OK) {
    spdlog::error("dds: delete_datareader failed");
  }
}

void DeleteWriter(const Participant::Entities& e, fdds::DataWriter* writer) noexcept {
  if (writer == nullptr) return;
  writer->set_listener(nullptr);
  // The history is emptied first, under the writer's mutex (clear_history): Fast DDS 2.9's writer
  // destructor releases the changes of a non-empty history without that mutex and removes them
  // only afterwards, and a reliable writer's periodic heartbeat that falls in between walks
  // changes already reset to sequence number 0 and never ends, holding the mutex the destructor
  // waits for. The heartbeat runs as long as a matched reader has not acknowledged everything: a
  // killed reader stays matched until its participant's lease runs out (docs/fastdds.md §5).
  // Deleting discards the history anyway; an empty one returns RETCODE_ERROR (nothing removed).
  std::size_t removed = 0;
  (void)writer->clear_history(&removed);
  if (e.publisher->delete_datawriter(writer) != ReturnCode_t::RETCODE_OK) {
    spdlog::error("dds: delete_datawriter failed");
  }
}

const char* QosPolicyName(fdds::QosPolicyId_t id) {
  switch (id) {
    case fdds::USERDATA_QOS_POLICY_ID:
      return "USER_DATA";
    case fdds::DURABILITY_QOS_POLICY_ID:
      return "DURABILITY";
    case fdds::PRESENTATION_QOS_POLICY_ID:
      return "PRESENTATION";
    case fdds::DEADLINE_QOS_POLICY_ID:
      return "DEADLINE";
    case fdds::LATENCYBUDGET_QOS_POLICY_ID:
      return "LATENCY_BUDGET";
    case fdds::OWNERSHIP_QOS_POLICY_ID:
      return "OWNERSHIP";
    case fdds::OWNERSHIPSTRENGTH_QOS_POLICY_ID:
      return "OWNERSHIP_STRENGTH";
    case fdds::LIVELINESS_QOS_POLICY_ID:
      return "LIVELINESS";
    case fdds::TIMEBASEDFILTER_QOS_POLICY_ID:
      return "TIME_BASED_FILTER";
    case fdds::PARTITION_QOS_POLICY_ID:
      return "PARTITION";
    case fdds::RELIABILITY_QOS_POLICY_ID:
      return "RELIABILITY";
    case fdds::DESTINATIONORDER_QOS_POLICY_ID:
      return "DESTINATION_ORDER";
    case fdds::HISTORY_QOS_POLICY_ID:
      return "HISTORY";
    case fdds::RESOURCELIMITS_QOS_POLICY_ID:
      return "RESOURCE_LIMITS";
    case fdds::DATAREPRESENTATION_QOS_POLICY_ID:
      return "DATA_REPRESENTATION";
    case fdds::TYPECONSISTENCYENFORCEMENT_QOS_POLICY_ID:
      return "TYPE_CONSISTENCY_ENFORCEMENT";
    case fdds::DISABLEPOSITIVEACKS_QOS_POLICY_ID:
      return "DISABLE_POSITIVE_ACKS";
    default:
      return "UNKNOWN";
  }
}

void QosMismatchLogger::on_offered_incompatible_qos(fdds::DataWriter* writer,
                                                    const fdds::OfferedIncompatibleQosStatus& s) {
  spdlog::warn(
      "dds: writer on topic {}: a remote reader requests an incompatible {} QoS policy, so they "
      "do not match ({} such readers so far; docs/service.md lists what a consumer must request)",
      writer->get_topic()->get_name(), QosPolicyName(s.last_policy_id), s.total_count);
}

void QosMismatchLogger::on_requested_incompatible_qos(
    fdds::DataReader* reader, const fdds::RequestedIncompatibleQosStatus& s) {
  spdlog::warn(
      "dds: reader on topic {}: a remote writer offers an incompatible {} QoS policy, so they "
      "do not match ({} such writers so far; docs/service.md lists what a consumer must request)",
      reader->get_topicdescription()->get_name(), QosPolicyName(s.last_policy_id), s.total_count);
}

void MatchListener::Set(std::int32_t current_count) {
  {
    // Under the mutex: a waiter between its check and its wait would otherwise miss the notify.
    std::lock_guard<std::mutex> lock(mutex_);
    matched_.store(static_cast<std::uint32_t>(std::max(0, current_count)),
                   std::memory_order_relaxed);
  }
  cv_.notify_all();
}

bool MatchListener::WaitAtLeast(std::uint32_t n, std::int64_t deadline_steady_ms) {
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_for(
      lock, std::chrono::milliseconds(std::max<std::int64_t>(0, deadline_steady_ms - SteadyMs())),
      [&] { return matched_.load(std::memory_order_relaxed) >= n; });
}

eprosima::fastrtps::rtps::GUID_t WriterOf(const fdds::SampleInfo& info) {
  return eprosima::fastrtps::rtps::iHandle2GUID(info.publication_handle);
}

std::string PublisherOf(const fdds::SampleInfo& info) {
  const eprosima::fastrtps::rtps::GUID_t guid =
      eprosima::fastrtps::rtps::iHandle2GUID(info.publication_handle);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(24);
  for (const auto b : guid.guidPrefix.value) {
    out.push_back(kHex[(b >> 4) & 0xF]);
    out.push_back(kHex[b & 0xF]);
  }
  return out;
}

}  // namespace endpoints
}  // namespace goniobias::service
