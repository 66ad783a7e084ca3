// The DomainParticipant owner (see participant.h).
#include "dds/participant.h"

#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <filesystem>

#include "dds/endpoints.h"
#include "dds/shm_peers.h"
#include "goniobiasPubSubTypes.h"

namespace goniobias::service {

using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
using endpoints::DurationMs;
using endpoints::Fail;

std::string DefaultQosFile() {
  if (const char* env = std::getenv("GONIOBIAS_QOS_FILE"); env != nullptr && *env != '\0') {
    return env;
  }
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path() / "../share/goniobias/qos/goniobias_qos.xml";
    if (fs::exists(installed, ec)) return installed.lexically_normal().string();
  }
#ifdef GONIOBIAS_SOURCE_QOS_FILE
  return GONIOBIAS_SOURCE_QOS_FILE;
#else
  return "deploy/qos/goniobias_qos.xml";
#endif
}

namespace {

void Destroy(fdds::DomainParticipant* participant) noexcept {
  if (participant == nullptr) return;
  if (participant->delete_contained_entities() != ReturnCode_t::RETCODE_OK) {
    spdlog::error("dds: delete_contained_entities failed");
  }
  if (fdds::DomainParticipantFactory::get_instance()->delete_participant(participant) !=
      ReturnCode_t::RETCODE_OK) {
    spdlog::error("dds: delete_participant failed");
  }
}

// Shared memory is the only transport: no builtin transports, every user transport SHM.
bool ShmOnly(const fdds::DomainParticipantQos& pqos) {
  if (pqos.transport().use_builtin_transports || pqos.transport().user_transports.empty()) {
    return false;
  }
  return std::all_of(
      pqos.transport().user_transports.begin(), pqos.transport().user_transports.end(),
      [](const auto& t) {
        return dynamic_cast<const eprosima::fastdds::rtps::SharedMemTransportDescriptor*>(
                   t.get()) != nullptr;
      });
}

// ParticipantOptions::shm_peer_ports as initial peers, with the domain's discovery port (which
// an empty list means by default). Returns how many participants were added.
std::size_t AddShmPeers(const ParticipantOptions& o, fdds::DomainParticipantQos* pqos) {
  auto& peers = pqos->wire_protocol().builtin.initialPeersList;
  if (o.shm_peer_ports.empty() || !peers.empty() || !ShmOnly(*pqos)) return 0;
  peers.push_back(ShmLocator(static_cast<std::uint32_t>(7400 + 250 * o.domain_id), true));
  for (const int port : o.shm_peer_ports) {
    peers.push_back(ShmLocator(static_cast<std::uint32_t>(port), false));
  }
  return o.shm_peer_ports.size();
}

void ApplySecurity(const SecurityOptions& s, fdds::DomainParticipantQos* pqos) {
  auto& props = pqos->properties().properties();
  for (auto& [name, value] : SecurityProperties(s)) props.emplace_back(name, value);
}

}  // namespace

