// The records' JSON (the monitor's output, parsed by tests/integration and bench/): field names,
// nesting and values exactly as the hand-written lists the monitor used before the records
// serialised themselves (kept below, verbatim but for the enum-to-name calls).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "dds/records.h"

namespace goniobias::service {
namespace {

// ---- The monitor's former field lists ----------------------------------------------------------
nlohmann::json OldEstimateJson(const EstimateRecord& r) {
  return {{"type", "estimate"},
          {"channel_id", r.channel_id},
          {"status", std::string(core::ToString(r.status))},
          {"s_beta_rad", r.s_beta_rad},
          {"sigma_s_beta_rad", r.sigma_s_beta_rad},
          {"n_samples", r.n_samples},
          {"t_ns", r.t_ns},
          {"t_first_ns", r.t_first_ns},
          {"method", std::string(core::ToString(r.method))},
          {"crlb_sigma_s_beta_rad", r.crlb_sigma_s_beta_rad},
          {"chi2", r.chi2},
          {"dof", r.dof},
          {"plane_inclination_rad", r.plane_inclination_rad},
          {"plane_node_rad", r.plane_node_rad},
          {"drift_lr_chi2", r.drift_lr_chi2},
          {"triple_s_beta_rad", r.triple_s_beta_rad},
          {"triple_sigma_s_beta_rad", r.triple_sigma_s_beta_rad},
          {"n_triples_used", r.n_triples_used},
          {"n_triples_rejected", r.n_triples_rejected},
          {"estimate_seq", r.estimate_seq},
          {"published_t_ns", r.published_t_ns},
          {"arc_rad", r.arc_rad},
          {"n_samples_window", r.n_samples_window},
          {"n_outliers", r.n_outliers},
          {"change_point_t_ns", r.change_point_t_ns},
          {"fit_s_beta_rad", r.fit_s_beta_rad},
          {"fit_sigma_s_beta_rad", r.fit_sigma_s_beta_rad},
          {"reason", r.reason},
          {"sigma_source", r.sigma_source},
          {"noise_scale_beta", r.noise_scale_beta},
          {"noise_scale_alpha", r.noise_scale_alpha},
          {"chi2_test_applied", r.chi2_test_applied},
          {"service_instance_id", r.service_instance_id},
          {"service_start_t_ns", r.service_start_t_ns},
          {"publisher", r.publisher}};
}

nlohmann::json OldChannelStatusJson(const ChannelStatusRecord& r) {
  return {{"type", "channel_status"},
          {"channel_id", r.channel_id},
          {"published_t_ns", r.published_t_ns},
          {"samples_received", r.samples_received},
          {"samples_accepted", r.samples_accepted},
          {"rejected",
           {{"non_finite", r.rejected.non_finite},
            {"beta_out_of_range", r.rejected.beta_out_of_range},
            {"invalid_sigma", r.rejected.invalid_sigma},
            {"time_backwards", r.rejected.time_backwards},
            {"duplicate_seq", r.rejected.duplicate_seq},
            {"queue_overflow", r.rejected.queue_overflow},
            {"time_in_future", r.rejected.time_in_future},
            {"sigma_out_of_bounds", r.rejected.sigma_out_of_bounds},
            {"alpha_out_of_range", r.rejected.alpha_out_of_range},
            {"channel_error", r.rejected.channel_error},
            {"out_of_order", r.rejected.out_of_order},
            {"worker_stopped", r.rejected.worker_stopped},
            {"time_out_of_range", r.rejected.time_out_of_range}}},
          {"estimates_published", r.estimates_published},
          {"last_sample_t_ns", r.last_sample_t_ns},
          {"last_receive_t_ns", r.last_receive_t_ns},
          {"stale", r.stale},
          {"last_estimate_status", r.last_estimate_status
                                       ? std::string(core::ToString(*r.last_estimate_status))
                                       : std::string()},
          {"worker", r.worker},
          {"seq_gaps", r.seq_gaps},
          {"seq_reordered", r.seq_reordered},
          {"timeline_resets", r.timeline_resets},
          {"error", r.error},
          {"estimates_deferred", r.estimates_deferred},
          {"publisher", r.publisher}};
}

nlohmann::json OldServiceStatusJson(const ServiceStatusRecord& r) {
  return {{"type", "service_status"},
          {"service_name", r.service_name},
          {"published_t_ns", r.published_t_ns},
          {"channels_active", r.channels_active},
          {"max_channels", r.max_channels},
          {"samples_received", r.samples_received},
          {"samples_accepted", r.samples_accepted},
          {"samples_rejected", r.samples_rejected},
          {"rejected_channel_limit", r.rejected_channel_limit},
          {"rejected_invalid_channel_id", r.rejected_invalid_channel_id},
          {"estimates_published", r.estimates_published},
          {"shutting_down", r.shutting_down},
          {"rejected_sensor_not_permitted", r.rejected_sensor_not_permitted},
          {"channels_expired", r.channels_expired},
          {"rejected_sensor_quota", r.rejected_sensor_quota},
          {"dds_samples_lost", r.dds_samples_lost},
          {"dds_samples_rejected", r.dds_samples_rejected},
          {"publisher", r.publisher}};
}

// The monitor adds "type" to each record's own serialisation.
template <typename Record>
nlohmann::json WithType(const char* type, const Record& r) {
  nlohmann::json j = r;
  j["type"] = type;
  return j;
}

TEST(RecordJson, EstimateHasTheMonitorsFieldsAndValues) {
  EstimateRecord r;
  r.channel_id = "c1";
  r.status = core::EstimateStatus::kWeakGeometry;
  r.method = core::EstimateMethod::kFit;
  r.reason = "short arc";
  r.s_beta_rad = 1.25e-4;
  r.sigma_s_beta_rad = 3e-6;
  r.n_samples = 9;
  r.t_ns = 7;
  r.estimate_seq = 3;
  r.fit_sigma_s_beta_rad = 0.5;
  r.service_instance_id = 0x8000000000000001ULL;  // above 2^63: JSON keeps it unsigned
  r.service_start_t_ns = 1'700'000'000'000'000'000;
  r.publisher = "0102";
  EXPECT_EQ(WithType("estimate", r).dump(), OldEstimateJson(r).dump());
}

TEST(RecordJson, ChannelStatusNestsRejectionsAndShowsNoStatusAsEmpty) {
  ChannelStatusRecord r;
  r.channel_id = "c2";
  r.rejected.invalid_sigma = 4;
  r.rejected.queue_overflow = 6;
  r.rejected.time_in_future = 7;
  r.timeline_resets = 1;
  r.estimates_deferred = 5;
  r.rejected.worker_stopped = 3;
  r.rejected.time_out_of_range = 4;
  r.error = "cannot allocate";
  r.stale = true;
  EXPECT_EQ(WithType("channel_status", r).dump(), OldChannelStatusJson(r).dump());
  EXPECT_EQ(WithType("channel_status", r)["last_estimate_status"], "");
  r.last_estimate_status = core::EstimateStatus::kSegmented;
  r.estimates_published = 2;
  EXPECT_EQ(WithType("channel_status", r).dump(), OldChannelStatusJson(r).dump());
  EXPECT_EQ(WithType("channel_status", r)["last_estimate_status"], "segmented");
}

TEST(RecordJson, ServiceStatusHasTheMonitorsFieldsAndValues) {
  ServiceStatusRecord r;
  r.service_name = "goniobias";
  r.channels_active = 5;
  r.shutting_down = true;
  r.publisher = "ab";
  EXPECT_EQ(WithType("service_status", r).dump(), OldServiceStatusJson(r).dump());
}

TEST(RecordJson, EnumsReadBackFromTheirNames) {
  EstimateRecord r;
  r.status = core::EstimateStatus::kModelSensitive;
  r.method = core::EstimateMethod::kTriples;
  const EstimateRecord back = nlohmann::json(r).get<EstimateRecord>();
  EXPECT_EQ(back.status, core::EstimateStatus::kModelSensitive);
  EXPECT_EQ(back.method, core::EstimateMethod::kTriples);
  nlohmann::json bad = r;
  bad["status"] = "no_such_status";
  EXPECT_THROW(bad.get<EstimateRecord>(), nlohmann::json::exception);
}

}  // namespace
}  // namespace goniobias::service
