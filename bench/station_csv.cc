// Writes a station-like recorded CSV for the offline-at-scale benchmark (bench/offline_estimate.sh,
// docs/performance.md "Offline estimate at scale"): a file of the size a station records in a
// month, not a test case. Deterministic for a given seed.
//
// The station: `sensors` az/el sensors, each with two target channels (S042/T1, S042/T2) and
// `passes` straight-leg passes spread over 30 days, alternating between its channels. A pass lasts
// 3-5 min at 10 Hz, with 3-5" noise and a constant elevation bias per sensor of up to +-120"; the
// aircraft starts 10-40 km away at 1.5-9 km height and flies roughly towards the sensor at
// 200 m/s (core/synthetic_leg.h). Rows are written in time order over the whole file, as a
// recorder interleaves its channels: so each channel's rows are in time order.
//
// Usage: station_csv OUT.csv [sensors=100] [passes=12] [seed=1]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "goniobias/core/synthetic_leg.h"

namespace {

using goniobias::core::kArcsecToRad;
using goniobias::core::kPi;
using goniobias::core::Sample;

struct Row {
  int channel = 0;
  Sample sample;
};

constexpr std::int64_t kDayNs = 86'400'000'000'000LL;

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT.csv [sensors=100] [passes=12] [seed=1]\n", argv[0]);
    return 2;
  }
  const int sensors = argc > 2 ? std::atoi(argv[2]) : 100;
  const int passes = argc > 3 ? std::atoi(argv[3]) : 12;
  const unsigned long seed = argc > 4 ? std::strtoul(argv[4], nullptr, 10) : 1;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<std::string> ids;
  std::vector<Row> rows;
  for (int s = 0; s < sensors; ++s) {
    char id[32];
    for (int c = 1; c <= 2; ++c) {
      std::snprintf(id, sizeof id, "S%03d/T%d", s, c);
      ids.push_back(id);
    }
    const double bias_rad = (2.0 * u(rng) - 1.0) * 120.0 * kArcsecToRad;
    // Pass start times: distinct slots over 30 days, so that one channel's passes never overlap.
    std::vector<std::int64_t> starts;
    for (int p = 0; p < passes; ++p) {
      starts.push_back((static_cast<std::int64_t>(p) * 30 * kDayNs) / passes +
                       static_cast<std::int64_t>(u(rng) * 0.5 * 30.0 * kDayNs / passes));
    }
    for (int p = 0; p < passes; ++p) {
      goniobias::core::StraightLegSpec spec;
      const double range_m = 10'000.0 + 30'000.0 * u(rng);
      const double height_m = 1'500.0 + 7'500.0 * u(rng);
      const double bearing_rad = 2.0 * kPi * u(rng);
      // Roughly towards the sensor: aimed at a point up to 3 km beside it.
      const double miss_m = 3'000.0 * (2.0 * u(rng) - 1.0);
      const double e0 = range_m * std::sin(bearing_rad), n0 = range_m * std::cos(bearing_rad);
      const double te = -e0 + miss_m * std::cos(bearing_rad),
                   tn = -n0 - miss_m * std::sin(bearing_rad);
      const double norm = std::hypot(te, tn);
      spec.start_enu_m = {e0, n0, height_m};
      spec.velocity_enu_mps = {200.0 * te / norm, 200.0 * tn / norm, 0.0};
      spec.duration_s = 180.0 + 120.0 * u(rng);
      spec.t0_ns = 1'700'000'000'000'000'000LL + starts[static_cast<std::size_t>(p)];
      spec.s_beta_rad = bias_rad;
      const double noise_rad = (3.0 + 2.0 * u(rng)) * kArcsecToRad;
      spec.sigma_beta_rad = noise_rad;
      spec.sigma_alpha_rad = noise_rad;
      const int channel = 2 * s + (p % 2);
      for (const Sample& smp : goniobias::core::MakeStraightLeg(spec, rng)) {
        rows.push_back({channel, smp});
      }
    }
  }
  std::stable_sort(rows.begin(), rows.end(),
                   [](const Row& a, const Row& b) { return a.sample.t_ns < b.sample.t_ns; });
  std::FILE* out = std::fopen(argv[1], "w");
  if (out == nullptr) {
    std::fprintf(stderr, "%s: cannot write\n", argv[1]);
    return 2;
  }
  std::fputs("channel_id,t_s,beta_rad,alpha_rad,sigma_beta_arcsec,sigma_alpha_arcsec\n", out);
  for (const Row& r : rows) {
    const Sample& s = r.sample;
    std::fprintf(out, "%s,%lld.%09lld,%.12f,%.12f,%.3f,%.3f\n",
                 ids[static_cast<std::size_t>(r.channel)].c_str(),
                 static_cast<long long>(s.t_ns / 1'000'000'000LL),
                 static_cast<long long>(s.t_ns % 1'000'000'000LL), s.beta_rad, s.alpha_rad,
                 s.sigma_beta_rad / kArcsecToRad, s.sigma_alpha_rad / kArcsecToRad);
  }
  std::fclose(out);
  std::fprintf(stderr, "%s: %zu rows, %zu channels\n", argv[1], rows.size(), ids.size());
  return 0;
}
