// Conversions between IDL types and goniobias types (see wire.h).
#include "dds/wire.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <type_traits>
#include <utility>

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

namespace {

double Finite(double x) { return std::isfinite(x) ? x : 0.0; }

std::uint32_t NonNegative(int x) { return x < 0 ? 0u : static_cast<std::uint32_t>(x); }

// Through a terminated copy and operator=(const char*), not fixed_string::assign(data, n): in
// Fast DDS 2.9 assign writes no terminator, and the generated serializer sends c_str(), so a
// shorter string written into a reused wire object went out with the tail of the longer one
// before it (wire_test.cc). No allocation: the bound is 128 characters at most.
template <typename FixedString>
void Assign(FixedString& dst, std::string_view s) {
  std::array<char, FixedString::max_size + 1> terminated{};
  const std::size_t n = std::min(s.size(), FixedString::max_size);
  std::copy_n(s.data(), n, terminated.data());
  terminated[n] = '\0';
  dst = terminated.data();
}

}  // namespace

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

// ---- Sensors and passes -----------------------------------------------------------------------

namespace {

idl::SensorStatus ToWire(core::SensorStatus s) {
  switch (s) {
    case core::SensorStatus::kOk:
      return idl::SENSOR_OK;
    case core::SensorStatus::kInconsistent:
      return idl::SENSOR_INCONSISTENT;
    case core::SensorStatus::kStepDetected:
      return idl::SENSOR_STEP_DETECTED;
    case core::SensorStatus::kNoPasses:
      return idl::SENSOR_NO_PASSES;
  }
  return idl::SENSOR_NO_PASSES;
}

// A value this build does not know (a newer peer) reads as no_passes: carries no numbers.
core::SensorStatus FromWire(idl::SensorStatus s) {
  switch (s) {
    case idl::SENSOR_OK:
      return core::SensorStatus::kOk;
    case idl::SENSOR_INCONSISTENT:
      return core::SensorStatus::kInconsistent;
    case idl::SENSOR_STEP_DETECTED:
      return core::SensorStatus::kStepDetected;
    case idl::SENSOR_NO_PASSES:
      return core::SensorStatus::kNoPasses;
  }
  return core::SensorStatus::kNoPasses;
}

idl::PassEnd ToWire(core::PassEnd e) {
  switch (e) {
    case core::PassEnd::kGap:
      return idl::PASS_END_GAP;
    case core::PassEnd::kManoeuvre:
      return idl::PASS_END_MANOEUVRE;
    case core::PassEnd::kOpen:
      return idl::PASS_END_OPEN;
  }
  return idl::PASS_END_OPEN;
}

core::PassEnd FromWire(idl::PassEnd e) {
  switch (e) {
    case idl::PASS_END_GAP:
      return core::PassEnd::kGap;
    case idl::PASS_END_MANOEUVRE:
      return core::PassEnd::kManoeuvre;
    case idl::PASS_END_OPEN:
      return core::PassEnd::kOpen;
  }
  return core::PassEnd::kOpen;
}

}  // namespace

SensorEstimateRecord ToRecord(std::string_view sensor_id, const core::SensorEstimate& e,
                              std::uint64_t estimate_seq, std::int64_t published_t_ns) {
  SensorEstimateRecord r;
  r.sensor_id = std::string(sensor_id);
  r.status = e.status;
  r.reason = std::string(e.reason);
  r.s_beta_rad = e.s_beta_rad;
  r.sigma_s_beta_rad = e.sigma_s_beta_rad;
  r.filter_sigma_s_beta_rad = e.filter_sigma_s_beta_rad;
  r.passes_seen = NonNegative(e.passes_seen);
  r.passes_used = NonNegative(e.passes_used);
  r.consistency_chi2 = e.consistency_chi2;
  r.consistency_dof = NonNegative(e.consistency_dof);
  r.consistency_threshold = e.consistency_threshold;
  r.n_disagreeing_passes = static_cast<std::uint32_t>(e.disagreeing_pass_ids.size());
  r.steps_detected = NonNegative(e.steps_detected);
  r.step_t_ns = e.step_t_ns;
  r.t_first_ns = e.t_first_ns;
  r.t_last_ns = e.t_last_ns;
  r.t_ns = e.t_estimate_ns;
  r.estimate_seq = estimate_seq;
  r.published_t_ns = published_t_ns;
  return r;
}

