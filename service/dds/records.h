// Plain C++ mirrors of the wire types in idl/goniobias.idl, so that code outside service/dds/
// never sees Fast DDS or generated types. Conversions live in dds_node.cc.
#pragma once

#include <cstdint>
#include <string>

namespace goniobias::service {

struct EstimateRecord {
  std::string channel_id;
  std::string status;  // core::ToString(EstimateStatus): ok, weak_geometry, ...
  std::string method;  // none, triples, ml_fit
  std::string reason;
  std::int64_t t_ns = 0, t_first_ns = 0;
  double s_beta_rad = 0, sigma_s_beta_rad = 0, crlb_sigma_s_beta_rad = 0, chi2 = 0;
  std::uint32_t n_samples = 0, dof = 0;
  double plane_inclination_rad = 0, plane_node_rad = 0, drift_lr_chi2 = 0;
  double triple_s_beta_rad = 0, triple_sigma_s_beta_rad = 0;
  std::uint32_t n_triples_used = 0, n_triples_rejected = 0;
  std::uint64_t estimate_seq = 0;
  std::int64_t published_t_ns = 0;
  double arc_rad = 0;
  std::uint32_t n_samples_window = 0, n_outliers = 0;
  std::int64_t change_point_t_ns = 0;
  double fit_s_beta_rad = 0, fit_sigma_s_beta_rad = 0;
  // Reader side only (not on the wire): GUID prefix of the publishing participant, hex. Lets a
  // consumer tell which instance (shard, primary or standby) wrote the sample; the same prefix is
  // on that instance's ServiceStatus, which names it.
  std::string publisher;
};

struct ChannelStatusRecord {
  std::string channel_id;
  std::int64_t published_t_ns = 0;
  std::uint64_t samples_received = 0, samples_accepted = 0;
  std::uint64_t rejected_non_finite = 0, rejected_beta_out_of_range = 0, rejected_invalid_sigma = 0;
  std::uint64_t rejected_time_backwards = 0, rejected_duplicate_seq = 0;
  std::uint64_t rejected_queue_overflow = 0;
  std::uint64_t estimates_published = 0;
  std::int64_t last_sample_t_ns = 0, last_receive_t_ns = 0;
  bool stale = false;
  std::string last_estimate_status;  // "" when none yet
  std::uint32_t worker = 0;
  std::uint64_t seq_gaps = 0;
  std::string publisher;  // reader side only, as in EstimateRecord
};

struct ServiceStatusRecord {
  std::string service_name;
  std::int64_t published_t_ns = 0;
  std::uint32_t channels_active = 0, max_channels = 0;
  std::uint64_t samples_received = 0, samples_accepted = 0, samples_rejected = 0;
  std::uint64_t rejected_channel_limit = 0, rejected_invalid_channel_id = 0;
  std::uint64_t estimates_published = 0;
  bool shutting_down = false;
  std::string publisher;  // reader side only, as in EstimateRecord
};

}  // namespace goniobias::service