Participant::Participant(const ParticipantOptions& options)
    : entities_(std::make_unique<Entities>()) {
  Entities& e = *entities_;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  const std::string qos_file = options.qos_file.empty() ? DefaultQosFile() : options.qos_file;
  if (factory->load_XML_profiles_file(qos_file) != ReturnCode_t::RETCODE_OK) {
    Fail("dds: cannot load QoS profiles from " + qos_file);
  }
  // From the profile as loaded, not a copy of PARTICIPANT_QOS_DEFAULT: only then does the XML
  // apply (docs/fastdds.md).
  fdds::DomainParticipantQos pqos;
  if (factory->get_participant_qos_from_profile(options.participant_profile, pqos) !=
      ReturnCode_t::RETCODE_OK) {
    Fail("dds: no participant profile '" + options.participant_profile + "' in " + qos_file);
  }
  pqos.name(options.participant_name);
  if (options.participant_lease_ms > 0) {
    // What bounds an ownership fail-over in Fast DDS 2.9: peers drop this participant, and its
    // writers lose their instances, once it is silent this long. Announce four times per lease
    // so that a late or lost announcement does not unmatch a live process.
    auto& dc = pqos.wire_protocol().builtin.discovery_config;
    dc.leaseDuration = DurationMs(options.participant_lease_ms);
    dc.leaseDuration_announcementperiod =
        DurationMs(std::max<std::int64_t>(1, options.participant_lease_ms / 4));
  }
  if (const std::size_t peers = AddShmPeers(options, &pqos); peers > 0) {
    spdlog::info(
        "dds: announcing over shared memory to {} live participant(s) directly, besides "
        "the discovery port",
        peers);
  }
  if (options.security.enabled()) {
    ApplySecurity(options.security, &pqos);
    secure_ = true;
  }
  if (options.participant_id >= 0) {
    pqos.wire_protocol().participant_id = options.participant_id;
    e.participant = factory->create_participant(static_cast<fdds::DomainId_t>(options.domain_id),
                                                pqos, &e.peer_counter, fdds::StatusMask::none());
    if (e.participant == nullptr) {
      spdlog::warn("dds: no participant with id {} on domain {}; letting Fast DDS choose",
                   options.participant_id, options.domain_id);
    }
  }
  if (e.participant == nullptr) {
    pqos.wire_protocol().participant_id = -1;
    e.participant = factory->create_participant(static_cast<fdds::DomainId_t>(options.domain_id),
                                                pqos, &e.peer_counter, fdds::StatusMask::none());
  }
  if (e.participant == nullptr) {
    Fail("dds: cannot create participant on domain " + std::to_string(options.domain_id) +
         " with profile " + options.participant_profile +
         (secure_ ? " and the secure profile (check the certificate's validity and CA, that the "
                    "permissions' subject_name is the certificate's subject in RFC 2253 order, "
                    "and the signatures of governance and permissions: docs/security.md)"
                  : ""));
  }
  try {
    e.sample_type = fdds::TypeSupport(new goniobias::AngleSamplePubSubType());
    e.batch_type = fdds::TypeSupport(new goniobias::AngleSampleBatchPubSubType());
    e.estimate_type = fdds::TypeSupport(new goniobias::BiasEstimatePubSubType());
    e.channel_status_type = fdds::TypeSupport(new goniobias::ChannelStatusPubSubType());
    e.service_status_type = fdds::TypeSupport(new goniobias::ServiceStatusPubSubType());
    e.sensor_estimate_type = fdds::TypeSupport(new goniobias::SensorBiasEstimatePubSubType());
    e.pass_estimate_type = fdds::TypeSupport(new goniobias::PassBiasEstimatePubSubType());
    e.corrected_type = fdds::TypeSupport(new goniobias::CorrectedAngleSampleBatchPubSubType());
    for (fdds::TypeSupport* t :
         {&e.sample_type, &e.batch_type, &e.estimate_type, &e.channel_status_type,
          &e.service_status_type, &e.sensor_estimate_type, &e.pass_estimate_type,
          &e.corrected_type}) {
      if (t->register_type(e.participant) != ReturnCode_t::RETCODE_OK) {
        Fail(std::string("dds: cannot register type ") + t->get_type_name());
      }
    }
    fdds::PublisherQos pub_qos = fdds::PUBLISHER_QOS_DEFAULT;
    for (const std::string& p : options.publisher_partitions)
      pub_qos.partition().push_back(p.c_str());
    e.publisher = e.participant->create_publisher(pub_qos);
    if (e.publisher == nullptr) Fail("dds: cannot create publisher");
    fdds::SubscriberQos sub_qos = fdds::SUBSCRIBER_QOS_DEFAULT;
    for (const std::string& p : options.subscriber_partitions)
      sub_qos.partition().push_back(p.c_str());
    e.subscriber = e.participant->create_subscriber(sub_qos);
    if (e.subscriber == nullptr) Fail("dds: cannot create subscriber");
  } catch (...) {
    Destroy(e.participant);
    throw;
  }
  spdlog::debug("dds: participant on domain {} with profile {} ({}){}", options.domain_id,
                options.participant_profile, qos_file, secure_ ? ", secure" : "");
}

Participant::~Participant() { Destroy(entities_->participant); }

std::uint32_t Participant::remote_participants() const {
  const std::int32_t n = entities_->peer_counter.peers.load(std::memory_order_relaxed);
  return n > 0 ? static_cast<std::uint32_t>(n) : 0u;
}

std::uint64_t Participant::participants_unauthorized() const {
  return entities_->peer_counter.unauthorized.load(std::memory_order_relaxed);
}

}  // namespace goniobias::service
