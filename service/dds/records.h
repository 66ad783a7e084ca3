// Plain C++ mirrors of the wire types in idl/goniobias.idl, so that code outside service/dds/
// never sees Fast DDS or generated types. Statuses and methods stay core's enums; they become
// strings only in JSON (below) and text output. Conversions to and from the wire: dds/wire.h.
//
// JSON (the monitor's output, parsed by tests/integration and bench/): each record serialises
// under its member names; the caller adds "type". A new field is declared here, listed in its
// NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE, and mapped in dds/wire.cc.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "goniobias/core/estimator.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/sensor_estimate.h"

// core's enums as their stable names (core::ToString); core itself stays free of JSON. Parsing
// an unknown name throws nlohmann::json::other_error; parsing walks the values up to the last one
// declared (kMultiPass, kFit), to be moved when core appends one.
namespace nlohmann {

template <>
struct adl_serializer<goniobias::core::EstimateStatus> {
  static void to_json(json& j, goniobias::core::EstimateStatus s) {
    j = std::string(goniobias::core::ToString(s));
  }
  static void from_json(const json& j, goniobias::core::EstimateStatus& s) {
    const std::string& name = j.get_ref<const std::string&>();
    for (int i = 0; i <= static_cast<int>(goniobias::core::EstimateStatus::kMultiPass); ++i) {
      const auto candidate = static_cast<goniobias::core::EstimateStatus>(i);
      if (goniobias::core::ToString(candidate) == name) {
        s = candidate;
        return;
      }
    }
    throw json::other_error::create(501, "unknown estimate status '" + name + "'", &j);
  }
};

template <>
struct adl_serializer<goniobias::core::EstimateMethod> {
  static void to_json(json& j, goniobias::core::EstimateMethod m) {
    j = std::string(goniobias::core::ToString(m));
  }
  static void from_json(const json& j, goniobias::core::EstimateMethod& m) {
    const std::string& name = j.get_ref<const std::string&>();
    for (int i = 0; i <= static_cast<int>(goniobias::core::EstimateMethod::kFit); ++i) {
      const auto candidate = static_cast<goniobias::core::EstimateMethod>(i);
      if (goniobias::core::ToString(candidate) == name) {
        m = candidate;
        return;
      }
    }
    throw json::other_error::create(501, "unknown estimate method '" + name + "'", &j);
  }
};

// ChannelStatus.last_estimate_status: "" while the channel has no estimate yet.
template <>
struct adl_serializer<std::optional<goniobias::core::EstimateStatus>> {
  static void to_json(json& j, const std::optional<goniobias::core::EstimateStatus>& s) {
    if (s) {
      j = *s;
    } else {
      j = "";
    }
  }
  static void from_json(const json& j, std::optional<goniobias::core::EstimateStatus>& s) {
    if (j.is_string() && j.get_ref<const std::string&>().empty()) {
      s.reset();
    } else {
      s = j.get<goniobias::core::EstimateStatus>();
    }
  }
};

// core's sensor status and pass end as their stable names, as the estimate status above.
template <>
struct adl_serializer<goniobias::core::SensorStatus> {
  static void to_json(json& j, goniobias::core::SensorStatus s) {
    j = std::string(goniobias::core::ToString(s));
  }
  static void from_json(const json& j, goniobias::core::SensorStatus& s) {
    const std::string& name = j.get_ref<const std::string&>();
    for (int i = 0; i <= static_cast<int>(goniobias::core::SensorStatus::kNoPasses); ++i) {
      const auto candidate = static_cast<goniobias::core::SensorStatus>(i);
      if (goniobias::core::ToString(candidate) == name) {
        s = candidate;
        return;
      }
    }
    throw json::other_error::create(501, "unknown sensor status '" + name + "'", &j);
  }
};

template <>
struct adl_serializer<goniobias::core::PassEnd> {
  static void to_json(json& j, goniobias::core::PassEnd e) {
    j = std::string(goniobias::core::ToString(e));
  }
  static void from_json(const json& j, goniobias::core::PassEnd& e) {
    const std::string& name = j.get_ref<const std::string&>();
    for (int i = 0; i <= static_cast<int>(goniobias::core::PassEnd::kOpen); ++i) {
      const auto candidate = static_cast<goniobias::core::PassEnd>(i);
      if (goniobias::core::ToString(candidate) == name) {
        e = candidate;
        return;
      }
    }
    throw json::other_error::create(501, "unknown pass end '" + name + "'", &j);
  }
};

}  // namespace nlohmann

