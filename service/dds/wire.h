// The one place that converts between the IDL types (generated from idl/goniobias.idl) and
// goniobias's own types: samples (pool InputSample), estimates (core::BiasEstimate and
// EstimateRecord) and the two status records. Private to service/dds/ and its tests: it includes
// generated code.
//
// Rules of the wire (idl/goniobias.idl): numbers are never NaN or infinite; a status that claims
// numbers while S_beta or its sigma is not finite is published as fit_diverged with zeros; ids
// longer than their bound are truncated (ids are validated upstream, pool/channel_registry.h).
// Every function is thread-safe (no shared state). The sample conversions sit on the ingest hot
// path: they are inline and never allocate.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "dds/records.h"
#include "goniobias.h"
#include "goniobias/core/estimator.h"
#include "pool/worker_pool.h"

namespace goniobias::service::wire {

namespace idl = ::goniobias;  // the generated types

// A bounded IDL string as a view (no copy). Valid while `s` is.
template <typename FixedString>
std::string_view View(const FixedString& s) {
  return std::string_view(s.c_str(), s.size());
}

idl::EstimateStatus ToWire(core::EstimateStatus s);
// A value this build does not know (a newer peer) reads as kFitDiverged: carries no numbers.
core::EstimateStatus FromWire(idl::EstimateStatus s);
idl::EstimateMethod ToWire(core::EstimateMethod m);
core::EstimateMethod FromWire(idl::EstimateMethod m);

// ---- Samples (hot path) -----------------------------------------------------------------------

template <typename WireSample>  // idl::AngleSample or idl::AngleSampleItem
InputSample SampleFromWire(const WireSample& w) {
  InputSample in;
  in.seq = w.seq();
  in.sample.t_ns = w.t_ns();
  in.sample.beta_rad = w.beta_rad();
  in.sample.alpha_rad = w.alpha_rad();
  in.sample.sigma_beta_rad = w.sigma_beta_rad();
  in.sample.sigma_alpha_rad = w.sigma_alpha_rad();
  return in;
}

template <typename WireSample>  // idl::AngleSample or idl::AngleSampleItem
void SampleToWire(const InputSample& in, WireSample* w) {
  w->seq(in.seq);
  w->t_ns(in.sample.t_ns);
  w->beta_rad(in.sample.beta_rad);
  w->alpha_rad(in.sample.alpha_rad);
  w->sigma_beta_rad(in.sample.sigma_beta_rad);
  w->sigma_alpha_rad(in.sample.sigma_alpha_rad);
}

void ToWire(std::string_view channel_id, const InputSample& in, idl::AngleSample* w);
// At most idl::kBatchMaxSamples samples; the rest is not written (returns how many were).
std::size_t ToWire(std::string_view channel_id, std::span<const InputSample> samples,
                   idl::AngleSampleBatch* w);

// ---- Estimates and status -------------------------------------------------------------------

// core's estimate as a record, as it is: NaN numbers stay NaN (ToWire applies the wire's rules);
// negative counts become 0.
EstimateRecord ToRecord(std::string_view channel_id, const core::BiasEstimate& e,
                        std::uint64_t estimate_seq, std::int64_t published_t_ns);

// Applies the wire's rules: non-finite numbers become 0; a status that claims numbers while
// s_beta_rad or sigma_s_beta_rad is not finite becomes kFitDiverged (reason "estimate not
// finite" unless one is given); statuses without numbers carry s_beta = sigma = 0.
void ToWire(const EstimateRecord& r, idl::BiasEstimate* w);
EstimateRecord FromWire(const idl::BiasEstimate& w);  // publisher left empty

void ToWire(const ChannelStatusRecord& r, idl::ChannelStatus* w);
ChannelStatusRecord FromWire(const idl::ChannelStatus& w);

void ToWire(const ServiceStatusRecord& r, idl::ServiceStatus* w);
ServiceStatusRecord FromWire(const idl::ServiceStatus& w);

// ---- Sensors and passes -----------------------------------------------------------------------

// core's sensor estimate and pass as records, as they are (NaN stays NaN; ToWire applies the
// wire's rules: a sensor with no number is sent as no_passes with zeros, a pass whose numbers are
// not finite as fit_diverged, as an estimate is).
SensorEstimateRecord ToRecord(std::string_view sensor_id, const core::SensorEstimate& e,
                              std::uint64_t estimate_seq, std::int64_t published_t_ns);
PassEstimateRecord ToRecord(std::string_view channel_id, std::string_view sensor_id,
                            const core::PassEstimate& p, std::int64_t published_t_ns);

void ToWire(const SensorEstimateRecord& r, idl::SensorBiasEstimate* w);
SensorEstimateRecord FromWire(const idl::SensorBiasEstimate& w);  // publisher left empty
void ToWire(const PassEstimateRecord& r, idl::PassBiasEstimate* w);
PassEstimateRecord FromWire(const idl::PassBiasEstimate& w);  // publisher left empty

// ---- Compensated angles ---------------------------------------------------------------------

idl::CorrectionSource ToWire(core::CorrectionSource s);
// A value this build does not know (a newer peer) reads as kNone.
core::CorrectionSource FromWire(idl::CorrectionSource s);

// At most idl::kBatchMaxSamples samples; the rest is not written (returns how many were). The
// numbers are finite by construction (accepted samples, usable estimates: core/compensation.h).
// On the compensation path (once per channel per worker round): reuses *w's sequence storage.
std::size_t ToWire(std::string_view channel_id, std::string_view sensor_id,
                   std::span<const CorrectedSample> samples, idl::CorrectedAngleSampleBatch* w);
// Appends one record per item to *out.
void FromWire(const idl::CorrectedAngleSampleBatch& w, std::vector<CorrectedSampleRecord>* out);

}  // namespace goniobias::service::wire