PassEstimateRecord ToRecord(std::string_view channel_id, std::string_view sensor_id,
                            const core::PassEstimate& p, std::int64_t published_t_ns) {
  PassEstimateRecord r;
  r.channel_id = std::string(channel_id);
  r.pass_index = NonNegative(p.index);
  r.sensor_id = std::string(sensor_id);
  r.t_first_ns = p.t_first_ns;
  r.t_last_ns = p.t_last_ns;
  r.n_raw_samples = p.n_raw_samples < 0 ? 0u : static_cast<std::uint64_t>(p.n_raw_samples);
  r.n_bins = NonNegative(p.n_bins);
  r.bin_size = NonNegative(p.bin_size);
  r.end = p.end;
  r.status = p.estimate.status;
  r.method = p.estimate.method;
  r.s_beta_rad = p.estimate.s_beta_rad;
  r.sigma_s_beta_rad = p.estimate.sigma_s_beta_rad;
  r.crlb_sigma_s_beta_rad = p.estimate.crlb_sigma_s_beta_rad;
  r.chi2 = p.estimate.chi2;
  r.dof = NonNegative(p.estimate.dof);
  r.arc_rad = p.estimate.arc_rad;
  r.reason = std::string(p.estimate.reason);
  r.published_t_ns = published_t_ns;
  return r;
}

void ToWire(const SensorEstimateRecord& r, idl::SensorBiasEstimate* w) {
  core::SensorStatus status = r.status;
  std::string_view reason = r.reason;
  if (status != core::SensorStatus::kNoPasses &&
      !(std::isfinite(r.s_beta_rad) && std::isfinite(r.sigma_s_beta_rad))) {
    status = core::SensorStatus::kNoPasses;  // never publish NaN as a usable number
    if (reason.empty()) reason = "estimate not finite";
  }
  const bool numbers = status != core::SensorStatus::kNoPasses;
  Assign(w->sensor_id(), r.sensor_id);
  w->status(ToWire(status));
  Assign(w->reason(), reason);
  w->s_beta_rad(numbers ? r.s_beta_rad : 0.0);
  w->sigma_s_beta_rad(numbers ? r.sigma_s_beta_rad : 0.0);
  w->filter_sigma_s_beta_rad(numbers ? Finite(r.filter_sigma_s_beta_rad) : 0.0);
  w->passes_seen(r.passes_seen);
  w->passes_used(r.passes_used);
  w->consistency_chi2(Finite(r.consistency_chi2));
  w->consistency_dof(r.consistency_dof);
  w->consistency_threshold(Finite(r.consistency_threshold));
  w->n_disagreeing_passes(r.n_disagreeing_passes);
  w->steps_detected(r.steps_detected);
  w->step_t_ns(r.step_t_ns);
  w->t_first_ns(r.t_first_ns);
  w->t_last_ns(r.t_last_ns);
  w->t_ns(r.t_ns);
  w->estimate_seq(r.estimate_seq);
  w->published_t_ns(r.published_t_ns);
  const bool alpha =
      r.joint_fits_ok > 0 && std::isfinite(r.s_alpha_rad) && std::isfinite(r.sigma_s_alpha_rad);
  w->s_alpha_rad(alpha ? r.s_alpha_rad : 0.0);
  w->sigma_s_alpha_rad(alpha ? r.sigma_s_alpha_rad : 0.0);
  Assign(w->method(), r.method);
  w->joint_status(ToWire(r.joint_status));
  Assign(w->joint_reason(), r.joint_reason);
  Assign(w->joint_partner_sensor_id(), r.joint_partner_sensor_id);
  w->joint_chi2(Finite(r.joint_chi2));
  w->joint_dof(r.joint_dof);
  w->joint_chi2_threshold(Finite(r.joint_chi2_threshold));
  const bool joint_beta = r.joint_fits_ok > 0 && std::isfinite(r.joint_s_beta_rad) &&
                          std::isfinite(r.joint_sigma_s_beta_rad);
  w->joint_s_beta_rad(joint_beta ? r.joint_s_beta_rad : 0.0);
  w->joint_sigma_s_beta_rad(joint_beta ? r.joint_sigma_s_beta_rad : 0.0);
  w->joint_fits(r.joint_fits);
  w->joint_fits_ok(r.joint_fits_ok);
}