namespace goniobias::service {

struct EstimateRecord {
  std::string channel_id;
  core::EstimateStatus status = core::EstimateStatus::kTooFewSamples;
  core::EstimateMethod method = core::EstimateMethod::kNone;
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
  std::string sigma_source = "declared";  // core::ToString(core::SigmaSource)
  double noise_scale_beta = 0, noise_scale_alpha = 0;
  bool chi2_test_applied = false;
  // The publishing service instance (docs/service.md, "Ordering"): estimate_seq counts within it.
  std::uint64_t service_instance_id = 0;
  std::int64_t service_start_t_ns = 0;
  // Reader side only (not on the wire): GUID prefix of the publishing participant, hex. Lets a
  // consumer tell which instance (shard, primary or standby) wrote the sample; the same prefix is
  // on that instance's ServiceStatus, which names it.
  std::string publisher;
};

// ChannelStatus.rejected_*: one counter per reason (totals since service start).
struct ChannelRejections {
  std::uint64_t non_finite = 0, beta_out_of_range = 0, invalid_sigma = 0;
  std::uint64_t time_backwards = 0, duplicate_seq = 0;
  std::uint64_t queue_overflow = 0;
  std::uint64_t time_in_future = 0, sigma_out_of_bounds = 0, alpha_out_of_range = 0;
  std::uint64_t channel_error = 0, out_of_order = 0;
  std::uint64_t worker_stopped = 0;
  std::uint64_t time_out_of_range = 0;
};

struct ChannelStatusRecord {
  std::string channel_id;
  std::int64_t published_t_ns = 0;
  std::uint64_t samples_received = 0, samples_accepted = 0;
  ChannelRejections rejected;
  std::uint64_t estimates_published = 0;
  std::int64_t last_sample_t_ns = 0, last_receive_t_ns = 0;
  bool stale = false;
  // None until the channel's first estimate (the wire cannot say "none": a reader infers it from
  // estimates_published == 0; JSON shows "").
  std::optional<core::EstimateStatus> last_estimate_status;
  std::uint32_t worker = 0;
  std::uint64_t seq_gaps = 0;
  std::uint64_t timeline_resets = 0, seq_reordered = 0;
  std::uint64_t estimates_deferred = 0;  // ran later than due: the worker drained samples first
  std::string error;                     // "" unless the channel failed (then: why)
  std::string publisher;                 // reader side only, as in EstimateRecord
};

struct ServiceStatusRecord {
  std::string service_name;
  std::int64_t published_t_ns = 0;
  std::uint32_t channels_active = 0, max_channels = 0;
  std::uint64_t samples_received = 0, samples_accepted = 0, samples_rejected = 0;
  std::uint64_t rejected_channel_limit = 0, rejected_invalid_channel_id = 0;
  std::uint64_t estimates_published = 0;
  bool shutting_down = false;
  std::uint64_t rejected_sensor_not_permitted = 0;
  std::uint64_t channels_expired = 0, rejected_sensor_quota = 0;
  std::uint64_t dds_samples_lost = 0, dds_samples_rejected = 0;
  std::string publisher;  // reader side only, as in EstimateRecord
};

// SensorBiasEstimates: one sensor's combination of the passes of all its channels.
struct SensorEstimateRecord {
  std::string sensor_id;
  core::SensorStatus status = core::SensorStatus::kNoPasses;
  std::string reason;
  double s_beta_rad = 0, sigma_s_beta_rad = 0, filter_sigma_s_beta_rad = 0;
  std::uint32_t passes_seen = 0, passes_used = 0;
  double consistency_chi2 = 0;
  std::uint32_t consistency_dof = 0;
  double consistency_threshold = 0;
  std::uint32_t n_disagreeing_passes = 0, steps_detected = 0;
  std::int64_t step_t_ns = 0, t_first_ns = 0, t_last_ns = 0, t_ns = 0;
  std::uint64_t estimate_seq = 0;
  std::int64_t published_t_ns = 0;
  // Two sensors (docs/two_sensor.md "Live"): S_alpha from the sensor's latest ok joint fit (0
  // while joint_fits_ok = 0: one sensor cannot observe it); method "two_sensor" when S_beta
  // above is that fit's (its sigma below the pass combination's), else "pass_combination".
  double s_alpha_rad = 0, sigma_s_alpha_rad = 0;
  std::string method = "pass_combination";
  // The latest joint fit of this sensor, any status (meaningful when joint_fits > 0).
  core::EstimateStatus joint_status = core::EstimateStatus::kTooFewSamples;
  std::string joint_reason, joint_partner_sensor_id;
  double joint_chi2 = 0;
  std::uint32_t joint_dof = 0;
  double joint_chi2_threshold = 0;
  double joint_s_beta_rad = 0, joint_sigma_s_beta_rad = 0;  // of the latest ok joint fit
  std::uint32_t joint_fits = 0, joint_fits_ok = 0;
  // The pointing model (core::SensorEstimate::pointing; docs/sensors.md): status "" when the
  // sensor models s_beta alone. Arrays in core::PointingTerm order, 0 where not estimated.
  std::string pointing_status;
  std::uint32_t pointing_estimated_mask = 0, pointing_held_mask = 0;
  std::array<double, core::kPointingTermCount> pointing_terms_rad{}, pointing_sigmas_rad{};
  std::array<double, core::kPointingTermCount * core::kPointingTermCount>
      pointing_covariance_rad2{};
  double pointing_chi2 = 0, pointing_chi2_threshold = 0;
  std::uint64_t pointing_dof = 0;
  std::uint32_t pointing_passes_used = 0;
  std::string publisher;  // reader side only, as in EstimateRecord
};

// PassBiasEstimates: one finished pass of one channel.
struct PassEstimateRecord {
  std::string channel_id;
  std::uint32_t pass_index = 0;
  std::string sensor_id;
  std::int64_t t_first_ns = 0, t_last_ns = 0;
  std::uint64_t n_raw_samples = 0;
  std::uint32_t n_bins = 0, bin_size = 1;
  core::PassEnd end = core::PassEnd::kOpen;
  core::EstimateStatus status = core::EstimateStatus::kTooFewSamples;
  core::EstimateMethod method = core::EstimateMethod::kNone;
  double s_beta_rad = 0, sigma_s_beta_rad = 0, crlb_sigma_s_beta_rad = 0, chi2 = 0;
  std::uint32_t dof = 0;
  double arc_rad = 0;
  std::string reason;
  std::int64_t published_t_ns = 0;
  std::string publisher;  // reader side only, as in EstimateRecord
};

// One corrected sample of CorrectedAngleSamples (a batch item with its batch's ids). `source` is
// core::ToString(CorrectionSource); estimate_id: the sensor_id, the channel_id or "" by source.
struct CorrectedSampleRecord {
  std::string channel_id, sensor_id;
  std::uint64_t seq = 0;
  std::int64_t t_ns = 0;
  double beta_rad = 0, alpha_rad = 0, sigma_beta_rad = 0, sigma_alpha_rad = 0;
  double beta_corrected_rad = 0, sigma_beta_corrected_rad = 0;
  std::string source = "none";
  std::string estimate_id;
  std::uint64_t estimate_seq = 0;
  std::int64_t estimate_t_ns = 0;
  double estimate_s_beta_rad = 0, estimate_sigma_s_beta_rad = 0;
  std::string publisher;  // reader side only, as in EstimateRecord
};

NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(CorrectedSampleRecord, channel_id, sensor_id, seq, t_ns,
                                   beta_rad, alpha_rad, sigma_beta_rad, sigma_alpha_rad,
                                   beta_corrected_rad, sigma_beta_corrected_rad, source,
                                   estimate_id, estimate_seq, estimate_t_ns, estimate_s_beta_rad,
                                   estimate_sigma_s_beta_rad, publisher)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(
    SensorEstimateRecord, sensor_id, status, reason, s_beta_rad, sigma_s_beta_rad,
    filter_sigma_s_beta_rad, passes_seen, passes_used, consistency_chi2, consistency_dof,
    consistency_threshold, n_disagreeing_passes, steps_detected, step_t_ns, t_first_ns, t_last_ns,
    t_ns, estimate_seq, published_t_ns, s_alpha_rad, sigma_s_alpha_rad, method, joint_status,
    joint_reason, joint_partner_sensor_id, joint_chi2, joint_dof, joint_chi2_threshold,
    joint_s_beta_rad, joint_sigma_s_beta_rad, joint_fits, joint_fits_ok, pointing_status,
    pointing_estimated_mask, pointing_held_mask, pointing_terms_rad, pointing_sigmas_rad,
    pointing_covariance_rad2, pointing_chi2, pointing_dof, pointing_chi2_threshold,
    pointing_passes_used, publisher)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(PassEstimateRecord, channel_id, pass_index, sensor_id,
                                   t_first_ns, t_last_ns, n_raw_samples, n_bins, bin_size, end,
                                   status, method, s_beta_rad, sigma_s_beta_rad,
                                   crlb_sigma_s_beta_rad, chi2, dof, arc_rad, reason,
                                   published_t_ns, publisher)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(EstimateRecord, channel_id, status, method, reason, t_ns,
                                   t_first_ns, s_beta_rad, sigma_s_beta_rad, crlb_sigma_s_beta_rad,
                                   chi2, n_samples, dof, plane_inclination_rad, plane_node_rad,
                                   drift_lr_chi2, triple_s_beta_rad, triple_sigma_s_beta_rad,
                                   n_triples_used, n_triples_rejected, estimate_seq, published_t_ns,
                                   arc_rad, n_samples_window, n_outliers, change_point_t_ns,
                                   fit_s_beta_rad, fit_sigma_s_beta_rad, sigma_source,
                                   noise_scale_beta, noise_scale_alpha, chi2_test_applied,
                                   service_instance_id, service_start_t_ns, publisher)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ChannelRejections, non_finite, beta_out_of_range, invalid_sigma,
                                   time_backwards, duplicate_seq, queue_overflow, time_in_future,
                                   sigma_out_of_bounds, alpha_out_of_range, channel_error,
                                   out_of_order, worker_stopped, time_out_of_range)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ChannelStatusRecord, channel_id, published_t_ns,
                                   samples_received, samples_accepted, rejected,
                                   estimates_published, last_sample_t_ns, last_receive_t_ns, stale,
                                   last_estimate_status, worker, seq_gaps, seq_reordered,
                                   timeline_resets, error, estimates_deferred, publisher)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ServiceStatusRecord, service_name, published_t_ns,
                                   channels_active, max_channels, samples_received,
                                   samples_accepted, samples_rejected, rejected_channel_limit,
                                   rejected_invalid_channel_id, estimates_published, shutting_down,
                                   rejected_sensor_not_permitted, channels_expired,
                                   rejected_sensor_quota, dds_samples_lost, dds_samples_rejected,
                                   publisher)

}  // namespace goniobias::service
