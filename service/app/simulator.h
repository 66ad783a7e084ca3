// Synthetic station for `goniobias simulate` and the tests: K channels, each a planar trajectory
// tan(beta) = tan(theta) sin(alpha + mu) (docs/method.md §1, eq. 5) swept at constant alpha rate,
// measured with known biases S_beta, S_alpha (measured - true) and Gaussian noise, plus optional
// faults on the first `fault_channels` channels. Deterministic for a given seed. No DDS here.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "goniobias/core/types.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

struct FaultKinds {
  bool nan = false;        // beta = NaN
  bool duplicate = false;  // the same sample (same seq) sent twice
  bool backwards = false;  // an extra sample 1 s older than the previous one
  bool dropout = false;    // a sample not sent (seq still advances)
  bool nonplanar = false;  // the middle third of the run leaves the plane (beta drifts)
  bool future = false;     // an extra sample stamped in the year 2100 (a publisher clock gone wild)
  // An extra finite but absurd sample, in turn: sigma 1e300 rad, sigma 1e-300 rad, alpha 1e300
  // rad (one such sample made every fit of its window fail, or an `ok` estimate 3.7 sigma off).
  bool absurd = false;
  // A sample held back and sent right after the next one sent (a swapped pair: the service
  // counts it seq_reordered and, older than what it already accepted, refuses it out_of_order).
  bool reorder = false;
};

struct SimulatorOptions {
  std::uint32_t channels = 16;
  double rate_hz = 10.0;
  double duration_s = 10.0;
  std::uint64_t seed = 1;
  std::string channel_prefix = "ch";
  double max_abs_s_beta_rad = 0.5 * core::kDegToRad;  // |S_beta| uniform below
  double max_abs_s_alpha_rad = 1.0 * core::kDegToRad;
  double sigma_beta_rad = 10.0 * core::kArcsecToRad;
  double sigma_alpha_rad = 10.0 * core::kArcsecToRad;
  double arc_rad = 90.0 * core::kDegToRad;  // alpha swept over the run
  bool send_sigmas = true;  // false: samples carry sigma 0 (the service's default applies)
  std::uint32_t fault_channels = 0;
  double fault_rate = 0.05;  // per sample of a fault channel
  FaultKinds faults;
  std::int64_t t0_ns = 0;  // epoch of the first sample
};

struct ChannelTruth {
  std::string channel_id;
  double s_beta_rad = 0, s_alpha_rad = 0;
  double plane_inclination_rad = 0, plane_node_rad = 0;
  double sigma_beta_rad = 0, sigma_alpha_rad = 0;
  bool faulty = false;
  std::uint64_t sent = 0;  // samples emitted (including injected faults)
  std::uint64_t injected_nan = 0, injected_duplicate = 0, injected_backwards = 0;
  std::uint64_t injected_dropout = 0, nonplanar_samples = 0;
  std::uint64_t injected_future = 0, injected_absurd_sigma = 0, injected_absurd_alpha = 0;
  std::uint64_t injected_reordered = 0;
  // Dropouts with a sample sent before and after them: the seq gaps a receiver can see (one
  // before the first sample sent, or after the last, leaves no trace).
  std::uint64_t injected_dropout_detectable = 0;
};

class Simulator {
 public:
  explicit Simulator(const SimulatorOptions& options);

  std::uint64_t total_ticks() const { return ticks_; }
  // Appends the samples channel k emits at tick i (0, 1 or 2 samples) to *out.
  void Emit(std::uint32_t k, std::uint64_t tick, std::vector<InputSample>* out);
  const std::vector<ChannelTruth>& truth() const { return truth_; }
  // {"channels":{"<id>":{"s_beta_rad":..,"s_alpha_rad":..,...}}, "options":{...}}
  std::string TruthJson() const;

 private:
  struct State {
    double alpha0_rad;
    double omega_rad_per_s;
    std::uint64_t seq = 0;
    std::int64_t last_t_ns = 0;
    InputSample last;
    bool has_last = false;
    InputSample held;  // the reorder fault's sample, sent after the next one
    bool has_held = false;
    bool has_sent = false;
    std::uint64_t pending_dropouts = 0;  // since the last sample sent (after the first)
  };
  void EmitOne(std::uint32_t k, std::uint64_t tick, std::vector<InputSample>* out);
  static void SendHeld(State& s, ChannelTruth& t, std::vector<InputSample>* out);
  SimulatorOptions opt_;
  std::uint64_t ticks_;
  std::vector<ChannelTruth> truth_;
  std::vector<State> state_;
  std::mt19937_64 rng_;
};

}  // namespace goniobias::service
