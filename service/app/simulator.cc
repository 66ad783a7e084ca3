#include "app/simulator.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>

#include "goniobias/core/types.h"

namespace goniobias::service {

using core::kDegToRad;
using core::kPi;

Simulator::Simulator(const SimulatorOptions& o)
    : opt_(o),
      ticks_(static_cast<std::uint64_t>(std::llround(o.rate_hz * o.duration_s))),
      rng_(o.seed) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> incl(20.0 * kDegToRad, 70.0 * kDegToRad);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  truth_.resize(o.channels);
  state_.resize(o.channels);
  for (std::uint32_t k = 0; k < o.channels; ++k) {
    ChannelTruth& t = truth_[k];
    char id[32];
    std::snprintf(id, sizeof id, "%05u", k);
    t.channel_id = o.channel_prefix + id;
    t.s_beta_rad = u(rng_) * o.max_abs_s_beta_rad;
    t.s_alpha_rad = u(rng_) * o.max_abs_s_alpha_rad;
    t.plane_inclination_rad = incl(rng_);
    t.plane_node_rad = angle(rng_);
    t.sigma_beta_rad = o.sigma_beta_rad;
    t.sigma_alpha_rad = o.sigma_alpha_rad;
    t.faulty = k < o.fault_channels;
    // Start the arc where the plane climbs through the equator +- 45 deg: good geometry.
    State& s = state_[k];
    s.alpha0_rad = -t.plane_node_rad + angle(rng_) * 0.25;
    s.omega_rad_per_s = o.duration_s > 0 ? o.arc_rad / o.duration_s : 0.0;
  }
}

// The reorder fault's held sample goes out right after a later one: counted when it is sent, so a
// sample still held when the run ends is neither sent nor injected.
void Simulator::SendHeld(State& s, ChannelTruth& t, std::vector<InputSample>* out) {
  if (!s.has_held) return;
  out->push_back(s.held);
  s.has_held = false;
  ++t.sent;
  ++t.injected_reordered;
}

void Simulator::Emit(std::uint32_t k, std::uint64_t tick, std::vector<InputSample>* out) {
  const std::size_t before = out->size();
  EmitOne(k, tick, out);
  State& s = state_[k];
  if (out->size() > before) {  // a later sample went out: the dropouts before it are gaps
    truth_[k].injected_dropout_detectable += s.pending_dropouts;
    s.pending_dropouts = 0;
    s.has_sent = true;
  }
}

