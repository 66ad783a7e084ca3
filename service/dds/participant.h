// The process's DomainParticipant (RAII) and the options every endpoint role shares. Fast DDS
// types stay out of this header: the endpoint roles (sample_ingest.h, estimate_publisher.h,
// monitor_reader.h, sample_writer.h) reach the entities through dds/endpoints.h, private to
// service/dds/.
//
// Construction loads the XML profiles (QoS and transports), creates the participant from the
// named profile, registers the wire types and creates one publisher and one subscriber.
// Destruction: delete_contained_entities(), then delete_participant(). Every endpoint role
// object refers to its Participant and must be destroyed before it.
// Errors: the constructor throws std::runtime_error naming what failed (edges only).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "config/security.h"

namespace goniobias::service {

struct ParticipantOptions {
  int domain_id = 0;
  std::string qos_file;  // "" = DefaultQosFile()
  std::string participant_profile = "goniobias_udp_loopback";
  std::string participant_name = "goniobias";
  // > 0: the participant's discovery lease (Fast DDS default 20 s). In Fast DDS 2.9 this, not the
  // writer liveliness lease, is what hands a dead owner's instances to the next strongest writer
  // (docs/fastdds.md).
  std::int64_t participant_lease_ms = 0;
  // >= 0: the RTPS participant id (its unicast ports), e.g. one that avoids a dead predecessor's
  // shared-memory ports (dds/shm_cleanup.h). -1: Fast DDS chooses. When Fast DDS cannot create
  // the participant with this id (a port taken over UDP), it is created with -1.
  int participant_id = -1;
  // Metatraffic unicast ports of live participants found in /dev/shm (dds/shm_peers.h). With a
  // shared-memory-only profile that sets no initial peers of its own, they become the initial
  // peers, beside the domain's SHM discovery port: after a predecessor's kill -9 the first
  // announcements reach them even when the discovery port was reset. Empty: the profile's.
  std::vector<int> shm_peer_ports;
  // enabled(): the secure profile, applied as the standard dds.sec.* properties (docs/security.md).
  SecurityOptions security;
  // PARTITION of the participant's one publisher and one subscriber (empty: the default
  // partition). The secure profile puts a sensor's samples in sensor.<ID> and the service's
  // sample readers in sensor.*, as the permissions grant them.
  std::vector<std::string> publisher_partitions, subscriber_partitions;
};

// Topic names; the defaults are the public contract (docs/service.md).
struct SampleTopics {
  std::string samples = "AngleSamples";
  std::string batches = "AngleSampleBatches";
};
struct EstimateTopics {
  std::string estimates = "BiasEstimates";
  std::string channel_status = "ChannelStatus";
  std::string service_status = "ServiceStatus";
  std::string sensor_estimates = "SensorBiasEstimates";
  std::string pass_estimates = "PassBiasEstimates";
  std::string corrected_samples = "CorrectedAngleSamples";
};

// Ownership of BiasEstimates / ChannelStatus / ServiceStatus, applied to writers and readers
// alike (an EXCLUSIVE reader does not match a SHARED writer, nor the reverse). SHARED by default:
// it is every DDS vendor's default, so a consumer built from idl/goniobias.idl with default QoS
// matches. EXCLUSIVE is for a standby pair: writers then offer OWNERSHIP_STRENGTH `strength` and
// AUTOMATIC liveliness with `liveliness_lease_ms`; what actually moves ownership in Fast DDS 2.9
// is ParticipantOptions::participant_lease_ms.
struct OwnershipOptions {
  bool exclusive = false;
  std::uint32_t strength = 0;
  std::int64_t liveliness_lease_ms = 1000;
};

// Path of deploy/qos/goniobias_qos.xml: $GONIOBIAS_QOS_FILE, else next to the executable
// (../share/goniobias/qos), else the source tree it was built from.
std::string DefaultQosFile();

class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  struct Entities;  // dds/endpoints.h
  Entities& entities() const { return *entities_; }

  // Remote participants discovered and not (yet) lost: the discovery server, publishers,
  // consumers. Any thread; never blocks.
  std::uint32_t remote_participants() const;
  // Failed authentications of remote participants (secure profile): each failed handshake
  // attempt, so a refused peer that keeps retrying (about once a second) counts again; each is
  // also logged with its GUID. Any thread.
  std::uint64_t participants_unauthorized() const;
  bool secure() const { return secure_; }

 private:
  std::unique_ptr<Entities> entities_;
  bool secure_ = false;
};

}  // namespace goniobias::service
