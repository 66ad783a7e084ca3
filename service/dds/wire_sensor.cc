// Conversions of the sensor and pass estimates between IDL and goniobias types (wire.h, "Sensors
// and passes").
#include <string>

#include "dds/wire.h"
#include "dds/wire_internal.h"

namespace goniobias::service::wire {

using internal::Assign;
using internal::Finite;
using internal::NonNegative;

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

namespace {

// A pointing model into the record: NaN-free, the covariance spread over all five terms.
void ApplyPointingModel(const core::PointingFit& fit, SensorEstimateRecord* r) {
  r->pointing_status = std::string(core::ToString(fit.status));
  for (int t = 0; t < core::kPointingTermCount; ++t) {
    const core::PointingTermResult& term = fit.term[static_cast<std::size_t>(t)];
    if (term.state == core::TermState::kEstimated) {
      r->pointing_estimated_mask |= 1u << t;
      r->pointing_terms_rad[static_cast<std::size_t>(t)] = Finite(term.value_rad);
      r->pointing_sigmas_rad[static_cast<std::size_t>(t)] = Finite(term.sigma_rad);
    } else if (term.state != core::TermState::kNotModelled) {
      r->pointing_held_mask |= 1u << t;
    }
  }
  const std::size_t n = fit.estimated_order.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const auto ti = static_cast<std::size_t>(fit.estimated_order[i]);
      const auto tj = static_cast<std::size_t>(fit.estimated_order[j]);
      r->pointing_covariance_rad2[ti * core::kPointingTermCount + tj] =
          Finite(fit.covariance_rad2[i * n + j]);
    }
  }
  r->pointing_chi2 = Finite(fit.chi2);
  r->pointing_dof = fit.dof > 0 ? static_cast<std::uint64_t>(fit.dof) : 0u;
  r->pointing_chi2_threshold = Finite(fit.chi2_threshold);
  r->pointing_passes_used = NonNegative(fit.passes_used);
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
  if (e.pointing) ApplyPointingModel(*e.pointing, &r);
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
  Assign(w->pointing_status(), r.pointing_status);
  w->pointing_estimated_mask(r.pointing_estimated_mask);
  w->pointing_held_mask(r.pointing_held_mask);
  for (std::size_t i = 0; i < r.pointing_terms_rad.size(); ++i) {
    w->pointing_terms_rad()[i] = Finite(r.pointing_terms_rad[i]);
    w->pointing_sigmas_rad()[i] = Finite(r.pointing_sigmas_rad[i]);
  }
  for (std::size_t i = 0; i < r.pointing_covariance_rad2.size(); ++i)
    w->pointing_covariance_rad2()[i] = Finite(r.pointing_covariance_rad2[i]);
  w->pointing_chi2(Finite(r.pointing_chi2));
  w->pointing_dof(r.pointing_dof);
  w->pointing_chi2_threshold(Finite(r.pointing_chi2_threshold));
  w->pointing_passes_used(r.pointing_passes_used);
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
  r.pointing_status = std::string(View(w.pointing_status()));
  r.pointing_estimated_mask = w.pointing_estimated_mask();
  r.pointing_held_mask = w.pointing_held_mask();
  for (std::size_t i = 0; i < r.pointing_terms_rad.size(); ++i) {
    r.pointing_terms_rad[i] = w.pointing_terms_rad()[i];
    r.pointing_sigmas_rad[i] = w.pointing_sigmas_rad()[i];
  }
  for (std::size_t i = 0; i < r.pointing_covariance_rad2.size(); ++i)
    r.pointing_covariance_rad2[i] = w.pointing_covariance_rad2()[i];
  r.pointing_chi2 = w.pointing_chi2();
  r.pointing_dof = w.pointing_dof();
  r.pointing_chi2_threshold = w.pointing_chi2_threshold();
  r.pointing_passes_used = w.pointing_passes_used();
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

}  // namespace goniobias::service::wire
