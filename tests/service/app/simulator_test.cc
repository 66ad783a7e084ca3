// The simulator offline: what its truth says it injected is what it emits, so the live fault
// tests can hold the service's counters to exact numbers; and what it sends stays within the
// service's default bounds.
#include "app/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <set>
#include <vector>

#include "config/service_config.h"
#include "goniobias/core/types.h"

namespace goniobias::service {
namespace {

constexpr std::uint32_t kChannels = 20, kFaulty = 6;

SimulatorOptions FaultyRun() {
  SimulatorOptions o;
  o.channels = kChannels;
  o.rate_hz = 25.0;
  o.duration_s = 8.0;
  o.seed = 92;  // the live test's seed: its ch00005 drops both its first and its last sample
  o.fault_channels = kFaulty;
  o.fault_rate = 0.08;
  o.faults.reorder = true;
  o.faults.duplicate = true;
  o.faults.dropout = true;
  return o;
}

// As `simulate` sends them: tick by tick, channel by channel.
std::vector<std::vector<InputSample>> EmitAll(Simulator& sim) {
  std::vector<std::vector<InputSample>> per(kChannels);
  std::vector<InputSample> out;
  for (std::uint64_t tick = 0; tick < sim.total_ticks(); ++tick) {
    for (std::uint32_t k = 0; k < kChannels; ++k) {
      out.clear();
      sim.Emit(k, tick, &out);
      per[k].insert(per[k].end(), out.begin(), out.end());
    }
  }
  return per;
}

TEST(SimulatorFaults, TruthCountsWhatAReceiverCanSee) {
  Simulator sim(FaultyRun());
  const auto per = EmitAll(sim);
  std::uint64_t edge_dropouts = 0, reordered = 0;
  for (std::uint32_t k = 0; k < kChannels; ++k) {
    const ChannelTruth& t = sim.truth()[k];
    SCOPED_TRACE(t.channel_id);
    ASSERT_EQ(per[k].size(), t.sent);
    // What a receiver sees: seqs never received between the first and the last received
    // (gaps), samples arriving after a later seq that are not repeats (reordered), repeats.
    std::set<std::uint64_t> seen;
    std::uint64_t max_seq = 0, late = 0, repeats = 0;
    for (std::size_t i = 0; i < per[k].size(); ++i) {
      const InputSample& s = per[k][i];
      if (!seen.insert(s.seq).second) {
        ++repeats;
      } else if (s.seq < max_seq) {
        ++late;
        // A swapped pair: the held sample comes right after the one that overtook it.
        EXPECT_GT(per[k][i - 1].seq, s.seq) << i;
      }
      max_seq = std::max(max_seq, s.seq);
    }
    const std::uint64_t gaps = *seen.rbegin() - *seen.begin() + 1 - seen.size();
    EXPECT_EQ(gaps, t.injected_dropout_detectable);
    EXPECT_EQ(late, t.injected_reordered);
    EXPECT_EQ(repeats, t.injected_duplicate);
    EXPECT_LE(t.injected_dropout_detectable, t.injected_dropout);
    edge_dropouts += t.injected_dropout - t.injected_dropout_detectable;
    reordered += t.injected_reordered;
    if (k >= kFaulty) {
      EXPECT_EQ(t.sent, sim.total_ticks()) << "a clean channel";
    }
  }
  EXPECT_GT(reordered, 0u);
  EXPECT_EQ(edge_dropouts, 2u) << "seed 92 drops ch00005's first and last sample";
}

// An arc of many turns (the soak's --arc-deg 3000: 8.3 turns) goes out wrapped into one turn,
// so the service's default bound refuses none of it; the absurd-alpha fault still goes out as is.
TEST(SimulatorAlpha, AnArcOfManyTurnsIsSentWithinTheServicesBound) {
  SimulatorOptions o;
  o.channels = 4;
  o.rate_hz = 100.0;
  o.duration_s = 10.0;
  o.arc_rad = 3000.0 * core::kDegToRad;
  o.seed = 26;
  o.fault_channels = 1;
  o.fault_rate = 0.05;
  o.faults.absurd = true;
  Simulator sim(o);
  const core::SampleBounds service_default = ServiceConfig{}.channel.bounds;
  std::uint64_t refused_good = 0, refused_absurd = 0, beyond_one_turn = 0, sent = 0;
  std::vector<InputSample> out;
  for (std::uint64_t tick = 0; tick < sim.total_ticks(); ++tick) {
    for (std::uint32_t k = 0; k < o.channels; ++k) {
      out.clear();
      sim.Emit(k, tick, &out);
      for (const InputSample& s : out) {
        ++sent;
        const bool absurd = std::abs(s.sample.alpha_rad) > 1e100;
        if (!absurd && std::abs(s.sample.alpha_rad) > core::kPi) ++beyond_one_turn;
        const core::Status bounds = core::CheckSampleBounds(s.sample, service_default);
        if (!bounds.ok() && bounds.error().code == core::ErrorCode::kAlphaOutOfRange) {
          ++(absurd ? refused_absurd : refused_good);
        }
      }
    }
  }
  EXPECT_EQ(refused_good, 0u) << "of " << sent << " samples";
  EXPECT_EQ(beyond_one_turn, 0u) << "of " << sent << " samples";
  EXPECT_EQ(refused_absurd, sim.truth()[0].injected_absurd_alpha);
  EXPECT_GT(sim.truth()[0].injected_absurd_alpha, 0u);
}

}  // namespace
}  // namespace goniobias::service