SensorEstimateRecord FromWire(const idl::SensorBiasEstimate& w) {
  SensorEstimateRecord r;
  r.sensor_id = std::string(View(w.sensor_id()));
  r.status = FromWire(w.status());
  r.reason = std::string(View(w.reason()));
  r.s_beta_rad = w.s_beta_rad();
  r.sigma_s_beta_rad = w.sigma_s_beta_rad();
  r.filter_sigma_s_beta_rad = w.filter_sigma_s_beta_rad();
  r.passes_seen = w.passes_seen();
  r.passes_used = w.passes_used();
  r.consistency_chi2 = w.consistency_chi2();
  r.consistency_dof = w.consistency_dof();
  r.consistency_threshold = w.consistency_threshold();
  r.n_disagreeing_passes = w.n_disagreeing_passes();
  r.steps_detected = w.steps_detected();
  r.step_t_ns = w.step_t_ns();
  r.t_first_ns = w.t_first_ns();
  r.t_last_ns = w.t_last_ns();
  r.t_ns = w.t_ns();
  r.estimate_seq = w.estimate_seq();
  r.published_t_ns = w.published_t_ns();
  r.s_alpha_rad = w.s_alpha_rad();
  r.sigma_s_alpha_rad = w.sigma_s_alpha_rad();
  r.method = std::string(View(w.method()));
  r.joint_status = FromWire(w.joint_status());
  r.joint_reason = std::string(View(w.joint_reason()));
  r.joint_partner_sensor_id = std::string(View(w.joint_partner_sensor_id()));
  r.joint_chi2 = w.joint_chi2();
  r.joint_dof = w.joint_dof();
  r.joint_chi2_threshold = w.joint_chi2_threshold();
  r.joint_s_beta_rad = w.joint_s_beta_rad();
  r.joint_sigma_s_beta_rad = w.joint_sigma_s_beta_rad();
  r.joint_fits = w.joint_fits();
  r.joint_fits_ok = w.joint_fits_ok();
  return r;
}

void ToWire(const PassEstimateRecord& r, idl::PassBiasEstimate* w) {
  core::EstimateStatus status = r.status;
  std::string_view reason = r.reason;
  if (core::HasEstimate(status) &&
      !(std::isfinite(r.s_beta_rad) && std::isfinite(r.sigma_s_beta_rad))) {
    status = core::EstimateStatus::kFitDiverged;  // as for a channel's estimate
    if (reason.empty()) reason = "estimate not finite";
  }
  const bool numbers = core::HasEstimate(status);
  Assign(w->channel_id(), r.channel_id);
  w->pass_index(r.pass_index);
  Assign(w->sensor_id(), r.sensor_id);
  w->t_first_ns(r.t_first_ns);
  w->t_last_ns(r.t_last_ns);
  w->n_raw_samples(r.n_raw_samples);
  w->n_bins(r.n_bins);
  w->bin_size(r.bin_size);
  w->end(ToWire(r.end));
  w->status(ToWire(status));
  w->method(ToWire(r.method));
  w->s_beta_rad(numbers ? r.s_beta_rad : 0.0);
  w->sigma_s_beta_rad(numbers ? r.sigma_s_beta_rad : 0.0);
  w->crlb_sigma_s_beta_rad(Finite(r.crlb_sigma_s_beta_rad));
  w->chi2(Finite(r.chi2));
  w->dof(r.dof);
  w->arc_rad(Finite(r.arc_rad));
  Assign(w->reason(), reason);
  w->published_t_ns(r.published_t_ns);
}

