// Conversions between IDL types and goniobias types (see wire.h): the status and method enums,
// samples, channel estimates and the status records. Sensors and passes: wire_sensor.cc;
// compensated angles: wire_corrected.cc.
#include "dds/wire.h"

#include <algorithm>
#include <type_traits>
#include <utility>

#include "dds/wire_internal.h"
#include "pool/channel_registry.h"

namespace goniobias::service::wire {

// One channel-id bound everywhere. pool/ and shard/ cannot include generated code, and the IDL
// spells the bound as a literal in each struct (see idl/goniobias.idl): checked here.
static_assert(kMaxChannelIdLength == idl::kChannelIdMaxLength,
              "pool/channel_registry.h's kMaxChannelIdLength must equal the IDL's constant");
template <typename Wire>
constexpr std::size_t kChannelIdBound =
    std::remove_cvref_t<decltype(std::declval<Wire&>().channel_id())>::max_size;
static_assert(kChannelIdBound<idl::AngleSample> == idl::kChannelIdMaxLength &&
                  kChannelIdBound<idl::AngleSampleBatch> == idl::kChannelIdMaxLength &&
                  kChannelIdBound<idl::BiasEstimate> == idl::kChannelIdMaxLength &&
                  kChannelIdBound<idl::ChannelStatus> == idl::kChannelIdMaxLength &&
                  kChannelIdBound<idl::PassBiasEstimate> == idl::kChannelIdMaxLength &&
                  kChannelIdBound<idl::CorrectedAngleSampleBatch> == idl::kChannelIdMaxLength,
              "every channel_id in idl/goniobias.idl must be string<kChannelIdMaxLength>");

using internal::Assign;
using internal::Finite;
using internal::NonNegative;

idl::EstimateStatus ToWire(core::EstimateStatus s) {
  switch (s) {
    case core::EstimateStatus::kOk:
      return idl::ESTIMATE_OK;
    case core::EstimateStatus::kWeakGeometry:
      return idl::ESTIMATE_WEAK_GEOMETRY;
    case core::EstimateStatus::kNonPlanar:
      return idl::ESTIMATE_NON_PLANAR;
    case core::EstimateStatus::kTooFewSamples:
      return idl::ESTIMATE_TOO_FEW_SAMPLES;
    case core::EstimateStatus::kDegenerateGeometry:
      return idl::ESTIMATE_DEGENERATE_GEOMETRY;
    case core::EstimateStatus::kNoRootInBound:
      return idl::ESTIMATE_NO_ROOT_IN_BOUND;
    case core::EstimateStatus::kFitDiverged:
      return idl::ESTIMATE_FIT_DIVERGED;
    case core::EstimateStatus::kSegmented:
      return idl::ESTIMATE_SEGMENTED;
    case core::EstimateStatus::kModelSensitive:
      return idl::ESTIMATE_MODEL_SENSITIVE;
    case core::EstimateStatus::kMultiPass:
      return idl::ESTIMATE_MULTI_PASS;
  }
  return idl::ESTIMATE_FIT_DIVERGED;  // a status the IDL does not know yet: carries no numbers
}

core::EstimateStatus FromWire(idl::EstimateStatus s) {
  switch (s) {
    case idl::ESTIMATE_OK:
      return core::EstimateStatus::kOk;
    case idl::ESTIMATE_WEAK_GEOMETRY:
      return core::EstimateStatus::kWeakGeometry;
    case idl::ESTIMATE_NON_PLANAR:
      return core::EstimateStatus::kNonPlanar;
    case idl::ESTIMATE_TOO_FEW_SAMPLES:
      return core::EstimateStatus::kTooFewSamples;
    case idl::ESTIMATE_DEGENERATE_GEOMETRY:
      return core::EstimateStatus::kDegenerateGeometry;
    case idl::ESTIMATE_NO_ROOT_IN_BOUND:
      return core::EstimateStatus::kNoRootInBound;
    case idl::ESTIMATE_SEGMENTED:
      return core::EstimateStatus::kSegmented;
    case idl::ESTIMATE_MODEL_SENSITIVE:
      return core::EstimateStatus::kModelSensitive;
    case idl::ESTIMATE_MULTI_PASS:
      return core::EstimateStatus::kMultiPass;
    default:
      return core::EstimateStatus::kFitDiverged;
  }
}

idl::EstimateMethod ToWire(core::EstimateMethod m) {
  switch (m) {
    case core::EstimateMethod::kTriples:
      return idl::METHOD_TRIPLES;
    case core::EstimateMethod::kFit:
      return idl::METHOD_ML_FIT;
    default:
      return idl::METHOD_NONE;
  }
}

core::EstimateMethod FromWire(idl::EstimateMethod m) {
  switch (m) {
    case idl::METHOD_TRIPLES:
      return core::EstimateMethod::kTriples;
    case idl::METHOD_ML_FIT:
      return core::EstimateMethod::kFit;
    default:
      return core::EstimateMethod::kNone;
  }
}

void ToWire(std::string_view channel_id, const InputSample& in, idl::AngleSample* w) {
  Assign(w->channel_id(), channel_id);
  SampleToWire(in, w);
}

std::size_t ToWire(std::string_view channel_id, std::span<const InputSample> samples,
                   idl::AngleSampleBatch* w) {
  Assign(w->channel_id(), channel_id);
  const std::size_t n = std::min<std::size_t>(samples.size(), idl::kBatchMaxSamples);
  w->samples().resize(n);
  for (std::size_t i = 0; i < n; ++i) SampleToWire(samples[i], &w->samples()[i]);
  return n;
}

EstimateRecord ToRecord(std::string_view channel_id, const core::BiasEstimate& e,
                        std::uint64_t estimate_seq, std::int64_t published_t_ns) {
  EstimateRecord r;
  r.channel_id = std::string(channel_id);
  r.status = e.status;
  r.method = e.method;
  r.reason = std::string(e.reason);
  r.t_ns = e.t_last_ns;
  r.t_first_ns = e.t_first_ns;
  r.s_beta_rad = e.s_beta_rad;
  r.sigma_s_beta_rad = e.sigma_s_beta_rad;
  r.crlb_sigma_s_beta_rad = e.crlb_sigma_s_beta_rad;
  r.chi2 = e.chi2;
  r.n_samples = NonNegative(e.n_samples);
  r.dof = NonNegative(e.dof);
  r.plane_inclination_rad = e.plane_inclination_rad;
  r.plane_node_rad = e.plane_node_rad;
  r.drift_lr_chi2 = e.drift_lr_chi2;
  r.triple_s_beta_rad = e.triple_s_beta_rad;
  r.triple_sigma_s_beta_rad = e.triple_sigma_s_beta_rad;
  r.n_triples_used = NonNegative(e.n_triples_used);
  r.n_triples_rejected = NonNegative(e.n_triples_rejected);
  r.estimate_seq = estimate_seq;
  r.published_t_ns = published_t_ns;
  r.arc_rad = e.arc_rad;
  r.n_samples_window = NonNegative(e.n_samples_window);
  r.n_outliers = NonNegative(e.n_outliers);
  r.change_point_t_ns = e.change_point_t_ns;
  r.fit_s_beta_rad = e.fit_s_beta_rad;
  r.fit_sigma_s_beta_rad = e.fit_sigma_s_beta_rad;
  r.sigma_source = std::string(core::ToString(e.sigma_source));
  r.noise_scale_beta = e.noise_scale_beta;
  r.noise_scale_alpha = e.noise_scale_alpha;
  r.chi2_test_applied = e.chi2_test_applied;
  return r;
}

void ToWire(const EstimateRecord& r, idl::BiasEstimate* w) {
  core::EstimateStatus status = r.status;
  std::string_view reason = r.reason;
  if (core::HasEstimate(status) &&
      !(std::isfinite(r.s_beta_rad) && std::isfinite(r.sigma_s_beta_rad))) {
    status = core::EstimateStatus::kFitDiverged;  // never publish NaN as a usable number
    if (reason.empty()) reason = "estimate not finite";
  }
  const bool numbers = core::HasEstimate(status);
  Assign(w->channel_id(), r.channel_id);
  w->t_ns(r.t_ns);
  w->t_first_ns(r.t_first_ns);
  w->s_beta_rad(numbers ? r.s_beta_rad : 0.0);
  w->sigma_s_beta_rad(numbers ? r.sigma_s_beta_rad : 0.0);
  w->status(ToWire(status));
  w->method(ToWire(r.method));
  w->n_samples(r.n_samples);
  w->crlb_sigma_s_beta_rad(Finite(r.crlb_sigma_s_beta_rad));
  w->chi2(Finite(r.chi2));
  w->dof(r.dof);
  w->plane_inclination_rad(Finite(r.plane_inclination_rad));
  w->plane_node_rad(Finite(r.plane_node_rad));
  w->drift_lr_chi2(Finite(r.drift_lr_chi2));
  w->triple_s_beta_rad(Finite(r.triple_s_beta_rad));
  w->triple_sigma_s_beta_rad(Finite(r.triple_sigma_s_beta_rad));
  w->n_triples_used(r.n_triples_used);
  w->n_triples_rejected(r.n_triples_rejected);
  w->estimate_seq(r.estimate_seq);
  w->published_t_ns(r.published_t_ns);
  w->arc_rad(Finite(r.arc_rad));
  w->n_samples_window(r.n_samples_window);
  w->n_outliers(r.n_outliers);
  w->change_point_t_ns(r.change_point_t_ns);
  w->fit_s_beta_rad(Finite(r.fit_s_beta_rad));
  w->fit_sigma_s_beta_rad(Finite(r.fit_sigma_s_beta_rad));
  Assign(w->reason(), reason);
  Assign(w->sigma_source(), r.sigma_source);
  w->noise_scale_beta(Finite(r.noise_scale_beta));
  w->noise_scale_alpha(Finite(r.noise_scale_alpha));
  w->chi2_test_applied(r.chi2_test_applied);
  w->service_instance_id(r.service_instance_id);
  w->service_start_t_ns(r.service_start_t_ns);
}

EstimateRecord FromWire(const idl::BiasEstimate& w) {
  EstimateRecord r;
  r.channel_id = std::string(View(w.channel_id()));
  r.status = FromWire(w.status());
  r.method = FromWire(w.method());
  r.reason = std::string(View(w.reason()));
  r.t_ns = w.t_ns();
  r.t_first_ns = w.t_first_ns();
  r.s_beta_rad = w.s_beta_rad();
  r.sigma_s_beta_rad = w.sigma_s_beta_rad();
  r.crlb_sigma_s_beta_rad = w.crlb_sigma_s_beta_rad();
  r.chi2 = w.chi2();
  r.n_samples = w.n_samples();
  r.dof = w.dof();
  r.plane_inclination_rad = w.plane_inclination_rad();
  r.plane_node_rad = w.plane_node_rad();
  r.drift_lr_chi2 = w.drift_lr_chi2();
  r.triple_s_beta_rad = w.triple_s_beta_rad();
  r.triple_sigma_s_beta_rad = w.triple_sigma_s_beta_rad();
  r.n_triples_used = w.n_triples_used();
  r.n_triples_rejected = w.n_triples_rejected();
  r.estimate_seq = w.estimate_seq();
  r.published_t_ns = w.published_t_ns();
  r.arc_rad = w.arc_rad();
  r.n_samples_window = w.n_samples_window();
  r.n_outliers = w.n_outliers();
  r.change_point_t_ns = w.change_point_t_ns();
  r.fit_s_beta_rad = w.fit_s_beta_rad();
  r.fit_sigma_s_beta_rad = w.fit_sigma_s_beta_rad();
  r.sigma_source = std::string(View(w.sigma_source()));
  r.noise_scale_beta = w.noise_scale_beta();
  r.noise_scale_alpha = w.noise_scale_alpha();
  r.chi2_test_applied = w.chi2_test_applied();
  r.service_instance_id = w.service_instance_id();
  r.service_start_t_ns = w.service_start_t_ns();
  return r;
}

void ToWire(const ChannelStatusRecord& r, idl::ChannelStatus* w) {
  Assign(w->channel_id(), r.channel_id);
  w->published_t_ns(r.published_t_ns);
  w->samples_received(r.samples_received);
  w->samples_accepted(r.samples_accepted);
  w->rejected_non_finite(r.rejected.non_finite);
  w->rejected_beta_out_of_range(r.rejected.beta_out_of_range);
  w->rejected_invalid_sigma(r.rejected.invalid_sigma);
  w->rejected_time_backwards(r.rejected.time_backwards);
  w->rejected_duplicate_seq(r.rejected.duplicate_seq);
  w->rejected_queue_overflow(r.rejected.queue_overflow);
  w->estimates_published(r.estimates_published);
  w->last_sample_t_ns(r.last_sample_t_ns);
  w->last_receive_t_ns(r.last_receive_t_ns);
  w->stale(r.stale);
  // The wire has no "none": readers infer it from estimates_published == 0 (FromWire below).
  w->last_estimate_status(
      ToWire(r.last_estimate_status.value_or(core::EstimateStatus::kTooFewSamples)));
  w->worker(r.worker);
  w->seq_gaps(r.seq_gaps);
  w->rejected_time_in_future(r.rejected.time_in_future);
  w->rejected_sigma_out_of_bounds(r.rejected.sigma_out_of_bounds);
  w->rejected_alpha_out_of_range(r.rejected.alpha_out_of_range);
  w->rejected_channel_error(r.rejected.channel_error);
  w->timeline_resets(r.timeline_resets);
  Assign(w->error(), r.error);
  w->rejected_out_of_order(r.rejected.out_of_order);
  w->seq_reordered(r.seq_reordered);
  w->estimates_deferred(r.estimates_deferred);
  w->rejected_worker_stopped(r.rejected.worker_stopped);
  w->rejected_time_out_of_range(r.rejected.time_out_of_range);
}

ChannelStatusRecord FromWire(const idl::ChannelStatus& w) {
  ChannelStatusRecord r;
  r.channel_id = std::string(View(w.channel_id()));
  r.published_t_ns = w.published_t_ns();
  r.samples_received = w.samples_received();
  r.samples_accepted = w.samples_accepted();
  r.rejected.non_finite = w.rejected_non_finite();
  r.rejected.beta_out_of_range = w.rejected_beta_out_of_range();
  r.rejected.invalid_sigma = w.rejected_invalid_sigma();
  r.rejected.time_backwards = w.rejected_time_backwards();
  r.rejected.duplicate_seq = w.rejected_duplicate_seq();
  r.rejected.queue_overflow = w.rejected_queue_overflow();
  r.estimates_published = w.estimates_published();
  r.last_sample_t_ns = w.last_sample_t_ns();
  r.last_receive_t_ns = w.last_receive_t_ns();
  r.stale = w.stale();
  if (r.estimates_published > 0) r.last_estimate_status = FromWire(w.last_estimate_status());
  r.worker = w.worker();
  r.seq_gaps = w.seq_gaps();
  r.rejected.time_in_future = w.rejected_time_in_future();
  r.rejected.sigma_out_of_bounds = w.rejected_sigma_out_of_bounds();
  r.rejected.alpha_out_of_range = w.rejected_alpha_out_of_range();
  r.rejected.channel_error = w.rejected_channel_error();
  r.timeline_resets = w.timeline_resets();
  r.error = std::string(View(w.error()));
  r.rejected.out_of_order = w.rejected_out_of_order();
  r.seq_reordered = w.seq_reordered();
  r.estimates_deferred = w.estimates_deferred();
  r.rejected.worker_stopped = w.rejected_worker_stopped();
  r.rejected.time_out_of_range = w.rejected_time_out_of_range();
  return r;
}

void ToWire(const ServiceStatusRecord& r, idl::ServiceStatus* w) {
  Assign(w->service_name(), r.service_name);
  w->published_t_ns(r.published_t_ns);
  w->channels_active(r.channels_active);
  w->max_channels(r.max_channels);
  w->samples_received(r.samples_received);
  w->samples_accepted(r.samples_accepted);
  w->samples_rejected(r.samples_rejected);
  w->rejected_channel_limit(r.rejected_channel_limit);
  w->rejected_invalid_channel_id(r.rejected_invalid_channel_id);
  w->estimates_published(r.estimates_published);
  w->shutting_down(r.shutting_down);
  w->rejected_sensor_not_permitted(r.rejected_sensor_not_permitted);
  w->channels_expired(r.channels_expired);
  w->rejected_sensor_quota(r.rejected_sensor_quota);
  w->dds_samples_lost(r.dds_samples_lost);
  w->dds_samples_rejected(r.dds_samples_rejected);
}

ServiceStatusRecord FromWire(const idl::ServiceStatus& w) {
  ServiceStatusRecord r;
  r.service_name = std::string(View(w.service_name()));
  r.published_t_ns = w.published_t_ns();
  r.channels_active = w.channels_active();
  r.max_channels = w.max_channels();
  r.samples_received = w.samples_received();
  r.samples_accepted = w.samples_accepted();
  r.samples_rejected = w.samples_rejected();
  r.rejected_channel_limit = w.rejected_channel_limit();
  r.rejected_invalid_channel_id = w.rejected_invalid_channel_id();
  r.estimates_published = w.estimates_published();
  r.shutting_down = w.shutting_down();
  r.rejected_sensor_not_permitted = w.rejected_sensor_not_permitted();
  r.channels_expired = w.channels_expired();
  r.rejected_sensor_quota = w.rejected_sensor_quota();
  r.dds_samples_lost = w.dds_samples_lost();
  r.dds_samples_rejected = w.dds_samples_rejected();
  return r;
}

}  // namespace goniobias::service::wire