void Simulator::EmitOne(std::uint32_t k, std::uint64_t tick, std::vector<InputSample>* out) {
  ChannelTruth& t = truth_[k];
  State& s = state_[k];
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double dt_s = static_cast<double>(tick) / opt_.rate_hz;
  const double alpha_true = s.alpha0_rad + s.omega_rad_per_s * dt_s;
  double beta_true =
      std::atan(std::tan(t.plane_inclination_rad) * std::sin(alpha_true + t.plane_node_rad));
  if (t.faulty && opt_.faults.nonplanar && tick >= ticks_ / 3 && tick < 2 * ticks_ / 3) {
    // Leaves the plane smoothly: up to 0.2 deg in the middle of the segment.
    // The middle third of the run, in whole ticks.
    const auto third = ticks_ / 3;
    const double phase = static_cast<double>(tick - third) / static_cast<double>(third);
    beta_true += 0.2 * kDegToRad * std::sin(kPi * phase);
    ++t.nonplanar_samples;
  }
  // Noise is drawn for every sample of every channel so that faults do not shift the streams.
  const double nb = noise(rng_), na = noise(rng_);
  const double fault_draw = u01(rng_), kind_draw = u01(rng_);

  InputSample in;
  in.seq = ++s.seq;
  in.sample.t_ns = opt_.t0_ns + static_cast<std::int64_t>(std::llround(dt_s * 1e9));
  in.sample.beta_rad = beta_true + t.s_beta_rad + t.sigma_beta_rad * nb;
  // Sent within one turn, as a sensor reports its azimuth: an arc of many turns swept unwrapped
  // would leave the service's bound (SampleBounds::max_abs_alpha_rad, four turns) and be refused.
  in.sample.alpha_rad =
      core::NormalizeAlphaRad(alpha_true + t.s_alpha_rad + t.sigma_alpha_rad * na);
  in.sample.sigma_beta_rad = opt_.send_sigmas ? t.sigma_beta_rad : 0.0;
  in.sample.sigma_alpha_rad = opt_.send_sigmas ? t.sigma_alpha_rad : 0.0;

  if (t.faulty && fault_draw < opt_.fault_rate) {
    // Pick one enabled kind uniformly.
    // New kinds go at the end: a seed gives the same faults as before for the older kinds.
    constexpr int kKinds = 7;
    bool kinds[kKinds] = {opt_.faults.nan,     opt_.faults.duplicate, opt_.faults.backwards,
                          opt_.faults.dropout, opt_.faults.future,    opt_.faults.absurd,
                          opt_.faults.reorder};
    int enabled = 0;
    for (bool b : kinds) enabled += b ? 1 : 0;
    if (enabled > 0) {
      int pick = static_cast<int>(kind_draw * enabled);
      if (pick >= enabled) pick = enabled - 1;
      int kind = -1;
      for (int i = 0; i < kKinds; ++i) {
        if (kinds[i] && pick-- == 0) {
          kind = i;
          break;
        }
      }
      switch (kind) {
        case 0:
          in.sample.beta_rad = std::numeric_limits<double>::quiet_NaN();
          ++t.injected_nan;
          out->push_back(in);
          ++t.sent;
          SendHeld(s, t, out);
          return;  // not stored as "last": the next duplicate repeats a good sample
        case 1:
          if (s.has_last) {
            out->push_back(s.last);  // the previous good sample again (same seq, same time)
            ++t.sent;
            ++t.injected_duplicate;
          }
          break;
        case 2:
          if (s.has_last) {
            InputSample back = in;
            back.sample.t_ns = s.last.sample.t_ns - 1'000'000'000;
            out->push_back(back);  // a new seq, but older than the last sample
            ++t.sent;
            ++t.injected_backwards;
            in.seq = ++s.seq;
          }
          break;
        case 3:
          ++t.injected_dropout;
          if (s.has_sent) ++s.pending_dropouts;
          s.last_t_ns = in.sample.t_ns;
          return;
        case 4: {
          InputSample wild = in;  // its own seq; the good sample follows with the next one
          wild.sample.t_ns = 4'102'444'800'000'000'000;  // 2100-01-01T00:00:00Z
          out->push_back(wild);
          ++t.sent;
          ++t.injected_future;
          in.seq = ++s.seq;
          break;
        }
        case 5: {
          InputSample wild = in;
          const std::uint64_t n = t.injected_absurd_sigma + t.injected_absurd_alpha;
          if (n % 3 == 2) {
            wild.sample.alpha_rad = 1e300;
            ++t.injected_absurd_alpha;
          } else {
            wild.sample.sigma_beta_rad = n % 3 == 0 ? 1e300 : 1e-300;
            ++t.injected_absurd_sigma;
          }
          out->push_back(wild);
          ++t.sent;
          in.seq = ++s.seq;
          break;
        }
        case 6:
          if (!s.has_held) {  // one swap at a time: held until the next sample goes out
            s.held = in;
            s.has_held = true;
            s.last_t_ns = in.sample.t_ns;
            return;
          }
          break;
        default:
          break;
      }
    }
  }
  out->push_back(in);
  ++t.sent;
  SendHeld(s, t, out);
  s.last = in;
  s.has_last = true;
  s.last_t_ns = in.sample.t_ns;
}

std::string Simulator::TruthJson() const {
  nlohmann::json j;
  nlohmann::json& ch = j["channels"];
  ch = nlohmann::json::object();
  for (const ChannelTruth& t : truth_) {
    ch[t.channel_id] = {{"s_beta_rad", t.s_beta_rad},
                        {"s_alpha_rad", t.s_alpha_rad},
                        {"plane_inclination_rad", t.plane_inclination_rad},
                        {"plane_node_rad", t.plane_node_rad},
                        {"sigma_beta_rad", t.sigma_beta_rad},
                        {"sigma_alpha_rad", t.sigma_alpha_rad},
                        {"faulty", t.faulty},
                        {"samples_sent", t.sent},
                        {"injected",
                         {{"nan", t.injected_nan},
                          {"duplicate", t.injected_duplicate},
                          {"backwards", t.injected_backwards},
                          {"dropout", t.injected_dropout},
                          {"future", t.injected_future},
                          {"absurd_sigma", t.injected_absurd_sigma},
                          {"absurd_alpha", t.injected_absurd_alpha},
                          {"reordered", t.injected_reordered},
                          {"dropout_detectable", t.injected_dropout_detectable},
                          {"nonplanar_samples", t.nonplanar_samples}}}};
  }
  j["options"] = {{"channels", opt_.channels},
                  {"rate_hz", opt_.rate_hz},
                  {"duration_s", opt_.duration_s},
                  {"seed", opt_.seed},
                  {"fault_channels", opt_.fault_channels},
                  {"fault_rate", opt_.fault_rate}};
  return j.dump(1);
}

}  // namespace goniobias::service