PassEstimateRecord FromWire(const idl::PassBiasEstimate& w) {
  PassEstimateRecord r;
  r.channel_id = std::string(View(w.channel_id()));
  r.pass_index = w.pass_index();
  r.sensor_id = std::string(View(w.sensor_id()));
  r.t_first_ns = w.t_first_ns();
  r.t_last_ns = w.t_last_ns();
  r.n_raw_samples = w.n_raw_samples();
  r.n_bins = w.n_bins();
  r.bin_size = w.bin_size();
  r.end = FromWire(w.end());
  r.status = FromWire(w.status());
  r.method = FromWire(w.method());
  r.s_beta_rad = w.s_beta_rad();
  r.sigma_s_beta_rad = w.sigma_s_beta_rad();
  r.crlb_sigma_s_beta_rad = w.crlb_sigma_s_beta_rad();
  r.chi2 = w.chi2();
  r.dof = w.dof();
  r.arc_rad = w.arc_rad();
  r.reason = std::string(View(w.reason()));
  r.published_t_ns = w.published_t_ns();
  return r;
}

idl::CorrectionSource ToWire(core::CorrectionSource s) {
  switch (s) {
    case core::CorrectionSource::kSensor:
      return idl::CORRECTION_SENSOR;
    case core::CorrectionSource::kChannel:
      return idl::CORRECTION_CHANNEL;
    default:
      return idl::CORRECTION_NONE;
  }
}

core::CorrectionSource FromWire(idl::CorrectionSource s) {
  switch (s) {
    case idl::CORRECTION_SENSOR:
      return core::CorrectionSource::kSensor;
    case idl::CORRECTION_CHANNEL:
      return core::CorrectionSource::kChannel;
    default:
      return core::CorrectionSource::kNone;
  }
}

std::size_t ToWire(std::string_view channel_id, std::string_view sensor_id,
                   std::span<const CorrectedSample> samples, idl::CorrectedAngleSampleBatch* w) {
  Assign(w->channel_id(), channel_id);
  Assign(w->sensor_id(), sensor_id);
  const std::size_t n = std::min<std::size_t>(samples.size(), idl::kBatchMaxSamples);
  w->samples().resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const CorrectedSample& c = samples[i];
    idl::CorrectedAngleSampleItem& o = w->samples()[i];
    o.seq(c.seq);
    o.t_ns(c.sample.t_ns);
    o.beta_rad(c.sample.beta_rad);
    o.alpha_rad(c.sample.alpha_rad);
    o.sigma_beta_rad(c.sample.sigma_beta_rad);
    o.sigma_alpha_rad(c.sample.sigma_alpha_rad);
    o.beta_corrected_rad(c.corrected.beta_corrected_rad);
    o.sigma_beta_corrected_rad(c.corrected.sigma_beta_corrected_rad);
    o.source(ToWire(c.applied.source));
    o.estimate_seq(c.applied.estimate.seq);
    o.estimate_t_ns(c.applied.estimate.t_ns);
    o.estimate_s_beta_rad(c.applied.estimate.s_beta_rad);
    o.estimate_sigma_s_beta_rad(c.applied.estimate.sigma_s_beta_rad);
  }
  return n;
}

void FromWire(const idl::CorrectedAngleSampleBatch& w, std::vector<CorrectedSampleRecord>* out) {
  const std::string channel(View(w.channel_id())), sensor(View(w.sensor_id()));
  for (const idl::CorrectedAngleSampleItem& o : w.samples()) {
    CorrectedSampleRecord r;
    r.channel_id = channel;
    r.sensor_id = sensor;
    r.seq = o.seq();
    r.t_ns = o.t_ns();
    r.beta_rad = o.beta_rad();
    r.alpha_rad = o.alpha_rad();
    r.sigma_beta_rad = o.sigma_beta_rad();
    r.sigma_alpha_rad = o.sigma_alpha_rad();
    r.beta_corrected_rad = o.beta_corrected_rad();
    r.sigma_beta_corrected_rad = o.sigma_beta_corrected_rad();
    const core::CorrectionSource source = FromWire(o.source());
    r.source = std::string(core::ToString(source));
    r.estimate_id = source == core::CorrectionSource::kSensor    ? sensor
                    : source == core::CorrectionSource::kChannel ? channel
                                                                 : std::string();
    r.estimate_seq = o.estimate_seq();
    r.estimate_t_ns = o.estimate_t_ns();
    r.estimate_s_beta_rad = o.estimate_s_beta_rad();
    r.estimate_sigma_s_beta_rad = o.estimate_sigma_s_beta_rad();
    out->push_back(std::move(r));
  }
}

}  // namespace goniobias::service::wire
