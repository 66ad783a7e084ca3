// Conversions of the compensated angles between IDL and goniobias types (wire.h, "Compensated
// angles").
#include <algorithm>
#include <string>
#include <utility>

#include "dds/wire.h"
#include "dds/wire_internal.h"

namespace goniobias::service::wire {

using internal::Assign;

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